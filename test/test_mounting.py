"""laser_node.mounting: laser_left's mounting from TF, laser_right's handed back as URDF and TF (no ROS)."""
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from laser_node import geometry, mounting
from laser_node.combiner import LEFT_TO_BASE, RIGHT_TO_BASE


def rotation_rpy(roll, pitch, yaw):
    """The URDF's convention written out on its own: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def pose(xyz, roll, pitch, yaw):
    m = np.eye(4)
    m[:3, :3] = rotation_rpy(roll, pitch, yaw)
    m[:3, 3] = xyz
    return m


def quaternion_of_yaw(yaw):
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def test_a_level_mounting_on_tf_is_the_planar_left_to_base_whatever_its_height():
    m = mounting.pose_matrix((0.10, 0.10, 0.23), quaternion_of_yaw(LEFT_TO_BASE[2]))
    assert mounting.planar_mounting(m) == pytest.approx(LEFT_TO_BASE, abs=1e-12)


def test_a_slightly_tilted_mounting_is_taken_but_a_leaning_or_upside_down_one_is_refused_naming_the_frames():
    assert mounting.planar_mounting(pose((0.1, 0.1, 0.2), 0.0, math.radians(2.0), 1.0))[2] == pytest.approx(1.0)
    with pytest.raises(mounting.MountingError, match=r'base_footprint -> laser_left leans 10\.0 deg.*pitch 10\.0'):
        mounting.planar_mounting(pose((0.1, 0.1, 0.2), 0.0, math.radians(10.0), 1.0))
    with pytest.raises(mounting.MountingError, match='upside down.*URDF'):
        mounting.planar_mounting(pose((0.1, 0.1, 0.2), math.pi, 0.0, 1.0))


def test_a_zero_quaternion_is_refused_not_divided_by():
    with pytest.raises(mounting.MountingError, match='not a rotation'):
        mounting.pose_matrix((0, 0, 0), (0, 0, 0, 0))


def test_rpy_inverts_the_urdf_convention_and_the_quaternion_agrees():
    for angles in [(0.1, -0.2, 2.5), (-3.0, 0.4, -1.2), (0.0, 0.0, -1.1781)]:
        assert mounting.rpy(rotation_rpy(*angles)) == pytest.approx(angles, abs=1e-12)
    # A quaternion of a yaw alone and the yaw's rotation are one matrix.
    assert mounting.quaternion_matrix(*quaternion_of_yaw(0.7)) == pytest.approx(rotation_rpy(0, 0, 0.7), abs=1e-12)
    # And back, the quaternion published on /tf_static, through every branch (half turns included).
    for angles in [(0.1, -0.2, 2.5), (math.pi, 0.0, 0.0), (0.0, math.pi, 0.3), (0.0, 0.0, math.pi), (0, 0, -1.1781)]:
        r = rotation_rpy(*angles)
        q = mounting.rotation_quaternion(r)
        assert q[3] >= 0.0 and math.isclose(sum(v * v for v in q), 1.0)
        assert mounting.quaternion_matrix(*q) == pytest.approx(r, abs=1e-12)


def contract_right_to_left():
    """transform.txt of the contract's mountings: laser_right into laser_left."""
    return geometry.invert(geometry.se2_to_matrix(*LEFT_TO_BASE)) @ geometry.se2_to_matrix(*RIGHT_TO_BASE)


def test_laser_right_in_base_footprint_is_left_to_base_then_the_calibration():
    right = mounting.right_mounting(mounting.left_matrix(LEFT_TO_BASE, height=0.2), contract_right_to_left())
    assert geometry.matrix_to_se2(right) == pytest.approx(RIGHT_TO_BASE, abs=1e-12)
    assert right[2, 3] == pytest.approx(0.2)  # the calibration is planar: laser_right at laser_left's height


def parse_origin(text):
    """The matrix a URDF parser builds from the snippet's <origin>, and the joint element."""
    joint = ET.fromstring(text[text.index('<joint'):])
    origin = joint.find('origin')
    xyz = [float(v) for v in origin.get('xyz').split()]
    return pose(xyz, *[float(v) for v in origin.get('rpy').split()]), joint


def test_the_urdf_joint_places_laser_right_where_the_calibration_puts_it():
    right = mounting.right_mounting(mounting.left_matrix(LEFT_TO_BASE, 0.2), contract_right_to_left())
    text = mounting.urdf_joint(right, note='from laser_node -- calibration of today')
    parsed, joint = parse_origin(text)
    assert (joint.get('type'), joint.find('parent').get('link'), joint.find('child').get('link')) == \
        ('fixed', 'base_footprint', 'laser_right')
    assert parsed == pytest.approx(right, abs=2e-6)  # 6 decimals: a micrometre, a microradian
    assert '-- calibration' not in text  # '--' would end the XML comment early
    # A tilted mounting (from a URDF via ~use_tf) keeps its roll and pitch through the snippet.
    tilted = mounting.right_mounting(pose((0.1, 0.1, 0.3), 0.02, -0.03, 1.1781), contract_right_to_left())
    assert parse_origin(mounting.urdf_joint(tilted))[0] == pytest.approx(tilted, abs=2e-6)


def test_the_static_transform_publisher_line_gives_yaw_pitch_roll_in_tf2s_order():
    tilted = mounting.right_mounting(pose((0.1, 0.1, 0.3), 0.02, -0.03, 1.1781), contract_right_to_left())
    text = mounting.static_transform_publisher(tilted, note='calibrated')
    line = next(l for l in text.splitlines() if l.startswith('rosrun'))
    words = line.split()
    assert words[:3] == ['rosrun', 'tf2_ros', 'static_transform_publisher']
    x, y, z, yaw, pitch, roll = [float(w) for w in words[3:9]]
    assert words[9:] == ['base_footprint', 'laser_right']
    assert pose((x, y, z), roll, pitch, yaw) == pytest.approx(tilted, abs=2e-6)
    node = ET.fromstring(next(l for l in text.splitlines() if l.startswith('<node')))
    assert node.get('args') == ' '.join(words[3:])
    assert (node.get('pkg'), node.get('type')) == ('tf2_ros', 'static_transform_publisher')


def test_the_snippets_are_written_beside_the_transform_file_and_a_failed_write_keeps_the_old_ones(tmp_path,
                                                                                                   monkeypatch):
    transform = tmp_path / 'robot_a.txt'
    right = mounting.right_mounting(mounting.left_matrix(LEFT_TO_BASE), contract_right_to_left())
    urdf, tf = mounting.write_mounting(str(transform), right, note='first')
    assert (urdf, tf) == (str(tmp_path / 'robot_a_laser_right_joint.urdf'),
                          str(tmp_path / 'robot_a_laser_right_static_tf.txt'))
    assert parse_origin(open(urdf).read())[0] == pytest.approx(right, abs=2e-6)
    before = open(urdf).read(), open(tf).read()

    def failing(path, text):
        with open(path, 'w') as f:
            f.write(text[:10])
        raise OSError('disk full')
    monkeypatch.setattr(mounting, '_write_text', failing)
    with pytest.raises(OSError, match='disk full'):
        mounting.write_mounting(str(transform), mounting.left_matrix((0.0, 0.0, 0.0)), note='second')
    assert (open(urdf).read(), open(tf).read()) == before
    assert sorted(os.listdir(tmp_path)) == ['robot_a_laser_right_joint.urdf', 'robot_a_laser_right_static_tf.txt']

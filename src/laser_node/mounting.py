"""The scanners' mountings as TF and a URDF give them, and back (no ROS).

laser_node works in the floor plane: ~left_to_base is (x, y, yaw) of
laser_left in base_footprint, and transform.txt maps laser_right into
laser_left. A robot's URDF gives the same mountings in 3D (robot_state_publisher
puts them on TF). `planar_mounting` takes laser_left's from there (the nodes'
~use_tf); `right_mounting` with `urdf_joint` and `static_transform_publisher`
hand the calibrated laser_right back in the integrator's terms, and
`write_mounting` saves both next to the transform file.

Angles follow REP 103 and the URDF: rpy are fixed-axis roll, pitch, yaw,
R = Rz(yaw) Ry(pitch) Rx(roll); tf2_ros' static_transform_publisher takes the
same angles in the order yaw pitch roll.
"""
import math
import os

import numpy as np

from laser_node import files, geometry

# The frames of the contract (interface.md).
BASE_FRAME, LEFT_FRAME, RIGHT_FRAME = 'base_footprint', 'laser_left', 'laser_right'

# A scanner whose scan plane leans more than this from the floor's is not one laser_node can use as a
# planar scanner: its points would be foreshortened by more than 1 - cos(5 deg) = 0.4 % (4 mm at 1 m),
# and one mounted upside down (roll 180 deg) mirrors its scan.
MAX_TILT = math.radians(5.0)


class MountingError(ValueError):
    """A mounting laser_node cannot use as a planar scanner; the message says which and what to do."""


def quaternion_matrix(x, y, z, w):
    """3x3 rotation of a quaternion (normalised here: TF's are, a hand-typed one may not be)."""
    q = np.array([x, y, z, w], dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < 1e-9:
        raise MountingError('the quaternion (%g, %g, %g, %g) is not a rotation' % (x, y, z, w))
    x, y, z, w = q / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_quaternion(rotation):
    """(x, y, z, w) of a 3x3 rotation, w >= 0 (Shepperd's method: exact near every angle)."""
    r = np.asarray(rotation, dtype=float)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0] * 4
        q[i], q[j], q[k], q[3] = 0.25 * s, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s, (r[k, j] - r[j, k]) / s
    q = np.array(q)
    return tuple(float(v) for v in (q if q[3] >= 0.0 else -q))


def pose_matrix(translation, quaternion):
    """4x4 of a translation (x, y, z) [m] and a quaternion (x, y, z, w), as a TF transform gives them."""
    m = np.eye(4)
    m[:3, :3] = quaternion_matrix(*quaternion)
    m[:3, 3] = [float(v) for v in translation]
    return m


def rpy(rotation):
    """(roll, pitch, yaw) [rad] of a 3x3 rotation, the URDF's fixed-axis angles."""
    r = np.asarray(rotation, dtype=float)
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    if abs(r[2, 0]) < 1.0 - 1e-12:
        return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])
    return 0.0, pitch, math.atan2(-r[0, 1], r[1, 1])  # pitch +-90 deg: roll and yaw are one angle


def tilt(matrix):
    """Angle [rad] between the child frame's z axis and the parent's: 0 for a scanner scanning level."""
    return math.acos(max(-1.0, min(1.0, float(np.asarray(matrix, dtype=float)[2, 2]))))


def planar_mounting(matrix, parent=BASE_FRAME, child=LEFT_FRAME):
    """(x, y, yaw) of a 4x4 mounting in the floor plane; MountingError when it leans beyond MAX_TILT."""
    m = np.asarray(matrix, dtype=float)
    leaning = tilt(m)
    if leaning > MAX_TILT:
        roll, pitch, _ = rpy(m[:3, :3])
        raise MountingError(
            '%s -> %s leans %.1f deg from the floor plane (roll %.1f, pitch %.1f deg%s); laser_node needs '
            'scanners that scan parallel to the floor (within %.0f deg): fix the joint in the URDF, or mount '
            'the scanner level' % (parent, child, math.degrees(leaning), math.degrees(roll), math.degrees(pitch),
                                   ': upside down' if leaning > math.pi / 2 else '', math.degrees(MAX_TILT)))
    return geometry.matrix_to_se2(m)


def left_matrix(left_to_base, height=0.0):
    """4x4 of laser_left in base_footprint from ~left_to_base (x, y, yaw) at `height` [m] above the floor."""
    m = geometry.se2_to_matrix(*left_to_base)
    m[2, 3] = float(height)
    return m


def right_mounting(left_to_base_matrix, right_to_left):
    """4x4 of laser_right in base_footprint: laser_left's mounting followed by transform.txt."""
    return np.asarray(left_to_base_matrix, dtype=float) @ np.asarray(right_to_left, dtype=float)


def _origin(matrix):
    m = np.asarray(matrix, dtype=float)
    return [float(v) for v in m[:3, 3]], list(rpy(m[:3, :3]))


def _numbers(values):
    return ' '.join('%.6f' % (0.0 if abs(v) < 5e-7 else v) for v in values)  # no "-0.000000"


def urdf_joint(matrix, parent=BASE_FRAME, child=RIGHT_FRAME, note=''):
    """A URDF fixed joint placing `child` in `parent` at `matrix`, with an XML comment saying `note`."""
    xyz, angles = _origin(matrix)
    comment = '<!-- %s -->\n' % note.replace('--', '- -') if note else ''
    return ('%s<joint name="%s_joint" type="fixed">\n'
            '  <parent link="%s"/>\n'
            '  <child link="%s"/>\n'
            '  <origin xyz="%s" rpy="%s"/>\n'
            '</joint>\n' % (comment, child, parent, child, _numbers(xyz), _numbers(angles)))


def static_transform_publisher(matrix, parent=BASE_FRAME, child=RIGHT_FRAME, note=''):
    """The same mounting as a `rosrun tf2_ros static_transform_publisher` line and as a launch <node>."""
    xyz, (roll, pitch, yaw) = _origin(matrix)
    args = '%s %s %s' % (_numbers(xyz), _numbers([yaw, pitch, roll]), '%s %s' % (parent, child))
    return ('%s# x y z [m] yaw pitch roll [rad] parent child\n'
            'rosrun tf2_ros static_transform_publisher %s\n'
            '<node pkg="tf2_ros" type="static_transform_publisher" name="%s_mounting" args="%s"/>\n'
            % ('# %s\n' % note if note else '', args, child, args))


def mounting_files(transform_file):
    """(URDF joint file, static_transform_publisher file) written beside `transform_file`."""
    stem = os.path.splitext(os.path.abspath(os.path.expanduser(transform_file)))[0]
    return stem + '_laser_right_joint.urdf', stem + '_laser_right_static_tf.txt'


def write_mounting(transform_file, matrix, note=''):
    """Write laser_right's mounting (base_footprint -> laser_right) as both snippets, each atomically.

    Returns the two paths (mounting_files). A failed write leaves the file it
    would have replaced as it was.
    """
    urdf_path, tf_path = mounting_files(transform_file)
    for path, text in ((urdf_path, urdf_joint(matrix, note=note)),
                       (tf_path, static_transform_publisher(matrix, note=note))):
        files.atomic_write(path, lambda tmp, text=text: _write_text(tmp, text))
    return urdf_path, tf_path


def _write_text(path, text):
    with open(path, 'w') as f:
        f.write(text)

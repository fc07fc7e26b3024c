"""Core helpers without a ROS master: scan projection, SE(2), clouds, transform.txt."""
import math
import os
import stat

import numpy as np
import pytest
from std_msgs.msg import Header

from laser_node import cloud, files, geometry, scan
from rostest_util import REAL_BAG


def real_scans(limit=None):
    if not REAL_BAG.exists():
        pytest.skip('real URG-04LX bag not found at %s (the ../shared folder beside the clone); '
                    'these tests need it' % REAL_BAG)
    import rosbag
    with rosbag.Bag(str(REAL_BAG)) as bag:
        for i, (_, msg, _) in enumerate(bag.read_messages(topics=['/scan'])):
            if limit is not None and i >= limit:
                break
            yield msg


def test_projection_matches_polar_formula_on_every_valid_beam_of_real_scans():
    checked = dropped = 0
    for msg in real_scans():
        pts = scan.laser_scan_to_points(msg)
        r = np.asarray(msg.ranges)
        theta = msg.angle_min + msg.angle_increment * np.arange(r.size)
        ok = np.isfinite(r) & (r >= msg.range_min) & (r <= msg.range_max)
        expected = np.column_stack((r[ok] * np.cos(theta[ok]), r[ok] * np.sin(theta[ok])))
        assert pts.shape == expected.shape
        np.testing.assert_allclose(pts, expected, rtol=0, atol=1e-12)
        # no projected point comes from an error code: all lie beyond range_min
        assert np.all(np.hypot(pts[:, 0], pts[:, 1]) >= msg.range_min - 1e-12)
        checked += ok.sum()
        dropped += (~ok).sum()
    # the bag's README counts 13,342 error codes below range_min
    assert dropped >= 13000
    assert checked > 200000


def test_projection_drops_inf_nan_codes_and_far():
    ranges = [1.0, float('inf'), float('nan'), 0.0, 0.007, 0.015, 6.0, 2.0]
    pts = scan.scan_to_points(ranges, 0.0, math.pi / 2, 0.02, 5.6)
    np.testing.assert_allclose(pts, [[1.0, 0.0], [2.0 * math.cos(7 * math.pi / 2), 2.0 * math.sin(7 * math.pi / 2)]],
                               atol=1e-12)


@pytest.mark.parametrize('pose', [(0.0, 0.0, 0.0), (0.3, -0.2, 0.35), (-1.0, 2.0, -3.0)])
def test_se2_round_trip_and_inverse(pose):
    m = geometry.se2_to_matrix(*pose)
    x, y, yaw = geometry.matrix_to_se2(m)
    assert (x, y) == pytest.approx(pose[:2])
    assert geometry.wrap_angle(yaw - pose[2]) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(geometry.invert(m) @ m, np.eye(4), atol=1e-12)
    a, b = (0.5, 0.1, 0.3), pose
    composed = geometry.compose_se2(a, b)
    np.testing.assert_allclose(geometry.se2_to_matrix(*composed),
                               geometry.se2_to_matrix(*a) @ geometry.se2_to_matrix(*b), atol=1e-12)
    np.testing.assert_allclose(geometry.relative_se2(a, composed), b[:2] + (geometry.wrap_angle(b[2]),),
                               atol=1e-12)


def test_quaternion_yaw_of_the_simulators_quaternions():
    from laser_node.sim.messages import yaw_quaternion
    for yaw in (0.0, 0.3, -2.0, 3.1):
        assert geometry.quaternion_yaw(yaw_quaternion(yaw)) == pytest.approx(yaw, abs=1e-12)


def test_transform_points_2d_and_3d():
    m = geometry.se2_to_matrix(1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(geometry.transform_points(m, [[1.0, 0.0]]), [[1.0, 3.0]], atol=1e-12)
    np.testing.assert_allclose(geometry.transform_points(m, [[1.0, 0.0, 0.5]]), [[1.0, 3.0, 0.5]], atol=1e-12)
    with pytest.raises(ValueError):
        geometry.transform_points(m, [1.0, 2.0])


def test_point_cloud2_round_trip():
    pts = np.random.default_rng(1).normal(size=(500, 3))
    msg = cloud.points_to_cloud(pts, Header(frame_id='base_footprint'))
    assert msg.width == 500 and msg.point_step == 12 and len(msg.data) == 6000
    np.testing.assert_allclose(cloud.cloud_to_points(msg), pts.astype(np.float32), atol=0)
    flat = cloud.cloud_to_points(cloud.points_to_cloud(pts[:, :2], Header()))
    assert np.all(flat[:, 2] == 0.0)
    assert cloud.cloud_to_points(cloud.points_to_cloud(np.zeros((0, 2)), Header())).shape == (0, 3)


def test_transform_file_round_trip(tmp_path):
    m = geometry.se2_to_matrix(0.0123, -0.1999, 3.92699)
    path = tmp_path / 'sub' / 'transform.txt'
    files.write_transform(str(path), m)
    np.testing.assert_allclose(np.loadtxt(str(path)), m, atol=1e-11)
    np.testing.assert_allclose(files.read_transform(str(path)), m, atol=1e-11)
    assert not [p for p in path.parent.iterdir() if p.name != 'transform.txt'], 'temp file left behind'


@pytest.mark.parametrize('content, words', [
    (None, 'does not exist'),
    ('1 0 0\n0 1 0\n0 0 1\n', '3x3'),
    ('garbage here\n', 'not readable'),
    ('1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 nan\n', 'NaN'),
    ('2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n', 'not a rigid'),
    ('1 0 0 0\n0 -1 0 0\n0 0 1 0\n0 0 0 1\n', 'mirror image'),          # determinant -1: orthonormal
    ('1 0 0 1e300\n0 1 0 0\n0 0 1 0\n0 0 0 1\n', 'not a mounting'),     # finite, absurd
    ('1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 inf\n', 'NaN or inf'),
])
def test_transform_file_errors_name_the_file_and_the_fix(tmp_path, content, words):
    path = tmp_path / 'transform.txt'
    if content is not None:
        path.write_text(content)
    with pytest.raises(files.TransformFileError) as err:
        files.read_transform(str(path))
    assert str(path) in str(err.value) and words in str(err.value)
    assert 'calibration' in str(err.value)


def test_failed_atomic_write_keeps_the_old_file(tmp_path):
    path = tmp_path / 'transform.txt'
    path.write_text('the user made this\n')

    def broken(tmp):
        with open(tmp, 'w') as f:
            f.write('half')
        raise RuntimeError('disk full')
    with pytest.raises(RuntimeError):
        files.atomic_write(str(path), broken)
    assert path.read_text() == 'the user made this\n'
    assert os.listdir(str(tmp_path)) == ['transform.txt']
    with pytest.raises(ValueError):
        files.write_transform(str(path), np.full((4, 4), np.nan))
    assert path.read_text() == 'the user made this\n'


def test_check_writable(tmp_path):
    assert files.check_writable(str(tmp_path / 'new' / 'deeper' / 'f.txt')) is None
    ro = tmp_path / 'ro'
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        if os.access(str(ro), os.W_OK):
            pytest.skip('running as root: permissions are not enforced')
        assert 'not writable' in files.check_writable(str(ro / 'f.txt'))
    finally:
        ro.chmod(stat.S_IRWXU)
    (tmp_path / 'file').write_text('')
    assert 'not a directory' in files.check_writable(str(tmp_path / 'file' / 'x.txt'))


# ------------------------------------------------------------------ line model (laser_node.lines)
def ordered_corner(noise=0.0, seed=0):
    """A right-angle corner 0.5 m ahead swept by a scanner at the origin: 2 mm spacing."""
    rng = np.random.default_rng(seed)
    corner = np.array([0.5, 0.0])
    arm = np.linspace(0.3, 0.0, 150, endpoint=False)[:, None]
    left = corner + arm * np.array([-1.0, -1.0]) / math.sqrt(2.0)
    right = corner + arm[::-1] * np.array([-1.0, 1.0]) / math.sqrt(2.0)
    pts = np.vstack((left, corner, right))
    return pts + rng.normal(0.0, noise, pts.shape)


def test_segments_split_at_the_corner_and_at_gaps():
    from laser_node import lines
    pts = ordered_corner()
    segs = lines.segments(pts, max_gap=0.03, tolerance=0.003, min_points=8)
    assert segs == [(0, 151), (150, 301)]     # the corner point ends one piece and starts the next
    gapped = np.vstack((pts[:100], pts[100:150] + [0.0, 0.1]))
    assert len(lines.segments(gapped, 0.03, 0.003, 8)) == 2
    assert lines.segments(pts[:5], 0.03, 0.003, 8) == []


def test_line_model_averages_the_noise_along_each_piece():
    from laser_node import lines
    pts = ordered_corner(noise=0.002, seed=3)
    model, normals = lines.line_model(pts, max_gap=0.03, tolerance=0.008, min_points=8)
    exact = ordered_corner()
    on = np.linalg.norm(normals, axis=1) > 0
    assert on.sum() > 280
    np.testing.assert_allclose(np.linalg.norm(normals[on], axis=1), 1.0)
    assert (np.einsum('ij,ij->i', normals[on], model[on]) < 0).all()     # facing the scanner
    # across the line the model is far closer to the truth than the raw points
    off_model = np.abs(np.einsum('ij,ij->i', normals[on], model[on] - exact[on]))
    off_raw = np.abs(np.einsum('ij,ij->i', normals[on], pts[on] - exact[on]))
    assert np.median(off_model) < 0.25 * np.median(off_raw)
    # a return far off its piece (a post in front of the board) constrains nothing
    pts[40] += normals[40] * -0.02
    _, normals = lines.line_model(pts, max_gap=0.03, tolerance=0.008, min_points=8)
    assert not normals[40].any()


# ------------------------------------------------------------------ parameter types (laser_node.params)
def test_parameter_values_are_checked_against_their_defaults():
    from laser_node.params import ParameterError, coerce
    assert coerce('cycles', 10.0, 0) == 10 and isinstance(coerce('cycles', 10.0, 0), int)
    assert coerce('max_rms', 1, 0.01) == 1.0 and isinstance(coerce('max_rms', 1, 0.01), float)
    assert coerce('limit', float('inf'), float('inf')) == float('inf')   # an infinite default may stay so
    assert coerce('left_to_base', [0, 0.1, 1], (0.1, 0.1, 1.1781)) == (0.0, 0.1, 1.0)
    assert coerce('coarse_distances', (0.2,), [1.0, 0.5]) == [0.2]
    for name, value, default, message in [
            ('save_transform', 0, True, 'true or false'),
            ('cycles', 2.5, 0, 'whole number'),
            ('cycles', True, 0, 'number'),
            ('max_rms', float('nan'), 0.01, 'finite number'),
            ('max_rms', float('inf'), 0.01, 'finite number'),
            ('left_to_base', [0.1, 0.1], (0.1, 0.1, 1.1781), 'list of 3 numbers'),
            ('coarse_distances', ['a'], [1.0], 'list of any numbers'),
            ('transform_file', 3, '~/t.txt', 'string')]:
        with pytest.raises(ParameterError, match=r'~%s must be .*%s' % (name, message)):
            coerce(name, value, default)


def test_aligner_survives_a_cloud_the_icp_refuses_while_tracking():
    """The binding raises ValueError for a cloud it cannot align (too few points after the
    filter, say); the tracker counts it untrusted, and re-finding from the last pose after
    reacquire_after such frames must not raise it again."""
    from laser_node.aligner import AlignerParams, Alignment, DockAligner

    class RefusingIcp:
        def set_reference(self, _points):
            pass

        def align_reference_onto(self, *_args, **_kwargs):
            raise ValueError('source has too few points')

    aligner = DockAligner(np.zeros((20, 2)), RefusingIcp(), AlignerParams(reacquire_after=2))
    aligner.last = Alignment(np.eye(4), 1e-5, 3e-3, 1.0, True, 'tracking')
    aligner.last_time = 0.0
    for k in range(4):
        a = aligner.update(np.random.default_rng(k).normal(size=(30, 2)), 0.1 * (k + 1))
        assert not a.good and a.reason
    assert aligner.searching

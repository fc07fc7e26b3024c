"""Tests of laser_node.icp (the PCL ICP binding): accuracy on a synthetic dock
and on real URG-04LX scans, the docking pattern, input checking, PCD files."""
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from laser_node import icp

REAL_SCANS = Path(__file__).resolve().parents[1].parent / 'shared' / 'data' / 'real_scans'
BAG = REAL_SCANS / 'ccny_laser_scan_matcher_demo_urg04lx.bag'


# ------------------------------------------------------------------ helpers
# The settings these cases were written for: single clouds aligned from afar, no voxel filter
# (laser_node.icp.IcpParams' defaults are the docking node's). Pinned here so that the cases
# keep testing what they always did.
SETTINGS = dict(max_iterations=30, transformation_epsilon=1e-8, euclidean_fitness_epsilon=1e-6,
                max_correspondence_distance=0.1, metric='point_to_line', normal_radius=0.04, voxel_size=0.0,
                coarse_distances=(2.0, 1.0, 0.6), coarse_max_iterations=10, fitness_max_range=float('inf'))


def icp_aligner(**settings):
    return icp.IcpAligner(**dict(SETTINGS, **settings))


def se2(x, y, yaw_deg):
    return icp.planar_transform(x, y, np.radians(yaw_deg))


def apply(t, points):
    return points[:, :2] @ t[:2, :2].T + t[:2, 3]


def pose_error(estimate, truth):
    e = np.linalg.inv(truth) @ estimate
    return np.hypot(e[0, 3], e[1, 3]), abs(np.degrees(np.arctan2(e[1, 0], e[0, 0])))


def assert_planar(t):
    assert t.shape == (4, 4) and t.dtype == np.float64
    np.testing.assert_allclose(t[2], [0, 0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(t[3], [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(t[:2, 2], [0, 0], atol=1e-12)
    np.testing.assert_allclose(t[:2, :2] @ t[:2, :2].T, np.eye(2), atol=1e-9)
    assert np.linalg.det(t[:2, :2]) == pytest.approx(1.0)


def dock_cloud(rng=None, noise=0.0, spacing=0.01, origin=(0.0, 0.0)):
    """Two 1 m boards at a right angle (corner 0.75 m ahead, opening towards
    the origin) with three 3 cm thick, 4 cm wide battens; a point every
    `spacing` along the faces seen from the robot, plus Gaussian noise."""
    corner = np.array([0.75, 0.0])
    segments = []
    for direction, battens in (((-1.0, 1.0), (0.25, 0.6)), ((-1.0, -1.0), (0.4,))):
        d = np.array(direction) / np.sqrt(2.0)
        inward = np.array([-d[1], d[0]])
        if inward @ -corner < 0:
            inward = -inward
        edges = [0.0] + [x for t in battens for x in (t, t + 0.04)] + [1.0]
        for k in range(0, len(edges) - 1, 2):      # the board between battens
            segments.append((corner + d * edges[k], corner + d * edges[k + 1]))
        for t in battens:                          # each batten's three faces
            a, b, h = corner + d * t, corner + d * (t + 0.04), inward * 0.03
            segments += [(a, a + h), (a + h, b + h), (b + h, b)]
    pts = []
    for a, b in segments:
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        pts.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    pts = np.concatenate(pts) - np.asarray(origin)
    if noise:
        pts = pts + rng.normal(0.0, noise, pts.shape)
    return pts


def to_points(ranges, angle_min, angle_increment, range_min, range_max):
    try:
        from laser_node.scan import scan_to_points
    except ImportError:     # the colleague's module; same rules
        r = np.asarray(ranges, dtype=float)
        a = angle_min + angle_increment * np.arange(r.size)
        with np.errstate(invalid='ignore'):
            ok = np.isfinite(r) & (r >= range_min) & (r < range_max)
        return np.column_stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])])
    return scan_to_points(ranges, angle_min, angle_increment, range_min, range_max)


@pytest.fixture(scope='module')
def real_scans():
    if not BAG.exists():
        pytest.skip('real scan bag not found at %s (CI puts shared/ beside the clone)' % BAG)
    rosbag = pytest.importorskip('rosbag', reason='needs ROS python3-rosbag')
    scans = []
    with rosbag.Bag(str(BAG)) as bag:
        for i, (_, msg, _) in enumerate(bag.read_messages(topics=['/scan'])):
            if i % 90 == 0:
                pts = to_points(msg.ranges, msg.angle_min, msg.angle_increment,
                                msg.range_min, msg.range_max)
                # Error codes (0.0, 0.007, ...) are below range_min: dropped.
                assert np.hypot(pts[:, 0], pts[:, 1]).min() >= msg.range_min
                scans.append(pts)
    assert len(scans) >= 3
    return scans


OFFSETS = [(0.03, 0.0, 1.0), (0.2, -0.1, 5.0), (-0.3, 0.35, -15.0), (0.0, -0.5, 15.0)]


# ----------------------------------------------------------------- accuracy
@pytest.mark.parametrize('offset', OFFSETS)
def test_recovers_offsets_on_clean_synthetic_dock(offset):
    target = dock_cloud()
    truth = se2(*offset)                      # source -> target
    source = apply(np.linalg.inv(truth), dock_cloud(spacing=0.0093))  # other samples
    r = icp_aligner().align(source, target)
    err_m, err_deg = pose_error(r.transform, truth)
    assert err_m < 1e-3 and err_deg < 0.05, (err_m, err_deg)
    assert r.converged and r.iterations > 0
    assert r.rms == pytest.approx(np.sqrt(r.fitness_score))
    assert r.fitness_score < 1e-4
    assert_planar(r.transform)


def test_recovers_offsets_on_noisy_synthetic_dock():
    rng = np.random.default_rng(7)
    for offset in OFFSETS:
        target = dock_cloud(rng, noise=0.01)
        truth = se2(*offset)
        source = apply(np.linalg.inv(truth), dock_cloud(rng, noise=0.01))
        r = icp_aligner(voxel_size=0.01).align(source, target)
        err_m, err_deg = pose_error(r.transform, truth)
        # ~3 sigma of the pose for 1 cm noise on both of these ~330-point clouds
        assert err_m < 5e-3 and err_deg < 0.5, (offset, err_m, err_deg)


def test_point_to_point_recovers_small_offsets():
    target = dock_cloud()
    for offset in [(0.03, 0.01, 1.0), (-0.05, 0.02, -3.0)]:
        truth = se2(*offset)
        source = apply(np.linalg.inv(truth), dock_cloud(spacing=0.0093))
        r = icp_aligner(metric='point_to_point', max_iterations=100).align(source, target)
        err_m, err_deg = pose_error(r.transform, truth)
        assert err_m < 5e-3 and err_deg < 0.3, (offset, err_m, err_deg)
        assert_planar(r.transform)


REAL_OFFSETS = [(0.3, 0.0, 20.0), (-0.2, 0.2, -15.0), (0.1, -0.25, 10.0), (0.0, 0.3, -20.0),
                (0.02, 0.01, 0.5)]


@pytest.mark.parametrize('offset', REAL_OFFSETS)
def test_recovers_known_transform_of_real_urg04lx_scans(real_scans, offset):
    truth = se2(*offset)
    for scan in real_scans:
        r = icp_aligner().align(apply(np.linalg.inv(truth), scan), scan)
        err_m, err_deg = pose_error(r.transform, truth)
        assert err_m < 1e-3 and err_deg < 0.05, (offset, err_m, err_deg)
        assert_planar(r.transform)


def test_real_scan_interleaved_beams(real_scans):
    """Source and target from different beams of one scan: no exact pairs."""
    truth = se2(0.2, -0.15, 12.0)
    for scan in real_scans:
        r = icp_aligner().align(apply(np.linalg.inv(truth), scan[1::2]), scan[0::2])
        err_m, err_deg = pose_error(r.transform, truth)
        assert err_m < 3e-3 and err_deg < 0.05, (err_m, err_deg)


# ---------------------------------------------------------- docking pattern
def test_fixed_reference_reused_and_reference_pattern():
    rng = np.random.default_rng(3)
    reference = dock_cloud(rng, noise=0.005)
    aligner = icp_aligner(voxel_size=0.01)
    assert not aligner.has_reference
    aligner.set_reference(reference)
    assert aligner.has_reference
    pts, normals = aligner.reference_points(), aligner.reference_normals()
    assert pts.shape == normals.shape and pts.shape[1] == 3
    assert 0 < len(pts) < len(reference)                 # voxel filtered
    np.testing.assert_allclose(pts[:, 2], 0.0)
    lengths = np.linalg.norm(normals, axis=1)
    assert np.mean(np.isclose(lengths, 1.0, atol=1e-5)) > 0.95
    np.testing.assert_allclose(normals[:, 2], 0.0)

    ref_to_live = se2(-0.12, 0.2, 8.0)                  # pose of the reference in the live frame
    live = apply(ref_to_live, dock_cloud(rng, noise=0.005, spacing=0.007))
    live = np.vstack([live, rng.uniform(-2, 2, (200, 2)) + [0, 3.0]])  # clutter far away

    onto = aligner.align_reference_onto(live, None)
    err_m, err_deg = pose_error(onto.transform, ref_to_live)
    assert err_m < 3e-3 and err_deg < 0.2
    # The same as aligning live onto the reference and inverting.
    fwd = aligner.align_to_reference(live, None)
    np.testing.assert_allclose(onto.transform, np.linalg.inv(fwd.transform), atol=1e-9)
    # Reference-side fitness ignores the clutter; PCL's source-side one does not.
    assert onto.fitness_score < 1e-4 < fwd.fitness_score
    # One-shot align builds the same target: same answer.
    once = icp_aligner(voxel_size=0.01).align(live, reference)
    np.testing.assert_allclose(once.transform, fwd.transform, atol=1e-6)

    # Warm start (previous frame's result): fewer iterations, same pose.
    warm = aligner.align_reference_onto(live, onto.transform @ se2(0.02, -0.01, 0.8),
                                        warm_start=True)
    assert warm.iterations < onto.iterations
    err_m, err_deg = pose_error(warm.transform, ref_to_live)
    assert err_m < 3e-3 and err_deg < 0.2
    # A guess as (x, y, yaw).
    g = aligner.align_reference_onto(live, (-0.1, 0.18, np.radians(6)))
    assert pose_error(g.transform, ref_to_live)[0] < 3e-3


@pytest.mark.parametrize('fitness_max_range', [float('inf'), 0.03])
def test_reference_search_structures_give_the_plain_nearest_points(fitness_max_range):
    """The reference's nearest-point grid (final stage) pairs as the k-d tree of
    a per-call target does, and the hinted reference-side fitness is the
    brute-force one over every live point."""
    rng = np.random.default_rng(5)
    reference = dock_cloud(rng, noise=0.005)
    live = apply(se2(-0.05, 0.08, 3.0), dock_cloud(rng, noise=0.005, spacing=0.007))
    live = np.vstack([live, rng.uniform(-2, 2, (200, 2)) + [0, 3.0]])   # clutter away from the dock
    settings = dict(voxel_size=0.0, fitness_max_range=fitness_max_range)
    aligner = icp_aligner(**settings)
    aligner.set_reference(reference)
    live_to_ref_guess = np.linalg.inv(se2(-0.06, 0.07, 2.0))
    for warm in (True, False):
        plain = icp_aligner(**settings).align(live, reference, live_to_ref_guess, warm_start=warm)
        gridded = aligner.align_to_reference(live, live_to_ref_guess, warm_start=warm)
        np.testing.assert_array_equal(gridded.transform, plain.transform)
        assert (gridded.iterations, gridded.fitness_score) == (plain.iterations, plain.fitness_score)

    onto = aligner.align_reference_onto(live, se2(-0.06, 0.07, 2.0), warm_start=True)
    # The binding's arithmetic: the reference moved in float64, then float32 like the clouds.
    r, t = onto.transform[:2, :2], onto.transform[:2, 3]
    ref = aligner.reference_points()
    qx = ((r[0, 0] * ref[:, 0] + r[0, 1] * ref[:, 1]) + t[0]).astype(np.float32)
    qy = ((r[1, 0] * ref[:, 0] + r[1, 1] * ref[:, 1]) + t[1]).astype(np.float32)
    lx, ly = live[:, 0].astype(np.float32), live[:, 1].astype(np.float32)
    dx, dy = qx[:, None] - lx[None, :], qy[:, None] - ly[None, :]
    d2 = (dx * dx + dy * dy).min(axis=1).astype(float)
    seen = d2 <= fitness_max_range ** 2
    total = 0.0
    for v in d2[seen]:      # summed in the binding's order
        total += v
    assert onto.inlier_fraction == seen.mean()
    assert onto.fitness_score == pytest.approx(total / seen.sum(), rel=1e-12)


def test_concurrent_alignments_on_one_aligner_agree():
    rng = np.random.default_rng(11)
    aligner = icp_aligner(voxel_size=0.01)
    aligner.set_reference(dock_cloud(rng, noise=0.005))
    live = apply(se2(0.1, 0.05, 4.0), dock_cloud(rng, noise=0.005))
    expected = aligner.align_reference_onto(live).transform
    out = [None] * 4

    def work(i):
        out[i] = [aligner.align_reference_onto(live).transform for _ in range(5)]
    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for results in out:
        for t in results:
            np.testing.assert_allclose(t, expected, atol=1e-12)


def test_result_is_planar_whatever_the_input():
    rng = np.random.default_rng(5)
    flat = dock_cloud(rng, noise=0.01)
    target = np.column_stack([flat, rng.normal(0, 0.3, len(flat))])   # z is ignored
    source = np.column_stack([apply(se2(0.05, 0.0, 3.0), target), rng.normal(0, 0.3, len(target))])
    roll = np.eye(4)
    roll[1:3, 1:3] = [[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]]
    roll[2, 3] = 0.4
    for metric in icp.METRICS:
        for guess in (None, roll, se2(0.1, 0.1, 10.0) @ roll):
            r = icp_aligner(metric=metric).align(source.astype(np.float32), target, guess)
            assert_planar(r.transform)


def test_float32_and_3_columns_match_float64_2_columns():
    target = dock_cloud()
    source = apply(se2(0.04, -0.02, 2.0), dock_cloud(spacing=0.011))
    a = icp_aligner().align(source, target)
    b = icp_aligner().align(np.column_stack([source, np.ones(len(source))]).astype(np.float32),
                               target.astype(np.float32))
    np.testing.assert_allclose(a.transform, b.transform, atol=1e-5)


# ------------------------------------------------------------- bad input
GOOD = dock_cloud()


@pytest.mark.parametrize('bad', [
    np.empty((0, 2)), np.empty((0, 3)), GOOD[:2], np.zeros(10), np.zeros((10, 4)),
    np.zeros((10, 1)), np.zeros((2, 10, 2)), [[1.0, np.nan]] * 10, [[np.inf, 0.0]] * 10,
    np.array([['a', 'b']] * 10), np.array([[1, 2]] * 10, dtype=object), None,
    np.ones((10, 2), dtype=complex), np.ones((10, 2), dtype=bool)])
def test_bad_clouds_raise_value_error(bad):
    aligner = icp_aligner()
    with pytest.raises(ValueError):
        aligner.align(bad, GOOD)
    with pytest.raises(ValueError):
        aligner.align(GOOD, bad)
    with pytest.raises(ValueError):
        aligner.set_reference(bad)
    aligner.set_reference(GOOD)
    with pytest.raises(ValueError):
        aligner.align_to_reference(bad)
    with pytest.raises(ValueError):
        aligner.align_reference_onto(bad)


@pytest.mark.parametrize('bad, message', [
    (np.zeros((5, 4)), r'source must have shape \(N, 2\) or \(N, 3\), got \(5, 4\)'),
    (GOOD[:2], r'source has 2 point\(s\); ICP needs at least 3'),
    (np.ones((10, 2), dtype=complex), 'source must be a real numeric array, got dtype complex128'),
    ([[1.0, np.nan]] * 10, 'source contains NaN or infinite coordinates')])
def test_bad_cloud_message_names_the_cloud_and_the_fault(bad, message):
    with pytest.raises(ValueError, match=message):
        icp_aligner().align(bad, GOOD)


def test_nan_point_among_good_ones_is_rejected():
    cloud = GOOD.copy()
    cloud[17, 1] = np.nan
    with pytest.raises(ValueError, match='NaN'):
        icp_aligner().align(cloud, GOOD)


@pytest.mark.parametrize('guess', [np.eye(3), np.eye(4)[:3], np.zeros(16), [1.0, 2.0],
                                   np.full((4, 4), np.nan), 'identity'])
def test_bad_initial_guess_raises_value_error(guess):
    with pytest.raises(ValueError):
        icp_aligner().align(GOOD, GOOD, guess)


def test_too_few_points_after_voxel_filter_and_no_reference():
    tight = np.random.default_rng(0).normal(0.025, 1e-3, (50, 2))   # all in one 5 cm voxel
    with pytest.raises(ValueError, match='at least 3'):
        icp_aligner(voxel_size=0.05).align(tight, GOOD)
    with pytest.raises(ValueError, match='set_reference'):
        icp_aligner().align_to_reference(GOOD)
    with pytest.raises(ValueError):
        icp_aligner().reference_points()


@pytest.mark.parametrize('kwargs', [dict(metric='point_to_plane'), dict(max_iterations=0),
                                    dict(max_correspondence_distance=0.0),
                                    dict(max_correspondence_distance=float('nan')),
                                    dict(voxel_size=-0.01), dict(normal_radius=0.0),
                                    dict(coarse_distances=(1.0, -1.0)),
                                    dict(coarse_max_iterations=0),
                                    dict(transformation_epsilon=-1.0)])
def test_bad_parameters_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        icp_aligner(**kwargs)


def test_defaults_are_icp_params_alone():
    """The binding has no defaults of its own: every value comes from IcpParams."""
    assert icp.IcpAligner().params == icp.IcpParams()
    with pytest.raises(TypeError):
        icp._icp.Aligner()
    with pytest.raises(TypeError):
        icp.IcpAligner(max_iteration=5)   # a misspelt keyword is not ignored


def test_no_correspondences_is_a_result_not_an_error():
    far = GOOD + [50.0, 0.0]
    r = icp_aligner(coarse_distances=()).align(far, GOOD)
    assert not r.converged
    np.testing.assert_allclose(r.transform, np.eye(4))


# ---------------------------------------------------------------- PCD files
def test_pcd_round_trip_is_a_pcl_file(tmp_path):
    pts = np.random.default_rng(1).uniform(-2, 2, (123, 3))
    path = tmp_path / 'reference.pcd'
    assert icp.write_pcd(path, pts) == str(path)
    header = path.read_bytes().split(b'DATA binary\n')[0].decode('ascii')
    for line in ('VERSION 0.7', 'FIELDS x y z', 'SIZE 4 4 4', 'TYPE F F F', 'WIDTH 123',
                 'HEIGHT 1', 'POINTS 123'):
        assert line in header.splitlines(), header
    back = icp.read_pcd(path)
    assert back.shape == (123, 3) and back.dtype == np.float64
    np.testing.assert_array_equal(back, pts.astype(np.float32).astype(np.float64))

    icp.write_pcd(path, pts[:, :2].astype(np.float32), binary=False)   # (N,2): z = 0
    text = path.read_text()
    assert 'DATA ascii' in text and 'FIELDS x y z' in text
    back = icp.read_pcd(path)
    np.testing.assert_array_equal(back[:, :2], pts[:, :2].astype(np.float32))
    np.testing.assert_array_equal(back[:, 2], 0.0)
    assert [p.name for p in tmp_path.iterdir()] == ['reference.pcd']   # no temp left


def test_pcd_write_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / 'reference.pcd'
    icp.write_pcd(path, GOOD)
    before = path.read_bytes()

    def half_then_fail(tmp, points, binary):
        with open(tmp, 'wb') as f:
            f.write(b'# .PCD v0.7 - half a fi')
        raise icp._icp.PcdIoError('disk full')
    monkeypatch.setattr(icp._icp, 'write_pcd', half_then_fail)
    with pytest.raises(icp.PcdError, match='disk full'):
        icp.write_pcd(path, GOOD[:10])
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ['reference.pcd']
    for bad in (np.empty((0, 3)), np.zeros((5, 4)), [[np.nan, 0, 0]]):
        with pytest.raises(ValueError):
            icp.write_pcd(path, bad)
    assert path.read_bytes() == before
    # Like transform.txt, the reference goes into a folder made on demand.
    fresh = tmp_path / 'no' / 'such' / 'dir.pcd'
    icp.write_pcd(fresh, GOOD)
    np.testing.assert_allclose(icp.read_pcd(fresh)[:, :2], np.asarray(GOOD)[:, :2], atol=1e-6)
    with pytest.raises(icp.PcdError, match='is a directory'):
        icp.write_pcd(tmp_path / 'no', GOOD)


def test_pcd_missing_or_corrupt_gives_clear_error(tmp_path):
    missing = tmp_path / 'missing.pcd'
    with pytest.raises(icp.PcdError, match='missing.pcd: no such file'):
        icp.read_pcd(missing)
    assert issubclass(icp.PcdError, ValueError)
    with pytest.raises(icp.PcdError, match='directory'):
        icp.read_pcd(tmp_path)

    good = tmp_path / 'good.pcd'
    icp.write_pcd(good, np.random.default_rng(2).uniform(-1, 1, (200, 3)))
    data = good.read_bytes()
    header, _, body = data.partition(b'DATA binary\n')
    cases = {
        'garbage.pcd': b'this is not a point cloud\n' * 20,
        'empty.pcd': b'',
        'truncated.pcd': header + b'DATA binary\n' + body[:100],
        'no_xyz.pcd': b'# .PCD v0.7\nVERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\n'
                      b'COUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\n'
                      b'DATA ascii\n1 2 3\n',
        'huge.pcd': header.replace(b'WIDTH 200', b'WIDTH 2000000000')
                          .replace(b'POINTS 200', b'POINTS 2000000000') + b'DATA binary\n' + body,
    }
    for name, content in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(icp.PcdError) as info:
            icp.read_pcd(path)
        assert name in str(info.value), info.value
    with pytest.raises(icp.PcdError, match="no field 'x'"):
        icp.read_pcd(tmp_path / 'no_xyz.pcd')


def test_helpers():
    t = icp.planar_transform(1.0, -2.0, 0.5)
    assert icp.planar_pose(t) == pytest.approx((1.0, -2.0, 0.5))
    assert os.path.basename(icp.__file__) == 'icp.py'


# ------------------------------------------------------------------ caller's line model
def scan_ordered(points):
    """Points in the order a scanner at the origin would sweep them."""
    return points[np.argsort(np.arctan2(points[:, 1], points[:, 0]))]


def test_align_with_normals_onto_a_line_model():
    from laser_node import lines
    rng = np.random.default_rng(7)
    truth = se2(0.02, -0.015, 1.5)
    target = scan_ordered(dock_cloud(rng, noise=0.002, spacing=0.004))
    source = apply(np.linalg.inv(truth), scan_ordered(dock_cloud(rng, noise=0.002, spacing=0.004)))
    model, normals = lines.line_model(target, max_gap=0.03, tolerance=0.006, min_points=8)
    aligner = icp_aligner(metric='point_to_line', max_correspondence_distance=0.05, coarse_distances=(),
                             max_iterations=100, transformation_epsilon=1e-12)
    result = aligner.align_with_normals(source, model, normals, se2(0.0, 0.0, 0.0))
    assert result.converged
    assert_planar(result.transform)
    dxy, dyaw = pose_error(result.transform, truth)
    assert dxy < 0.001 and dyaw < 0.05


@pytest.mark.parametrize('settings, normals, message', [
    ({}, np.zeros((5, 2)), 'shape'),
    ({}, np.full((10, 2), 0.5), 'unit vector'),
    ({}, np.full((10, 2), np.nan), 'unit vector'),
    ({'metric': 'point_to_point'}, np.zeros((10, 2)), 'point_to_line'),
    ({'voxel_size': 0.01}, np.zeros((10, 2)), 'voxel_size'),
])
def test_align_with_normals_rejects_bad_normals(settings, normals, message):
    target = np.column_stack([np.linspace(0.0, 1.0, 10), np.zeros(10)])
    with pytest.raises(ValueError, match=message):
        icp_aligner(**settings).align_with_normals(target, target, normals)

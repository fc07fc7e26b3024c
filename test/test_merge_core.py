"""The time-correct merge of N scanners (laser_node.combiner, laser_node.pairing): grouping, motion
compensation, and the pose the aligner finds on a cloud of a driving robot."""
import math
import os
from types import SimpleNamespace

import genpy
import numpy as np
import pytest

from laser_node import geometry, pipeline
from laser_node.combiner import MotionCompensation, ScanCombiner
from laser_node.pairing import ScanGrouping
from laser_node.params import ParameterError
from laser_node.sim import Simulation, load_world, loop
from laser_node.sim.simulation import OdomOutput, ScanOutput

pytestmark = pytest.mark.unit

NAMES = ('front_left', 'front_right', 'rear_right', 'rear_left')


def scan(stamp, ranges=(1.0,) * 5, time_increment=0.01):
    return SimpleNamespace(angle_min=-0.2, angle_max=0.2, angle_increment=0.1, range_min=0.02, range_max=5.6,
                           ranges=list(ranges), time_increment=time_increment,
                           header=SimpleNamespace(stamp=genpy.Time.from_sec(stamp)))


# ---------------------------------------------------------------- grouping
def test_four_scanners_make_one_group_of_each_ones_nearest_scan():
    grouping = ScanGrouping(NAMES, pair_slop=0.04, single_timeout=0.06)
    out = []
    for k, name in enumerate(NAMES):   # one 40 ms cycle, the scanners 10 ms apart
        stamp = 1.0 + 0.01 * k
        out += grouping.add(name, scan(stamp), stamp, stamp + 0.04)
    assert len(out) == 1 and out[0].stamp == pytest.approx(1.03)
    assert [s.header.stamp.to_sec() for s in out[0].scans] == pytest.approx([1.0, 1.01, 1.02, 1.03])


def test_a_dead_scanner_of_four_leaves_the_others_grouped_once_it_is_overdue():
    grouping = ScanGrouping(NAMES, pair_slop=0.04, single_timeout=0.06)
    for k, name in enumerate(NAMES):
        grouping.add(name, scan(1.0 + 0.01 * k), 1.0 + 0.01 * k, 1.04 + 0.01 * k)
    out = []
    for k, name in enumerate(NAMES[:3]):   # rear_left died after 1.07
        stamp = 1.04 + 0.01 * k
        out += grouping.add(name, scan(stamp), stamp, stamp + 0.04)
    assert out == [] and grouping.flush(1.12) == []   # rear_left silent 0.05 s: not yet overdue
    out = grouping.flush(1.14)
    assert len(out) == 1 and out[0].scans[3] is None
    assert [s.header.stamp.to_sec() for s in out[0].scans[:3]] == pytest.approx([1.04, 1.05, 1.06])
    assert grouping.take_notices() == [('missing', 'rear_left', 'front_left')]


def test_a_scanner_that_never_started_does_not_hold_the_others_back_longer_than_the_timeout():
    grouping = ScanGrouping(NAMES, pair_slop=0.04, single_timeout=0.06)
    for k, name in enumerate(NAMES[:3]):
        grouping.add(name, scan(1.0 + 0.01 * k), 1.0 + 0.01 * k, 1.04 + 0.01 * k)
    assert grouping.flush(1.09) == []
    out = grouping.flush(1.11)
    assert len(out) == 1 and out[0].scans[3] is None and out[0].stamp == pytest.approx(1.02)


def test_a_grouping_refuses_fewer_than_two_scanners_or_a_name_twice():
    with pytest.raises(ValueError, match='two or more scanners of distinct names'):
        ScanGrouping(['a', 'a'], 0.04, 0.06)


# ---------------------------------------------------------------- the scanner list
def test_the_scanner_list_gives_topics_frames_and_mountings_and_refuses_what_it_cannot_merge(tmp_path):
    values = pipeline.node_values('scan_combiner', {'scanners': [{'name': 'a', 'pose': [1.0, 0.5, 0.3]},
                                                                 {'name': 'b', 'topic': 'x/scan'}],
                                                    'mountings_file': str(tmp_path / 'none.yaml')})
    assert [(s['topic'], s['frame']) for s in values['scanners']] == [('a/scan', 'a'), ('x/scan', 'b')]
    with pytest.raises(ParameterError, match='b has no mounting'):
        pipeline.make_combiner(values)
    with pytest.raises(ParameterError, match='lists one scanner'):
        pipeline.node_values('scan_combiner', {'scanners': [{'name': 'a', 'pose': [0.0, 0.0, 0.0]}]})
    with pytest.raises(ParameterError, match=r'scanners\[0\] has unknown keys: mountng'):
        pipeline.node_values('scan_combiner', {'scanners': [{'name': 'a', 'mountng': [0.0, 0.0, 0.0]}, {'name': 'b'}]})


def test_a_mountings_file_overrides_the_guesses_of_the_scanners_it_names(tmp_path):
    from laser_node import files
    path = str(tmp_path / 'mountings.yaml')
    files.write_mountings(path, {'b': (0.2, -0.1, -1.0)}, {'b': np.eye(3) * 1e-6}, 'b')
    values = pipeline.node_values('scan_combiner', {'scanners': [{'name': 'a', 'pose': [1.0, 0.5, 0.3]},
                                                                 {'name': 'b', 'pose': [0.0, 0.0, 0.0]}],
                                                    'mountings_file': path})
    assert pipeline.scanner_mountings(values) == [(1.0, 0.5, 0.3), (0.2, -0.1, -1.0)]


# ---------------------------------------------------------------- motion compensation
def test_each_beam_is_moved_to_the_robot_pose_at_the_cloud_stamp():
    """A robot driving at 0.3 m/s along x sees a wall 1 m ahead: every beam, taken 10 ms after the one
    before, lands where the wall is seen from the pose at the stamp of the newest scan."""
    compensation = MotionCompensation()
    for k in range(30):
        t = 0.8 + 0.02 * k
        compensation.add(t, (0.3 * t, 0.0, 0.0))
    combiner = ScanCombiner.of_scanners([np.eye(4), np.eye(4)], crop_radius=5.0, self_filter_radius=0.0)
    angles = -0.2 + 0.1 * np.arange(5)
    older = scan(1.0, [(1.0 - 0.3 * (1.0 + 0.01 * i)) / math.cos(a) for i, a in enumerate(angles)])
    newer = scan(1.05, [(1.0 - 0.3 * (1.05 + 0.01 * i)) / math.cos(a) for i, a in enumerate(angles)])
    points, labels, compensated = combiner.combine_scans([older, newer], compensation)
    assert compensated and labels.tolist() == [0] * 5 + [1] * 5
    assert points[:, 0] == pytest.approx(np.full(10, 1.0 - 0.3 * 1.05), abs=1e-9)
    # Without odometry (or none covering the beams) the cloud is merged as it is, and says so.
    assert not combiner.combine_scans([older, newer], MotionCompensation())[2]
    uncompensated = combiner.combine_scans([older, newer])[0]
    assert np.ptp(uncompensated[:, 0]) > 0.02


def test_the_motion_of_a_turning_robot_is_its_pose_in_the_reference_pose_and_extrapolated_a_little():
    compensation = MotionCompensation()
    def pose(t):
        return (0.2 * t, 0.1 * t * t, 3.0 + 1.5 * t)   # yaw crosses pi: unwrapped
    for k in range(20):   # odometry at 50 Hz, yaw wrapped as a message carries it
        x, y, yaw = pose(0.02 * k)
        compensation.add(0.02 * k, (x, y, geometry.wrap_angle(yaw)))
    times = [0.1, 0.2, 0.3]
    motion = compensation.motion(times, 0.25)
    for t, m in zip(times, motion):
        expected = geometry.relative_se2(pose(0.25), pose(t))
        assert m[:2] == pytest.approx(expected[:2], abs=2e-4) and geometry.wrap_angle(m[2]) == pytest.approx(
            expected[2], abs=1e-9)
    assert compensation.motion([0.38 + 0.1], 0.38) is not None      # 0.1 s past the newest odometry
    assert compensation.motion([0.38 + 0.2], 0.38) is None          # too far ahead: not guessed


# ---------------------------------------------------------------- the aligned pose of a driving robot
def aligned_errors(compensated, speed=0.3, near=0.04):
    """([m] |aligned - true| translation, [m] the fold: how far apart each scanner's part alone is aligned),
    one per cloud, of the TurtleBot driving through the goal at `speed` (its two scanners 40 ms apart), against
    a reference taken standing still at the goal, of the clouds taken within `near` of it (farther, the ICP's
    own bias grows: 0.7 mm at 0.1 m standing still)."""
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'thesis_dock.yaml'))
    sim = Simulation(world, {'initial_pose': list(world.goal), 'seed': 5, 'exact': True, 'range_noise': False,
                             'wheel_slip_sigma': 0.0, 'scan_jitter': 0.0, 'laser_left_phase': 0.0,
                             'laser_right_phase': 0.04})
    left, right = (geometry.se2_to_matrix(*s.told_mount) for s in sim.scanners)
    stream = loop.CloudStream(loop.combiner_values(sim, {'motion_compensation': compensated}),
                              geometry.invert(left) @ right)
    goal = sim.true_pose()
    sim.set_pose(0.5, *geometry.compose_se2(goal, (-0.12, 0.0, 0.0)))   # standing still at the goal until then
    aligner, reference, errors, folds, t = None, None, [], [], 0.0
    while t < 0.9 + 0.16 / speed:   # until the robot is past the goal
        t += 0.02
        if t >= 0.5:
            sim.command(t, speed)
        released = []
        for output in sim.advance_to(t):
            if isinstance(output, (ScanOutput, OdomOutput)):
                released += stream.add(output, t)
        for release in released + stream.flush(t):
            points, scanners = stream.combine(release)
            truth = geometry.relative_se2(sim.poses_at([release.stamp])[0], goal)
            if t < 0.5:
                reference = points
            elif release.stamp > 0.52:   # scans of the new place only
                if aligner is None:
                    aligner = pipeline.make_aligner(pipeline.node_values('aligner'), reference)
                a = aligner.update(points, release.stamp, set(scanners.tolist()))
                if math.hypot(*truth[:2]) < near:
                    assert sim.base.velocity[0] == pytest.approx(speed)
                    errors.append(math.hypot(a.pose[0] - truth[0], a.pose[1] - truth[1]) if a.good else math.inf)
                    each = [geometry.matrix_to_se2(aligner.icp.align_reference_onto(points[scanners == k],
                                                                                    a.goal_in_robot).transform)
                            for k in (0, 1)]
                    folds.append(math.hypot(each[0][0] - each[1][0], each[0][1] - each[1][1]))
    assert stream.uncompensated == 0 and len(errors) >= 2
    return errors, folds


def test_a_robot_driving_at_0_3_m_s_is_aligned_within_a_millimetre_with_the_motion_compensated():
    errors, folds = aligned_errors(compensated=True)
    print('compensated: aligned %s mm, fold %s mm' % (['%.2f' % (1e3 * e) for e in errors],
                                                   ['%.2f' % (1e3 * f) for f in folds]))
    assert max(errors) < 0.001 and max(folds) < 0.0015


def test_without_compensation_the_same_clouds_are_off_by_the_motion():
    """The dock's beams of laser_left come ~75 ms before laser_right's (40 ms of phase, and each sees the dock
    at the other end of its sweep): 23 mm at 0.3 m/s folded into one cloud, which the ICP averages to ~3 mm."""
    errors, folds = aligned_errors(compensated=False)
    print('uncompensated: aligned %s mm, fold %s mm' % (['%.2f' % (1e3 * e) for e in errors],
                                                     ['%.2f' % (1e3 * f) for f in folds]))
    assert min(errors) > 0.0025 and min(folds) > 0.015


def test_the_in_process_loop_merges_the_industrial_robots_four_scanners_by_their_list():
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'industrial_hall.yaml'))
    overrides = dict(pipeline.read_config('simulator_industrial.yaml'), seed=4)
    del overrides['world_file']
    sim = Simulation(world, overrides)
    stream = loop.CloudStream(loop.combiner_values(sim), None)
    assert stream.compensation is not None
    clouds = []
    for k in range(1, 26):   # 0.5 s at 50 Hz
        t = 0.02 * k
        released = []
        for output in sim.advance_to(t):
            if isinstance(output, (ScanOutput, OdomOutput)):
                released += stream.add(output, t)
        clouds += [stream.combine(r) for r in released + stream.flush(t)]
    assert len(clouds) >= 10
    assert all(set(scanners.tolist()) == {0, 1, 2, 3} for _, scanners in clouds[2:])

"""The joint calibration of N scanners: every mounting in base_footprint from the pairwise overlaps.

In-process, on the simulator core: the industrial robot (config/simulator_industrial.yaml, four
S300-class scanners at the corners of a 2 x 1 m base) at its goal in the industrial hall, and a
small synthetic scene for the solve itself. Errors are against the simulator's true mountings.
The gauge, laser_front_left, is held at its measured mounting: the simulated robot's is exact, as
laser_left's is taken as measured in the two-scanner calibration; the other three are drawn off
their measured mountings by up to 5 mm / 1 deg (mounting_error_max). The accepted calibration, to
2 mm / 0.05 deg with the loop closed, is shown through the node: test/calibration_industrial.test.
"""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from laser_node import files, geometry, lines
from laser_node.calibration import (CalibrationParams, JointCalibrator, JointCycle, joint_alignment, joint_report,
                                   report_text, stopping_decision, write_report)
from laser_node.calibration.correspondence import free_space_violations
from laser_node.calibration.joint import ScannerCloud, point_noise
from laser_node.sim import Simulation, load_world
from laser_node.sim.loop import scan_batches

PACKAGE = Path(__file__).resolve().parents[1]
INDUSTRIAL = yaml.safe_load((PACKAGE / 'config' / 'simulator_industrial.yaml').read_text())
HALL = load_world(str(PACKAGE / 'config' / 'worlds' / 'industrial_hall.yaml'))
# The hall's nearest walls are 10 m away and the corners' circle is 1.12 m: the alignment reaches
# the hall and leaves the robot's own outline out. Four S300s in the hall overlap by hundreds of
# pairs per pose; a scanner with fewer sees too little of what its neighbours see.
HALL_PARAMS = dict(calibration_radius=12.0, reference_radius=12.0, self_filter_radius=1.15, min_pose_scans=20,
                   min_overlap_points=300)
# Robot turns [deg] between the static batches: one pose leaves laser_front_right free along x.
TURNS = (0.0, 20.0, -20.0)
SCANS = 100


def hall_robot(seed):
    """The industrial robot at its goal, laser_front_left (the gauge) mounted exactly as measured."""
    cfg = dict(INDUSTRIAL, seed=seed, initial_pose=list(HALL.goal))
    cfg['scanners'] = [dict(entry) for entry in INDUSTRIAL['scanners']]
    cfg['scanners'][0]['mounting_error'] = [0.0, 0.0, 0.0]
    return Simulation(HALL, cfg, scanners_dir=str(PACKAGE / 'config' / 'scanners'))


def calibrate(sim, guesses, turns=TURNS, before_batch=None):
    """The JointCalibrator after one cycle per pose of `turns` [deg] (the robot put down turned about
    its goal); `before_batch(pose)` runs once the robot stands at each pose."""
    calibrator = JointCalibrator(CalibrationParams(poses=len(set(turns)), **HALL_PARAMS), guesses)
    for turn in turns:
        pose = geometry.compose_se2(HALL.goal, (0.0, 0.0, math.radians(turn)))
        sim.set_pose(sim.time, *pose)
        sim.advance_to(sim.time + 0.1)
        if before_batch is not None:
            before_batch(pose)
            sim.advance_to(sim.time + 0.1)
        calibrator.add_scans(*scan_batches(sim, SCANS * 0.04 + 0.05))
        calibrator.cycle()
    return calibrator


def measured(sim):
    return [(s.name, s.told_mount) for s in sim.scanners]


@pytest.mark.unit
def test_a_refused_cycle_saves_nothing_and_the_stopping_rule_reads_the_least_certain_scanner(tmp_path):
    calibrator = JointCalibrator(CalibrationParams(), [('a', (0.0, 0.0, 0.0)), ('b', (1.0, 0.0, 0.0)),
                                                       ('c', (0.0, 1.0, 0.0))])
    covariances = {'a': np.zeros((3, 3)), 'b': np.diag([1e-8, 3e-8, 1e-10]), 'c': np.diag([9e-8, 1e-8, 4e-10])}
    mountings = {'a': (0.0, 0.0, 0.0), 'b': (1.0, 0.0, 0.0), 'c': (0.0, 1.0, 0.0)}
    refused = JointCycle(1, False, 'first cycle: waiting for a second one that agrees', mountings=mountings,
                         covariances=covariances, pose_scans=(100, 60))
    with pytest.raises(ValueError, match='refused, nothing saved'):
        calibrator.save(refused, str(tmp_path / 'mountings.yaml'))
    assert not (tmp_path / 'mountings.yaml').exists()
    # the default length (laser_node.calibration.stopping) judges the rig by its least certain scanner
    assert refused.scans == 160
    assert np.allclose(refused.sigma, [3e-4, math.sqrt(3e-8), 2e-5])
    weakest, direction = refused.weak_direction
    assert math.isclose(weakest, 3e-4) and abs(direction) < 1e-9
    assert refused.covariance is covariances['c']
    accepted = JointCycle(2, True, 'ok', mountings=mountings, covariances=covariances, pose_scans=(100, 100))
    params = CalibrationParams(mode='survey')
    assert stopping_decision([refused, accepted], 2, 10, 100, params)[0] == 'continue'  # 0.3 mm > survey's 0.2 mm
    covariances['c'] = np.diag([1e-8, 1e-8, 4e-10])
    assert stopping_decision([refused, accepted], 2, 10, 100, params) == ('save', 'ok')


@pytest.mark.unit
def test_the_joint_report_gives_each_scanners_mounting_uncertainty_and_checks_and_the_loop_closure(tmp_path):
    params = CalibrationParams()
    covariances = {'a': np.zeros((3, 3)), 'b': np.diag([4e-8, 1e-8, 1e-10]), 'c': np.diag([1e-8, 9e-8, 4e-10])}
    mountings = {'a': (1.0, 0.5, 0.78), 'b': (1.0, -0.5, -0.78), 'c': (-1.0, 0.0, 3.1)}
    figures = {n: {'dock_points': 400, 'offset_m': 0.003, 'free_space_share': 0.004, 'free_space_pair': (n, 'a'),
                   'overlap_points': 350, 'overlap_rms_m': 0.002, 'change_xy_m': 1e-4, 'change_yaw_rad': 2e-5}
               for n in ('b', 'c')}
    first = JointCycle(1, False, 'first cycle: waiting for a second one that agrees', mountings=mountings,
                       covariances=covariances, pose_scans=(100,), evidence=figures)
    saved = JointCycle(2, True, 'ok', mountings=mountings, covariances=covariances, pose_scans=(200,),
                       evidence=figures, loop_closure=(1e-4, -2e-4, 1e-5), loop_sigma=(3e-4, 2e-5),
                       residual_rms=0.004, pairs=2400)
    data = write_report(str(tmp_path / 'mountings_report.yaml'), joint_report(
        [first, saved], params, 'a', 100.0, 130.0, 'mountings.yaml', 'reference.pcd', saved))
    assert yaml.safe_load((tmp_path / 'mountings_report.yaml').read_text()) == yaml.safe_load(yaml.safe_dump(data))
    assert (data['result'], data['cycles']['run'], data['cycles']['accepted']) == ('saved', 2, 1)
    assert data['files'] == {'mountings': 'mountings.yaml', 'reference': 'reference.pcd'}
    assert data['mode']['gauge'] == 'a' and data['time']['duration_s'] == 30.0
    by_name = {s['name']: s for s in data['scanners']}
    assert list(by_name) == ['a', 'b', 'c'] and 'checks' not in by_name['a']  # the gauge is as measured
    assert [s['gauge'] for s in data['scanners']] == [True, False, False]
    assert by_name['b']['xyz_yaw'] == [1.0, -0.5, -0.78]
    assert math.isclose(by_name['b']['uncertainty']['sigma_x_m'], 2e-4)
    assert math.isclose(by_name['c']['uncertainty']['weakest_translation']['sigma_m'], 3e-4)
    assert abs(by_name['c']['uncertainty']['weakest_translation']['direction_deg_in_base_footprint']) == 90.0
    checks = by_name['c']['checks']
    assert checks['free_space_violations'] == {'share': 0.004, 'limit': params.max_free_space_violations,
                                               'worst_pair': ['c', 'a']}
    assert checks['overlap']['points'] == 350 and checks['offset_from_measured']['m'] == 0.003
    assert data['loop_closure']['measured'] and data['loop_closure']['sigma_xy_yaw'] == [3e-4, 2e-5]
    assert data['poses_used'] == {'count': 1, 'scans_per_pose': [200]}
    text = report_text(data)
    assert 'c: x -1.0000 m, y 0.0000 m' in text and '0.4 % free-space violations, 350 overlapping pairs' in text
    assert 'loop closure: 0.22 mm / 0.0006 deg' in text
    # A run that saved nothing says why, from the last cycle's figures.
    refused = joint_report([first], params, 'a', 100.0, 110.0, refusal='not decided within 30 cycles')
    assert (refused['result'], refused['reason']) == ('refused', 'not decided within 30 cycles')
    assert not refused['loop_closure']['measured'] and refused['scanners'][1]['checks']['overlap']['points'] == 350


@pytest.mark.slow
def test_a_scanner_mounted_90_deg_off_its_measured_mounting_is_refused():
    sim = hall_robot(seed=4)
    guesses = measured(sim)
    name, (x, y, yaw) = guesses[3]
    guesses[3] = (name, (x, y, yaw + math.pi / 2))
    calibrator = calibrate(sim, guesses, turns=(0.0, 0.0))
    assert not any(c.accepted for c in calibrator.history)
    for cycle in calibrator.history:
        assert 'laser_rear_left' in cycle.reason, cycle.reason
    data = joint_report(calibrator.history, calibrator.params, 'laser_front_left', 0.0, 1.0)
    assert data['result'] == 'refused' and 'laser_rear_left' in data['reason']


@pytest.mark.slow
def test_a_scanner_whose_overlap_is_blocked_is_refused():
    """Boards put close around laser_rear_right's corner at every pose (as a cover left on it): it sees
    little of what its neighbours see, and nothing is accepted."""
    sim = hall_robot(seed=4)

    def block(pose):
        for k, (x, y, sx, sy) in enumerate([(-0.85, -0.775, 1.1, 0.35), (-1.125, -0.45, 0.15, 1.0)]):
            cx, cy, _ = geometry.compose_se2(pose, (x, y, 0.0))
            sim.put_box(sim.time, 'board_%d' % k, (cx, cy), (sx, sy), pose[2])

    calibrator = calibrate(sim, measured(sim), turns=TURNS + (TURNS[-1],), before_batch=block)
    assert not any(c.accepted for c in calibrator.history), [c.reason for c in calibrator.history]
    for cycle in calibrator.history:
        assert cycle.scanner == 'laser_rear_right' and cycle.check in ('right_sees_dock', 'overlap'), cycle.reason


# ------------------------------------------------------------------ the solve on a synthetic scene

def room_points(mounting, step=0.01):
    """A 6 x 4 m room's walls and a 0.5 m box in it, as seen (in beam order, noise-free) from a scanner
    mounted at `mounting` on a robot at the room's centre."""
    walls = [((-3, -2), (3, -2)), ((3, -2), (3, 2)), ((3, 2), (-3, 2)), ((-3, 2), (-3, -2)),
             ((1.0, 0.8), (1.5, 0.8)), ((1.5, 0.8), (1.5, 1.3))]
    base = np.vstack([np.column_stack((np.linspace(a[0], b[0], int(math.hypot(b[0] - a[0], b[1] - a[1]) / step)),
                                       np.linspace(a[1], b[1], int(math.hypot(b[0] - a[0], b[1] - a[1]) / step))))
                      for a, b in walls])
    local = geometry.transform_points(geometry.invert(geometry.se2_to_matrix(*mounting)), base)
    return local[np.argsort(np.arctan2(local[:, 1], local[:, 0]))]


def cloud(points):
    return ScannerCloud(points, lines.line_pieces(points, 0.05, 0.006, 8), math.radians(0.5))


@pytest.mark.unit
def test_the_joint_solve_recovers_every_mounting_from_a_start_off_by_a_centimetre_and_a_degree():
    truth = np.array([[0.3, 0.2, 0.5], [0.3, -0.2, -0.6], [-0.3, 0.0, 3.0]])
    start = truth + [[0.0, 0.0, 0.0], [0.01, -0.008, 0.015], [-0.006, 0.01, -0.017]]
    fit = joint_alignment([[cloud(room_points(m)) for m in truth]], start, 0, [0.1, 0.04, 0.02, 0.01], 20)
    assert fit.converged
    assert np.all(np.abs(fit.mountings - truth)[:, :2] < 1e-5) and np.all(np.abs(fit.mountings - truth)[:, 2] < 1e-5)
    assert np.all(fit.covariance[0] == 0.0)


@pytest.mark.unit
def test_a_scanner_that_shares_nothing_with_the_others_is_named():
    truth = np.array([[0.3, 0.2, 0.5], [0.3, -0.2, -0.6], [-0.3, 0.0, 3.0]])
    clouds = [[cloud(room_points(truth[0])), cloud(room_points(truth[1])), cloud(room_points(truth[2]) + 50.0)]]
    with pytest.raises(ValueError, match='rear has 0 point-to-line pairs'):
        joint_alignment(clouds, truth, 0, [0.04], 5, ['front_left', 'front_right', 'rear'])


@pytest.mark.unit
def test_free_space_with_neighbouring_beams_spares_a_point_between_two_beams_of_a_grazing_wall():
    # a wall at a grazing angle: beam 1 sees it at 10 m, beam 2 at 12 m
    ranges = np.array([8.0, 10.0, 12.0, 14.0])
    point = np.array([[10.9 * math.cos(0.017), 10.9 * math.sin(0.017)]])  # on beam 2, beside beam 1
    assert free_space_violations(point, ranges, 0.0, 0.01, 0.05) == 1.0
    assert free_space_violations(point, ranges, 0.0, 0.01, 0.05, neighbours=1) == 0.0
    # a point well in front of all three beams still violates
    assert free_space_violations(point * 0.5, ranges, 0.0, 0.01, 0.05, neighbours=1) == 1.0


@pytest.mark.unit
def test_free_space_spares_a_beam_whose_scans_disagree_and_still_refuses_a_steady_one():
    """A wall 10 m ahead on beam 1, averaged over 100 scans: one of them, a sweep under way while the robot was
    turned, saw 20 m there, which moves the mean 10 cm beyond the wall. A point of another scanner on the wall
    lies 10 cm in front of that mean: past the margin, within 3 sigma of the beam's own scatter."""
    from laser_node.calibration import BeamAverager
    from types import SimpleNamespace
    scans = [SimpleNamespace(angle_min=0.0, angle_increment=0.01, range_min=0.1, range_max=29.0,
                             ranges=[8.0, 10.0 + 0.001 * ((k % 3) - 1), 12.0]) for k in range(99)]
    scans.append(SimpleNamespace(**dict(vars(scans[0]), ranges=[8.0, 20.0, 12.0])))
    average = BeamAverager()
    average.add(scans)
    point = np.array([[10.0 * math.cos(0.01), 10.0 * math.sin(0.01)]])
    ranges, variances = average.mean_ranges(), average.mean_variances()
    assert ranges[1] == pytest.approx(10.1, abs=1e-3)
    assert free_space_violations(point, ranges, 0.0, 0.01, 0.05) == 1.0
    assert free_space_violations(point, ranges, 0.0, 0.01, 0.05, 0, np.zeros(1), variances) == 0.0
    # a point 1 m in front of the wall: no scatter explains it
    assert free_space_violations(point * 0.9, ranges, 0.0, 0.01, 0.05, 0, np.zeros(1), variances) == 1.0
    # a steady beam (the 99 scans alone) keeps the margin as it was
    steady = BeamAverager()
    steady.add(scans[:99])
    assert free_space_violations(point * 0.99, steady.mean_ranges(), 0.0, 0.01, 0.05, 0, np.zeros(1),
                                 steady.mean_variances()) == 1.0


@pytest.mark.unit
def test_mountings_that_are_no_mountings_are_neither_written_nor_read(tmp_path):
    path = tmp_path / 'mountings.yaml'
    good = {'a': (1.0, 0.5, 0.78), 'b': (-1.0, -0.5, -2.35)}
    covariances = {'a': np.zeros((3, 3)), 'b': np.diag([1e-8, 1e-8, 1e-9])}
    with pytest.raises(ValueError, match='b: the covariance must be a finite 3x3'):
        files.write_mountings(str(path), good, dict(covariances, b=np.full((3, 3), np.nan)), 'a')
    assert not path.exists()
    files.write_mountings(str(path), good, covariances, 'a')
    assert files.read_mountings(str(path))[0] == good
    path.write_text(path.read_text().replace('-2.35', '.nan'))
    with pytest.raises(files.MountingsFileError, match='b: the mounting must be 3 finite numbers'):
        files.read_mountings(str(path))


@pytest.mark.unit
def test_the_industrial_profile_lists_the_simulated_robots_scanners_as_measured_and_a_bad_entry_is_named():
    from laser_node import pipeline
    from laser_node.params import ParameterError
    values = pipeline.node_values('laser_calibration', profile='industrial')
    calibrator = pipeline.make_joint_calibrator(values)
    told = {s['name']: s['pose'] for s in INDUSTRIAL['scanners']}
    assert calibrator.names == list(told) and np.allclose(calibrator.guesses, list(told.values()))
    assert [s['topic'] for s in values['scanners']] == [n + '/scan' for n in told]
    assert (calibrator.params.calibration_radius, calibrator.params.poses) == (12.0, 3)
    with pytest.raises(ParameterError, match=r'~scanners\[1\] has no pose'):
        pipeline.node_values('laser_calibration', {'scanners': [{'name': 'a', 'pose': [0, 0, 0]}, {'name': 'b'}]})
    with pytest.raises(ParameterError, match='names a more than once'):
        pipeline.node_values('laser_calibration', {'scanners': [{'name': 'a', 'pose': [0, 0, 0]}] * 2})


@pytest.mark.unit
def test_a_points_noise_across_its_surface_is_its_range_noise_times_the_cosine_of_incidence_squared():
    # one wall 2 m ahead, seen head-on in the middle and at ~45 deg at its ends
    y = np.linspace(-2.0, 2.0, 401)
    points = np.column_stack((np.full_like(y, 2.0), y))
    wall = ScannerCloud(points, lines.line_pieces(points, 0.05, 0.006, 8), math.radians(0.5),
                        range_variances=np.full(len(y), 1e-6))
    noise = point_noise(wall)
    incidence = np.arctan2(np.abs(y), 2.0)
    assert np.allclose(noise, 1e-6 * np.cos(incidence) ** 2, rtol=1e-6)


@pytest.mark.slow
def test_the_joint_covariance_covers_the_error_of_noisy_scans_over_many_draws():
    """The 1-sigma is the error's spread: over 8 draws of 1 mm range noise along every beam (each point's
    variance known, as the averaged beams give it) the errors of the two free scanners' x, y and yaw,
    each over its reported 1-sigma, have an RMS near 1 and fall outside 2 sigma about as often as a normal
    variable does (5 %)."""
    truth = np.array([[0.3, 0.2, 0.5], [0.3, -0.2, -0.6], [-0.3, 0.0, 3.0]])
    rng = np.random.default_rng(1)
    z = []
    for _ in range(8):
        clouds = []
        for mounting in truth:
            points = room_points(mounting)
            r = np.hypot(points[:, 0], points[:, 1])
            noisy = points * ((r + rng.normal(0.0, 0.001, len(r))) / r)[:, None]
            clouds.append(ScannerCloud(noisy, lines.line_pieces(noisy, 0.05, 0.006, 8), math.radians(0.5),
                                       range_variances=np.full(len(r), 0.001 ** 2)))
        fit = joint_alignment([clouds], truth, 0, [0.04, 0.02, 0.01], 20)
        z += [list((fit.mountings[k] - truth[k]) / fit.sigma(k)) for k in (1, 2)]
    z = np.abs(np.array(z))
    assert 0.7 <= math.sqrt(np.mean(z ** 2)) <= 1.4, z
    assert np.mean(z > 2.0) <= 0.12 and z.max() < 4.0, z

"""The calibration on docks and mountings it was not tuned for: right, or refused with a reason.

In-process (the simulator core and the same Calibrator the node runs). Errors are against the
simulator's actual scanner poses, never the nominal numbers. The long matrices are in
bench/bench_calibration_matrix.py.
"""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from laser_node import geometry, lines, pipeline
from laser_node.calibration import (MODES, CalibrationParams, CycleResult, calibrate_to_target, progress, report,
                                    report_text, stopping_decision)
from laser_node.calibration.checks import RESULT_CHECKS, SCENE_CHECKS, ResultEvidence, SceneEvidence, first_refusal
from laser_node.calibration.fit import _noise_correlation
from laser_node.params import ParameterError
from laser_node.sim import loop
from laser_node.sim.simulation import Simulation
from laser_node.sim.world import load_world

from docking_fixtures import CONFIG, config, on_every_core

BAG = Path(__file__).resolve().parents[2] / 'shared' / 'data' / 'calibration_cases' / 'asymmetric_100deg_dock.bag'
# The bag's README: true mountings, and what the operator measured.
ASYM_LEFT, ASYM_RIGHT = [0.12, 0.09, 1.22173], [0.11, -0.11, -1.117011]
MEASURED_LEFT = [0.118, 0.092, 1.214749]


def true_right_to_left(sim):
    left, right = sim.scanner('laser_left').mount, sim.scanner('laser_right').mount
    return geometry.invert(geometry.se2_to_matrix(*left)) @ geometry.se2_to_matrix(*right)


def error_of(truth, transform):
    """(mm, deg) of a right -> left transform against the truth."""
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(truth) @ transform)
    return math.hypot(dx, dy) * 1e3, math.degrees(dyaw)


def make_calibrator(**overrides):
    return pipeline.make_calibrator(pipeline.node_values('laser_calibration', overrides))


def run(world, seed, cycles, left=ASYM_LEFT, right=ASYM_RIGHT, told=MEASURED_LEFT, turns=None, scans=100,
        **overrides):
    """(calibrator, truth) after `cycles` cycles of `scans` pairs; `turns`: robot yaw [deg] per cycle."""
    w = load_world(str(CONFIG / 'worlds' / world))
    sim = Simulation(w, {'initial_pose': list(w.goal), 'seed': seed, 'laser_left_pose': left,
                         'laser_right_pose': right, 'laser_right_phase': 0.049})
    calibrator = make_calibrator(left_to_base=list(told), **overrides)
    for k in range(cycles):
        if turns and k and turns[k] != turns[k - 1]:
            sim.set_pose(sim.time, *geometry.compose_se2(w.goal, (0.0, 0.0, math.radians(turns[k]))))
            sim.advance_to(sim.time + 0.3)
        l, r = loop.scans_of(sim.advance_to(sim.time + scans * 0.1 + 0.05))
        calibrator.add_scans(l, r)
        calibrator.cycle()
    return calibrator, true_right_to_left(sim)


OPEN_GATE = {'max_sigma_xy': 0.005, 'max_sigma_yaw': 0.005}


@pytest.mark.slow
@pytest.mark.parametrize('seed', [1, 3])
def test_100deg_dock_with_asymmetric_mountings_stays_in_the_right_minimum(seed):
    """A 100 deg dock with asymmetric mountings, whose trimmed cost has wrong minima mm apart that a cycle
    warm-started from the last one can walk into: every cycle's result (accepted or not) stays at the truth."""
    calibrator, truth = run('dock_100deg.yaml', seed, cycles=4, **OPEN_GATE)
    for cycle in calibrator.history:
        mm, deg = error_of(truth, cycle.right_to_left)
        assert mm < 1.0 and abs(deg) < 0.2, cycle.describe()
    assert any(c.accepted for c in calibrator.history), calibrator.history[-1].describe()


@pytest.mark.slow
def test_survey_gate_refuses_a_short_calibration_and_names_the_yaw():
    """200 scan pairs: the yaw's 1-sigma (~0.07 deg) is above survey's ~max_sigma_yaw: refused, saying what to do."""
    calibrator, truth = run('dock_100deg.yaml', 5, cycles=2, mode='survey')
    last = calibrator.history[-1]
    assert not any(c.accepted for c in calibrator.history)
    assert last.reason.startswith('uncertain: the yaw'), last.reason
    assert 'turn the robot' in last.reason and '~cycles' in last.reason
    # What it would have said is right, and the reported 3 sigma covers it.
    mm, deg = error_of(truth, last.right_to_left)
    assert abs(math.radians(deg)) < 3.0 * last.sigma[2], (deg, last.sigma)


@pytest.mark.slow
def test_flat_face_is_refused_at_one_pose_and_calibrated_when_the_robot_turns():
    """A flat face with one notch: at one pose the translation along the face hangs on the notch's edges
    (ambiguous or uncertain, refused). Turning the robot in place by a few degrees between batches,
    one transform fitted to all poses, calibrates it."""
    single, _ = run('flat_notch.yaml', 7, cycles=3, left=[0.10, 0.10, 1.1781], right=[0.10, -0.10, -1.1781],
                    told=[0.10, 0.10, 1.1781])
    assert not any(c.accepted for c in single.history)
    reason = single.history[-1].reason
    assert reason.startswith(('ambiguous', 'uncertain')), reason
    assert 'turn the robot' in reason
    turns = [0.0, 0.0, 4.0, 4.0, -4.0, -4.0]
    turned, truth = run('flat_notch.yaml', 7, cycles=len(turns), left=[0.10, 0.10, 1.1781],
                        right=[0.10, -0.10, -1.1781], told=[0.10, 0.10, 1.1781], turns=turns, poses=3)
    last = turned.history[-1]
    assert last.poses == 3, last.describe()
    accepted = [c for c in turned.history if c.accepted]
    assert accepted, last.describe()
    mm, deg = error_of(truth, accepted[-1].right_to_left)
    assert mm < 1.0 and abs(deg) < 0.05, accepted[-1].describe()
    # The reference belongs to the first pose (the goal): the robot's later turns are not in it.
    assert len(accepted[-1].reference) > 300


@pytest.mark.slow
def test_report_holds_what_was_saved(tmp_path):
    calibrator, truth = run('dock_100deg.yaml', 3, cycles=3, **OPEN_GATE)
    saved = [c for c in calibrator.history if c.accepted][-1]
    data = report(calibrator.history, calibrator.params, 100.0, 130.0, 'transform.txt', 'reference.pcd', saved)
    text = yaml.safe_dump(data)  # plain types only
    back = yaml.safe_load(text)
    assert back['result'] == 'saved' and back['cycles']['run'] == 3
    np.testing.assert_allclose(back['transform']['matrix'], saved.right_to_left)
    np.testing.assert_allclose(back['uncertainty']['covariance']['matrix'], saved.covariance)
    assert back['poses_used'] == {'count': 1, 'scans_per_pose': [saved.scans]}
    assert back['overlap']['points'] == saved.overlap_points > 60
    assert 0.0 < back['residuals']['point_to_line_rms_m'] < 0.002
    assert back['time']['duration_s'] == 30.0
    assert 'calibration saved' in report_text(back)
    refused = report(calibrator.history[:1], calibrator.params, 0.0, 1.0)
    assert refused['result'] == 'refused' and refused['reason'] == calibrator.history[0].reason


def read_bag_pairs(path, slop=0.06):
    rosbag = pytest.importorskip('rosbag')
    scans = {'/laser_left/scan': [], '/laser_right/scan': []}
    with rosbag.Bag(str(path)) as bag:
        for topic, msg, _ in bag.read_messages(topics=list(scans)):
            scans[topic].append(msg)
    left, right = scans['/laser_left/scan'], scans['/laser_right/scan']
    stamps = np.array([m.header.stamp.to_sec() for m in right])
    pairs = []
    for m in left:
        k = int(np.argmin(np.abs(stamps - m.header.stamp.to_sec())))
        if abs(stamps[k] - m.header.stamp.to_sec()) <= slop:
            pairs.append((m, right[k]))
    return pairs


@pytest.mark.slow
@pytest.mark.skipif(not BAG.exists(), reason='needs ../shared/data/calibration_cases/asymmetric_100deg_dock.bag '
                                             '(the shared data folder beside the repository)')
def test_recorded_100deg_dock_bag():
    """The recording of the 100 deg dock (another simulator, true mountings known), fed in cycles of 100
    pairs as the node would: every cycle within 1 mm of the truth and its yaw within the reported 3 sigma;
    the last (600 pairs) within 0.1 deg."""
    pairs = read_bag_pairs(BAG)
    assert len(pairs) > 550
    calibrator = make_calibrator(left_to_base=MEASURED_LEFT)
    truth = geometry.invert(geometry.se2_to_matrix(*ASYM_LEFT)) @ geometry.se2_to_matrix(*ASYM_RIGHT)
    for start in range(0, len(pairs) - 99, 100):
        batch = pairs[start:start + 100]
        calibrator.add_scans([p[0] for p in batch], [p[1] for p in batch])
        calibrator.cycle()
    assert len(calibrator.history) == 6
    for cycle in calibrator.history:
        mm, deg = error_of(truth, cycle.right_to_left)
        assert mm < 1.0 and abs(math.radians(deg)) < 3.0 * cycle.sigma[2], cycle.describe()
    last = calibrator.history[-1]
    assert abs(error_of(truth, last.right_to_left)[1]) < 0.1, last.describe()
    # Accepted, or refused only for its uncertainty (600 pairs at one pose), never for anything else.
    assert last.accepted or last.reason.startswith('uncertain'), last.describe()


def wall_with_offsets(offsets):
    """Line model of a wall 0.5 m ahead seen by a scanner, each point pushed `offsets` [m] along the beam."""
    theta = np.linspace(-0.5, 0.5, len(offsets))
    r = 0.5 / np.cos(theta) + offsets
    points = np.column_stack((r * np.cos(theta), r * np.sin(theta)))
    return points, lines.line_pieces(points, max_gap=0.03, tolerance=0.006, min_points=8)


def test_correlated_residuals_inflate_the_variance_and_independent_ones_do_not():
    """Offsets that follow the surface (AR(1), 0.6 between neighbours) leave fewer independent points:
    the variance factor is ~1 + 2 sum w_k 0.6^k (~3); independent noise leaves it at 1."""
    rng = np.random.default_rng(4)
    for seed in range(5):
        white = np.random.default_rng(seed).normal(0.0, 0.0005, 400)
        assert _noise_correlation(*wall_with_offsets(white), lags=8) == 1.0
    ar = np.zeros(400)
    for i in range(1, len(ar)):
        ar[i] = 0.6 * ar[i - 1] + rng.normal(0.0, 0.0005)
    factor = _noise_correlation(*wall_with_offsets(ar), lags=8)
    assert 2.0 < factor < 4.0, factor
    assert _noise_correlation(*wall_with_offsets(ar), lags=0) == 1.0


def cycle_at(sigma_xy, sigma_yaw, scans, accepted=True, reason='ok', number=1):
    covariance = np.diag([sigma_xy ** 2, (0.5 * sigma_xy) ** 2, sigma_yaw ** 2])
    return CycleResult(number, np.eye(4), 0.0, 0.001, 100, 0.0, scans, 0.0, 0.0, accepted, reason,
                       covariance=covariance, weak_direction=(sigma_xy, 0.0))


def test_the_default_length_saves_at_the_target_and_refuses_what_it_cannot_reach():
    p = CalibrationParams(mode='survey')   # targets 0.2 mm / 0.0002 rad
    # At the target and accepted: saved.
    assert stopping_decision([cycle_at(0.0001, 0.00019, 6000)], 60, 120, 100, p) == ('save', 'ok')
    # Accepted but short of the target, reachable: go on (0.0004 rad after 1000 pairs -> 4000 pairs).
    decision, _ = stopping_decision([cycle_at(0.0001, 0.0004, 1000)], 10, 120, 100, p)
    assert decision == 'continue'
    # 10 times the target after 300 pairs: 30000 pairs, 300 cycles: refused now, saying why and what to do.
    decision, reason = stopping_decision([cycle_at(0.0001, 0.002, 300, False, 'uncertain: ...')], 3, 120, 100, p)
    assert decision == 'refuse' and reason.startswith('out of reach') and 'yaw' in reason and '~max_cycles' in reason
    # ... but not on the first cycles, whose 1-sigma scatters.
    assert stopping_decision([cycle_at(0.0001, 0.002, 200, False, 'uncertain')], 2, 120, 100, p)[0] == 'continue'
    # The limit: refused, naming the target.
    decision, reason = stopping_decision([cycle_at(0.0001, 0.00025, 12000)], 120, 120, 100, p)
    assert decision == 'refuse' and 'target precision was not reached' in reason
    # At the target but ambiguous, cycle after cycle: the scene will not change, refused with that reason.
    stuck = [cycle_at(0.0001, 0.00015, 5000 + 100 * k, False, 'ambiguous: another alignment') for k in range(3)]
    assert stopping_decision(stuck[:2], 51, 120, 100, p)[0] == 'continue'
    decision, reason = stopping_decision(stuck, 52, 120, 100, p)
    assert decision == 'refuse' and 'ambiguous' in reason
    # The report says why the run ended, not only what its last cycle said.
    assert report(stuck, p, 0.0, 1.0, refusal=reason)['reason'] == reason


def test_the_modes_set_the_targets_and_an_explicit_value_takes_their_place():
    """docking (the default) and survey: each its targets and limits; a parameter other than 0 overrides the mode's,
    the targets never above the limits, and an unknown mode is refused by the table."""
    docking, survey = CalibrationParams(), CalibrationParams(mode='survey')
    assert docking.mode == 'docking' and docking.target_sigma_yaw == MODES['docking']['target_sigma_yaw']
    assert survey.max_sigma_yaw == MODES['survey']['max_sigma_yaw'] == 0.000582
    for mode in MODES.values():
        assert mode['target_sigma_xy'] <= mode['max_sigma_xy'] and mode['target_sigma_yaw'] <= mode['max_sigma_yaw']
    assert CalibrationParams(mode='survey', target_sigma_yaw=0.001).target_sigma_yaw == 0.001
    # 0.07 deg after 200 pairs (the thesis dock's second cycle): at docking's target, far from survey's.
    second = cycle_at(0.0002, 0.0012, 200, number=2)
    assert stopping_decision([second], 2, 120, 100, docking) == ('save', 'ok')
    assert stopping_decision([second], 2, 120, 100, survey)[0] == 'continue'
    row = next(r for r in pipeline.node_table('laser_calibration') if r.name == 'mode')
    with pytest.raises(ParameterError, match='~mode'):
        row.check('fast')


def test_the_progress_says_where_the_sigma_stands_and_the_time_left():
    """After each cycle: the 1-sigma against the target and the forecast from the 1/sqrt(time) outlook."""
    p = CalibrationParams(mode='survey')   # 0.2 mm / 0.0002 rad
    # 0.0004 rad after 1000 pairs (10 cycles in 100 s): 4x the pairs, 30 more cycles at 10 s each.
    state = progress(cycle_at(0.0001, 0.0004, 1000), 10, 100, 100.0, p)
    assert state.state == 'averaging' and state.mode == 'survey' and state.cycle == 10
    assert state.sigma_yaw == 0.0004 and state.target_yaw == 0.0002 and state.target_xy == 0.0002
    assert state.seconds_left == pytest.approx(300.0)
    line = state.describe()
    assert 'cycle 10' in line and '0.0229 deg' in line and '~300 s left' in line and 'survey' in line, line
    # Done: nothing left; unknown before a cycle measured a 1-sigma; a fixed count: the cycles left.
    assert progress(cycle_at(0.0001, 0.00019, 6000), 60, 100, 600.0, p, 'save').seconds_left == 0.0
    unmeasured = CycleResult(1, np.eye(4), 0.0, 0.0, 0, 0.0, 100, None, None, False, 'first cycle')
    assert math.isnan(progress(unmeasured, 1, 100, 10.0, p).seconds_left)
    assert 'time left unknown' in progress(unmeasured, 1, 100, 10.0, p).describe()
    assert progress(cycle_at(0.0001, 0.0004, 300), 3, 100, 30.0, p, cycles=8).seconds_left == pytest.approx(50.0)
    # At the target but not yet accepted (the first cycle waits for a second one): one more cycle.
    assert progress(cycle_at(0.0001, 0.0001, 100, False, 'first cycle'), 1, 100, 10.0, p).seconds_left == 10.0


def calibrate_thesis_dock_at_the_default_length(seed, mode='survey'):
    """(decision, reason, cycles run, (dx [mm], dy [mm], dyaw [deg]) of the saved result or None) of one
    calibration of the thesis' dock and mounting with noise seed `seed`, at the default length in `mode`."""
    cal = config('calibration.yaml')
    w = load_world(str(CONFIG / 'worlds' / 'thesis_dock.yaml'))
    sim = Simulation(w, {'initial_pose': list(w.goal), 'seed': seed})
    calibrator = make_calibrator(mode=mode)
    decision, reason, run_cycles, saved = calibrate_to_target(
        calibrator, lambda _: loop.scans_of(sim.advance_to(sim.time + cal['scans_per_cycle'] * 0.1 + 0.05)),
        cal['max_cycles'], cal['scans_per_cycle'], skip_forecast=True)
    if saved is None:
        return decision, reason, run_cycles, None
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(true_right_to_left(sim)) @ saved.right_to_left)
    return decision, reason, run_cycles, (dx * 1e3, dy * 1e3, math.degrees(dyaw))


@pytest.mark.slow
def test_ten_survey_calibrations_in_a_row_agree():
    """The requirement of a mounting kept for good: ten calibrations in a row agree within 1 mm and 0.05 deg, each
    within 2 mm / 0.05 deg of the true mounting, at the default length in survey mode (the stopping rule: until the
    1-sigma is at survey's target). The thesis' dock and mounting, ten noise seeds, calibrated on the machine's cores at once (each seed is its own
    simulation: the results are those of one after the other)."""
    errors, cycles = [], []
    for decision, reason, run_cycles, error in on_every_core(calibrate_thesis_dock_at_the_default_length,
                                                             range(300, 310)):
        assert decision == 'save', reason
        errors.append(error)
        cycles.append(run_cycles)
    errors = np.array(errors)
    assert np.hypot(errors[:, 0], errors[:, 1]).max() < 2.0 and np.abs(errors[:, 2]).max() < 0.05, errors
    assert np.ptp(errors[:, :2], axis=0).max() < 1.0, errors
    assert np.ptp(errors[:, 2]) < 0.05, (errors, cycles)


class _Fit:
    """The parts of a FineResult the checks read."""

    def __init__(self, sigma_yaw=0.0001, cost=1.0, right_to_left=None):
        self.sigma = np.array([0.0001, 0.0001, sigma_yaw])
        self.cost = cost
        self.right_to_left = np.eye(4) if right_to_left is None else right_to_left


def evidence(**changes):
    """ResultEvidence of a cycle that passes every check, with `changes`."""
    fields = dict(params=CalibrationParams(), best=_Fit(), rival=None, right_dock=500, offset=0.001,
                  violations=0.0, overlap_points=200, rms=0.001, weak_sigma=0.0001, weak_deg=10.0,
                  change_xy=0.0001, change_yaw=0.0001)
    fields.update(changes)
    return ResultEvidence(**fields)


def test_the_checks_are_named_and_the_first_failing_one_refuses():
    """Each refusal is one named check; a cycle failing several is refused by the first in the list (a wrong
    alignment is called wrong, not uncertain), and one passing all is accepted."""
    names = [c.name for c in SCENE_CHECKS + RESULT_CHECKS]
    assert len(names) == len(set(names)) and all(names)
    assert first_refusal(RESULT_CHECKS, evidence()) == (None, 'ok')
    name, reason = first_refusal(RESULT_CHECKS, evidence(violations=0.3, best=_Fit(sigma_yaw=0.01)))
    assert name == 'free_space' and reason.startswith('30 % of the points lie where the other scanner'), reason
    name, reason = first_refusal(RESULT_CHECKS, evidence(best=_Fit(sigma_yaw=0.01), change_xy=None))
    assert name == 'certain_yaw' and 'turn the robot' in reason, reason
    rival = _Fit(cost=1.1, right_to_left=geometry.se2_to_matrix(0.005, 0.0, 0.0))
    name, reason = first_refusal(RESULT_CHECKS, evidence(rival=rival))
    assert name == 'unambiguous' and reason.startswith('ambiguous: another alignment 5.0 mm / 0.000 deg'), reason
    assert first_refusal(RESULT_CHECKS, evidence(change_xy=None))[0] == 'second_cycle'
    assert first_refusal(RESULT_CHECKS, evidence(change_yaw=0.01))[1].startswith('not settled')
    # Before any alignment: the dock in laser_left's view first.
    scene = SceneEvidence(CalibrationParams(), left_dock=10, right_points=10)
    assert first_refusal(SCENE_CHECKS, scene)[1].startswith('laser_left sees 10 points within 0.80 m')


def test_teach_cuts_its_reference_with_the_calibrations_settings():
    """Teach's rows of the controller's table (config/controller.yaml, teach/) hold what config/calibration.yaml
    holds, so a taught reference is averaged and cut as the calibration's is."""
    controller, calibration = pipeline.node_values('controller'), pipeline.node_values('laser_calibration')
    for name in pipeline.TEACH_CALIBRATION_ROWS + ('pair_slop',):
        assert controller['teach/' + name] == calibration[name], name
    teacher = pipeline.make_teacher(controller, np.eye(4))
    assert teacher.params.left_to_base == tuple(controller['left_to_base'])
    assert teacher.params.reference_radius == calibration['reference_radius']

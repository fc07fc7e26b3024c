"""The docking pipeline's core in closed loop with the simulator core (no ROS master).

Each test docks the simulated robot for real and asserts on the ground truth.
"""
import math

import numpy as np
import pytest

from laser_node import geometry, pipeline
from laser_node.combiner import ScanCombiner
from laser_node.controller import STOP, PreciseParams, PreciseRegulator, Status, Target
from laser_node.scan import laser_scan_to_points
from laser_node.sim import loop

from docking_fixtures import calibrated_sim, dock_from, package_frame, reference_of, true_right_to_left


@pytest.fixture(scope='module')
def calibrated():
    sim, calibrator, goal = calibrated_sim(for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    return sim, goal, reference, right_to_left


def final_error(goal, run):
    dx, dy, dyaw = geometry.relative_se2(goal, run.final)
    return math.hypot(dx, dy), abs(math.degrees(dyaw))


def docked_within_issue_bounds(fixture, start):
    """Dock from `start` (goal frame); assert docked within 2 mm and 0.3 deg; the Run."""
    sim, goal, reference, right_to_left = fixture
    run = dock_from(sim, goal, start, reference, right_to_left)
    position, heading = final_error(goal, run)
    assert run.result == 'docked', run.states[-5:]
    assert position < 0.002, 'ended %.2f mm from the goal' % (position * 1e3)
    assert heading < 0.3, 'ended %.2f deg from the goal heading' % heading
    return run


@pytest.mark.parametrize('start', [(-0.5, 0.03, 0.1), (-1.0, -0.05, -0.15), (-0.7, 0.65, -0.45), (-0.7, -0.65, 0.45)],
                         ids=['half_metre', 'far_axis', 'left_board', 'right_board'])
@pytest.mark.slow
def test_precise_profile_docks_within_millimetres(calibrated, start):
    run = docked_within_issue_bounds(calibrated, start)
    assert not run.moved_before_fit
    assert run.time < 40.0  # the median over the families is the bench's 25 s goal


def max_turn_from_goal(goal, run):
    """[deg] the most the robot's heading was away from the goal heading once the fine stage began."""
    began = run.trajectory[0][0] + next(t for t, state, _ in run.states if state == 'fine')
    return max(abs(math.degrees(geometry.wrap_angle(yaw - goal[2]))) for t, _, _, yaw in run.trajectory
               if t >= began)


@pytest.fixture(scope='module')
def told_wrong():
    """A robot told its left scanner 5 mm / 5 mm / 1 deg off, turning 7 mm from base_footprint."""
    sim, calibrator, goal = calibrated_sim(seed=21, sim_overrides={
        'laser_left_mounting_error': [0.005, 0.005, 0.01745], 'laser_right_mounting_error': [-0.004, 0.003, -0.01],
        'turning_centre': [-0.005, 0.005], 'wheel_scale_errors': [0.01, -0.01]}, for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    return sim, goal, reference, right_to_left


@pytest.mark.slow
@pytest.mark.parametrize('start, most_turned', [((-0.7, 0.65, -0.45), 70.0), ((-0.7, -0.65, 0.45), 70.0),
                                                 ((-0.22, 0.02, 0.05), 15.0), ((0.0, 0.015, 0.0), 30.0),
                                                 ((-0.01, -0.012, 0.2), 30.0)],
                         ids=['left_board', 'right_board', 'near_off_axis', 'sideways_at_the_goal', 'sideways_turned'])
def test_a_robot_not_as_told_docks_without_turning_away(told_wrong, start, most_turned):
    """The old fine stage turned toward a sideways error at the goal, each bounded turn adding an
    error of its own, and gave up turned 160-175 deg away. Now a sideways error is driven out by
    backing off along the dock axis, and turns are planned about the learnt turning centre. Nor
    does the approach ever turn its back on the dock (`most_turned`, deg from the goal heading)."""
    run = docked_within_issue_bounds(told_wrong, start)
    goal = told_wrong[1]
    assert max_turn_from_goal(goal, run) < 30.0, run.states[-8:]
    assert max(abs(math.degrees(geometry.wrap_angle(yaw - goal[2]))) for _, _, _, yaw in run.trajectory) < most_turned


@pytest.mark.slow
def test_a_fine_stage_that_gives_up_stops_at_the_goal_heading(told_wrong):
    """An unreachable tolerance (0.05 mm): the stage runs out of corrections, turns to the goal
    heading, stops, and says how far it is; the goal, failed, then leaves the robot at the staging pose."""
    sim, goal, reference, right_to_left = told_wrong
    started = sim.time + 0.5   # dock_from puts the robot down and lets 0.5 s pass
    run = dock_from(sim, goal, (-0.3, 0.01, 0.05), reference, right_to_left, fine_tolerance=0.00005,
                    max_fine_iterations=3, docking={'max_retries': 0})   # a goal would retry from the staging pose
    assert run.result == 'failed', run.states[-5:]
    assert 'after 3 corrections' in run.states[-1][2] and 'mm from the goal at its heading' in run.states[-1][2]
    gave_up = started + next(t for t, state, _ in run.states if state == 'backing_off')
    at_give_up = [p for p in run.trajectory if p[0] <= gave_up][-1]
    dx, dy, dyaw = geometry.relative_se2(goal, at_give_up[1:])
    assert abs(math.degrees(dyaw)) < 0.3 and math.hypot(dx, dy) < 0.003
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    assert dx == pytest.approx(-0.5, abs=0.05) and abs(dy) < 0.05, (dx, dy)


def test_the_turning_centre_is_learnt_from_still_measurements():
    """Synthetic: base_footprint 6 mm from where the base turns; four turns between measurements."""
    from laser_node.controller import TurningCentreEstimator
    centre = np.array([-0.004, 0.0045])
    goal_in_world = (1.0, 0.2, 0.3)
    estimator = TurningCentreEstimator((0.0, 0.0), 0.01, 0.0005, 0.05)
    rng = np.random.default_rng(1)
    odom = (0.0, 0.0, 0.0)   # pose of the turning centre; base_footprint is at -centre in its frame
    for turn in (0.3, -0.5, 0.2, 0.6):
        base = geometry.compose_se2(odom, (-centre[0], -centre[1], 0.0))
        seen = geometry.relative_se2(base, goal_in_world)
        seen = (seen[0] + rng.normal(0, 1e-4), seen[1] + rng.normal(0, 1e-4), seen[2])
        estimator.add(odom, seen)
        odom = geometry.compose_se2(odom, (0.01, 0.0, turn))     # a short move, then a turn in place
    assert estimator.pairs == 3
    assert np.hypot(*(np.array(estimator.centre) - centre)) < 0.0007, estimator.centre
    assert max(estimator.sigma()) < 0.002


@pytest.mark.slow
def test_thesis_profile_docks_to_its_centimetre(calibrated):
    sim, goal, reference, right_to_left = calibrated
    run = dock_from(sim, goal, (-1.0, 0.02, 0.1), reference, right_to_left, profile='thesis')
    position, heading = final_error(goal, run)
    assert run.result == 'docked', run.states[-5:]
    assert position < 0.02


@pytest.mark.slow
def test_robot_does_not_move_without_the_dock():
    sim, calibrator, goal = calibrated_sim(for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    from laser_node.sim.world import load_world
    from docking_fixtures import CONFIG
    sim.world = load_world(str(CONFIG / 'worlds' / 'no_dock.yaml'))
    start = geometry.compose_se2(goal, (-0.6, 0.0, 0.0))
    run = dock_from(sim, goal, (-0.6, 0.0, 0.0), reference, right_to_left, timeout=8.0)
    moved = geometry.relative_se2(start, run.final)
    assert run.result == 'timeout'
    assert math.hypot(moved[0], moved[1]) < 1e-3 and abs(moved[2]) < 1e-3
    assert {s for _, s, _ in run.states} == {'searching'}


@pytest.mark.slow
def test_calibration_recovers_the_mounting():
    """The default cycles (100 scan pairs, 10 s), ten of them: within 3 mm and 0.1 deg."""
    sim, calibrator, goal = calibrated_sim(cycles=10)
    accepted = [c for c in calibrator.history if c.accepted]
    assert accepted, calibrator.history[-1].describe()
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(true_right_to_left(sim)) @ accepted[-1].right_to_left)
    assert math.hypot(dx, dy) < 0.003
    assert abs(math.degrees(dyaw)) < 0.1
    reference = accepted[-1].reference
    r = np.hypot(reference[:, 0], reference[:, 1])
    assert r.max() < 0.8 and r.min() > 0.2 and len(reference) > 300


@pytest.mark.slow
def test_calibration_of_exact_ranges_is_exact():
    """No range noise, no millimetre steps: the line model's alignment has no bias of its own
    (local line fits bend at the dock's corner and battens: 0.25 mm / 0.02 deg)."""
    sim, calibrator, _ = calibrated_sim(cycles=2, sim_overrides={'range_noise': False, 'range_resolution': 1e-7})
    accepted = [c for c in calibrator.history if c.accepted]
    assert accepted, calibrator.history[-1].describe()
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(true_right_to_left(sim)) @ accepted[-1].right_to_left)
    assert math.hypot(dx, dy) < 2e-5 and abs(math.degrees(dyaw)) < 0.002


@pytest.mark.slow
def test_calibration_refuses_a_result_far_from_the_measured_mounting():
    """~initial_translation 0.3 m off: ICP either stays near the wrong place (free space refutes
    it) or finds the truth 0.3 m from where the mounting says; nothing is accepted either way."""
    truth = true_right_to_left()
    wrong = (truth[0, 3] + 0.3, truth[1, 3])
    _, calibrator, _ = calibrated_sim(cycles=3, calibration={'initial_translation': list(wrong)})
    assert not any(c.accepted for c in calibrator.history)
    for cycle in calibrator.history:
        assert 'from where the mounting puts it' in cycle.reason or 'empty space' in cycle.reason, cycle.reason


@pytest.mark.slow
def test_the_dock_turned_by_90_degrees_respects_free_space_but_not_the_mounting():
    """The alias a cold start from 40 deg off can find (seen at 300 averaged scans): the right
    scanner's view turned by -90 deg about the dock's corner. Only the mounting check refutes it."""
    sim, calibrator, _ = calibrated_sim(cycles=3)
    p = calibrator.params
    left_points, right_points = calibrator.left.points(), calibrator.right.points()
    left_sel = calibrator.alignment_points(left_points, np.eye(4))
    alias = true_right_to_left(sim) @ geometry.se2_to_matrix(-0.333, 0.428, -math.pi / 2)
    right_sel = calibrator.alignment_points(right_points, alias)
    refined = calibrator.refine(right_sel, left_sel, alias).right_to_left
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(true_right_to_left(sim)) @ refined)
    assert abs(abs(math.degrees(dyaw)) - 90.0) < 1.0      # it is a fit: ICP stays there
    assert calibrator.violations(refined, left_sel, right_sel) <= p.max_free_space_violations
    assert calibrator.translation_offset(refined) > 0.4 > p.max_translation_offset


@pytest.mark.slow
def test_calibration_refuses_or_converges_from_40_degrees_off():
    """Every cycle is accepted only at the true mounting, and refused for what it is: a wrong alignment by a
    check that finds it wrong, the true one only as not yet certain (4 short cycles: the yaw gate)."""
    finds_it_wrong = ('from where the mounting puts it', 'empty space', 'right points overlap the left cloud',
                      'overlap RMS', 'in view of both scanners')
    not_yet_certain = ('uncertain', 'first cycle', 'not settled')
    for off in (math.radians(40), -math.radians(40)):
        sim, calibrator, _ = calibrated_sim(cycles=4, calibration={'initial_yaw': 3.92699 + off,
                                                                   'initial_yaw_hypotheses': [0.0]})
        truth = true_right_to_left(sim)
        for cycle in calibrator.history:
            dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(truth) @ cycle.right_to_left)
            true_mounting = math.hypot(dx, dy) < 0.005 and abs(math.degrees(dyaw)) < 0.5
            if cycle.accepted:
                assert true_mounting, cycle.describe()
            elif true_mounting:
                assert cycle.reason.startswith(not_yet_certain), cycle.describe()
            else:
                assert any(words in cycle.reason for words in finds_it_wrong), cycle.describe()


@pytest.mark.slow
def test_calibration_refuses_without_the_dock():
    sim, calibrator, _ = calibrated_sim(world='no_dock.yaml', cycles=3)
    assert not any(c.accepted for c in calibrator.history)
    assert 'dock' in calibrator.history[-1].reason


class TestControllerSafety:
    def make(self, **kw):
        c = PreciseRegulator(PreciseParams(**kw))
        for i in range(20):
            c.add_odom(i * 0.02, (0.0, 0.0, 0.0))
        return c

    def test_no_motion_without_target_or_with_poor_fit(self):
        c = self.make()
        assert c.step(0.4) == (STOP, 'searching')
        c.add_target(Target(1.0, 0.0, 0.0, 0.01, 0.38))  # 10 cm RMS: poor for the precise gate
        assert c.step(0.4) == (STOP, 'searching')

    def test_stale_target_stops(self):
        c = self.make()
        c.add_target(Target(1.0, 0.2, 0.0, 1e-5, 0.38))
        twist, status = c.step(0.40)
        assert twist.wz != 0.0 and status == Status.TURNING
        assert c.step(0.38 + 0.36)[0] == STOP

    def test_infinite_fitness_is_no_fit(self):
        c = self.make()
        c.add_target(Target(1.0, 0.2, 0.0, math.inf, 0.38))
        assert c.step(0.40)[0] == STOP

    def test_a_stage_that_gave_up_and_measured_its_way_back_within_both_tolerances_is_docked(self):
        """After the rounds ran out the stage drives back to its best pose and turns to the goal heading; the
        still measurement there decides: within fine_tolerance and final_tolerance it is docked, else failed."""
        for off, status in ((0.0009, Status.DOCKED), (0.0011, Status.FAILED)):
            c = self.make()
            c.begin_fine(0.4)
            c.stage.giving_up = 'still 1.1 mm from the goal after 8 corrections (22 deg turned)'
            robot = (0.0, 0.0, 0.0)
            assert c.plan_correction(0.4, robot, (off, 0.0, c.p.final_tolerance * 0.5)) == (0.0, 0.0)
            assert c.status == status, c.detail
            assert ('docked: %.1f mm' % (off * 1e3) if status == Status.DOCKED else 'at its heading') in c.detail

    def test_docked_stays_still(self):
        c = self.make()
        c.status = Status.DOCKED
        c.add_target(Target(1.0, 0.2, 0.3, 1e-5, 0.38))
        assert c.step(0.40) == (STOP, 'docked')


def test_combiner_crops_and_removes_the_robot():
    combiner = ScanCombiner(np.eye(4), (0.0, 0.0, 0.0), crop_radius=2.0, self_filter_radius=0.2)
    pts = combiner.combine(np.array([[0.1, 0.0], [1.0, 0.0], [2.5, 0.0]]), None)
    np.testing.assert_allclose(pts, [[1.0, 0.0]])
    assert combiner.combine(None, None).shape == (0, 2)


@pytest.mark.slow
def test_aligner_rejects_a_jump_and_finds_the_dock_again(calibrated):
    sim, goal, reference, right_to_left = calibrated
    # [m/s] this robot's top speed: 8 cm in a frame or two is a jump
    aligner = pipeline.make_aligner(pipeline.node_values('aligner', {'max_linear_speed': 0.1}), reference)
    combiner = pipeline.make_combiner(pipeline.node_values('scan_combiner'), right_to_left)

    def frames(pose, seconds=0.5):
        sim.set_pose(sim.time, *pose)
        placed = sim.time
        left, right = loop.scans_of(sim.advance_to(sim.time + seconds))
        # only sweeps begun after the robot was put down
        return [(combiner.combine(laser_scan_to_points(l), laser_scan_to_points(r)), l.header.stamp.to_sec())
                for l, r in zip(left, right) if min(l.header.stamp.to_sec(), r.header.stamp.to_sec()) - 1.0 >= placed]

    near = geometry.compose_se2(goal, (-0.3, 0.0, 0.0))
    for points, stamp in frames(near):
        first = aligner.update(points, stamp)
    assert first.good
    expected = geometry.relative_se2(package_frame(sim, near), package_frame(sim, goal))
    assert first.pose[0] == pytest.approx(expected[0], abs=0.003)
    # Put down 8 cm away in an instant: ICP follows, but no robot moves that fast.
    for offset, first_status in (((-0.38, 0.0, 0.0), 'jumped'), ((-0.8, 0.1, 0.1), 'lost')):
        moved = geometry.compose_se2(goal, offset)
        statuses = [aligner.update(points, stamp) for points, stamp in frames(moved, 1.0)]
        assert statuses[0].status == first_status and not statuses[0].good
        assert statuses[-1].good, 'the aligner did not find the dock again'
        expected = geometry.relative_se2(package_frame(sim, moved), package_frame(sim, goal))
        assert statuses[-1].pose[0] == pytest.approx(expected[0], abs=0.003)


# ---------------------------------------------------------------- the motion layer
def test_the_staging_plan_backs_off_along_the_goal_axis_with_the_dock_ahead():
    from laser_node.motion import staging_plan
    goal = (1.0, 0.5, 0.3)
    robot = geometry.compose_se2(goal, (-0.05, 0.02, 0.1))
    plan = staging_plan(robot, goal, 0.5)
    staging = geometry.compose_se2(goal, (-0.5, 0.0, 0.0))
    assert [kind for kind, _ in plan] == ['turn', 'move', 'turn']
    np.testing.assert_allclose(plan[1][1], staging[:2])
    ahead, aside, _ = geometry.relative_se2((robot[0], robot[1], plan[0][1]), staging)
    assert ahead < 0.0 and abs(aside) < 1e-9   # straight back to it: the dock stays in front
    assert plan[2][1] == goal[2]
    assert staging_plan(staging, goal, 0.5) == [('turn', goal[2])]   # already there: only the heading


@pytest.mark.parametrize('limits, position, heading', [('fine', 0.002, 0.005), ('retreat', 0.02, 0.05)])
def test_odometry_moves_end_where_the_plan_says(limits, position, heading):
    """A base obeying the executor at 50 Hz one step late, with no dynamics: back off to a staging pose and in
    again, to the fine stage's millimetres (within 2 mm, 0.3 deg) or the retreat's coarse centimetres."""
    from laser_node import docking
    from laser_node.controller import OdomHistory, PreciseParams, fine_move_limits
    from laser_node.motion import OdomMoves, staging_plan
    p = fine_move_limits(PreciseParams()) if limits == 'fine' else docking.retreat_limits(docking.DockingParams())
    goal = (0.3, -0.2, 0.4)
    odom, pose, command, t = OdomHistory(), (0.0, 0.0, 0.0), (0.0, 0.0), 0.0
    moves = OdomMoves(staging_plan(pose, goal, 0.1) + [('move', goal[:2])])
    odom.add(t, pose)
    while not moves.done and t < 60.0:
        v, w = command
        pose = geometry.compose_se2(pose, (v * 0.02, 0.0, w * 0.02))
        t += 0.02
        odom.add(t, pose)
        command = moves.step(odom, p)
    assert moves.done, 'the plan did not end in 60 s'
    dx, dy, dyaw = geometry.relative_se2(goal, pose)
    assert math.hypot(dx, dy) < position and abs(dyaw) < heading, (dx, dy, dyaw)


def test_a_move_stops_early_by_what_the_base_covered_since_the_odometry_it_read():
    """Odometry `age` s old at the step: the base has gone on for that long at the speed odometry shows, so a
    turn or a line ends that much sooner; with fresh odometry the same step still drives."""
    from laser_node.controller import OdomHistory, PreciseParams, fine_move_limits
    from laser_node.motion import OdomMoves
    p = fine_move_limits(PreciseParams())
    for kind, target, rate in (('turn', 0.02, (0.0, 0.1)), ('move', (0.004, 0.0), (0.04, 0.0))):
        odom = OdomHistory()
        for i in range(6):   # 0.1 s turning at 0.1 rad/s or driving at 0.04 m/s, ending at the origin
            t = -0.1 + i * 0.02
            odom.add(t, (rate[0] * t, 0.0, rate[1] * t))
        fresh = OdomMoves([(kind, target)]).step(odom, p, now=0.0)
        late = OdomMoves([(kind, target)]).step(odom, p, now=0.2)   # 0.2 s later: 0.02 rad / 8 mm gone on
        assert fresh != (0.0, 0.0) and late == (0.0, 0.0), (kind, fresh, late)

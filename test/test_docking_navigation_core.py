"""Docks on the map and contacts confirmed (laser_node.docking), without ROS.

The session's decisions stepped by hand (fast), then in closed loop with the floor world's simulator
(laser_node.sim.loop: the navigation stand-in in process, the contacts as the charging signal).
"""
import math

import pytest

from laser_node import docking, geometry, pipeline
from laser_node.controller import Target
from laser_node.motion import staging_pose

GATE = 0.0001     # [m^2] the precise regulator's fitness gate
DOCK = (3.0, 4.0, 1.0)   # a dock's goal on the map [m, m, rad]


def session(navigate=False, dock_on_map=None, charging=False, now=0.0, **docking_values):
    """A Dock goal at `now` [s] with the controller's values and `docking_values` over them."""
    values = pipeline.node_values('controller')
    values.update(docking_values)
    return docking.DockingSession(pipeline.make_docking_params(values), pipeline.make_regulator_params(values),
                                  now, 0.0, navigate, dock_on_map, charging)


def test_out_of_view_a_navigating_goal_asks_for_the_staging_pose_and_a_refusal_ends_it_failed_to_stage():
    s = session(navigate=True, dock_on_map=DOCK)
    s.add_odom(0.0, (0.0, 0.0, 0.0))
    for k in range(1, 20):   # looking for the dock in view first, still
        assert s.step(0.1 * k) == docking.STOP and s.navigation_goal is None and s.steering
    s.step(2.1)
    assert s.navigation_goal == pytest.approx(staging_pose(DOCK, 0.5)) and s.state == docking.FB_NAVIGATING and s.label == 'navigating'
    assert not s.steering   # the navigation stack drives: the regulation publishes nothing
    s.navigation_ended(2.4, False, 'move_base: goal refused')
    assert s.done and s.result.error_code == docking.FAILED_TO_STAGE and 'goal refused' in s.result.error_msg
    assert s.result.navigated and s.result.num_retries == 0


def test_a_navigation_not_done_within_its_timeout_fails_to_stage():
    s = session(navigate=True, dock_on_map=DOCK, navigation_timeout=5.0)
    s.step(2.1)
    assert s.navigation_goal is not None
    s.step(7.0)
    assert s.step(7.2) == docking.STOP
    assert s.result.error_code == docking.FAILED_TO_STAGE and 'within 5 s' in s.result.error_msg
    assert s.navigation_goal is None   # the server cancels its move_base goal


def test_a_dock_without_a_map_pose_out_of_view_fails_to_stage_saying_teach_it_on_the_map():
    s = session(navigate=True, dock_on_map=None)
    s.step(2.1)
    assert s.result.error_code == docking.FAILED_TO_STAGE and 'map' in s.result.error_msg


def test_a_dock_in_view_skips_the_navigation():
    s = session(navigate=True, dock_on_map=DOCK)
    s.add_odom(0.0, (0.0, 0.0, 0.0))
    s.add_odom(0.1, (0.0, 0.0, 0.0))
    s.add_target(Target(0.6, 0.0, 0.0, GATE / 2, 0.1))
    for k in range(2, 40):
        s.add_odom(0.1 * k, (0.0, 0.0, 0.0))
        s.step(0.1 * k)
    assert s.navigation_started is None and s.steering and not s.done


def test_a_trusted_fit_where_the_map_has_no_such_dock_is_not_the_dock_in_view():
    """A flat dock's reference fits other walls: with the robot on the map, a fit 5 m from the dock's map
    pose does not skip the navigation; one where the map has the dock does."""
    for robot_on_map, navigates in (((0.0, 0.0, 0.0), True), (staging_pose(DOCK, 0.6), False)):
        s = session(navigate=True, dock_on_map=DOCK)
        s.add_map_pose(robot_on_map)
        for k in range(0, 25):
            s.add_odom(0.1 * k, (0.0, 0.0, 0.0))
            if k:
                s.add_target(Target(0.6, 0.0, 0.0, GATE / 2, 0.1 * k))
            s.step(0.1 * k)
        assert (s.navigation_goal is not None) == navigates, robot_on_map


def still_docked(s, frames=10, charging=None):
    """Feed `frames` trusted Targets of a robot standing at the goal, stepping; the charging signal as given."""
    for k in range(frames + 1):
        t = 0.1 * (k + 1)
        s.add_odom(t, (0.0, 0.0, 0.0))
        if charging is not None:
            s.add_charging(t, charging)
        s.add_target(Target(0.0005, 0.0, 0.001, GATE / 2, t))
        s.step(t)
    return t


def test_without_a_charging_signal_docked_is_within_tolerance_as_before():
    s = session()
    still_docked(s)
    assert s.done and s.result.success and not s.result.charging


def test_with_a_charging_signal_docked_waits_for_it_then_succeeds_charging():
    s = session(charging=True)
    t = still_docked(s)
    assert not s.done and s.state == docking.FB_WAIT_FOR_CHARGE and s.label == 'waiting_for_charge'
    s.add_charging(t + 0.5, True)
    s.step(t + 0.5)
    assert s.result.success and s.result.charging and 'charging' in s.result.error_msg
    assert s.result.final[0] == pytest.approx(0.0005)


def test_no_charging_within_the_timeout_backs_off_to_the_staging_pose_to_retry():
    s = session(charging=True, charge_timeout=2.0)
    t = still_docked(s, charging=False)
    for k in range(25):
        s.step(t + 0.1 * k)
    assert not s.done and s.state == docking.FB_BACKING_OFF and s.retries == 1
    assert 'charging' in s.detail
    twist = s.step(t + 2.6)
    assert twist.vx < 0.0 or twist.wz != 0.0   # backing out, not forwards into the dock


# ---------------------------------------------------------------- the floor world, in closed loop
PRESS = (0.002, 0.005)
STAGING = 0.7     # [m] the flat bays dock reliably from about 0.7 m straight in front


def floor_session(now, dock_on_map=None, **values):
    """A Dock goal at `now` with the contacts as its charging signal; navigating to `dock_on_map` when given."""
    return session(dock_on_map is not None, dock_on_map, True, now=now, staging_distance=STAGING, **values)


@pytest.fixture(scope='module')
def floor():
    from laser_node.sim import scenarios
    sim, calibrator, goal = scenarios.calibrated_sim(world='floor.yaml', seed=3, for_docking=True)
    reference, right_to_left = scenarios.reference_of(calibrator)
    return sim, goal, reference, right_to_left


@pytest.mark.slow
def test_from_10_m_out_of_view_docked_by_navigation_charging_then_undocked_once_charging_ended(floor):
    from laser_node.sim import loop
    sim, goal, reference, right_to_left = floor
    sim.set_pose(sim.time, *sim.world.initial_pose)      # 10.7 m away: the dock out of the scanners' range
    sim.advance_to(sim.time + 0.5)
    s = floor_session(sim.time, dock_on_map=goal)
    run, outcome = loop.dock_goal(sim, reference, right_to_left, session=s, timeout=300.0)
    assert outcome.success and outcome.error_code == docking.NONE, outcome
    assert outcome.navigated and outcome.charging and sim.mated_contacts() == 'bay_1'
    assert 'navigating' in [state for _, state, _ in run.states]
    assert all(math.isfinite(v) for v in outcome.final) and 0.0 < outcome.final_spread < 0.002
    assert outcome.docking_time > 10.0
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    assert math.hypot(dx, dy) < 0.003
    # Undock: out, and success only once the contacts parted.
    out, undocked = loop.undock(sim, reference, right_to_left, charging=True)
    assert undocked.success and not undocked.charging, undocked
    assert sim.mated_contacts() is None
    assert undocked.distance == pytest.approx(0.5, abs=0.02)


@pytest.mark.slow
def test_contacts_too_narrow_to_mate_fail_to_charge_after_the_retries_at_the_staging_pose(floor):
    """bay_4 (its window narrower than the 1 mm fine tolerance): taught at its goal, docked with the contacts
    as the charging signal: FAILED_TO_CHARGE after one retry, the robot left at the staging pose."""
    from laser_node.sim import loop
    sim, _, _, right_to_left = floor
    bay_4 = next(c for c in sim.world.contacts if c.name == 'bay_4')
    goal = bay_4.mated_pose(PRESS)
    sim.set_pose(sim.time, *goal)
    sim.advance_to(sim.time + 0.5)
    teacher = pipeline.make_teacher(pipeline.node_values('controller'), right_to_left)
    for _ in range(3):
        teacher.add(*loop.scans_of(sim.advance_to(sim.time + 1.05)))
    reference, problem = teacher.reference()
    assert problem is None, problem
    truth = sim.true_pose()
    sim.set_pose(sim.time, *staging_pose(truth, STAGING))
    sim.advance_to(sim.time + 0.5)
    s = floor_session(sim.time, max_retries=1, charge_timeout=2.0)
    run, outcome = loop.dock_goal(sim, reference, right_to_left, session=s, timeout=300.0)
    assert not outcome.success and outcome.error_code == docking.FAILED_TO_CHARGE, outcome
    assert outcome.num_retries == 1 and 'staging pose' in outcome.error_msg
    assert [state for _, state, _ in run.states].count('waiting_for_charge') == 2
    dx, dy, dyaw = geometry.relative_se2(staging_pose(truth, STAGING), run.final)
    assert math.hypot(dx, dy) < 0.03 and abs(dyaw) < 0.05, (dx, dy, dyaw)
    assert sim.mated_contacts() is None


@pytest.mark.slow
def test_from_one_dock_to_the_flat_bay_beside_its_look_alike_by_navigation_mated_on_the_first_try(floor):
    """The day on the floor's step (bench/bench_floor.py): undocked at bay_1, Dock(bay_3) out of view
    navigates (the view check fits bay_3's reference onto bay_1's scene first), docks at the flat bay in
    the corridor beside its look-alike, mated on the first try, within 2 mm of the taught goal."""
    from laser_node.sim import loop
    sim, bay_1, _, right_to_left = floor
    bay_3 = next(c for c in sim.world.contacts if c.name == 'bay_3')
    sim.set_pose(sim.time, *bay_3.mated_pose(PRESS))
    sim.advance_to(sim.time + 0.5)
    reference, problem = loop.teach(sim, right_to_left)
    assert problem is None, problem
    goal = sim.true_pose()
    sim.set_pose(sim.time, *staging_pose(bay_1, 0.5))
    sim.advance_to(sim.time + 0.5)
    run, outcome = loop.dock_goal(sim, reference, right_to_left, session=floor_session(sim.time, dock_on_map=goal),
                                  timeout=300.0)
    assert outcome.success and outcome.navigated and outcome.charging, outcome
    assert outcome.num_retries == 0 and sim.mated_contacts() == 'bay_3'
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    assert math.hypot(dx, dy) < 0.002

"""Docking as a task (laser_node.docking, laser_node.docks) in closed loop with the simulator core, no ROS.

Each closed-loop test runs the real pipeline (laser_node.sim.loop) and asserts on the ground truth.
"""
import math

import numpy as np
import pytest

from laser_node import docking, docks, geometry, pipeline
from laser_node.sim import loop

from docking_fixtures import calibrated_sim, package_frame, reference_of, write_calibration


@pytest.fixture(scope='module')
def calibrated():
    sim, calibrator, goal = calibrated_sim(for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    return sim, goal, reference, right_to_left


def put_down(sim, goal, start_in_goal):
    sim.set_pose(sim.time, *geometry.compose_se2(goal, start_in_goal))
    sim.advance_to(sim.time + 0.5)


def moved(trajectory, samples=25):
    """The farthest the robot got from where it was [m], on the ground truth averaged over `samples` (0.5 s at
    50 Hz: its 0.3 mm noise per axis averages to 0.06 mm, so that a still robot never reads as 0.5 mm moved)."""
    xy = np.array([p[1:3] for p in trajectory])
    if len(xy) < samples:
        return 0.0
    smooth = np.column_stack([np.convolve(xy[:, k], np.ones(samples) / samples, mode='valid') for k in (0, 1)])
    return float(np.max(np.hypot(*(smooth - smooth[0]).T)))


def estimate_vs_truth(sim, goal, outcome):
    """(estimated - true) goal position in the package's base_footprint [m]."""
    true = geometry.relative_se2(package_frame(sim, sim.true_pose()), package_frame(sim, goal))
    return math.hypot(outcome.final[0] - true[0], outcome.final[1] - true[1])


@pytest.mark.slow
def test_a_dock_goal_docks_fills_every_result_field_and_knows_its_own_error(calibrated):
    sim, goal, reference, right_to_left = calibrated
    put_down(sim, goal, (-0.6, 0.04, 0.1))
    run, outcome = loop.dock_goal(sim, reference, right_to_left)
    assert outcome.success and outcome.error_code == docking.NONE, outcome
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    assert math.hypot(dx, dy) < 0.002
    assert outcome.num_retries == 0 and 5.0 < outcome.docking_time < 120.0
    assert all(math.isfinite(v) for v in outcome.final) and 0.0 < outcome.final_spread < 0.002
    assert estimate_vs_truth(sim, goal, outcome) < 0.001
    # Already docked: success at once, without a move.
    again, outcome = loop.dock_goal(sim, reference, right_to_left)
    assert outcome.success and 'already docked' in outcome.error_msg, outcome
    assert moved(again.trajectory) < 0.0005 and outcome.docking_time < 3.0
    # Undock: straight back out along the dock's axis.
    out, undocked = loop.undock(sim, reference, right_to_left)
    assert undocked.success, undocked.error_msg
    assert undocked.distance == pytest.approx(0.5, abs=0.02)
    dx, dy, dyaw = geometry.relative_se2(goal, out.final)
    assert dx == pytest.approx(-0.5, abs=0.02) and abs(dy) < 0.02 and abs(dyaw) < 0.05


@pytest.mark.slow
def test_undock_when_not_docked_fails_without_motion(calibrated):
    sim, goal, reference, right_to_left = calibrated
    put_down(sim, goal, (-0.4, 0.0, 0.0))
    run, outcome = loop.undock(sim, reference, right_to_left)
    assert not outcome.success and outcome.error_code == docking.UNDOCK_NOT_DOCKED and 'not docked' in outcome.error_msg
    assert moved(run.trajectory) < 0.0005


@pytest.mark.slow
def test_the_dock_hidden_for_two_seconds_costs_a_retry_and_no_motion_while_hidden(calibrated):
    sim, goal, reference, right_to_left = calibrated
    put_down(sim, goal, (-0.9, 0.05, 0.1))
    hidden = {}

    def hide(t, sim):
        if 'at' not in hidden and sim.true_pose() is not None:
            dx = geometry.relative_se2(goal, sim.true_pose())[0]
            if dx > -0.6:   # mid-approach
                hidden['at'] = t
                for name in ('laser_left', 'laser_right'):
                    sim.set_scanner_enabled(t, name, False)
        if 'at' in hidden and 'back' not in hidden and t > hidden['at'] + 2.0:
            hidden['back'] = t
            for name in ('laser_left', 'laser_right'):
                sim.set_scanner_enabled(t, name, True)

    run, outcome = loop.dock_goal(sim, reference, right_to_left, events=hide)
    assert 'back' in hidden, 'the robot never got to mid-approach'
    # From a second after hiding (the controller's stale stop and the base's latency) to the return: still.
    window = [p for p in run.trajectory if hidden['at'] + 1.0 <= p[0] <= hidden['back']]
    assert moved(window) < 0.0005, 'moved while the dock was hidden'
    assert outcome.success and outcome.num_retries == 1, outcome
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    assert math.hypot(dx, dy) < 0.002


@pytest.mark.slow
def test_the_dock_never_seen_ends_dock_not_seen_without_motion():
    sim, calibrator, goal = calibrated_sim(for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    put_down(sim, goal, (-0.5, 0.0, math.pi))   # facing away from the dock
    run, outcome = loop.dock_goal(sim, reference, right_to_left,
                                  {'docking': {'max_retries': 0, 'acquire_timeout': 3.0}})
    assert not outcome.success and outcome.error_code == docking.DOCK_NOT_SEEN, outcome
    assert moved(run.trajectory) < 0.0005


@pytest.mark.slow
def test_a_box_put_in_the_path_of_an_autostart_docking_stops_the_robot_before_contact(calibrated):
    """Autostart is a Dock goal: 4 s into a docking from 1 m, a 0.2 m box 0.15 m ahead of the robot's body."""
    sim, goal, reference, right_to_left = calibrated
    put_down(sim, goal, (-1.0, 0.0, 0.0))
    started, seen = sim.time, {}

    def put_box_ahead(t, sim):
        if 'box' not in seen and t >= started + 4.0:
            pose = sim.true_pose()
            seen['box'] = t
            seen['centre'] = geometry.compose_se2(pose, (sim.body.bounding_radius + 0.15 + 0.1, 0.0, 0.0))
            sim.put_box(t, 'box', seen['centre'][:2], (0.2, 0.2), pose[2])

    run = loop.dock(sim, reference, right_to_left, {'docking': {'obstacle_wait': 3.0}}, timeout=30.0,
                    events=put_box_ahead)
    sim.remove_box(sim.time, 'box')
    assert 'box' in seen, 'the docking ended before the box was put down: %s' % run.states[-3:]
    assert not sim.contacts, sim.contacts
    waited = next((t for t, state, _ in run.states if state == 'waiting'), None)
    assert waited is not None and waited < seen['box'] - started + 0.5, run.states
    still = [q for q in run.trajectory if q[0] >= started + waited + 0.5]
    assert moved(still) < 0.0005, 'moved while the box was in the path'
    assert run.result == 'failed' and 'stood in the path' in run.states[-1][2], run.states[-3:]


def test_something_in_the_path_is_an_obstacle_and_the_dock_is_not():
    dock = np.array([[0.5 + 0.01 * i, 0.3 - 0.01 * i] for i in range(30)])
    live = np.vstack((dock, [[0.25, 0.02], [0.26, 0.0], [0.25, -0.02]], [[0.3, 0.5]]))
    found = docking.path_obstruction(live, dock, (0.5, 0.0), 0.22, 0.03)
    assert len(found) == 3 and np.all(found[:, 0] < 0.3)   # the box, not the dock nor the point off the path


def test_a_timeout_ends_the_goal_with_the_robot_stopped():
    from laser_node.controller import STOP, Target
    p = pipeline.make_docking_params({'max_docking_time': 5.0})
    session = docking.DockingSession(p, pipeline.make_regulator_params(pipeline.node_values('controller')), 0.0)
    session.add_odom(0.0, (0.0, 0.0, 0.0))
    for k in range(30):
        session.add_target(Target(0.5, 0.0, 0.0, 1e-5, 0.1 * k))
    assert session.step(6.0) == STOP and session.done and session.label == 'failed'
    assert session.result.error_code == docking.TIMEOUT and 'deadline' in session.result.error_msg
    session.cancel(7.0)   # a cancel after the end changes nothing
    assert session.result.error_code == docking.TIMEOUT


# ---------------------------------------------------------------- the dock database
def test_docks_are_saved_whole_listed_refused_when_stale_and_removed(tmp_path):
    transform = geometry.se2_to_matrix(0.0, -0.2, 3.92699)
    transform_file = tmp_path / 'transform.txt'
    from laser_node import files
    files.write_transform(str(transform_file), transform)
    db = docks.DockDatabase(str(tmp_path / 'docks'), str(tmp_path / 'reference.pcd'), str(transform_file))
    with pytest.raises(docks.DockError) as err:
        db.reference_file('')
    assert err.value.code == docking.NOT_CALIBRATED
    points = np.random.default_rng(1).uniform(-0.5, 0.5, (200, 2))
    path = db.save('kitchen', points, transform, 100, (1.0, 2.0, 0.5))
    assert db.ids() == ['kitchen'] and db.reference_file('kitchen') == path
    assert db.info('kitchen')['scans'] == 100 and db.info('kitchen')['goal_in_odom'] == [1.0, 2.0, 0.5]
    with pytest.raises(docks.DockError) as err:
        db.save('kitchen', points, transform, 100)
    assert err.value.code == docks.TEACH_EXISTS
    with pytest.raises(docks.DockError) as err:
        db.save('../etc', points, transform, 100)
    assert err.value.code == docks.TEACH_BAD_ID
    with pytest.raises(docks.DockError) as err:
        db.reference_file('garage')
    assert err.value.code == docking.UNKNOWN_DOCK and 'kitchen' in str(err.value)
    # Calibrated again: the dock is stale until taught again.
    files.write_transform(str(transform_file), geometry.se2_to_matrix(0.0, -0.2, 3.9))
    with pytest.raises(docks.DockError) as err:
        db.reference_file('kitchen')
    assert err.value.code == docking.STALE_REFERENCE and 'teach it again' in str(err.value)
    # A failed overwrite leaves the old dock as it was.
    with pytest.raises(ValueError):
        db.save('kitchen', np.full((5, 2), np.nan), transform, 10, overwrite=True)
    assert db.info('kitchen')['scans'] == 100 and db.ids() == ['kitchen']
    assert db.remove('kitchen') == (True, "dock 'kitchen' removed") and db.ids() == []
    assert db.remove('kitchen')[0] is False


@pytest.mark.slow
def test_teaching_at_the_goal_gives_the_calibrations_reference_and_refuses_a_moving_scene(tmp_path):
    transform_file, reference_file, goal = write_calibration(str(tmp_path))
    from laser_node import files, icp
    sim, calibrator, goal = calibrated_sim(for_docking=True)
    right_to_left = files.read_transform(transform_file)
    teacher = pipeline.make_teacher(pipeline.node_values('controller'), right_to_left)
    for _ in range(3):
        teacher.add(*loop.scans_of(sim.advance_to(sim.time + 1.05)))
    reference, problem = teacher.reference()
    assert problem is None and len(reference) > 200
    calibrated = icp.read_pcd(reference_file)[:, :2]
    d = np.sqrt(((reference[:, None, :] - calibrated[None, :, :]) ** 2).sum(axis=2).min(axis=1))
    assert np.median(d) < 0.003
    # Moved in the middle of it: refused, naming why.
    teacher = pipeline.make_teacher(pipeline.node_values('controller'), right_to_left)
    teacher.add(*loop.scans_of(sim.advance_to(sim.time + 1.05)))
    sim.set_pose(sim.time, *geometry.compose_se2(goal, (-0.1, 0.0, 0.05)))
    teacher.add(*loop.scans_of(sim.advance_to(sim.time + 1.05)))
    _, problem = teacher.reference()
    assert problem[0] == docks.TEACH_NOT_STATIC and 'still' in problem[1]
    # A metre back: the dock is outside the reference radius.
    sim.set_pose(sim.time, *geometry.compose_se2(goal, (-1.2, 0.0, 0.0)))
    sim.advance_to(sim.time + 0.3)
    teacher = pipeline.make_teacher(pipeline.node_values('controller'), right_to_left)
    teacher.add(*loop.scans_of(sim.advance_to(sim.time + 1.05)))
    _, problem = teacher.reference()
    assert problem[0] == docks.TEACH_DOCK_NOT_SEEN


@pytest.mark.slow
def test_a_box_in_the_path_stops_the_robot_before_contact_and_removed_the_dock_completes(calibrated):
    sim, goal, reference, right_to_left = calibrated
    put_down(sim, goal, (-1.0, 0.0, 0.0))
    box = geometry.compose_se2(goal, (-0.5, 0.0, 0.0))
    sim.put_box(sim.time, 'box', box[:2], (0.1, 0.1))
    seen = {}

    def take_away(t, sim):
        if 'waiting_since' in seen and 'removed' not in seen and t > seen['waiting_since'] + 3.0:
            sim.remove_box(t, 'box')
            seen['removed'] = t

    session_holder = {}

    def events(t, sim):
        s = session_holder.get('s')
        if s is not None and s.state == docking.FB_WAITING and 'waiting_since' not in seen:
            seen['waiting_since'] = t
            seen['pose'] = sim.true_pose()
        take_away(t, sim)

    p = pipeline.make_docking_params()
    session = docking.DockingSession(p, pipeline.make_regulator_params(pipeline.node_values('controller')), sim.time)
    session_holder['s'] = session
    run, outcome = loop.dock_goal(sim, reference, right_to_left, events=events, session=session)
    assert 'removed' in seen, 'the robot never stopped for the box'
    gap = math.hypot(seen['pose'][0] - box[0], seen['pose'][1] - box[1]) - 0.178 - 0.05
    assert gap > 0.0, 'stopped %.0f mm from the box' % (gap * 1e3)
    window = [q for q in run.trajectory if seen['waiting_since'] + 0.5 <= q[0] <= seen['removed']]
    assert moved(window) < 0.0005, 'moved while the box was in the path'
    assert not sim.contacts, sim.contacts
    assert outcome.success, outcome
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    assert math.hypot(dx, dy) < 0.002

"""The holonomic regulation (profile holonomic, ~base holonomic) without ROS: its pieces, then closed loop.

The closed-loop tests dock the simulator's mecanum base (base_type omni), a robot not as told, onto the
thesis' dock with its two front scanners, and assert on the ground truth.
"""
import math

import numpy as np
import pytest

from laser_node import docking, geometry, pipeline
from laser_node.controller import (DRIVING, FINE, HolonomicParams, HolonomicRegulator, OdomHistory, Target,
                                   fine_move_limits)
from laser_node.motion import POSE, OdomMoves
from laser_node.params import ParameterError
from laser_node.sim import loop

from docking_fixtures import CONFIG, calibrated_sim, dock_from, reference_of


# ---------------------------------------------------------------- the profile and the base
def test_a_profile_is_refused_on_a_base_its_regulator_cannot_drive_saying_which_can():
    with pytest.raises(ParameterError, match=r"~profile thesis cannot drive ~base holonomic.*precise, holonomic"):
        pipeline.make_regulator_params(pipeline.node_values('controller', {'base': 'holonomic'}, 'thesis'))
    with pytest.raises(ParameterError, match=r"~profile holonomic cannot drive ~base differential"):
        pipeline.make_regulator_params(pipeline.node_values('controller', {'base': 'differential'}, 'holonomic'))
    # The precise regulator drives either (linear.y 0); each profile's default base is one it drives.
    assert type(pipeline.make_regulator_params(pipeline.node_values('controller', {'base': 'holonomic'}))).__name__ \
        == 'PreciseParams'
    assert pipeline.node_values('controller', profile='holonomic')['base'] == 'holonomic'
    assert pipeline.node_values('controller')['base'] == 'differential'


def test_the_holonomic_yaml_holds_the_table_defaults_inside_their_ranges():
    import yaml
    rows = {r.name: r for r in pipeline.controller_table('holonomic')}
    text = (CONFIG / 'controller_holonomic.yaml').read_text()
    for name, value in pipeline.flatten(yaml.safe_load(text)).items():
        default = rows[name].default
        assert value == (list(default) if isinstance(default, tuple) else default), name
    for line in text.splitlines():
        row = rows.get(line.split(':', 1)[0].strip())
        if row is not None and row.range_text() not in ('any', 'numbers') and not line.startswith('#') and (
                row.choices is not None or not isinstance(row.default, (str, bool))):
            assert '(%s)' % row.range_text() in line, line
    assert isinstance(pipeline.make_regulator_params(pipeline.node_values('controller', profile='holonomic')),
                      HolonomicParams)


# ---------------------------------------------------------------- the motion layer's pose move
def drive(moves, limits, pose, seconds=30.0):
    """A holonomic base obeying the executor at 50 Hz three steps (60 ms) late, with no dynamics:
    (final pose, [(pose, twist)])."""
    odom, commands, t, path = OdomHistory(), [(0.0, 0.0, 0.0)] * 3, 0.0, []
    odom.add(t, pose)
    while not moves.done and t < seconds:
        vx, vy, wz = commands.pop(0)
        pose = geometry.compose_se2(pose, (vx * 0.02, vy * 0.02, wz * 0.02))
        t += 0.02
        odom.add(t, pose)
        commands.append(moves.twist(odom, limits))
        path.append((pose, commands[-1]))
    assert moves.done, 'the plan did not end in %.0f s' % seconds
    return pose, path


def test_a_pose_move_goes_straight_onto_position_and_heading_together_within_the_lateral_limit():
    limits = fine_move_limits(HolonomicParams(), 0.1, 0.05)
    start, goal = (0.0, 0.0, 0.0), (0.02, 0.015, 0.05)   # a fine correction: mostly sideways, 2.9 deg
    pose, path = drive(OdomMoves([(POSE, goal)]), limits, start)
    dx, dy, dyaw = geometry.relative_se2(goal, pose)
    assert math.hypot(dx, dy) < 0.0005 and abs(dyaw) < 0.001, (dx, dy, dyaw)
    # Straight in the odometry frame: no point of the way strays from the line by a millimetre.
    line = np.array(goal[:2]) / math.hypot(*goal[:2])
    assert max(abs(p[0] * line[1] - p[1] * line[0]) for p, _ in path) < 0.001
    # The heading turns on the way, not after: half-way along, it has turned at least a third.
    halfway = next(p for p, _ in path if math.hypot(p[0], p[1]) >= 0.5 * math.hypot(*goal[:2]))
    assert halfway[2] > goal[2] / 3.0
    assert max(abs(c[1]) for _, c in path) <= 0.05 + 1e-12


def test_a_differential_step_refuses_a_pose_move_that_needs_linear_y():
    odom = OdomHistory()
    odom.add(0.0, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='linear.y'):
        OdomMoves([(POSE, (0.0, 0.05, 0.0))]).step(odom, fine_move_limits(HolonomicParams(), 0.1, 0.2))


# ---------------------------------------------------------------- the approach: no turn first, any side
@pytest.mark.parametrize('goal', [(-0.6, 0.4, 0.8), (0.1, -0.7, -1.2), (0.8, 0.3, 0.4)],
                         ids=['behind', 'beside', 'ahead'])
def test_the_approach_moves_toward_the_goal_and_turns_to_its_heading_at_once_wherever_it_lies(goal):
    regulator = HolonomicRegulator(HolonomicParams())
    for k in range(40):   # standing still, a good Target every 0.1 s
        regulator.add_odom(0.02 * k, (0.0, 0.0, 0.0))
        if k % 5 == 0:
            regulator.add_target(Target(*goal, fitness=1e-5, stamp=0.02 * k))
        twist, status = regulator.step(0.02 * k)
    assert status == DRIVING
    # One command, every axis at once: toward the goal's position and its heading.
    direction = math.atan2(twist.vy, twist.vx)
    assert abs(geometry.wrap_angle(direction - math.atan2(goal[1], goal[0]))) < 1e-6
    assert math.hypot(twist.vx, twist.vy) > 0.1 and twist.wz * goal[2] > 0.0
    p = regulator.p
    assert math.hypot(twist.vx, twist.vy) <= p.far_drive_speed + 1e-9 and abs(twist.vy) <= p.max_lateral_speed + 1e-9


def test_the_approach_ramps_within_its_accelerations_and_a_stale_target_stops_it_at_once():
    p = HolonomicParams()
    regulator = HolonomicRegulator(p)
    regulator.add_odom(0.0, (0.0, 0.0, 0.0))
    regulator.add_target(Target(0.0, 1.0, 0.0, 1e-5, 0.0))
    speeds = []
    for k in range(1, 15):
        regulator.add_odom(0.02 * k, (0.0, 0.0, 0.0))
        regulator.add_target(Target(0.0, 1.0, 0.0, 1e-5, 0.02 * k))
        speeds.append(regulator.step(0.02 * k)[0].vy)
    assert np.all(np.diff(speeds) <= p.linear_acceleration * 0.02 + 1e-12) and speeds[-1] > 0.1
    twist, _ = regulator.step(0.02 * 14 + p.stale_timeout + 0.01)
    assert (twist.vx, twist.vy, twist.wz) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('goal, seconds', [((1.0, 0.0, 0.0), 4.0), ((0.0, 0.0, math.pi - 0.01), 6.0)],
                         ids=['1 m ahead', 'half a turn'])
def test_the_approach_brakes_into_the_goal_no_sooner_than_its_accelerations_need(goal, seconds):
    """A base obeying at once, the goal fixed in odometry: the approach ends within the time a ramp up, the top
    speed and braking at half the acceleration take (a slowing in proportion crawls: 4.2 s, 7.3 s), and it
    asks no faster change of speed than the ramp allows."""
    p = HolonomicParams()
    regulator = HolonomicRegulator(p)
    pose, t, twists = (0.0, 0.0, 0.0), 0.0, []
    regulator.add_odom(t, pose)
    while regulator.status != FINE and t < 10.0:
        regulator.add_target(Target(*geometry.relative_se2(pose, goal), fitness=1e-5, stamp=t))
        twist, _ = regulator.step(t)
        twists.append(twist)
        pose = geometry.compose_se2(pose, (twist.vx * 0.02, twist.vy * 0.02, twist.wz * 0.02))
        t += 0.02
        regulator.add_odom(t, pose)
    assert regulator.status == FINE and t < seconds, 'the approach ended at %.2f s' % t
    ramped = twists[:-1]   # the last: the fine stage's move takes over
    speeds = np.array([math.hypot(w.vx, w.vy) for w in ramped])
    rates = np.array([w.wz for w in ramped])
    assert np.all(np.abs(np.diff(speeds)) <= p.linear_acceleration * 0.02 + 1e-9)
    assert np.all(np.abs(np.diff(rates)) <= p.angular_acceleration * 0.02 + 1e-9)
    assert speeds.max() <= p.far_drive_speed + 1e-9 and np.abs(rates).max() <= p.max_angular_speed + 1e-9


def test_a_failed_holonomic_attempt_backs_off_to_the_staging_pose_in_one_straight_move():
    """The dock lost while docking, then back: the retry's back-off is one pose move, sideways as needed."""
    p = pipeline.make_docking_params()
    session = docking.DockingSession(p, HolonomicParams(), 0.0)
    goal = (0.4, -0.3, 0.5)   # in odom: the robot stands at the origin
    t = 0.0
    while t < 6.0:
        session.add_odom(t, (0.0, 0.0, 0.0))
        if t < 1.5 or t > 4.0:   # seen, lost for 2.5 s, seen again
            session.add_target(Target(*goal, fitness=1e-5, stamp=t))
        twist = session.step(t)
        if session.retreat is not None:
            break
        t += 0.02
    assert session.retreat is not None and session.retries == 1, session.detail
    (kind, pose), = session.retreat.plan
    assert kind == POSE
    np.testing.assert_allclose(pose, geometry.compose_se2(goal, (-p.staging_distance, 0.0, 0.0)), atol=1e-9)
    session.add_odom(t + 0.02, (0.0, 0.0, 0.0))
    twist = session.step(t + 0.02)
    assert twist.vy != 0.0 and twist.vx < 0.0   # back and aside at once, toward the staging pose


# ---------------------------------------------------------------- the obstacle check in the direction of travel
def test_the_obstacle_check_looks_where_the_robot_travels_sideways_behind_or_turning():
    box_left = np.array([[0.0, 0.35], [0.02, 0.36], [-0.02, 0.35]])     # 35 cm to the left
    box_ahead = np.array([[0.35, 0.0], [0.36, 0.02], [0.35, -0.02]])
    live = np.vstack((box_left, box_ahead))
    no_dock = np.zeros((0, 2))
    found = docking.path_obstruction(live, no_dock, (0.0, 0.5), 0.22, 0.03)   # travelling left
    assert len(found) == 3 and np.all(found[:, 1] > 0.3)
    found = docking.path_obstruction(live, no_dock, (0.5, 0.0), 0.22, 0.03)   # ahead
    assert len(found) == 3 and np.all(found[:, 0] > 0.3)
    assert len(docking.path_obstruction(live, no_dock, (-0.5, 0.0), 0.22, 0.03)) == 0   # backing away from both
    # Turning in place: the disc its body sweeps (a 2 x 1 m base: 1.12 m), not a band toward the goal.
    corner = np.array([[0.9, -0.5], [0.91, -0.5], [0.9, -0.51]])
    found = docking.path_obstruction(np.vstack((live, corner)), no_dock, None, 0.22, 0.03, turning_radius=1.12)
    assert len(found) == 9
    assert len(docking.path_obstruction(np.vstack((live, corner)), no_dock, None, 0.22, 0.03, turning_radius=0.3)) == 0


def test_the_travel_watched_is_odometry_s_motion_the_swept_disc_or_the_goal():
    def odom_moving(vx, vy, wz):
        odom = OdomHistory()
        for k in range(10):
            odom.add(0.02 * k, (vx * 0.02 * k, vy * 0.02 * k, wz * 0.02 * k))
        return odom
    goal = (0.5, 0.0)
    np.testing.assert_allclose(docking.travel_of(odom_moving(0.0, 0.1, 0.0), goal), (0.0, 0.5), atol=1e-9)
    np.testing.assert_allclose(docking.travel_of(odom_moving(-0.05, 0.0, 0.0), goal), (-0.5, 0.0), atol=1e-9)
    assert docking.travel_of(odom_moving(0.0, 0.0, 0.3), goal) is None
    assert docking.travel_of(odom_moving(0.0, 0.0, 0.0), goal) == goal


# ---------------------------------------------------------------- closed loop
@pytest.fixture(scope='module')
def omni_not_as_told():
    """The mecanum base (seed 21: its scanners, turning centre and wheels drawn off what it is told)."""
    sim, calibrator, goal = calibrated_sim(seed=21, sim_overrides={'base_type': 'omni'}, for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    return sim, goal, reference, right_to_left


# The thesis' four start families (goal frame: x back, y aside, yaw), and two beside the dock axis, 0.6 m aside and
# turned 60 deg: the dock in view of the front scanners.
HOLONOMIC_STARTS = {'half_metre': (-0.5, 0.03, 0.1), 'far_axis': (-1.0, -0.05, -0.15),
                    'left_board': (-0.7, 0.65, -0.45), 'right_board': (-0.7, -0.65, 0.45),
                    'beside_left': (-0.6, 0.6, -1.05), 'beside_right': (-0.6, -0.6, 1.05)}


@pytest.mark.slow
def test_a_holonomic_base_not_as_told_docks_to_the_millimetre_from_every_family_and_beside(omni_not_as_told):
    sim, goal, reference, right_to_left = omni_not_as_told
    errors = {}
    for name, start in HOLONOMIC_STARTS.items():
        run = dock_from(sim, goal, start, reference, right_to_left, profile='holonomic', base='holonomic')
        dx, dy, dyaw = geometry.relative_se2(goal, run.final)
        assert run.result == 'docked', (name, run.states[-5:])
        assert not run.moved_before_fit
        errors[name] = (math.hypot(dx, dy), abs(math.degrees(dyaw)))
        if name.startswith('beside'):
            # No turn first: before the heading has turned half its 60 deg, the robot has already moved 5 cm.
            first = run.trajectory[0]
            turned_half = next(q for q in run.trajectory if abs(geometry.wrap_angle(q[3] - first[3])) > 0.5)
            assert math.hypot(turned_half[1] - first[1], turned_half[2] - first[2]) > 0.05, name
    positions = [e[0] for e in errors.values()]
    assert np.mean(positions) <= 0.001 and max(positions) <= 0.002, errors
    assert max(e[1] for e in errors.values()) <= 0.1, errors


@pytest.mark.slow
def test_a_differential_base_is_never_told_to_move_sideways():
    """The precise profile on the Kobuki (closed loop, from beside the axis): every Twist's linear.y is 0."""
    sim, calibrator, goal = calibrated_sim(seed=3, cycles=6, for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    sim.set_pose(sim.time, *geometry.compose_se2(goal, (-0.3, 0.05, 0.2)))
    sim.advance_to(sim.time + 0.5)
    values = pipeline.node_values('controller')
    session = docking.DockingSession(pipeline.make_docking_params(values), pipeline.make_regulator_params(values),
                                     sim.time)
    commanded = []
    step = session.step
    session.step = lambda now: commanded.append(step(now)) or commanded[-1]
    run, outcome = loop.dock_goal(sim, reference, right_to_left, session=session, timeout=60.0)
    assert outcome.success, run.states[-5:]
    assert any(c.vx for c in commanded) and any(c.wz for c in commanded)
    assert all(c.vy == 0.0 for c in commanded)

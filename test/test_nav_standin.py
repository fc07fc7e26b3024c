"""The navigation stand-in's core (laser_node.sim.navigation) driving the simulator core, no ROS master."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from laser_node.sim import Simulation, load_world
from laser_node.sim.navigation import (NAV_STANDIN, NavigationError, PathFollower, Planner, drive_to,
                                       wall_distances)
from laser_node.sim.world import parse_world

CONFIG = Path(__file__).resolve().parents[1] / 'config'
WORLDS = CONFIG / 'worlds'


@pytest.fixture(scope='module')
def floor():
    world = load_world(str(WORLDS / 'floor.yaml'))
    return world, Planner(world)


def drive(world, start, goal, planner, seed=4):
    """drive_to `goal` in a simulated floor from `start`: (outcome, sim)."""
    sim = Simulation(world, {'seed': seed, 'initial_pose': list(start)})
    return drive_to(sim, planner, goal, timeout=150.0), sim


@pytest.mark.slow
def test_a_goal_5_m_away_behind_a_pillar_is_reached_within_a_few_cm_without_touching(floor):
    world, planner = floor
    start, goal = (4.0, 3.0, 0.0), (9.0, 3.0, 0.5)
    outcome, sim = drive(world, start, goal, planner)
    assert len(outcome.corners) >= 3, 'the straight line crosses pillar_west: the plan must turn around it'
    x, y, yaw = sim.true_pose()
    assert outcome.status == 'arrived'
    assert math.hypot(x - goal[0], y - goal[1]) < 0.03 and abs(yaw - goal[2]) < 0.035
    assert not sim.contacts and outcome.closest > 0.1, 'the body came %.3f m from a wall' % outcome.closest


@pytest.mark.slow
def test_from_inside_a_dock_into_the_corridor_beside_another(floor):
    world, planner = floor
    start = world.contacts[0].mated_pose((0.002, 0.005))      # bay_1, pressed onto its contacts
    goal = (10.0, 8.9, math.pi / 2)                             # 0.55 m back from bay_3's goal
    outcome, sim = drive(world, start, goal, planner)
    x, y, _ = sim.true_pose()
    assert outcome.status == 'arrived' and math.hypot(x - goal[0], y - goal[1]) < 0.03
    assert not sim.contacts and outcome.closest > 0.05
    assert sim.mated_contacts() is None
    # every leg of the plan keeps the disc clear of every wall
    for a, b in zip(outcome.corners, outcome.corners[1:]):
        t = np.linspace(0.0, 1.0, 200)[:, None]
        points = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
        assert wall_distances(points, world.segments).min() > planner.blocked_below - 1e-6


@pytest.mark.parametrize('goal, words', [
    ((6.0, 3.0), 'inside an obstacle'),       # the centre of pillar_west
    ((15.95, 5.0), 'inside an obstacle'),     # in the east wall
    ((8.0, 8.0), 'inside an obstacle'),       # on the corridor wall
    ((30.0, 30.0), 'off the map'),
])
def test_a_goal_inside_a_wall_or_off_the_map_is_refused_saying_why(floor, goal, words):
    _, planner = floor
    with pytest.raises(NavigationError, match=words):
        planner.plan((4.0, 3.0, 0.0), goal)


def test_a_goal_no_free_path_reaches_is_refused():
    world = parse_world({'goal': [0, 0, 0], 'initial_pose': [0, 0, 0],
                         'polylines': [{'points': [[-2, -2], [6, -2], [6, 2], [-2, 2]], 'closed': True}],
                         'boxes': [{'center': [4.0, 0.0], 'size': [1.5, 1.5]}],       # a closed room...
                         'segments': [[2.5, -2.0, 2.5, 2.0]]})                       # ...behind a wall
    planner = Planner(world)
    with pytest.raises(NavigationError, match='no free path'):
        planner.plan((0.0, 0.0, 0.0), (3.2, 1.5))


def test_the_follower_turns_in_place_then_drives_and_stops_at_the_goal_heading():
    follower = PathFollower([(0.0, 0.0), (1.0, 1.0)], 0.0)
    v, w, status = follower.step((0.0, 0.0, 0.0))
    assert status == 'active' and v == 0.0 and w > 0.0           # facing away: turn first
    v, w, status = follower.step((0.0, 0.0, math.pi / 4))
    assert v > 0.0 and abs(w) < 0.01                             # facing it: drive
    v, w, status = follower.step((1.0, 1.0, math.pi / 4))
    v, w, status = follower.step((1.0, 1.0, math.pi / 4))
    assert v == 0.0 and w < 0.0                                  # at the corner: turn to the goal heading
    assert follower.step((1.0, 1.0, 0.001)) == (0.0, 0.0, 'arrived')


def test_nav_standin_yaml_holds_exactly_the_table_defaults():
    with open(str(CONFIG / 'nav_standin.yaml')) as f:
        data = yaml.safe_load(f)
    assert set(data) == {row.name for row in NAV_STANDIN}
    for row in NAV_STANDIN:
        assert data[row.name] == row.default and row.check(data[row.name]) == row.default, row.name


def test_node_docstring_lists_every_parameter():
    doc = __import__('laser_node_ros.nav_standin', fromlist=['x']).__doc__
    for row in NAV_STANDIN:
        assert '~%s (' % row.name in doc and row.doc in doc, row.name


def test_arrival_offsets_stay_within_their_limits_and_zeros_aim_at_the_goal():
    from laser_node.geometry import relative_se2
    from laser_node.sim.navigation import ArrivalOffsets
    goal = (3.0, 2.0, 1.0)
    assert ArrivalOffsets().aim(goal) == goal
    arrival = ArrivalOffsets({'arrival_error_max': [0.1, 0.05, 0.08], 'seed': 2})
    offsets = np.array([relative_se2(goal, arrival.aim(goal)) for _ in range(200)])
    assert np.all(np.abs(offsets) <= [0.1, 0.05, 0.08])
    assert np.all(np.abs(offsets).max(axis=0) > [0.08, 0.04, 0.06])     # they spread over the range
    limits = {'arrival_error_max': [0.1, 0.05, 0.08], 'seed': 5}
    assert ArrivalOffsets(limits).aim(goal) == ArrivalOffsets(limits).aim(goal)   # a seed draws the same


@pytest.mark.slow
def test_from_10_m_out_of_view_navigated_to_bay_1s_staging_pose_then_docked_it_charges():
    """The chain a Dock goal with navigation runs: stand-in to the staging pose (arriving off it), dock."""
    from laser_node.geometry import compose_se2, relative_se2
    from laser_node.sim import scenarios
    from laser_node.sim.navigation import ArrivalOffsets
    sim, calibrator, goal = scenarios.calibrated_sim(world='floor.yaml', seed=3, for_docking=True)
    reference, right_to_left = scenarios.reference_of(calibrator)
    sim.set_pose(sim.time, *sim.world.initial_pose)       # 10.7 m away, the dock out of the scanners' range
    sim.advance_to(sim.time + 0.5)
    staging = compose_se2(goal, (-0.8, 0.0, 0.0))
    arrival = ArrivalOffsets({'arrival_error_max': [0.05, 0.05, 0.05], 'seed': 1})
    outcome = drive_to(sim, Planner(sim.world), staging, arrival=arrival)
    assert outcome.status == 'arrived' and not sim.contacts
    # dock_from puts the robot down where it is: it docks from where the stand-in left it
    run = scenarios.dock_from(sim, goal, relative_se2(goal, sim.true_pose()), reference, right_to_left)
    assert run.result == 'docked' and sim.mated_contacts() == 'bay_1'

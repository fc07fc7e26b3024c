"""The floor simulator without a ROS master: dock contacts and their mating window, the floor world."""
import math
from pathlib import Path

import pytest

from laser_node.geometry import compose_se2
from laser_node.sim import Simulation, load_world
from laser_node.sim.config import ConfigError, make_config
from laser_node.sim.world import WorldFileError, parse_world

PACKAGE = Path(__file__).resolve().parents[1]
WORLDS = PACKAGE / 'config' / 'worlds'
PRESS = (0.002, 0.005)


@pytest.fixture(scope='module')
def floor():
    world = load_world(str(WORLDS / 'floor.yaml'))
    return world, Simulation(world, {'seed': 1})


def test_the_floor_has_four_docks_of_two_shapes_with_contacts_and_a_look_alike_beside_one(floor):
    world, _ = floor
    assert [c.name for c in world.contacts] == ['bay_1', 'bay_2', 'bay_3', 'bay_4']
    labels = set(world.labels)
    assert {'hall', 'bay_1', 'bay_2', 'bay_3', 'bay_4', 'lookalike'} <= labels
    # the corner docks are boxes (boards and battens), the flat stations one polyline of 7 sides
    assert world.labels.count('bay_1') == 4 * 7 and world.labels.count('bay_2') == 4 * 7
    assert world.labels.count('bay_3') == world.labels.count('lookalike') == world.labels.count('bay_4') == 7
    bay_3 = next(c for c in world.contacts if c.name == 'bay_3')
    assert bay_3.mated_pose(PRESS) == pytest.approx((10.0, 9.45, math.pi / 2), abs=1e-6)
    assert world.goal == pytest.approx(world.contacts[0].mated_pose(PRESS), abs=1e-9)


def test_at_each_docks_goal_the_contacts_mate_and_the_body_is_clear(floor):
    world, sim = floor
    for contacts in world.contacts:
        pose = contacts.mated_pose(PRESS)
        assert sim.mated_contacts(pose) == contacts.name
        assert sim.clearance(pose) > 0.1, contacts.name


@pytest.mark.parametrize('offset, mated', [
    ((0.0, 0.0039, 0.0), True), ((0.0, -0.0039, 0.0), True),
    ((0.0, 0.005, 0.0), False), ((0.0, -0.005, 0.0), False),           # 5 mm across
    ((0.0, 0.0, math.radians(0.9)), True), ((0.0, 0.0, math.radians(1.5)), False),
    ((-0.0014, 0.0, 0.0), True), ((-0.0016, 0.0, 0.0), False),         # pressed 2.1 and 1.9 mm
    ((0.0014, 0.0, 0.0), True), ((0.0016, 0.0, 0.0), False),           # 4.9 and 5.1 mm
])
def test_the_contacts_mate_only_within_4_mm_across_1_deg_and_pressed_2_to_5_mm(floor, offset, mated):
    world, sim = floor
    bay_1 = world.contacts[0]
    pose = compose_se2(bay_1.mated_pose(PRESS), offset)
    assert sim.mated_contacts(pose) == ('bay_1' if mated else None)


def test_a_docks_own_window_wins_over_the_parameters(floor):
    world, sim = floor
    bay_4 = world.contacts[3]
    centre = bay_4.mated_pose(PRESS)
    assert sim.mated_contacts(compose_se2(centre, (0.0, 0.00002, 0.0))) == 'bay_4'
    assert sim.mated_contacts(compose_se2(centre, (0.0, 0.00005, 0.0))) is None
    wide = Simulation(world, {'seed': 1, 'contacts_across': 0.01, 'contacts_press': [0.0, 0.02]})
    bay_1 = world.contacts[0]
    assert wide.mated_contacts(compose_se2(bay_1.mated_pose(PRESS), (0.0, 0.008, 0.0))) == 'bay_1'
    assert wide.mated_contacts(compose_se2(centre, (0.0, 0.0005, 0.0))) is None


def test_contacts_pressed_backwards_for_a_robot_backing_onto_its_station():
    world = parse_world({'goal': [0, 0, 0], 'initial_pose': [0, 0, 0], 'segments': [[1, -1, 1, 1]],
                         'groups': [{'name': 'station', 'contacts': {'pose': [0.5, 0.0, math.pi],
                                                                     'press_along': 'backward'}}]})
    sim = Simulation(world, {'seed': 1})
    assert sim.mated_contacts((0.5035, 0.0, math.pi)) == 'station'   # backed 3.5 mm further in
    assert sim.mated_contacts((0.4965, 0.0, math.pi)) is None


def test_the_robot_put_down_mated_reads_mated_and_driven_off_does_not(floor):
    world, _ = floor
    sim = Simulation(world, {'seed': 2, 'initial_pose': list(world.contacts[1].mated_pose(PRESS))})
    assert sim.mated_contacts() == 'bay_2'
    sim.advance_to(0.2)
    for k in range(10):
        sim.command(0.2 + 0.1 * k, -0.1)
        sim.advance_to(0.3 + 0.1 * k)
    assert sim.mated_contacts() is None


def test_worlds_without_contacts_have_none():
    world = load_world(str(WORLDS / 'thesis_dock.yaml'))
    assert world.contacts == []
    assert Simulation(world, {'seed': 1, 'initial_pose': list(world.goal)}).mated_contacts() is None


@pytest.mark.parametrize('contacts, words', [
    ({}, 'has no pose'),
    ({'pose': [0, 0]}, '[x, y, yaw]'),
    ({'pose': [0, 0, 0], 'press_along': 'sideways'}, 'forward or backward'),
    ({'pose': [0, 0, 0], 'window': {'across': -1}}, 'positive'),
    ({'pose': [0, 0, 0], 'window': {'press': [0.005, 0.002]}}, 'min < max'),
    ({'pose': [0, 0, 0], 'window': {'wide': 1}}, 'unknown keys'),
    ({'pose': [0, 0, 0], 'spring': 1}, 'unknown keys'),
])
def test_contacts_errors_name_the_fault(contacts, words):
    data = {'goal': [0, 0, 0], 'initial_pose': [0, 0, 0], 'segments': [[1, -1, 1, 1]],
            'groups': [{'name': 'dock', 'contacts': contacts}]}
    with pytest.raises(WorldFileError, match=words.replace('[', r'\[').replace(']', r'\]')):
        parse_world(data)


def test_two_contacts_of_one_name_are_refused():
    data = {'goal': [0, 0, 0], 'initial_pose': [0, 0, 0], 'segments': [[1, -1, 1, 1]],
            'groups': [{'name': 'dock', 'contacts': {'pose': [0, 0, 0]}},
                       {'name': 'other', 'contacts': {'name': 'dock', 'pose': [1, 0, 0]}}]}
    with pytest.raises(WorldFileError, match='more than once'):
        parse_world(data)


def test_contacts_press_and_map_frame_are_checked():
    with pytest.raises(ConfigError, match='contacts_press'):
        make_config({'contacts_press': [0.005, 0.002]})
    with pytest.raises(ConfigError, match='map_frame'):
        make_config({'map_frame': 'odom'})
    assert make_config({'map_frame': 'map'})['map_frame'] == 'map'


@pytest.mark.slow
def test_docking_at_bay_1_from_a_metre_away_mates_its_contacts():
    """The thesis' dock on the floor: calibrated and taught at its goal, docked from 0.8 m: charging."""
    from laser_node.sim import scenarios
    sim, calibrator, goal = scenarios.calibrated_sim(world='floor.yaml', seed=3, for_docking=True)
    assert sim.mated_contacts() == 'bay_1'
    reference, right_to_left = scenarios.reference_of(calibrator)
    run = scenarios.dock_from(sim, goal, (-0.8, 0.15, 0.2), reference, right_to_left)
    assert run.result == 'docked'
    assert sim.mated_contacts() == 'bay_1', 'docked at %r, contacts %r' % (
        run.final, sim.world.contacts[0].offsets(sim.true_pose()))


def test_world_markers_draw_each_docks_contacts_green_while_mated(floor):
    import genpy
    from laser_node.sim import messages
    world, _ = floor
    markers = {m.ns: m for m in messages.world_markers(world, 'world', 'base_footprint', 0.178, genpy.Time(),
                                                       mated='bay_3').markers}
    assert {'contacts/bay_1', 'contacts/bay_2', 'contacts/bay_3', 'contacts/bay_4'} <= set(markers)
    assert markers['contacts/bay_3'].color.g > 0.8 and markers['contacts/bay_3'].color.r < 0.2
    assert markers['contacts/bay_1'].color.r > 0.8
    assert markers['contacts/bay_1'].pose.position.x == pytest.approx(world.contacts[0].pose[0])
    thesis = load_world(str(WORLDS / 'thesis_dock.yaml'))
    assert not [m for m in messages.world_markers(thesis, 'world', 'base_footprint', 0.178, genpy.Time()).markers
                if m.ns.startswith('contacts/')]

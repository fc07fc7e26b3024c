"""Teach and the aligner on the industrial robot's four scanners (laser_node.docks.Teacher.of_scanners,
laser_node.aligner's ~min_scanners), in process: the reference taught at the goal from every scanner, then
the aligner on the live four-scanner cloud from starts beside and in front of the station."""
import math
import os

import numpy as np
import pytest

from laser_node import docks, geometry, pipeline
from laser_node.aligner import ONE_SCANNER, SCANNER_MISSING
from laser_node.sim import Simulation, load_world, loop
from laser_node.sim.messages import laser_scan
from laser_node.sim.simulation import OdomOutput, ScanOutput

pytestmark = pytest.mark.unit

# The industrial robot's Teach: its body reaches 1.12 m from the centre, the station lies 1.25 m behind it.
TEACH = {'teach/reference_radius': 3.0, 'teach/self_filter_radius': 1.15}


def industrial_sim(pose=None, seed=4):
    """The four-scanner robot in industrial_hall.yaml, mounted as told (the calibration's job is not tested
    here), standing at `pose` (world; default the goal)."""
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'industrial_hall.yaml'))
    overrides = dict(pipeline.read_config('simulator_industrial.yaml'), seed=seed, exact=True,
                     initial_pose=list(pose or world.goal))
    del overrides['world_file']
    return Simulation(world, overrides)


def scans_by_scanner(sim, duration):
    """{scanner name: [LaserScan]} of `duration` [s] of the simulation."""
    out = {s.name: [] for s in sim.scanners}
    for o in sim.advance_to(sim.time + duration):
        if isinstance(o, ScanOutput):
            out[o.scanner.name].append(laser_scan(o.scanner, loop._stamp(o.stamp), o.ranges))
    return out


def taught_reference(sim, scans=40):
    combiner = loop.combiner_values(sim)
    teacher = pipeline.make_teacher(pipeline.node_values('controller', TEACH), None, combiner)
    while teacher.scans < scans:
        batches = scans_by_scanner(sim, 0.4)
        teacher.add(*[batches[name] for name in teacher.names])
    return teacher.reference()


def live_clouds(sim, duration=0.3):
    stream = loop.CloudStream(loop.combiner_values(sim), None)
    clouds, t = [], sim.time
    while sim.time < t + duration - 1e-9:
        now = sim.time + 0.02
        released = []
        for output in sim.advance_to(now):
            if isinstance(output, (ScanOutput, OdomOutput)):
                released += stream.add(output, now)
        clouds += [(r.stamp,) + stream.combine(r) for r in released + stream.flush(now)]
    return clouds


@pytest.fixture(scope='module')
def reference():
    sim = industrial_sim()
    points, problem = taught_reference(sim)
    assert problem is None
    return sim.world.goal, points


def test_teach_builds_the_reference_from_every_scanner_all_round(reference):
    goal, points = reference
    r = np.hypot(points[:, 0], points[:, 1])
    assert len(points) > 300 and r.max() < 3.0 and r.min() > 1.15
    bearings = np.arctan2(points[:, 1], points[:, 0])
    assert (np.abs(bearings) > 2.5).sum() > 100    # the station behind, seen by the rear scanners


@pytest.mark.parametrize('offset', [(0.0, 0.5, 0.0), (0.0, -0.5, 0.1), (0.5, 0.0, 0.0), (0.5, 0.0, math.pi),
                                    (1.2, -0.8, -1.0)],
                         ids=['beside_left', 'beside_right_turned', 'farther_out', 'facing_the_station',
                              'far_beside_turned'])
def test_the_aligner_finds_the_taught_goal_from_beside_and_farther_out(reference, offset):
    """From any side (the industrial acquisition grid: goals all round, any heading), within 3 mm / 0.2 deg."""
    goal, points = reference
    start = geometry.compose_se2(goal, offset)
    sim = industrial_sim(start)
    aligner = pipeline.make_aligner(pipeline.node_values('aligner', profile='industrial'), points)
    results = [aligner.update(cloud, stamp, set(scanners.tolist())) for stamp, cloud, scanners in live_clouds(sim)]
    truth = geometry.relative_se2(start, goal)
    last = results[-1]
    assert last.good, last.reason
    x, y, yaw = last.pose
    assert math.hypot(x - truth[0], y - truth[1]) < 0.003 and abs(geometry.wrap_angle(yaw - truth[2])) < math.radians(0.2)


def test_a_cloud_without_one_of_the_four_scanners_is_tracked_but_not_trusted(reference):
    goal, points = reference
    sim = industrial_sim()
    aligner = pipeline.make_aligner(pipeline.node_values('aligner', {'min_scanners': 4}, profile='industrial'), points)
    clouds = live_clouds(sim)
    stamp, cloud, scanners = clouds[-1]
    assert aligner.update(cloud, stamp, set(scanners.tolist())).good
    three = scanners != 3
    result = aligner.update(cloud[three], stamp + 0.04, set(scanners[three].tolist()))
    assert not result.good and result.status == SCANNER_MISSING and '3 of the 4' in result.reason
    one = scanners == 0
    assert aligner.update(cloud[one], stamp + 0.08, {0}).status in (ONE_SCANNER, 'lost')
    assert aligner.last is not None   # the track kept


def test_teach_refuses_a_place_where_the_scanners_see_too_little():
    sim = industrial_sim()
    combiner = loop.combiner_values(sim)
    teacher = pipeline.make_teacher(pipeline.node_values('controller', dict(TEACH, **{
        'teach/reference_radius': 1.2, 'teach/self_filter_radius': 1.15})), None, combiner)
    batches = scans_by_scanner(sim, 0.4)
    teacher.add(*[batches[name] for name in teacher.names])
    points, (code, message) = teacher.reference()
    assert points is None and code == docks.TEACH_DOCK_NOT_SEEN and 'laser_rear_left' in message


def test_a_dock_taught_on_n_scanners_is_stale_once_a_mounting_changes(tmp_path, reference):
    goal, points = reference
    mountings = {'a': (1.0, 0.5, 0.7), 'b': (1.0, -0.5, -0.7)}
    database = docks.DockDatabase(str(tmp_path), str(tmp_path / 'none.pcd'), str(tmp_path / 'none.txt'), mountings)
    database.save('hall', points, database.current_transform(), 40)
    assert database.reference_file('hall').endswith('reference.pcd') and not database.stale('hall')
    moved = docks.DockDatabase(str(tmp_path), str(tmp_path / 'none.pcd'), str(tmp_path / 'none.txt'),
                               dict(mountings, b=(1.0, -0.5, -0.71)))
    with pytest.raises(docks.DockError, match='mountings of ~scanners'):
        moved.reference_file('hall')

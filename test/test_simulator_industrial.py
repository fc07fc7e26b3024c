"""The simulator's industrial robot (holonomic base, footprint, scanner models, N scanners) and the
proof that the TurtleBot default is untouched by them (laser_node.sim, no ROS master)."""
import hashlib
from pathlib import Path

import numpy as np
import pytest

from laser_node.sim import Simulation, load_world

PACKAGE = Path(__file__).resolve().parents[1]
WORLDS = PACKAGE / 'config' / 'worlds'

# sha256 and count of the outputs of these runs as the simulator produced them before the industrial
# robot was added (the TurtleBot default must stay bit for bit the same: scans, odometry, ground truth,
# contacts).
TURTLEBOT_DIGEST = ('df9554ae6675dc30ae077702d2e2716a8a473554758d6018b597632944f6325a', 711)
TURTLEBOT_STALL_DIGEST = ('99ac638fa4e3a943885025f5c240e1bf905ddbfaeeb3484d41765183066dd0cb', 842)


def digest_of(outputs):
    """(sha256 hex, count) over every output: kind, stamps, and what each carries."""
    digest = hashlib.sha256()
    for o in outputs:
        digest.update(('%s %r %r|' % (o.kind, o.stamp, o.time)).encode())
        if o.kind == 'scan':
            digest.update(o.name.encode() + o.frame_id.encode() + np.asarray(o.ranges, dtype=np.float32).tobytes())
        elif o.kind == 'odom':
            digest.update(repr((o.pose, o.twist, o.world_to_odom)).encode())
        elif o.kind in ('ground_truth', 'contact'):
            digest.update(repr(o.pose).encode())
        if o.kind == 'contact':
            digest.update(repr(o.touching).encode())
    return digest.hexdigest(), len(outputs)


def default_run_digest(seconds=6.0):
    """A seeded default run: drive, turn, a box put down, a scanner silenced and revived."""
    sim = Simulation(load_world(str(WORLDS / 'thesis_dock.yaml')), {'seed': 7})
    schedule = [(0.1 * k, 0.15, 0.0, 0.4 if k > 25 else 0.0) for k in range(40)] + [(4.0, 0.0, 0.0, 0.0)]
    out = []
    for t, vx, vy, wz in schedule:
        out += sim.advance_to(t)
        sim.command(t, vx, vy, wz)
        if t == 1.0:
            sim.put_box(t, 'crate', (4.3, 1.2), (0.3, 0.3), 0.2)
        if t == 2.0:
            sim.set_scanner_enabled(t, 'laser_right', False)
        if t == 3.0:
            sim.set_scanner_enabled(t, 'laser_right', True)
    return digest_of(out + sim.advance_to(seconds))


def stall_run_digest():
    """A seeded run into the dock (the body stalls against it) with raw error codes."""
    sim = Simulation(load_world(str(WORLDS / 'thesis_dock.yaml')),
                     {'seed': 21, 'error_codes': True, 'initial_pose': [4.3, 2.05, 0.1]})
    out = []
    for k in range(60):
        out += sim.advance_to(0.1 * k)
        sim.command(0.1 * k, 0.12, 0.0, 0.3 if k % 20 < 5 else -0.1)
    out += sim.advance_to(7.0)
    assert sim.contacts and sim.contacts[-1].touching == ('dock',)
    return digest_of(out)


@pytest.mark.unit
def test_the_turtlebot_default_run_is_bit_for_bit_what_it_was():
    assert default_run_digest() == TURTLEBOT_DIGEST
    assert stall_run_digest() == TURTLEBOT_STALL_DIGEST


# ------------------------------------------------------------------ the industrial robot
import math  # noqa: E402

import yaml  # noqa: E402

from laser_node.geometry import compose_se2  # noqa: E402
from laser_node.sim import SIMULATOR  # noqa: E402
from laser_node.sim.body import RectangleBody  # noqa: E402
from laser_node.sim.config import ConfigError, beam_count, load_scanner_model, make_config, MODEL_ROWS  # noqa: E402
from laser_node.sim.raycast import segment_distances  # noqa: E402
from laser_node.sim.simulation import ObstacleError  # noqa: E402
from laser_node.sim.world import World  # noqa: E402

SCANNERS_DIR = str(PACKAGE / 'config' / 'scanners')
INDUSTRIAL = yaml.safe_load((PACKAGE / 'config' / 'simulator_industrial.yaml').read_text())
# No noise, no slip, no jitter, the robot as told: for the geometry and kinematics tests.
QUIET = {'range_noise': False, 'wheel_slip_sigma': 0.0, 'ground_truth_sigma_xy': 0.0,
         'ground_truth_sigma_yaw': 0.0, 'scan_jitter': 0.0, 'seed': 1, 'exact': True}
# One scanner: for the tests of the base and the body, where four would only cost time.
ONE_SCANNER = {'scanners': INDUSTRIAL['scanners'][:1]}


def industrial(world=None, **overrides):
    """A Simulation of the industrial robot (config/simulator_industrial.yaml), `overrides` on top."""
    cfg = dict(INDUSTRIAL)
    cfg.update(overrides)
    if world is None:
        world = load_world(str(WORLDS / cfg['world_file']))
    return Simulation(world, cfg, scanners_dir=SCANNERS_DIR)


def open_floor():
    """One far wall: nothing in reach of the robot at the origin."""
    return World([[100.0, -100.0, 100.0, 100.0]], ['wall'], (0, 0, 0), (0, 0, 0), name='open')


def drive(sim, vx, vy, wz, seconds, rate=20.0):
    """Command a twist at `rate` for `seconds` from sim.time, then stop; returns the outputs."""
    out, t0 = [], sim.time
    for k in range(int(round(seconds * rate))):
        out += sim.advance_to(t0 + k / rate)
        sim.command(t0 + k / rate, vx, vy, wz)
    out += sim.advance_to(t0 + seconds)
    sim.command(t0 + seconds, 0.0, 0.0, 0.0)
    return out


def scans(outputs, name=None):
    return [o for o in outputs if o.kind == 'scan' and (name is None or o.name == name)]


def test_the_urg04lx_model_file_holds_the_turtlebot_scanner_rows_bit_for_bit():
    model = load_scanner_model('urg04lx.yaml', SCANNERS_DIR)
    table = {row.name: row.default for row in SIMULATOR}
    assert set(model) == {row.name for row in MODEL_ROWS}
    for name, value in model.items():
        assert value == table[name] and type(value) is type(table[name]), name


def test_s300_and_ust10lx_scans_have_their_datasheet_figures():
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], seed=7, scanners=[
        {'name': 'safety', 'model': 'sick_s300.yaml', 'pose': [1.0, 0.5, 0.7854], 'phase': 0.0},
        {'name': 'fast', 'model': 'hokuyo_ust10lx.yaml', 'pose': [-1.0, -0.5, -2.3562], 'phase': 0.0}])
    room = World([[x1, y1, x2, y2] for (x1, y1), (x2, y2) in
                  zip([(-6, -5), (8, -5), (8, 7), (-6, 7)], [(8, -5), (8, 7), (-6, 7), (-6, -5)])],
                 ['room'] * 4, (0, 0, 0), (0, 0, 0), name='room')
    sim.world = room
    out = sim.advance_to(1.0)
    safety, fast = scans(out, 'safety'), scans(out, 'fast')
    s300, ust = safety[0].scanner, fast[0].scanner
    assert s300.n_beams == 541 and s300.angle_increment == pytest.approx(math.radians(0.5))
    assert s300.angle_max - s300.angle_min == pytest.approx(math.radians(270.0))
    assert s300.scan_time == 0.04 and s300.range_max == 29.0
    assert ust.n_beams == 1081 and ust.angle_increment == pytest.approx(math.radians(0.25))
    assert ust.scan_time == 0.025 and ust.range_max == 30.0
    assert len(safety) == 25 and len(fast) == 40        # 25 Hz and 40 Hz over 1 s
    for scan in safety:
        ranges = scan.ranges[np.isfinite(scan.ranges)].astype(float)
        assert len(scan.ranges) == 541 and len(ranges) > 400
        assert np.allclose(ranges * 100.0, np.round(ranges * 100.0), atol=1e-4)   # whole centimetres
    ranges = fast[0].ranges[np.isfinite(fast[0].ranges)].astype(float)
    assert len(fast[0].ranges) == 1081
    assert not np.allclose(ranges * 100.0, np.round(ranges * 100.0), atol=1e-4)   # millimetres


def test_a_holonomic_command_moves_the_robot_sideways_at_that_speed_within_its_limits():
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    ramp = 0.2 / INDUSTRIAL['max_lateral_acceleration']          # s to reach 0.2 m/s
    latency = INDUSTRIAL['actuation_latency']
    y_at = {}
    for t in (2.0, 3.0):
        drive(sim, 0.0, 0.2, 0.0, t - sim.time)
        y_at[t] = sim.true_pose()[1]
    assert y_at[3.0] - y_at[2.0] == pytest.approx(0.2, abs=1e-6)   # 0.2 m per second once at speed
    assert y_at[2.0] == pytest.approx(0.2 * (2.0 - latency - 0.5 * ramp), abs=1e-6)
    x, _, yaw = sim.true_pose()
    assert x == pytest.approx(0.0, abs=1e-9) and yaw == pytest.approx(0.0, abs=1e-9)
    sim.advance_to(sim.time + 2.0)
    assert sim.base.velocity == (0.0, 0.0, 0.0)
    # x, y and yaw at once, each clamped to its own limit
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    drive(sim, 5.0, 5.0, 5.0, 4.0)
    sim.advance_to(3.5)
    assert sim.base.velocity == pytest.approx((INDUSTRIAL['max_linear_velocity'], INDUSTRIAL['max_lateral_velocity'],
                                               INDUSTRIAL['max_angular_velocity']))


def test_the_mecanum_base_stops_when_commands_stop_for_the_timeout():
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    sim.command(0.0, 0.0, 0.3, 0.0)
    sim.advance_to(5.0)
    stop = INDUSTRIAL['actuation_latency'] + INDUSTRIAL['command_timeout']
    assert sim.base.velocity == (0.0, 0.0, 0.0)
    # it ramped up for the timeout, then down at the lateral deceleration, and no farther
    assert 0.0 < sim.true_pose()[1] < 0.3 * stop


def test_mecanum_odometry_drifts_in_x_y_and_yaw_on_a_robot_not_as_told():
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], seed=4, ground_truth_sigma_xy=0.0,
                     **ONE_SCANNER)
    assert len(sim.robot_errors.wheel_scales) == 4 and all(sim.robot_errors.wheel_scales)
    drive(sim, 0.3, 0.2, 0.1, 6.0)
    sim.advance_to(sim.time + 2.0)
    truth, odom = sim.true_pose(), sim.odom_pose()
    drift = [abs(a - b) for a, b in zip(truth, odom)]
    assert min(drift[:2]) > 1e-4 and drift[2] > 1e-5, drift       # it drifts in every axis
    assert max(drift[:2]) < 0.1, drift                             # by percent, not more
    exact = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    drive(exact, 0.3, 0.2, 0.1, 6.0)
    exact.advance_to(exact.time + 2.0)
    assert exact.true_pose() == pytest.approx(exact.odom_pose(), abs=1e-9)


def test_four_scanners_publish_each_at_its_own_rate_and_phase():
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], seed=5, scanners=INDUSTRIAL['scanners'][:3] + [
        {'name': 'laser_rear_left', 'model': 'hokuyo_ust10lx.yaml', 'pose': [-1.0, 0.5, 2.356194490]}])
    names = [s.name for s in sim.scanners]
    assert names == ['laser_front_left', 'laser_front_right', 'laser_rear_right', 'laser_rear_left']
    assert [s.frame_id for s in sim.scanners] == names
    out = sim.advance_to(4.0)
    stamps = {name: np.array([o.stamp for o in scans(out, name)]) for name in names}
    periods = {name: float(np.mean(np.diff(s))) for name, s in stamps.items()}
    assert periods['laser_front_left'] == pytest.approx(0.04, abs=1e-4)
    assert periods['laser_rear_left'] == pytest.approx(0.025, abs=1e-4)
    assert len(stamps['laser_front_left']) == pytest.approx(100, abs=2)
    assert len(stamps['laser_rear_left']) == pytest.approx(160, abs=2)
    phases = [float(s[0]) for s in stamps.values()]
    assert len({round(p, 4) for p in phases}) == 4                 # each its own phase
    # three S300s on free-running clocks: their offsets wander (jitter), they never tick together
    a, b = stamps['laser_front_left'], stamps['laser_front_right']
    n = min(len(a), len(b))
    offsets = (b[:n] - a[:n]) % 0.04
    assert np.ptp(offsets) > 1e-4
    assert min(np.min(np.abs(offsets)), np.min(np.abs(offsets - 0.04))) > 1e-6


def test_the_robot_as_built_differs_from_the_told_one_scanner_by_scanner():
    sim = industrial(seed=11)
    limit = np.asarray(SIMULATOR_DEFAULT('mounting_error_max'))
    for scanner, entry in zip(sim.scanners, INDUSTRIAL['scanners']):
        error = np.asarray(scanner.mount) - np.asarray(entry['pose'])
        assert scanner.told_mount == tuple(entry['pose'])
        assert np.all(np.abs(error) <= limit) and np.all(error != 0.0), scanner.name
    assert sim.robot_errors.turning_centre != (0.0, 0.0)
    assert industrial(seed=11).robot_errors.mounts == sim.robot_errors.mounts
    assert industrial(seed=12).robot_errors.mounts != sim.robot_errors.mounts
    given = industrial(seed=11, scanners=[dict(INDUSTRIAL['scanners'][0], mounting_error=[0.01, 0.0, 0.0],
                                               phase=0.005)] + INDUSTRIAL['scanners'][1:])
    assert given.scanners[0].mount == pytest.approx((1.01, 0.5, 0.785398163))
    assert given.robot_errors.phases['laser_front_left'] == 0.005
    assert given.scanners[1].mount == sim.scanners[1].mount       # fixing one value keeps the others
    ideal = industrial(seed=11, exact=True)
    assert [s.mount for s in ideal.scanners] == [tuple(e['pose']) for e in INDUSTRIAL['scanners']]


def SIMULATOR_DEFAULT(name):
    return next(row.default for row in SIMULATOR if row.name == name)


def test_the_industrial_dock_is_seen_by_the_rear_scanners_from_behind():
    sim = industrial(seed=2, **{k: v for k, v in QUIET.items() if k != 'seed'})
    world = sim.world
    sim.set_pose(0.0, *world.goal)
    out = sim.advance_to(0.2)
    face = world.segments[[label == 'dock' for label in world.labels]]
    notch_back = np.array([[28.88, 10.25, 28.88, 10.55]])      # the notch's bottom, behind the robot's rear
    seen = {}
    for scan in scans(out):
        sc = scan.scanner
        ok = np.isfinite(scan.ranges)
        angles = sc.beam_angles[ok]
        r = scan.ranges[ok].astype(float)
        origin = compose_se2(world.goal, sc.mount)
        points = np.column_stack((origin[0] + r * np.cos(origin[2] + angles),
                                  origin[1] + r * np.sin(origin[2] + angles)))
        on = [(sum(float(segment_distances(p, segs).min()) < 0.01 for p in points)) for segs in (face, notch_back)]
        seen[sc.name] = np.maximum(seen.get(sc.name, 0), on)
    # the robot backs onto the station: its rear scanners see the face and the notch from behind;
    # the front ones (2 m ahead, looking back along the sides) see the station beside the body only
    for name in ('laser_rear_left', 'laser_rear_right'):
        assert seen[name][0] > 100, seen
    assert seen['laser_rear_right'][1] > 50, seen
    assert seen['laser_front_left'][1] < 5 and seen['laser_front_right'][1] < 5, seen
    assert sim.touching == ()


def test_the_rectangular_body_collides_with_its_sides_and_corners():
    world = World([[5.0, -50.0, 5.0, 50.0]], ['wall'], (0, 0, 0), (0, 0, 0), name='wall')
    sim = industrial(world, initial_pose=[3.5, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    drive(sim, 0.5, 0.0, 0.0, 1.8)      # touches after 1.56 s: latency, 1 s ramp, 0.5 s at speed
    sim.advance_to(sim.time + 0.2)
    assert sim.true_pose()[0] == pytest.approx(4.0, abs=1e-4)      # front face (1 m ahead) at the wall
    assert sim.touching == ('wall',) and sim.contacts[-1].touching == ('wall',)
    # sideways into a box: stops where the long side (0.5 m from the centre) touches it
    sim = industrial(open_floor(), initial_pose=[0.0, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    sim.put_box(0.0, 'crate', (0.0, 1.0), (0.6, 0.4))
    drive(sim, 0.0, 0.3, 0.0, 1.7)      # touches after 1.44 s
    assert sim.true_pose()[1] == pytest.approx(0.3, abs=1e-4) and sim.touching == ('crate',)
    # turning in place next to a wall: a corner (1.118 m out) meets it, the disc it would be never does
    sim = industrial(World([[1.05, -50.0, 1.05, 50.0]], ['wall'], (0, 0, 0), (0, 0, 0), name='wall'),
                     initial_pose=[0.0, 0.0, 0.0], **QUIET, **ONE_SCANNER)
    drive(sim, 0.0, 0.0, 0.5, 0.8)      # the corner touches after ~0.56 s, 0.1 rad
    yaw = sim.true_pose()[2]
    assert sim.touching == ('wall',) and math.cos(yaw) + 0.5 * abs(math.sin(yaw)) == pytest.approx(1.05, abs=1e-4)
    with pytest.raises(ObstacleError, match='2.000 x 1.000 m'):
        sim.put_box(sim.time, 'in_the_way', (0.0, -0.6), (0.4, 0.4))


def test_rectangle_clearance_is_the_gap_apart_and_minus_the_depth_overlapping():
    body = RectangleBody(2.0, 1.0)
    segs = np.array([[2.0, -5.0, 2.0, 5.0],      # 1 m ahead of the front face
                     [0.8, -5.0, 0.8, 5.0],      # through the body, 0.2 m inside the front face
                     [1.5, 1.0, 2.5, 2.0],       # off the front-left corner
                     [-0.2, 0.1, 0.3, 0.1]])     # wholly inside, 0.4 m from the nearest side
    got = body.clearances((0.0, 0.0, 0.0), segs)
    assert got == pytest.approx([1.0, -0.2, math.hypot(0.5, 0.5), -0.4])
    turned = body.clearances((0.0, 0.0, math.pi / 2), segs[:1])
    assert turned == pytest.approx([1.5])
    # a corner scanner's beams out pass, those along the side are stopped where they leave the body
    pose = np.array([[0.0, 0.0, 0.0]] * 3)
    hits = body.ray_hits([[1.0, 0.5]] * 3, [0.7854, math.pi, -math.pi / 2], pose)
    assert hits[0] == np.inf and hits[1] == pytest.approx(2.0) and hits[2] == pytest.approx(1.0)
    assert body.ray_hits([[3.0, 0.0]], [math.pi], pose[:1])[0] == pytest.approx(2.0)   # from outside


def test_the_industrial_configuration_and_bad_scanner_lists_are_checked():
    make_config(dict(INDUSTRIAL))
    assert [e['name'] for e in INDUSTRIAL['scanners']] == ['laser_front_left', 'laser_front_right',
                                                          'laser_rear_right', 'laser_rear_left']
    with pytest.raises(ConfigError, match=r'~scanners\[0\] has no model'):
        make_config({'scanners': [{'name': 'x', 'pose': [0, 0, 0]}]})
    with pytest.raises(ConfigError, match=r'~scanners\[1\].phase must be'):
        make_config({'scanners': [{'name': 'a', 'model': 'm', 'pose': [0, 0, 0]},
                                  {'name': 'b', 'model': 'm', 'pose': [0, 0, 0], 'phase': -1.0}]})
    with pytest.raises(ConfigError, match='scanner model .*no_such.yaml.*config/scanners'):
        industrial(open_floor(), scanners=[{'name': 'a', 'model': 'no_such.yaml', 'pose': [0, 0, 0]}])
    with pytest.raises(ConfigError, match='~wheel_scale_errors .* 4 numbers for a omni base'):
        make_config(dict(INDUSTRIAL, wheel_scale_errors=[0.01, 0.01]))


@pytest.mark.parametrize('name', ['urg04lx.yaml', 'sick_s300.yaml', 'hokuyo_ust10lx.yaml'])
def test_each_scanner_model_loads_and_its_sweep_fits_its_period(name):
    model = load_scanner_model(name, SCANNERS_DIR)
    assert (beam_count(model) - 1) * model['time_increment'] < model['scan_time']


def test_industrial_results_do_not_depend_on_how_often_the_caller_advances():
    schedule = [(0.1 * k, 0.2, -0.1, 0.05) for k in range(10)] + [(1.0, 0.0, 0.0, 0.0)]
    runs = []
    for chunk in (0.013, 0.25):
        sim = industrial(seed=9)
        out, t, k = [], 0.0, 0
        while t < 1.5:
            t = min(t + chunk, 1.5)
            while k < len(schedule) and schedule[k][0] <= t:
                out += sim.advance_to(schedule[k][0])
                sim.command(*schedule[k])
                k += 1
            out += sim.advance_to(t)
        runs.append([(o.kind, o.stamp, getattr(o, 'name', ''),
                      o.ranges.tobytes() if o.kind == 'scan' else repr(getattr(o, 'pose', None))) for o in out])
    assert runs[0] == runs[1] and len(scans_of(runs[0])) > 140


def scans_of(run):
    return [o for o in run if o[0] == 'scan']


def test_the_6_m_robot_stands_clear_at_its_hall_goal_and_backs_onto_the_station():
    corners = [('laser_front_left', [3.0, 1.0, 0.785398163]), ('laser_front_right', [3.0, -1.0, -0.785398163]),
               ('laser_rear_right', [-3.0, -1.0, -2.356194490]), ('laser_rear_left', [-3.0, 1.0, 2.356194490])]
    world = load_world(str(WORLDS / 'industrial_hall_6m.yaml'))
    sim = industrial(world, footprint=[6.0, 2.0], wheel_base=4.5, wheel_separation=1.7,
                     initial_pose=list(world.goal), seed=3,
                     scanners=[{'name': n, 'model': 'sick_s300.yaml', 'pose': p} for n, p in corners])
    out = sim.advance_to(0.3)
    assert sim.touching == () and sim.clearance() == pytest.approx(0.3, abs=1e-6)
    # the station's face is 0.3 m behind the rear: the rear scanners' nearest returns lie there
    for name in ('laser_rear_left', 'laser_rear_right'):
        ranges = scans(out, name)[0].ranges
        assert np.sum(np.isfinite(ranges) & (ranges < 1.0)) > 20, name

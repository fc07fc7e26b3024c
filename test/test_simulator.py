"""The simulator's core (laser_node.sim) without a ROS master."""
import importlib
import math
from pathlib import Path

import genpy
import numpy as np
import pytest
import yaml

from laser_node import scan as scan_lib
from laser_node.geometry import compose_se2, wrap_angle
from laser_node.sim import DEFAULTS, SIMULATOR, Simulation, load_world, messages
from laser_node.sim.clock import PacedClock
from laser_node.sim.config import ConfigError, make_config
from laser_node.sim.raycast import cast_rays, disc_hits, facing, segment_distances
from laser_node.sim.simulation import CONTACT_DISTANCE, ObstacleError
from laser_node.sim.world import World, WorldFileError, box_segments, parse_world

PACKAGE = Path(__file__).resolve().parents[1]
WORLDS = PACKAGE / 'config' / 'worlds'
SHARED = Path(__file__).resolve().parents[1].parent / 'shared'
REAL_BAG = SHARED / 'data' / 'real_scans' / 'ccny_laser_scan_matcher_demo_urg04lx.bag'

QUIET = {'range_noise': False, 'wheel_slip_sigma': 0.0, 'ground_truth_sigma_xy': 0.0,
         'ground_truth_sigma_yaw': 0.0, 'scan_jitter': 0.0, 'seed': 1, 'exact': True}


def wall_world(x=2.0):
    """A single long wall across x = `x`, robot at the origin."""
    return World([[x, -50.0, x, 50.0]], ['wall'], (0, 0, 0), (0, 0, 0), name='wall')


def run_commands(sim, schedule, until):
    """Feed (t, vx, vy, wz) commands in time order, run to `until`; returns all outputs."""
    out = []
    for t, vx, vy, wz in schedule:
        out += sim.advance_to(t)
        sim.command(t, vx, vy, wz)
    return out + sim.advance_to(until)


def run_in_chunks(sim, schedule, until, chunk):
    """run_commands, advancing in steps of `chunk` [s] as a wall-paced caller does."""
    t, k, out = 0.0, 0, []
    while t < until:
        t = min(t + chunk, until)
        while k < len(schedule) and schedule[k][0] <= t:
            out += sim.advance_to(schedule[k][0])
            sim.command(*schedule[k])
            k += 1
        out += sim.advance_to(t)
    return out


def stream(v=0.0, w=0.0, start=0.0, end=2.0, rate=10.0, vy=0.0):
    """A controller's command stream: (v, w) at `rate` from start to end, then one zero."""
    n = int(round((end - start) * rate))
    return [(start + k / rate, v, vy, w) for k in range(n)] + [(end, 0.0, 0.0, 0.0)]


def scans_of(outputs, name=None):
    return [o for o in outputs if o.kind == 'scan' and (name is None or o.name == name)]


def scan_world_points(sim, out, per_beam=True):
    """World points of a scan, projected with the pose at each beam (or at the stamp)."""
    sc = out.scanner
    r = np.asarray(out.ranges, dtype=float)
    ok = scan_lib.valid_beams(r, sc.range_min, sc.range_max)
    times = out.stamp + sc.beam_offsets if per_beam else np.full(sc.n_beams, out.stamp)
    poses = sim.poses_at(times)
    yaw = poses[:, 2] + sc.mount[2] + sc.beam_angles
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    ox = poses[:, 0] + c * sc.mount[0] - s * sc.mount[1]
    oy = poses[:, 1] + s * sc.mount[0] + c * sc.mount[1]
    return np.column_stack((ox + r * np.cos(yaw), oy + r * np.sin(yaw)))[ok], poses[ok]


# ---------------------------------------------------------------- configuration
def test_simulator_yaml_holds_exactly_the_table_defaults():
    """roslaunch (the YAML loaded) and an in-process Simulation (the table) simulate the same robot."""
    with open(str(PACKAGE / 'config' / 'simulator.yaml')) as f:
        data = yaml.safe_load(f)
    assert set(data) == {row.name for row in SIMULATOR}, 'keys differ: %s' % (set(data) ^ set(DEFAULTS))
    for row in SIMULATOR:
        assert data[row.name] == row.default, '%s: yaml %r, table %r' % (row.name, data[row.name], row.default)
        assert row.check(data[row.name]) == row.default, row.name


def test_node_docstring_lists_every_parameter_of_the_table_with_its_default():
    doc = importlib.import_module('laser_node_ros.simulator').__doc__
    for row in SIMULATOR:
        line = next((l for l in doc.splitlines() if l.strip().startswith('~%s (' % row.name)), None)
        assert line is not None, '~%s is not documented in the node docstring' % row.name
        assert repr(row.default) in line and row.doc in line, line
        if row.range_text() != 'any' and not isinstance(row.default, (bool, str)):
            assert row.range_text() in line, line
    for topic in ('laser_left/scan', 'laser_right/scan', 'odom', 'ground_truth/pose',
                  'mobile_base/commands/velocity', '~set_pose', '~laser_left_enabled',
                  '~laser_right_enabled', '~world_markers', '~applied_command', '/clock',
                  '~put_box', '~remove_box', '~contact'):
        assert topic in doc, topic


def test_config_rejects_unknown_names_and_wrong_types():
    with pytest.raises(ConfigError, match=r'unknown simulator parameters: ~max_linear_velocty \(did you mean '
                                          r'~max_linear_velocity\?\)'):
        make_config({'max_linear_velocty': 1.0})
    with pytest.raises(ConfigError, match='~range_noise must be true or false, got 0'):
        make_config({'range_noise': 0})
    with pytest.raises(ConfigError, match='~base_type'):
        make_config({'base_type': 'tank'})
    with pytest.raises(ConfigError, match='~error_code_values'):
        make_config({'error_code_values': [0.0, 0.5], 'error_code_weights': [1.0, 1.0]})
    with pytest.raises(ConfigError, match='~initial_pose must be a list'):
        make_config({'initial_pose': [1.0, math.nan, 0.0]})
    assert make_config({'seed': 3.0})['seed'] == 3


@pytest.mark.parametrize('values, words', [
    ({'robot_radius': 0.0}, ['~robot_radius', '> 0.0', '0.0', '[m]']),
    ({'physics_rate': -200.0}, ['~physics_rate', '> 0.0', '-200.0', '[Hz]']),
    ({'base_type': 'tank'}, ['~base_type', "'diff', 'omni'", "'tank'"]),
    ({'wheel_slip_sigma': 2.0}, ['~wheel_slip_sigma', '<= 0.5', '2.0']),
    ({'wheel_scale_errors': [0.5, 0.0]}, ['~wheel_scale_errors', '> -0.5 and < 0.5', '[0.5, 0.0]']),
    ({'wheel_scale_error_max': 0.5}, ['~wheel_scale_error_max', '< 0.5', '0.5']),
    ({'initial_pose': [1.0, 2.0]}, ['~initial_pose', '0 or 3 numbers', '[1.0, 2.0]']),
    ({'laser_left_pose': [0.1, 0.1]}, ['~laser_left_pose', '3 numbers', '[0.1, 0.1]']),
    ({'mounting_error_max': [0.005, -0.005, 0.0]}, ['~mounting_error_max', '>= 0.0', '-0.005']),
    ({'turning_centre': [0.01]}, ['~turning_centre', '0 or 2 numbers', '[0.01]']),
    ({'angle_min': 2.5, 'angle_max': 2.0}, ['~angle_min', '~angle_max', '2.5', '2.0']),
    ({'range_min': 6.0}, ['~range_min', '~range_max', '6.0', '5.6']),
    ({'seed': -2}, ['~seed', '-1, or >= 0', '-2']),
    ({'speed_factor': 0.0}, ['~speed_factor', '> 0.0', '0.0']),
    ({'scan_jitter': 0.05}, ['~scan_jitter', '~scan_time', '0.05', '0.1']),
    ({'time_increment': 0.001}, ['~time_increment', '~scan_time', '0.001']),
    ({'error_code_values': [0.0, 0.03], 'error_code_weights': [1.0, 1.0]}, ['~error_code_values', '~range_min', '0.03', '0.02']),
    ({'error_code_weights': [1.0]}, ['~error_code_weights', '~error_code_values', '[1.0]']),
])
def test_a_value_out_of_range_is_refused_in_one_line_naming_parameter_range_and_value(values, words):
    with pytest.raises(ConfigError) as refused:
        make_config(values)
    message = str(refused.value)
    assert '\n' not in message, message
    for word in words:
        assert word in message, message


def test_every_default_and_the_widest_generous_values_are_accepted():
    assert make_config() == DEFAULTS
    make_config({'max_angular_acceleration': 100.0, 'range_resolution': 1e-7, 'mounting_error_max': [0.0, 0.0, 0.0],
                 'turning_centre': [-0.05, 0.0], 'initial_pose': [3.5, 2.1, 0.0], 'speed_factor': 3})


# ---------------------------------------------------------------- worlds
def test_thesis_dock_world_is_the_thesis_dock():
    w = load_world(str(WORLDS / 'thesis_dock.yaml'))
    gx, gy, gyaw = w.goal
    dock = w.segments[np.array(w.labels) == 'dock']
    # inner corner: the dock point nearest to the goal along its heading
    corner = np.array([5.2, 2.1])
    assert 0.45 <= np.hypot(*(corner - [gx, gy])) <= 0.5
    ends = dock.reshape(-1, 2)
    assert np.min(np.hypot(*(ends - corner).T)) < 1e-9, 'a segment starts at the inner corner'
    heading = math.atan2(corner[1] - gy, corner[0] - gx)
    assert abs(wrap_angle(heading - gyaw)) < 1e-9, 'the robot faces the corner at the goal'
    lengths = np.hypot(dock[:, 2] - dock[:, 0], dock[:, 3] - dock[:, 1])
    boards = dock[np.abs(lengths - 1.0) < 1e-6]
    assert len(boards) == 4, 'two 1 m boards, two long faces each'
    angles = sorted({round(math.degrees(wrap_angle(math.atan2(b[3] - b[1], b[2] - b[0]) - gyaw)) % 180)
                     for b in boards})
    assert angles == [45, 135], 'boards at +-45 deg from the heading at the goal'
    battens = (np.abs(lengths - 0.045) < 1e-6).sum() // 2
    assert 5 <= battens <= 6, '2-3 battens per board'
    room = w.segments[np.array(w.labels) == 'room']
    xs, ys = room[:, [0, 2]], room[:, [1, 3]]
    assert (xs.max() - xs.min(), ys.max() - ys.min()) == (6.0, 5.0)
    # not symmetric about the dock's axis y = 2.1
    assert abs((ys.max() - gy) - (gy - ys.min())) > 0.5


def test_no_dock_world_is_the_same_room_without_the_dock():
    a = load_world(str(WORLDS / 'thesis_dock.yaml'))
    b = load_world(str(WORLDS / 'no_dock.yaml'))
    assert set(b.labels) == {'room'}
    np.testing.assert_array_equal(a.segments[np.array(a.labels) == 'room'], b.segments)
    assert a.goal == b.goal and a.initial_pose == b.initial_pose


def test_world_file_errors_name_the_fault(tmp_path):
    with pytest.raises(WorldFileError, match='unknown keys'):
        parse_world({'goal': [0, 0, 0], 'initial_pose': [0, 0, 0], 'boxes': [{'centre': [0, 0], 'size': [1, 1]}]})
    with pytest.raises(WorldFileError, match='goal'):
        parse_world({'initial_pose': [0, 0, 0], 'segments': [[0, 0, 1, 0]]})
    with pytest.raises(WorldFileError, match='does not exist'):
        load_world(str(tmp_path / 'missing.yaml'))


def test_box_is_four_closed_sides():
    segs = np.array(box_segments((1.0, 2.0), (0.4, 0.2), math.pi / 2))
    np.testing.assert_allclose(segs[:, 2:], np.roll(segs[:, :2], -1, axis=0), atol=1e-12)
    np.testing.assert_allclose(sorted(np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])),
                               [0.2, 0.2, 0.4, 0.4], atol=1e-12)


# ---------------------------------------------------------------- ray casting
def test_cast_rays_hits_nearest_segment_and_misses_give_inf():
    segs = [[2, -1, 2, 1], [3, -1, 3, 1], [0, 5, 1, 5]]
    r = cast_rays([[0, 0]] * 3, [0.0, math.pi, math.atan2(1, 2)], segs)
    np.testing.assert_allclose(r[:2], [2.0, np.inf])
    np.testing.assert_allclose(r[2], math.hypot(2, 1), atol=1e-12)


def test_zero_noise_beam_reads_known_wall_distance_to_the_millimetre():
    sim = Simulation(wall_world(2.0), dict(QUIET, self_occlusion=False))
    out = scans_of(sim.advance_to(0.2), 'laser_left')[0]
    sc = out.scanner
    r = np.asarray(out.ranges, dtype=float)
    theta = sc.mount[2] + sc.beam_angles  # robot at rest at the origin, yaw 0
    ox = sc.mount[0]
    expected = np.where(np.cos(theta) > 1e-9, (2.0 - ox) / np.cos(theta), np.inf)
    expected[expected > sc.range_max] = np.inf
    hit = np.isfinite(expected)
    assert hit.sum() > 200
    np.testing.assert_array_equal(np.isfinite(r), hit)
    assert np.max(np.abs(r[hit] - expected[hit])) <= 0.0005 + 1e-6
    # the beam looking straight at the wall
    straight = int(np.argmin(np.abs(wrap_angle(theta))))
    assert abs(r[straight] - (2.0 - ox) / math.cos(theta[straight])) <= 0.0005 + 1e-6
    assert abs(r[straight] - 1.9) < 0.002


def test_range_noise_follows_the_configured_sigma():
    for distance, sigma in ((0.6, 0.01), (3.1, 0.03)):
        sim = Simulation(wall_world(distance + 0.1), {'self_occlusion': False, 'seed': 2, 'exact': True})
        errors = []
        for out in scans_of(sim.advance_to(3.0), 'laser_left'):
            sc = out.scanner
            theta = sc.mount[2] + sc.beam_angles
            # beams within 3 deg of the normal: the true range hardly varies
            near = np.abs(wrap_angle(theta)) < math.radians(3)
            errors.append(np.asarray(out.ranges)[near] - distance / np.cos(theta[near]))
        e = np.concatenate(errors)
        assert abs(np.mean(e)) < 0.2 * sigma
        assert 0.85 * sigma < np.std(e) < 1.15 * sigma, (distance, np.std(e))


# ---------------------------------------------------------------- scan message
def test_scan_message_fields_are_those_of_hokuyo_node_for_an_urg04lx_ug01():
    sim = Simulation(load_world(str(WORLDS / 'thesis_dock.yaml')), {'seed': 3})
    outs = scans_of(sim.advance_to(0.3))
    assert {o.name for o in outs} == {'laser_left', 'laser_right'}
    for out in outs:
        msg = messages.laser_scan(out.scanner, messages.stamp_of(genpy.Time(100), out.stamp), out.ranges)
        assert msg.header.frame_id == out.name
        assert msg.angle_min == pytest.approx(-2.08621, abs=1e-9)
        assert msg.angle_max == pytest.approx(2.09235, abs=1e-9)
        assert msg.angle_increment == pytest.approx(0.00613592, abs=1e-12)
        assert msg.time_increment == pytest.approx(9.765625e-05, abs=1e-15)
        assert msg.scan_time == pytest.approx(0.1)
        assert msg.range_min == pytest.approx(0.02) and msg.range_max == pytest.approx(5.6)
        assert len(msg.ranges) == 682 and msg.intensities == []
        assert scan_lib.check_scan_shape(msg) is None
        r = np.asarray(msg.ranges)
        finite = r[np.isfinite(r)]
        assert np.all(np.abs(finite * 1000 - np.round(finite * 1000)) < 1e-3), 'whole millimetres'
        assert np.all(np.isposinf(r[~np.isfinite(r)])), 'no return is +inf by default'
        assert np.all((finite >= 0.02) & (finite <= 5.6))
        assert msg.header.stamp.to_sec() == pytest.approx(100 + out.stamp, abs=1e-6)
        # serialises as a real LaserScan does
        from io import BytesIO
        buf = BytesIO()
        msg.serialize(buf)
        assert len(buf.getvalue()) > 682 * 4


def test_scanners_run_at_10_hz_on_unsynchronised_clocks():
    sim = Simulation(wall_world(), {'seed': 4})
    outs = sim.advance_to(10.0)
    left = np.array([o.stamp for o in scans_of(outs, 'laser_left')])
    right = np.array([o.stamp for o in scans_of(outs, 'laser_right')])
    for stamps in (left, right):
        assert 99 <= len(stamps) <= 101
        periods = np.diff(stamps)
        assert abs(periods.mean() - 0.1) < 1e-3
        assert 0.0002 < periods.std() < 0.003, 'small jitter'
    offsets = (right[:len(left)] - left[:len(right)]) % 0.1
    assert np.all((offsets > 0.01) & (offsets < 0.09)), 'the two are not in phase'
    # published when the sweep is complete, never before
    for o in scans_of(outs):
        assert o.time == pytest.approx(o.stamp + 681 * 9.765625e-05)


def test_error_code_mode_reports_codes_below_range_min():
    cfg = {'error_codes': True, 'seed': 5}
    sim = Simulation(wall_world(2.0), cfg)
    outs = scans_of(sim.advance_to(2.0))
    r = np.concatenate([o.ranges for o in outs]).astype(float)
    assert np.all(np.isfinite(r)), 'no inf or NaN in error-code mode'
    codes = r[r < 0.02]
    assert len(codes) > 0.2 * len(r), 'beams away from the wall have no return'
    assert set(np.round(codes, 4)) <= {0.0, 0.007, 0.006, 0.015}
    assert np.mean(codes == 0.0) > 0.9 and len(set(np.round(codes, 4))) >= 3
    for o in outs:
        msg = messages.laser_scan(o.scanner, messages.stamp_of(genpy.Time(1), o.stamp), o.ranges)
        assert len(scan_lib.laser_scan_to_points(msg)) == np.sum(o.ranges >= 0.02)


# ---------------------------------------------------------------- occlusion
def test_robot_body_blocks_beams_crossing_it():
    world = World(box_segments((0, 0), (8, 8)), ['room'] * 4, (0, 0, 0), (0, 0, 0))
    seen = {}
    for occlusion in (True, False):
        sim = Simulation(world, dict(QUIET, self_occlusion=occlusion))
        seen[occlusion] = scans_of(sim.advance_to(0.2), 'laser_left')[0]
    sc = seen[True].scanner
    r_on, r_off = np.asarray(seen[True].ranges, float), np.asarray(seen[False].ranges, float)
    origin = np.array(sc.mount[:2])
    theta = sc.mount[2] + sc.beam_angles
    d = np.column_stack((np.cos(theta), np.sin(theta)))
    ahead = (-origin) @ d.T  # closest approach to the centre lies ahead of the scanner
    blocked = ahead > 0.0
    assert 50 < blocked.sum() < 300
    # blocked beams end on the rim of the 0.178 m disc; the others see the room
    pts = origin + r_on[:, None] * d
    np.testing.assert_allclose(np.hypot(*pts[blocked].T), 0.178, atol=0.0006)
    assert np.all(r_on[blocked] < 2 * 0.178)
    assert np.all(r_off > 3.0) and np.all(r_on[~blocked] > 3.0)
    # the consumers' radius filter removes exactly the self-hits
    assert np.sum(np.hypot(*pts.T) < 0.2) == blocked.sum()


def test_culling_box_backs_changes_no_range():
    world = load_world(str(WORLDS / 'thesis_dock.yaml'))
    assert world.one_sided.sum() == 4 * 9 and not world.one_sided[:4].any()  # 9 boxes, 4 walls
    for pose in (world.goal, world.initial_pose, (1.0, 1.0, 2.0), (4.9, 2.3, -0.4)):
        sim = Simulation(world, dict(QUIET, initial_pose=list(pose)))
        sc = sim.scanners[0]
        poses = np.tile(np.array(pose, dtype=float), (sc.n_beams, 1))
        culled = sc.measure(0.0, poses, world.segments, world.one_sided)
        full = sc.measure(0.0, poses, world.segments)
        np.testing.assert_array_equal(culled, full)
    # from the goal the scanner only needs the front sides of the boxes
    left = compose_se2(world.goal, sim.scanners[0].mount)[:2]
    assert facing(world.segments, world.one_sided, [left]).sum() <= 4 + 2 * 9


def test_disc_hits_from_outside_see_the_near_side():
    r = disc_hits([[-1.0, 0.0], [-1.0, 0.0]], [0.0, math.pi], [[0.0, 0.0]] * 2, 0.2)
    np.testing.assert_allclose(r, [0.8, np.inf])


# ---------------------------------------------------------------- the sweep
def test_a_turning_robot_sees_a_skewed_scan():
    sim = Simulation(wall_world(2.0), dict(QUIET, self_occlusion=False, max_angular_acceleration=100.0))
    outs = run_commands(sim, stream(w=1.5, end=1.0, rate=20), 0.7)
    out = [o for o in scans_of(outs, 'laser_left') if o.stamp > 0.3][0]
    exact, _ = scan_world_points(sim, out, per_beam=True)
    skewed, _ = scan_world_points(sim, out, per_beam=False)
    assert len(exact) > 50
    # with the pose at each beam's time the points lie on the wall ...
    assert np.max(np.abs(exact[:, 0] - 2.0)) < 0.001
    # ... with the pose at the stamp they do not (1.5 rad/s x 67 ms = 5.7 deg)
    assert np.max(np.abs(skewed[:, 0] - 2.0)) > 0.05


# ---------------------------------------------------------------- base
def test_01_m_s_for_2_s_moves_the_base_02_m():
    sim = Simulation(wall_world(50.0), {'seed': 6})
    x0 = sim.true_pose()[0]
    outs = sim.advance_to(0.0)
    sim.command(0.0, 0.1, 0.0, 0.0)
    sim.advance_to(0.035)
    assert sim.true_pose()[0] == x0, 'nothing happens within the 40 ms latency'
    outs = run_commands(sim, stream(v=0.1, start=0.1, end=2.0), 3.0)
    # ramps at 1 m/s^2 cost and give back 5 mm each: 0.2 m within slip (1 %)
    moved = sim.true_pose()[0] - x0
    assert moved == pytest.approx(0.2, abs=0.004)
    assert abs(sim.true_pose()[1]) < 0.005 and abs(sim.true_pose()[2]) < 0.03
    odom = [o for o in outs if o.kind == 'odom'][-1]
    assert odom.pose[0] == pytest.approx(0.2, abs=0.001), 'odometry measures the wheels'
    assert odom.twist == (0.0, 0.0, 0.0)


def test_commands_stopping_stop_the_base_after_the_timeout():
    sim = Simulation(wall_world(50.0), QUIET)
    sim.command(0.0, 0.2, 0.0, 0.0)
    sim.advance_to(0.6)
    assert sim.base.velocity[0] == pytest.approx(0.2), 'still driving just before the timeout'
    # timeout at 0.6 s after the command took effect (0.04 s), then 0.2 s of braking
    sim.advance_to(0.64 + 0.19)
    assert sim.base.velocity[0] > 0.0
    sim.advance_to(0.64 + 0.21)
    assert sim.base.velocity == (0.0, 0.0, 0.0)
    x = sim.true_pose()[0]
    sim.advance_to(3.0)
    assert sim.true_pose()[0] == x
    # 0.2 s ramp up (2 cm), cruise 0.24..0.64 s (8 cm), 0.2 s ramp down (2 cm)
    expected = 0.02 + 0.2 * 0.4 + 0.02
    assert x == pytest.approx(expected, abs=1e-6)


def test_commands_inside_the_dead_band_move_nothing():
    for v, w in ((0.004, 0.0), (-0.0049, 0.0), (0.0, 0.04), (0.002, 0.02)):
        sim = Simulation(wall_world(50.0), QUIET)
        run_commands(sim, stream(v=v, w=w, end=2.0), 2.5)
        assert sim.true_pose() == (0.0, 0.0, 0.0), (v, w)
    # just outside it the base does move
    sim = Simulation(wall_world(50.0), QUIET)
    run_commands(sim, stream(w=0.05, end=2.0), 2.5)
    assert sim.true_pose()[2] == pytest.approx(0.1, abs=0.005)
    # one wheel in the band, the other not: the base pivots on the stopped wheel
    sim = Simulation(wall_world(50.0), QUIET)
    run_commands(sim, stream(v=0.004, w=0.05, end=2.0), 2.5)
    assert sim.true_pose()[2] > 0.0


def test_speed_and_acceleration_limits():
    sim = Simulation(wall_world(50.0), QUIET)
    sim.command(0.0, 5.0, 0.0, 10.0)
    sim.advance_to(0.14)
    assert sim.base.velocity[0] == pytest.approx(0.1, abs=1e-9)
    assert sim.base.velocity[2] == pytest.approx(0.35, abs=1e-9)
    sim.advance_to(0.6)
    # |v| + |w| * track / 2 exceeds what the wheels can do at 0.7 m/s? Kobuki limits v, w separately.
    assert sim.base.velocity[0] == pytest.approx(0.56, abs=1e-9)
    sim = Simulation(wall_world(50.0), QUIET)
    run_commands(sim, stream(v=5.0, w=10.0, end=2.0), 1.5)
    assert sim.base.velocity[0] == pytest.approx(0.7) and sim.base.velocity[2] == pytest.approx(3.14)


def test_diff_base_ignores_linear_y_and_omni_base_honours_it():
    for base_type, expect_y in (('diff', 0.0), ('omni', 0.2)):
        sim = Simulation(wall_world(50.0), dict(QUIET, base_type=base_type))
        run_commands(sim, stream(v=0.0, vy=0.1, end=2.0), 3.0)
        assert sim.true_pose()[1] == pytest.approx(expect_y, abs=1e-6), base_type
        assert sim.true_pose()[0] == pytest.approx(0.0, abs=1e-9)


def test_odometry_drifts_from_the_truth_with_slip_only():
    for sigma in (0.0, 0.01):
        sim = Simulation(wall_world(50.0), {'wheel_slip_sigma': sigma, 'seed': 7, 'exact': True})
        outs = run_commands(sim, stream(v=0.3, w=0.3, end=6.0), 7.0)
        odom = [o for o in outs if o.kind == 'odom'][-1]
        truth = sim.true_pose()
        err = math.hypot(odom.pose[0] - truth[0], odom.pose[1] - truth[1])
        if sigma == 0.0:
            assert err < 1e-9
        else:
            assert 1e-4 < err < 0.1
        # world -> odom -> base is always the truth
        np.testing.assert_allclose(compose_se2(odom.world_to_odom, odom.pose), truth, atol=1e-9)


def test_placing_the_robot_moves_the_ground_truth_there():
    sim = Simulation(wall_world(50.0), {'seed': 8})
    outs = run_commands(sim, stream(v=0.2, end=1.0), 1.0)
    odom_before = [o for o in outs if o.kind == 'odom'][-1].pose
    sim.set_pose(1.0, 3.0, -1.0, 2.0)
    outs = sim.advance_to(1.5)
    gts = [o for o in outs if o.kind == 'ground_truth' and o.stamp >= 1.0]
    for gt in gts:
        assert math.hypot(gt.pose[0] - 3.0, gt.pose[1] + 1.0) < 0.002
        assert abs(wrap_angle(gt.pose[2] - 2.0)) < 0.003
    assert sim.base.velocity == (0.0, 0.0, 0.0), 'put down at rest'
    odom = [o for o in outs if o.kind == 'odom'][-1]
    assert odom.pose == pytest.approx(odom_before, abs=1e-9), 'odometry runs on from where it was'
    np.testing.assert_allclose(compose_se2(odom.world_to_odom, odom.pose), (3.0, -1.0, 2.0), atol=1e-9)
    # and it drives from there
    run_commands(sim, stream(v=0.1, start=1.5, end=2.5), 3.5)
    assert math.hypot(sim.true_pose()[0] - 3.0, sim.true_pose()[1] + 1.0) == pytest.approx(0.1, abs=0.003)


def test_silenced_scanner_publishes_nothing_until_revived():
    sim = Simulation(wall_world(), {'seed': 9})
    sim.advance_to(1.0)
    sim.set_scanner_enabled(1.0, 'laser_right', False)
    outs = sim.advance_to(2.0)
    assert len(scans_of(outs, 'laser_right')) == 0 and len(scans_of(outs, 'laser_left')) >= 9
    sim.set_scanner_enabled(2.0, 'laser_right', True)
    assert len(scans_of(sim.advance_to(3.0), 'laser_right')) >= 9


def test_results_do_not_depend_on_how_often_the_caller_advances():
    """The basis of speed_factor: wall pacing changes the advance_to chunks only."""
    script = stream(v=0.25, w=0.4, end=2.0, rate=20) + [(2.5, 0.0, 0.0, -0.8), (3.0, 0.0, 0.0, 0.0)]
    ends = []
    for chunk in (0.001, 0.013, 0.1):
        sim = Simulation(load_world(str(WORLDS / 'thesis_dock.yaml')), {'seed': 10})
        outs = run_in_chunks(sim, script, 4.0, chunk)
        last_scan = scans_of(outs, 'laser_left')[-1]
        ends.append((sim.true_pose(), np.asarray(last_scan.ranges)))
    for pose, ranges in ends[1:]:
        np.testing.assert_allclose(pose, ends[0][0], atol=1e-9)
        np.testing.assert_array_equal(ranges, ends[0][1])


def test_paced_clock_runs_at_the_speed_factor_and_slows_rather_than_skips():
    clock = PacedClock(100.0, speed_factor=4.0, max_lag=0.1)
    for k in range(1, 51):
        target = clock.target(100.0 + 0.01 * k)
        clock.reached(target)
    assert target == pytest.approx(2.0)
    assert clock.wall_at(3.0) == pytest.approx(100.75)
    assert clock.now(100.52) == pytest.approx(2.08)
    # the machine stalls for 1 s of wall time: no 4 s jump, the schedule moves back,
    # and a message received meanwhile is stamped where the simulation will be
    assert clock.now(101.4) == pytest.approx(2.1)
    assert clock.target(101.5) == pytest.approx(2.1)
    clock.reached(2.1)
    # and from there on it keeps the pace again
    for k in range(1, 26):
        target = clock.target(101.5 + 0.01 * k)
        clock.reached(target)
    assert target == pytest.approx(3.1)


# ---------------------------------------------------------------- the real driver's scans
def test_simulated_and_real_hokuyo_scans_go_through_the_same_conversion():
    if not REAL_BAG.exists():
        pytest.skip('real URG-04LX bag not found at %s (shared/ beside the clone); '
                    'this test compares the simulator with it' % REAL_BAG)
    import rosbag
    with rosbag.Bag(str(REAL_BAG)) as bag:
        real = [msg for _, msg, _ in bag.read_messages(topics=['/scan'])][:50]
    sims = []
    # the dock room returns every beam; an open room has beams with no return
    for world, error_codes in ((load_world(str(WORLDS / 'thesis_dock.yaml')), False),
                               (wall_world(2.0), False), (wall_world(2.0), True)):
        sim = Simulation(world, {'error_codes': error_codes, 'seed': 11})
        sims += [messages.laser_scan(o.scanner, messages.stamp_of(genpy.Time(1), o.stamp), o.ranges)
                 for o in scans_of(sim.advance_to(2.0))]
    real_codes = set()
    for msg in real + sims:
        assert scan_lib.check_scan_shape(msg) is None
        pts = scan_lib.laser_scan_to_points(msg)
        r = np.asarray(msg.ranges, dtype=float)
        assert pts.shape == (np.sum(np.isfinite(r) & (r >= msg.range_min) & (r <= msg.range_max)), 2)
        assert np.all(np.isfinite(pts))
        norms = np.hypot(*pts.T)
        assert np.all((norms >= msg.range_min) & (norms <= msg.range_max))
        assert pts.shape[0] > 100
    for msg in real:
        r = np.asarray(msg.ranges)
        real_codes |= set(np.round(r[r < msg.range_min], 3))
    # the same header values (the real bag is symmetric -2.0862..2.0862, 681 beams)
    for field in ('angle_increment', 'time_increment', 'scan_time', 'range_min', 'range_max'):
        assert getattr(sims[0], field) == pytest.approx(getattr(real[0], field), rel=1e-6), field
    sim_codes = {round(v, 3) for m in sims for v in m.ranges if v < m.range_min}
    assert sim_codes and sim_codes <= real_codes | {0.015}, (sim_codes, real_codes)


# ---------------------------------------------------------------- the robot as built, not as told
def test_each_seed_draws_its_own_robot_within_the_limits_and_exact_is_ideal():
    drawn = [Simulation(wall_world(50.0), {'seed': seed}).robot_errors for seed in range(20)]
    told = (DEFAULTS['laser_left_pose'], DEFAULTS['laser_right_pose'])
    limit = np.array(DEFAULTS['mounting_error_max'])
    for e in drawn:
        for true, nominal in zip((e.laser_left_pose, e.laser_right_pose), told):
            assert np.all(np.abs(np.subtract(true, nominal)) <= limit + 1e-12)
        assert max(abs(v) for v in e.turning_centre) <= DEFAULTS['turning_centre_max']
        assert max(abs(v) for v in e.wheel_scales) <= DEFAULTS['wheel_scale_error_max']
    yaw_errors = [abs(e.laser_left_pose[2] - told[0][2]) for e in drawn]
    assert max(yaw_errors) > 0.5 * limit[2]           # the errors are really there
    again = Simulation(wall_world(50.0), {'seed': 3}).robot_errors
    assert again.describe() == drawn[3].describe()      # seeded
    fixed = Simulation(wall_world(50.0), {'seed': 3, 'turning_centre': [0.01, 0.0]}).robot_errors
    assert fixed.turning_centre == (0.01, 0.0) and fixed.laser_left_pose == drawn[3].laser_left_pose
    ideal = Simulation(wall_world(50.0), {'seed': 3, 'exact': True}).robot_errors
    assert ideal.laser_left_pose == tuple(told[0]) and ideal.turning_centre == (0.0, 0.0)
    assert ideal.wheel_scales == (0.0, 0.0)


def test_a_turn_in_place_swings_base_footprint_about_the_true_turning_centre():
    """Odometry sees a pure rotation; base_footprint moves by 2 |c| sin(a / 2)."""
    centre = (0.004, -0.003)
    sim = Simulation(wall_world(50.0), dict(QUIET, exact=False, turning_centre=list(centre),
                                            wheel_scale_errors=[0.0, 0.0], mounting_error_max=[0.0, 0.0, 0.0]))
    start = sim.true_pose()
    outs = run_commands(sim, stream(v=0.0, w=0.5, end=2.0), 3.0)
    end = sim.true_pose()
    turned = wrap_angle(end[2] - start[2])
    assert abs(turned) > 0.8
    moved = math.hypot(end[0] - start[0], end[1] - start[1])
    assert moved == pytest.approx(2.0 * math.hypot(*centre) * abs(math.sin(turned / 2.0)), rel=1e-6)
    # the centre itself stayed where it was
    c0 = compose_se2(start, centre + (0.0,))
    c1 = compose_se2(end, centre + (0.0,))
    assert math.hypot(c1[0] - c0[0], c1[1] - c0[1]) < 1e-9
    odom = [o for o in outs if o.kind == 'odom'][-1].pose
    assert math.hypot(odom[0], odom[1]) < 1e-9


def test_wheel_scale_errors_make_odometry_short_or_long():
    sim = Simulation(wall_world(50.0), dict(QUIET, exact=False, turning_centre=[0.0, 0.0],
                                            wheel_scale_errors=[0.01, 0.01], mounting_error_max=[0.0, 0.0, 0.0]))
    start = sim.true_pose()
    outs = run_commands(sim, stream(v=0.2, w=0.0, end=2.0), 3.0)
    odom = [o for o in outs if o.kind == 'odom'][-1].pose
    true = sim.true_pose()[0] - start[0]
    assert true == pytest.approx(1.01 * odom[0], rel=1e-6)


# ---------------------------------------------------------------- boxes put down at run time, contact
BOX = {'center': (1.0, 0.0), 'size': (0.2, 0.6)}   # its near face at x = 0.9, robot at the origin facing it
RADIUS = DEFAULTS['robot_radius']


def beam_towards(scanner, world_angle):
    """Index of the beam of `scanner` (robot at yaw 0) pointing nearest to `world_angle`."""
    return int(np.argmin(np.abs(wrap_angle(scanner.mount[2] + scanner.beam_angles - world_angle))))


def test_segment_distances_are_to_the_nearest_point_of_each_segment():
    d = segment_distances((0.0, 0.0), [[1, -1, 1, 1], [2, 1, 3, 1], [-1, 0, -2, 0]])
    np.testing.assert_allclose(d, [1.0, math.sqrt(5.0), 1.0], atol=1e-12)


def test_a_box_put_down_is_seen_from_the_beam_taken_then_and_gone_after_it_is_taken_away():
    sim = Simulation(wall_world(3.0), QUIET)
    left = sim.scanner('laser_left')
    ahead = beam_towards(left, 0.0)
    beam_times = left.beam_offsets
    # Left sweeps start every 0.1 s from 0 (no jitter); put the box down within the
    # 0.2 s sweep, 1 ms before the beam pointing straight ahead is taken.
    t_put = 0.2 + beam_times[ahead] - 0.001
    sim.put_box(t_put, 'box_1', **BOX)
    t_remove = 0.5 + beam_times[ahead] + 0.001
    sim.remove_box(t_remove, 'box_1')
    sweeps = {round(o.stamp, 3): np.asarray(o.ranges, float) for o in scans_of(sim.advance_to(0.8), 'laser_left')}
    free, boxed = sweeps[0.0], sweeps[0.3]
    # straight ahead from the scanner at (0.10, 0.10): the wall at 2.90 m, the box face at 0.80 m
    assert abs(free[ahead] - 2.9) < 0.0015 and abs(boxed[ahead] - 0.8) < 0.0015
    assert (~np.isclose(boxed, free, rtol=0.0, atol=0.1)).sum() > 50, 'the box hides a stretch of the wall'
    np.testing.assert_array_equal(sweeps[0.1], free)
    np.testing.assert_array_equal(sweeps[0.4], boxed)
    np.testing.assert_array_equal(sweeps[0.6], free)
    np.testing.assert_array_equal(sweeps[0.7], free)
    # the sweeps in progress see the box from the beam taken at that time on
    np.testing.assert_array_equal(sweeps[0.2], np.where(0.2 + beam_times < t_put, free, boxed))
    np.testing.assert_array_equal(sweeps[0.5], np.where(0.5 + beam_times < t_remove, boxed, free))
    assert sweeps[0.2][ahead] == boxed[ahead] and sweeps[0.5][ahead] == boxed[ahead]
    assert sim.boxes == {} and sim.segments.shape[0] == 1 and sim.geometry_version == 2


def test_driving_into_a_box_stalls_the_body_where_it_touches_and_reports_the_contact():
    sim = Simulation(wall_world(3.0), QUIET)
    sim.put_box(0.0, 'box_1', **BOX)
    outs = run_commands(sim, stream(v=0.3, end=5.0, rate=20), 5.5)
    touch_x = 0.9 - RADIUS
    truth = np.array([o.pose for o in outs if o.kind == 'ground_truth'])
    assert truth[:, 0].max() <= touch_x + 1e-9, 'the body went into the box'
    x, y, yaw = sim.true_pose()
    assert abs(x - touch_x) < 1e-6 and abs(y) < 1e-9, 'stopped where it touches'
    # The robot kept being told to drive for 2.4 s: the wheels stalled, so odometry stopped too.
    assert abs(sim.odom_pose()[0] - x) < 1e-6
    assert sim.in_contact and sim.touching == ('box_1',) and -1e-9 <= sim.clearance() < CONTACT_DISTANCE
    events = [o for o in outs if o.kind == 'contact']
    assert [e.touching for e in events] == [('box_1',)] and events == sim.contacts
    # 0.04 s latency, 0.3 s ramp to 0.3 m/s (0.045 m), then 0.677 m at 0.3 m/s
    assert abs(events[0].stamp - (0.04 + 0.3 + (touch_x - 0.045) / 0.3)) < 0.01
    assert abs(events[0].pose[0] - touch_x) < 1e-6
    # driving away is free, and the contact ends
    outs = run_commands(sim, stream(v=-0.1, start=5.5, end=6.5, rate=20), 7.0)
    assert [o.touching for o in outs if o.kind == 'contact'] == [()]
    assert not sim.in_contact and sim.true_pose()[0] < touch_x - 0.05
    # once the box is gone the robot drives on through where it was
    sim.remove_box(7.0, 'box_1')
    run_commands(sim, stream(v=0.3, start=7.0, end=9.0, rate=20), 9.5)
    assert sim.true_pose()[0] > 0.9 and not sim.contacts[-1].touching


def test_a_box_against_the_robot_side_stops_a_turn_only_as_far_as_it_touches():
    """A differential base turning about a point off base_footprint swings the body sideways."""
    sim = Simulation(wall_world(3.0), dict(QUIET, exact=False, turning_centre=[-0.05, 0.0],
                                           wheel_scale_errors=[0.0, 0.0]))
    # base_footprint swings on a 5 cm circle about (-0.05, 0): turning left moves it to +y.
    sim.put_box(0.0, 'box_1', (0.0, RADIUS + 0.01 + 0.1), (0.4, 0.2))
    run_commands(sim, stream(w=1.0, end=3.0, rate=20), 3.5)
    assert sim.touching == ('box_1',)
    assert abs(sim.clearance()) < CONTACT_DISTANCE
    assert 0.1 < sim.true_pose()[2] < 1.0, 'turned until the side touched, then stalled'


def test_driving_into_the_dock_reports_the_dock_and_no_world_touches_the_robot_at_its_goal():
    clearances = {}
    for path in sorted(WORLDS.glob('*.yaml')):
        world = load_world(str(path))
        sim = Simulation(world, dict(QUIET, initial_pose=list(world.goal)))
        sim.advance_to(0.5)
        assert sim.contacts == [] and not sim.in_contact, path.name
        clearances[path.stem] = sim.clearance()
    # At the thesis dock's goal the body is 0.12 m from the battens of either board:
    # the robot docks in front of the dock, not against it.
    assert 0.11 < clearances['thesis_dock'] < 0.13
    assert min(clearances.values()) > 0.09, clearances
    world = load_world(str(WORLDS / 'thesis_dock.yaml'))
    sim = Simulation(world, dict(QUIET, initial_pose=list(world.goal)))
    outs = run_commands(sim, stream(v=0.1, end=4.0, rate=20), 4.5)
    assert [o.touching for o in outs if o.kind == 'contact'] == [('dock',)]
    assert 0.11 < math.hypot(sim.true_pose()[0] - world.goal[0], sim.true_pose()[1] - world.goal[1]) < 0.2


def test_a_world_swapped_in_is_what_the_scanners_see_and_the_body_meets_from_then_on():
    sim = Simulation(wall_world(3.0), QUIET)
    left = sim.scanner('laser_left')
    ahead = beam_towards(left, 0.0)
    sim.advance_to(0.25)
    sim.world = wall_world(0.5)   # the wall is now 0.4 m ahead of the scanner, 0.322 m from the rim
    sweeps = {round(o.stamp, 3): o.ranges for o in scans_of(sim.advance_to(0.5), 'laser_left')}
    assert abs(sweeps[0.2][ahead] - 2.9) < 0.0015 and abs(sweeps[0.3][ahead] - 0.4) < 0.0015
    run_commands(sim, stream(v=0.2, start=0.5, end=3.0, rate=20), 3.5)
    assert sim.touching == ('wall',) and abs(sim.true_pose()[0] - (0.5 - RADIUS)) < 1e-6


def test_put_box_and_remove_box_refuse_what_cannot_be_done_and_say_why():
    sim = Simulation(wall_world(3.0), QUIET)
    with pytest.raises(ObstacleError, match='overlap the robot body'):
        sim.put_box(0.0, 'on_the_robot', (0.25, 0.0), (0.2, 0.2))
    with pytest.raises(ObstacleError, match='overlap the robot body'):
        sim.put_box(0.0, 'around_the_robot', (0.0, 0.0), (2.0, 2.0))
    with pytest.raises(ObstacleError, match='positive'):
        sim.put_box(0.0, 'flat', (1.0, 0.0), (0.0, 0.3))
    with pytest.raises(ObstacleError, match='finite'):
        sim.put_box(0.0, 'nowhere', (math.nan, 0.0), (0.2, 0.3))
    with pytest.raises(ObstacleError, match='part of the world'):
        sim.put_box(0.0, 'wall', (1.0, 0.0), (0.2, 0.3))
    with pytest.raises(ObstacleError, match='needs a name'):
        sim.put_box(0.0, '', (1.0, 0.0), (0.2, 0.3))
    with pytest.raises(ObstacleError, match="no box 'ghost'.*none"):
        sim.remove_box(0.0, 'ghost')
    sim.put_box(0.1, 'box_1', **BOX)
    sim.put_box(0.2, 'box_1', (1.5, 0.0), (0.2, 0.6))   # the same name: moved
    sim.advance_to(0.3)
    assert sim.boxes == {'box_1': ((1.5, 0.0), (0.2, 0.6), 0.0)} and sim.segments.shape[0] == 1 + 4
    sim.remove_box(0.3, 'box_1')
    with pytest.raises(ObstacleError, match='no box'):
        sim.remove_box(0.3, 'box_1')


def test_boxes_and_contact_do_not_depend_on_how_often_the_caller_advances():
    script = stream(v=0.3, w=0.1, end=4.0, rate=20)
    ends = []
    for chunk in (0.003, 0.1):
        sim = Simulation(load_world(str(WORLDS / 'thesis_dock.yaml')), dict(QUIET, initial_pose=[3.5, 2.1, 0.0]))
        sim.put_box(0.35, 'box_1', (4.3, 2.3), (0.2, 0.5), 0.3)
        outs = run_in_chunks(sim, script, 4.5, chunk)
        ends.append((sim.true_pose(), [(c.stamp, c.touching) for c in sim.contacts],
                     [np.asarray(o.ranges) for o in scans_of(outs, 'laser_left')]))
    assert ends[0][1] and ends[0][1][0][1] == ('box_1',)
    np.testing.assert_allclose(ends[1][0], ends[0][0], atol=1e-9)
    assert ends[1][1] == ends[0][1]
    for a, b in zip(ends[0][2], ends[1][2]):
        np.testing.assert_array_equal(a, b)


def test_world_markers_draw_the_boxes_delete_those_taken_away_and_redden_a_touching_body():
    pytest.importorskip('visualization_msgs.msg')
    from visualization_msgs.msg import Marker
    world = wall_world(3.0)
    boxes = {'box_1': ((1.0, 0.5), (0.2, 0.6), 0.3)}
    markers = messages.world_markers(world, 'world', 'base_footprint', RADIUS, genpy.Time(), boxes=boxes,
                                     removed={'box_0'}, touching=True).markers
    by_ns = {m.ns: m for m in markers}
    box = by_ns['boxes/box_1']
    assert (box.type, box.action) == (Marker.CUBE, Marker.ADD)
    assert (box.pose.position.x, box.pose.position.y, box.scale.x, box.scale.y) == (1.0, 0.5, 0.2, 0.6)
    assert abs(2.0 * math.atan2(box.pose.orientation.z, box.pose.orientation.w) - 0.3) < 1e-12
    assert by_ns['boxes/box_0'].action == Marker.DELETE
    assert by_ns['robot'].color.r > 0.8 and by_ns['robot'].color.g < 0.2
    free = messages.world_markers(world, 'world', 'base_footprint', RADIUS, genpy.Time()).markers
    assert not [m for m in free if m.ns.startswith('boxes/')]
    assert next(m for m in free if m.ns == 'robot').color.r < 0.5

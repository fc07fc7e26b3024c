"""The simulator's tunables: names, defaults, units.

This table is the single source of the defaults: config/simulator.yaml repeats
it with comments for people, and a test fails when the two disagree.
"""
import math

from laser_node import params
from laser_node.combiner import LEFT_TO_BASE, RIGHT_TO_BASE

# (name, default, unit, meaning)
PARAMETERS = [
    # ---- world and robot body
    ('world_file', 'thesis_dock.yaml', 'path',
     'world YAML; a relative path is looked up in the package\'s config/worlds/'),
    ('initial_pose', [], '[m, m, rad]',
     '[x, y, yaw] in world where the robot starts; [] takes the world file\'s initial_pose'),
    ('robot_radius', 0.178, 'm', 'TurtleBot 2 body disc, used for self-occlusion'),
    ('self_occlusion', True, 'bool', 'beams crossing the robot body return where they leave it'),
    # ---- base (Kobuki)
    ('base_type', 'diff', '', '"diff" (Kobuki) or "omni" (linear.y honoured)'),
    ('wheel_separation', 0.23, 'm', 'Kobuki wheel track'),
    ('max_linear_velocity', 0.7, 'm/s', 'Kobuki top speed'),
    ('max_angular_velocity', 3.14, 'rad/s', 'Kobuki top turn rate (180 deg/s)'),
    ('max_linear_acceleration', 1.0, 'm/s^2', ''),
    ('max_angular_acceleration', 3.5, 'rad/s^2', ''),
    ('command_timeout', 0.6, 's', 'kobuki_node stops the base when no command came for this long'),
    ('actuation_latency', 0.04, 's', 'command receipt to wheel response'),
    ('wheel_dead_band', 0.005, 'm/s', 'commanded wheel speeds below this do not move the wheel'),
    ('wheel_slip_sigma', 0.01, 'fraction', 'std. dev. of each wheel\'s ground speed error (odometry drift)'),
    ('wheel_slip_time_constant', 1.0, 's', 'correlation time of the slip error'),
    ('physics_rate', 200.0, 'Hz', 'base integration step (commands and timeouts also split steps exactly)'),
    # ---- the robot as built, not as told (drawn once per run from `seed` unless given)
    ('exact', False, 'bool',
     'true: the ideal robot (mountings as told, turning about base_footprint, exact wheels) for maths tests'),
    ('mounting_error_max', [0.005, 0.005, 0.01745], '[m, m, rad]',
     'each scanner\'s true mounting differs from laser_*_pose by up to this per component (uniform, seeded)'),
    ('laser_left_mounting_error', [], '[m, m, rad]', '[dx, dy, dyaw] of laser_left\'s true mounting; [] draws it'),
    ('laser_right_mounting_error', [], '[m, m, rad]', '[dx, dy, dyaw] of laser_right\'s true mounting; [] draws it'),
    ('turning_centre_max', 0.005, 'm', 'the point the base turns about lies up to this far from base_footprint, per axis'),
    ('turning_centre', [], '[m, m]', '[x, y] of that point in base_footprint; [] draws it'),
    ('wheel_scale_error_max', 0.01, 'fraction', 'each wheel\'s ground speed / encoder speed - 1, up to this (uniform)'),
    ('wheel_scale_errors', [], 'fraction', '[left, right] wheel scale errors; [] draws them'),
    # ---- odometry, ground truth, TF
    ('odom_rate', 50.0, 'Hz', ''),
    ('odom_frame', 'odom', '', ''),
    ('base_frame', 'base_footprint', '', ''),
    ('world_frame', 'world', '', ''),
    ('publish_odom_tf', True, 'bool', 'odom -> base_footprint, as kobuki_node does'),
    ('publish_world_tf', True, 'bool', 'world -> odom such that world -> base_footprint is the ground truth'),
    ('ground_truth_rate', 50.0, 'Hz', ''),
    ('ground_truth_sigma_xy', 0.0003, 'm', 'Vicon-like position noise of ground_truth/pose'),
    ('ground_truth_sigma_yaw', 0.0005, 'rad', 'Vicon-like heading noise of ground_truth/pose'),
    # ---- scanners (two URG-04LX-UG01 under hokuyo_node)
    ('laser_left_pose', list(LEFT_TO_BASE), '[m, m, rad]', 'laser_left in base_footprint'),
    ('laser_right_pose', list(RIGHT_TO_BASE), '[m, m, rad]', 'laser_right in base_footprint'),
    ('laser_left_frame', 'laser_left', '', 'frame_id of laser_left/scan'),
    ('laser_right_frame', 'laser_right', '', 'frame_id of laser_right/scan'),
    ('laser_left_phase', 0.0, 's', 'start of the first laser_left sweep after start-up'),
    ('laser_right_phase', 0.043, 's', 'start of the first laser_right sweep (the two are not synchronised)'),
    ('scan_time', 0.1, 's', 'sweep period (10 Hz)'),
    ('scan_jitter', 0.001, 's', 'std. dev. of each period; the phase wanders as on a free-running sensor'),
    ('angle_min', -2.08621, 'rad', ''),
    ('angle_max', 2.09235, 'rad', ''),
    ('angle_increment', 0.00613592, 'rad', ''),
    ('time_increment', 9.765625e-05, 's', 'time between beams; beam i is taken at stamp + i * time_increment'),
    ('range_min', 0.02, 'm', ''),
    ('range_max', 5.6, 'm', ''),
    ('range_resolution', 0.001, 'm', 'ranges are quantised to this'),
    ('range_noise', True, 'bool', 'false: exact ranges (still quantised)'),
    ('noise_sigma_near', 0.01, 'm', 'range std. dev. up to noise_near_limit (datasheet +-30 mm read as 3 sigma)'),
    ('noise_fraction_far', 0.01, 'fraction', 'range std. dev. / range beyond noise_near_limit (datasheet +-3 % as 3 sigma)'),
    ('noise_near_limit', 1.0, 'm', ''),
    ('error_codes', False, 'bool',
     'false: no return is +inf (hokuyo_node 1.7.8); true: raw SCIP codes below range_min (older drivers, urg_node)'),
    ('error_code_values', [0.0, 0.007, 0.006, 0.015], 'm', 'codes drawn for a beam with no return'),
    ('error_code_weights', [12699.0, 436.0, 143.0, 62.0], '', 'relative frequency of each code (counts in a real URG-04LX bag)'),
    # ---- time
    ('publish_clock', False, 'bool', 'publish /clock (for use_sim_time) and run on the simulator\'s own clock'),
    ('speed_factor', 1.0, '', 'with publish_clock: simulated seconds per wall second, when the machine keeps up'),
    ('clock_rate', 100.0, 'Hz', 'with publish_clock: /clock messages per simulated second'),
    ('seed', -1, '', 'random seed; -1 draws one'),
    ('synchronous_publish', True, 'bool',
     'rospy publishers without a send thread: a third less CPU; a subscriber that stops reading '
     'for seconds stalls the simulator'),
]

DEFAULTS = {name: default for name, default, _, _ in PARAMETERS}


class ConfigError(params.ParameterError):
    """A simulator parameter value is out of range or of the wrong kind."""


def make_config(overrides=None):
    """DEFAULTS updated with `overrides`, checked. Unknown names are an error."""
    cfg = dict(DEFAULTS)
    for key, value in (overrides or {}).items():
        if key not in DEFAULTS:
            raise ConfigError('unknown simulator parameter %r' % key)
        cfg[key] = coerce(key, value)
    check_config(cfg)
    return cfg


def coerce(key, value):
    """`value` as the type of DEFAULTS[key] (laser_node.params); ConfigError names the parameter otherwise."""
    return params.coerce(key, value, DEFAULTS[key], ConfigError)


def _pose(cfg, key, allow_empty=False):
    value = cfg[key]
    if allow_empty and (value is None or value == [] or value == ''):
        return
    try:
        ok = len(value) == 3 and all(math.isfinite(float(v)) for v in value)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError('~%s must be [x, y, yaw], got %r' % (key, value))


def check_config(cfg):
    """Raise ConfigError naming the first parameter that cannot work."""
    positive = ['robot_radius', 'wheel_separation', 'max_linear_velocity', 'max_angular_velocity',
                'max_linear_acceleration', 'max_angular_acceleration', 'command_timeout',
                'wheel_slip_time_constant', 'physics_rate', 'odom_rate', 'ground_truth_rate',
                'scan_time', 'angle_increment', 'range_max', 'range_resolution', 'speed_factor',
                'clock_rate', 'noise_near_limit']
    non_negative = ['actuation_latency', 'wheel_dead_band', 'wheel_slip_sigma', 'ground_truth_sigma_xy',
                    'ground_truth_sigma_yaw', 'laser_left_phase', 'laser_right_phase', 'scan_jitter',
                    'time_increment', 'range_min', 'noise_sigma_near', 'noise_fraction_far',
                    'turning_centre_max', 'wheel_scale_error_max']
    for key in positive + non_negative:
        try:
            v = float(cfg[key])
        except (TypeError, ValueError):
            raise ConfigError('~%s must be a number, got %r' % (key, cfg[key]))
        if not math.isfinite(v) or v < 0.0 or (key in positive and v == 0.0):
            raise ConfigError('~%s must be %s, got %r'
                              % (key, 'positive' if key in positive else 'non-negative', cfg[key]))
    if cfg['base_type'] not in ('diff', 'omni'):
        raise ConfigError('~base_type must be "diff" or "omni", got %r' % cfg['base_type'])
    _pose(cfg, 'initial_pose', allow_empty=True)
    _pose(cfg, 'laser_left_pose')
    _pose(cfg, 'laser_right_pose')
    _pose(cfg, 'mounting_error_max')
    _pose(cfg, 'laser_left_mounting_error', allow_empty=True)
    _pose(cfg, 'laser_right_mounting_error', allow_empty=True)
    if min(cfg['mounting_error_max']) < 0.0:
        raise ConfigError('~mounting_error_max must be non-negative, got %r' % cfg['mounting_error_max'])
    for key, n in (('turning_centre', 2), ('wheel_scale_errors', 2)):
        if len(cfg[key]) not in (0, n) or not all(math.isfinite(v) for v in cfg[key]):
            raise ConfigError('~%s must be [] (drawn) or %d finite numbers, got %r' % (key, n, cfg[key]))
    if any(abs(v) >= 0.5 for v in cfg['wheel_scale_errors']) or cfg['wheel_scale_error_max'] >= 0.5:
        raise ConfigError('wheel scale errors must stay below 0.5 (50 %%), got %r / %r'
                          % (cfg['wheel_scale_errors'], cfg['wheel_scale_error_max']))
    if cfg['angle_max'] <= cfg['angle_min']:
        raise ConfigError('~angle_max must exceed ~angle_min')
    if cfg['range_max'] <= cfg['range_min']:
        raise ConfigError('~range_max must exceed ~range_min')
    if float(cfg['scan_jitter']) * 5.0 >= float(cfg['scan_time']):
        raise ConfigError('~scan_jitter must be well below ~scan_time')
    sweep = (beam_count(cfg) - 1) * float(cfg['time_increment'])
    if sweep >= float(cfg['scan_time']):
        raise ConfigError('a sweep (%.4f s) must fit in ~scan_time' % sweep)
    values, weights = list(cfg['error_code_values']), list(cfg['error_code_weights'])
    if not values or len(values) != len(weights) or min(weights) < 0 or sum(weights) <= 0:
        raise ConfigError('~error_code_values and ~error_code_weights must be lists of one length '
                          'with non-negative weights')
    if any(not (0.0 <= float(v) < float(cfg['range_min'])) for v in values):
        raise ConfigError('~error_code_values must lie in [0, range_min) so that consumers drop them')


def beam_count(cfg):
    """Beams per scan, as hokuyo_node derives it from the angle span."""
    return int(round((float(cfg['angle_max']) - float(cfg['angle_min'])) / float(cfg['angle_increment']))) + 1

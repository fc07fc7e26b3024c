"""The simulator's parameters: one table of Param rows (laser_node.params), as every node's.

Each row carries the name, the default, the unit, the range and a one-line
doc. The simulator node reads its private parameters against SIMULATOR
(laser_node_ros.simulator: a value outside its range refuses the node at
start, naming it; an unknown private parameter is warned about) and its
docstring lists the rows, grouped as GROUPS; the in-process Simulation
checks its overrides with make_config the same way. config/simulator.yaml
repeats every default with comments for people; test/test_simulator.py
fails when it and the table disagree.

The ranges are those a real robot and scanner can have, generously; the
rules that tie parameters together (a sweep fits in its period, the error
codes lie below range_min) are in check_config.

Scanners: by default the TurtleBot's two URG-04LX (the laser_* rows and
the URG-04LX rows of SCANNERS). ~scanners lists any number instead, each
naming a scanner model: a YAML file in config/scanners/ that gives every
MODEL_ROWS row from a datasheet (load_scanner_model checks it with those
rows and rules; urg04lx.yaml holds the table's own defaults).
"""
import math
import os

import yaml

from laser_node import params
from laser_node.combiner import LEFT_TO_BASE, RIGHT_TO_BASE
from laser_node.params import Param

WORLD = [
    Param('world_file', 'thesis_dock.yaml', '',
          "world YAML; a relative path is looked up in the package's config/worlds/"),
    Param('initial_pose', [], 'm, m, rad',
          "[x, y, yaw] in world where the robot starts; [] takes the world file's initial_pose", lengths=(0, 3)),
    Param('robot_radius', 0.178, 'm', 'the body disc (TurtleBot 2): it occludes beams and collides with walls '
          'and boxes', low=0.0, low_open=True, high=5.0),
    Param('self_occlusion', True, '', 'beams crossing the robot body return where they leave it (consumers drop '
          'them by radius)'),
    Param('footprint', [], 'm, m', '[length, width] of a rectangular body centred on base_footprint, length '
          'along x (the industrial robot: [2.0, 1.0]); [] takes the disc of ~robot_radius', low=0.0,
          low_open=True, high=50.0, lengths=(0, 2)),
]
BASE = [
    Param('base_type', 'diff', '', 'diff (Kobuki) or omni (a mecanum base: four wheels, linear.y honoured)',
          choices=('diff', 'omni')),
    Param('wheel_separation', 0.23, 'm', 'wheel track: left to right wheel centres (Kobuki)', low=0.0,
          low_open=True, high=5.0),
    Param('wheel_base', 0.23, 'm', 'omni: front to rear axle; a mecanum wheel turns the base with the lever '
          '(wheel_base + wheel_separation) / 2', low=0.0, low_open=True, high=20.0),
    Param('max_linear_velocity', 0.7, 'm/s', 'top speed (Kobuki)', low=0.0, low_open=True, high=10.0),
    Param('max_lateral_velocity', 0.7, 'm/s', 'omni: top speed sideways (linear.y)', low=0.0, low_open=True,
          high=10.0),
    Param('max_angular_velocity', 3.14, 'rad/s', 'top turn rate (Kobuki: 180 deg/s)', low=0.0, low_open=True,
          high=50.0),
    Param('max_linear_acceleration', 1.0, 'm/s^2', 'the base ramps its speed at most this fast', low=0.0,
          low_open=True, high=100.0),
    Param('max_lateral_acceleration', 1.0, 'm/s^2', 'omni: the base ramps its sideways speed at most this fast',
          low=0.0, low_open=True, high=100.0),
    Param('max_angular_acceleration', 3.5, 'rad/s^2', "the base ramps its turn rate at most this fast (the "
          "turtlebot's velocity smoother uses 3.5)", low=0.0, low_open=True, high=1000.0),
    Param('command_timeout', 0.6, 's', 'the base stops when no command came for this long (kobuki_node)',
          low=0.0, low_open=True, high=60.0),
    Param('actuation_latency', 0.04, 's', 'command receipt to wheel response', low=0.0, high=1.0),
    Param('wheel_dead_band', 0.005, 'm/s', 'a wheel commanded slower than this does not turn (static friction): '
          'a 1 mm correction needs a short burst, not a crawl', low=0.0, high=1.0),
    Param('wheel_slip_sigma', 0.01, 'fraction', "std. dev. of each wheel's ground speed error: odometry "
          'integrates wheel speed, so it drifts (omni: each of the four mecanum wheels)', low=0.0, high=0.5),
    Param('wheel_slip_time_constant', 1.0, 's', 'correlation time of the slip error (slip is not white noise)',
          low=0.0, low_open=True, high=1000.0),
    Param('physics_rate', 200.0, 'Hz', 'base integration step (commands and timeouts also split steps exactly)',
          low=0.0, low_open=True, high=10000.0),
]
# Drawn once per run from ~seed unless given; logged at start, and the node sets them as ~true/... parameters.
ROBOT_AS_BUILT = [
    Param('exact', False, '', 'true: the ideal robot (mountings as told, turning about base_footprint, exact '
          'wheels) for maths tests'),
    Param('mounting_error_max', [0.005, 0.005, 0.01745], 'm, m, rad', "each scanner's true mounting differs "
          'from laser_*_pose by up to this per component (uniform)', low=0.0, high=0.5, lengths=(3,)),
    Param('laser_left_mounting_error', [], 'm, m, rad', "[dx, dy, dyaw] of laser_left's true mounting - the "
          'told one; [] draws it', low=-0.5, high=0.5, lengths=(0, 3)),
    Param('laser_right_mounting_error', [], 'm, m, rad', "[dx, dy, dyaw] of laser_right's true mounting - the "
          'told one; [] draws it', low=-0.5, high=0.5, lengths=(0, 3)),
    Param('turning_centre_max', 0.005, 'm', 'the point the base turns about lies up to this far from '
          'base_footprint, per axis (uniform)', low=0.0, high=0.5),
    Param('turning_centre', [], 'm, m', '[x, y] of that point in base_footprint; [] draws it', low=-1.0, high=1.0,
          lengths=(0, 2)),
    Param('wheel_scale_error_max', 0.01, 'fraction', "each wheel's ground speed / encoder speed - 1 is up to "
          'this (uniform)', low=0.0, high=0.5, high_open=True),
    Param('wheel_scale_errors', [], 'fraction', 'wheel scale errors, [left, right] (diff) or [front_left, '
          'front_right, rear_left, rear_right] (omni); [] draws them', low=-0.5, low_open=True, high=0.5,
          high_open=True, lengths=(0, 2, 4)),
]
ODOMETRY = [
    Param('odom_rate', 50.0, 'Hz', 'odom and its TF (kobuki_node)', low=0.0, low_open=True, high=1000.0),
    Param('odom_frame', 'odom', '', 'frame of odometry'),
    Param('base_frame', 'base_footprint', '', 'frame of the robot'),
    Param('world_frame', 'world', '', 'frame of the world and the ground truth'),
    Param('publish_odom_tf', True, '', 'odom -> base_footprint on TF, as kobuki_node does'),
    Param('publish_world_tf', True, '', 'world -> odom such that world -> base_footprint is the ground truth '
          '(rviz shows everything in world)'),
    Param('ground_truth_rate', 50.0, 'Hz', 'ground_truth/pose, the Vicon stand-in', low=0.0, low_open=True,
          high=1000.0),
    Param('ground_truth_sigma_xy', 0.0003, 'm', 'position noise of ground_truth/pose (sub-millimetre)', low=0.0,
          high=0.1),
    Param('ground_truth_sigma_yaw', 0.0005, 'rad', 'heading noise of ground_truth/pose', low=0.0, high=0.1),
    Param('map_frame', '', '', "a perfect localizer: map_frame -> odom on TF in place of world -> odom, and "
          "world -> map_frame the identity, so map_frame -> base_footprint is the ground truth (the navigation "
          "stand-in, nav_standin, needs map); '' publishes no map"),
]
# The charging contacts a world declares on its docks (world.py: DockContacts); a dock's own window wins.
CONTACTS = [
    Param('contacts_across', 0.004, 'm', 'the contacts mate while base_footprint lies at most this far across '
          'the approach from where they touch', low=0.0, low_open=True, high=1.0),
    Param('contacts_yaw', 0.01745, 'rad', 'and its heading at most this far from the one they touch at',
          low=0.0, low_open=True, high=math.pi),
    Param('contacts_press', [0.002, 0.005], 'm', '[min, max] and it has pressed them this far along the '
          'approach (the springs give; the body is not stopped)', low=0.0, high=1.0, lengths=(2,)),
    Param('battery_state_rate', 5.0, 'Hz', 'battery_state (sensor_msgs/BatteryState, CHARGING while mated, else '
          'DISCHARGING); a world without contacts publishes none', low=0.0, low_open=True, high=1000.0),
]


# key: (required, Param row that checks its value)
SCANNER_KEYS = {
    'name': (True, Param('name', '', '', 'topic <name>/scan, frame <name> unless frame is given')),
    'model': (True, Param('model', '', '', 'scanner model YAML; a relative path is looked up in config/scanners/')),
    'pose': (True, Param('pose', (0.0, 0.0, 0.0), 'm, m, rad', 'mounting in base_footprint as told (TF carries '
                         'it; the true one adds the mounting error)')),
    'frame': (False, Param('frame', '', '', 'frame_id of the scans; default the name')),
    'phase': (False, Param('phase', 0.0, 's', 'start of the first sweep; default drawn in [0, scan_time)',
                           low=0.0, high=10.0)),
    'mounting_error': (False, Param('mounting_error', [], 'm, m, rad', 'true - told mounting; default drawn',
                                    low=-0.5, high=0.5, lengths=(0, 3))),
}


def _with_guesses(unknown, prefix=''):
    """'name (did you mean guess?), ...' of params.unknown_names' answer."""
    return ', '.join('%s%s%s' % (prefix, name, ' (did you mean %s%s?)' % (prefix, guess) if guess else '')
                     for name, guess in unknown)


def _scanner_entry(where, out, error):
    """One checked ~scanners entry: name and model not empty, frame the name unless given."""
    if not out['name'] or not out['model']:
        raise error('%s: name and model must not be empty, got %r' % (where, out))
    out.setdefault('frame', out['name'])
    return out


# Two URG-04LX-UG01 as hokuyo_node publishes them (682 beams).
SCANNERS = [
    Param('laser_left_pose', list(LEFT_TO_BASE), 'm, m, rad', 'laser_left in base_footprint as told (TF carries '
          'it; the true one adds the mounting error)', lengths=(3,)),
    Param('laser_right_pose', list(RIGHT_TO_BASE), 'm, m, rad', 'laser_right in base_footprint as told',
          lengths=(3,)),
    Param('laser_left_frame', 'laser_left', '', 'frame_id of laser_left/scan'),
    Param('laser_right_frame', 'laser_right', '', 'frame_id of laser_right/scan'),
    Param('laser_left_phase', 0.0, 's', 'start of the first laser_left sweep after start-up', low=0.0, high=10.0),
    Param('laser_right_phase', 0.043, 's', 'start of the first laser_right sweep (two free-running scanners are '
          'not synchronised)', low=0.0, high=10.0),
    Param('scan_time', 0.1, 's', 'sweep period (10 Hz)', low=0.0, low_open=True, high=10.0),
    Param('scan_jitter', 0.001, 's', 'std. dev. of each period, below a fifth of ~scan_time: the phase wanders '
          'as on a free-running sensor', low=0.0),
    Param('angle_min', -2.08621, 'rad', 'angle of the first beam', low=-math.pi, high=math.pi, below='angle_max'),
    Param('angle_max', 2.09235, 'rad', 'angle of the last beam, as the driver reports it', low=-math.pi,
          high=math.pi),
    Param('angle_increment', 0.00613592, 'rad', 'angle between beams (360 deg / 1024)', low=0.0001,
          high=math.pi),
    Param('time_increment', 9.765625e-05, 's', 'time between beams (0.1 s / 1024); beam i is taken at stamp + '
          'i * time_increment, and a sweep must fit in ~scan_time', low=0.0, high=1.0),
    Param('range_min', 0.02, 'm', 'shortest range reported', low=0.0, below='range_max'),
    Param('range_max', 5.6, 'm', 'longest range reported', low=0.0, low_open=True, high=1000.0),
    Param('range_resolution', 0.001, 'm', 'ranges are quantised to this (millimetres)', low=0.0, low_open=True,
          high=1.0),
    Param('range_noise', True, '', 'false: exact ranges (still quantised)'),
    Param('noise_sigma_near', 0.01, 'm', 'range std. dev. up to ~noise_near_limit (the datasheet\'s +-30 mm read '
          'as 3 sigma; 0.03 reads it as 1 sigma)', low=0.0, high=1.0),
    Param('noise_fraction_far', 0.01, 'fraction', 'range std. dev. / range beyond ~noise_near_limit (the '
          "datasheet's +-3 % read as 3 sigma; 0.03 reads it as 1 sigma)", low=0.0, high=0.5),
    Param('noise_near_limit', 1.0, 'm', 'where the noise changes from fixed to proportional', low=0.0,
          low_open=True, high=1000.0),
    Param('error_codes', False, '', 'false: no return is +inf (hokuyo_node 1.7.8); true: raw SCIP codes below '
          'range_min (older hokuyo_node, urg_node)'),
    Param('error_code_values', [0.0, 0.007, 0.006, 0.015], 'm', 'codes drawn for a beam with no return, each in '
          '[0, ~range_min) so that consumers drop them', low=0.0),
    Param('error_code_weights', [12699.0, 436.0, 143.0, 62.0], '', 'relative frequency of each code (counts in '
          'a real URG-04LX bag), one per ~error_code_values', low=0.0),
]
TIME = [
    Param('publish_clock', False, '', "publish /clock and run on the simulator's own clock (every node needs "
          '/use_sim_time: simulator.launch sets it)'),
    Param('speed_factor', 1.0, '', 'with ~publish_clock: simulated seconds per wall second while the machine '
          'keeps up (it slows down rather than skip)', low=0.0, low_open=True, high=1000.0),
    Param('clock_rate', 100.0, 'Hz', 'with ~publish_clock: /clock messages per simulated second (each costs '
          "every sim-time node a callback; 10 ms is finer than any node's period)", low=0.0, low_open=True,
          high=10000.0),
    Param('seed', -1, '', 'random seed of the noise and of the robot as built; -1 draws one', low=0, also=(-1,)),
    Param('synchronous_publish', True, '', 'rospy publishers write from the loop, not from a send thread per '
          'subscriber: less CPU; a subscriber that stops reading for seconds then stalls the simulator'),
]
SCANNER_LIST = [
    params.MappingListParam('scanners', [], '', "the robot's scanners, any number: name (topic <name>/scan), model "
                            '(a file of config/scanners/), pose [m, m, rad] as told, frame (default the name), '
                            'phase [s] (default drawn), mounting_error [m, m, rad] (default drawn); [] is the '
                            'TurtleBot: laser_left and laser_right with the laser_*/URG-04LX rows below',
                            SCANNER_KEYS, _scanner_entry, unique_why=' (its topic is /<name>/scan)'),
]
# (heading, rows): the table in the order the node docstring and config/simulator.yaml give it.
GROUPS = [('World and body', WORLD), ('Base (Kobuki; with base_type omni a mecanum base)', BASE),
          ('The robot as built, not as told (drawn once per run from ~seed unless given; logged at start and set '
           'as ~true/<scanner>_pose for each scanner, ~true/turning_centre, ~true/wheel_scale_errors)',
           ROBOT_AS_BUILT),
          ('Odometry, ground truth, TF', ODOMETRY),
          ('Charging contacts of the docks (a world file declares them)', CONTACTS),
          ('Scanners of any model, any number (the industrial robot)', SCANNER_LIST),
          ('Scanners (URG-04LX-UG01 under hokuyo_node)', SCANNERS),
          ('Time', TIME)]
SIMULATOR = [row for _, rows in GROUPS for row in rows]
DEFAULTS = {row.name: row.default for row in SIMULATOR}


class ConfigError(params.ParameterError):
    """A simulator parameter value is out of range or of the wrong kind."""


def make_config(overrides=None):
    """{name: value} of every row: the defaults updated with `overrides`, checked.

    A name no row declares is refused (in-process callers have no excuse for
    a misspelling; the node warns about its unknown private parameters
    before it gets here).
    """
    overrides = dict(overrides or {})
    unknown = params.unknown_names(sorted(overrides), DEFAULTS)
    if unknown:
        raise ConfigError('unknown simulator parameters: %s' % _with_guesses(unknown, '~'))
    cfg = params.check_values(SIMULATOR, overrides, ConfigError)
    check_config(cfg)
    return cfg


def check_config(cfg):
    """Raise ConfigError naming the parameters of the first rule between rows that `cfg` breaks."""
    check_scanner_rules(cfg)
    press_min, press_max = cfg['contacts_press']
    if not press_min < press_max:
        raise ConfigError('~contacts_press (%r m) must be [min, max] with min < max' % (cfg['contacts_press'],))
    if cfg['map_frame'] and cfg['map_frame'] in (cfg['world_frame'], cfg['odom_frame'], cfg['base_frame']):
        raise ConfigError('~map_frame (%r) must differ from ~world_frame, ~odom_frame and ~base_frame (%r, %r, %r)'
                          % (cfg['map_frame'], cfg['world_frame'], cfg['odom_frame'], cfg['base_frame']))
    wheels = 4 if cfg['base_type'] == 'omni' else 2
    if len(cfg['wheel_scale_errors']) not in (0, wheels):
        raise ConfigError('~wheel_scale_errors (%r) must give %d numbers for a %s base, or [] to draw them'
                          % (cfg['wheel_scale_errors'], wheels, cfg['base_type']))


def check_scanner_rules(cfg):
    """Raise ConfigError for the first rule between a scanner's rows (the table's or a model's) `cfg` breaks."""
    if not float(cfg['scan_jitter']) * 5.0 < float(cfg['scan_time']):
        raise ConfigError('~scan_jitter (%r s) must be below a fifth of ~scan_time (%r s): a sweep period is '
                          'never negative' % (cfg['scan_jitter'], cfg['scan_time']))
    sweep = (beam_count(cfg) - 1) * float(cfg['time_increment'])
    if sweep >= float(cfg['scan_time']):
        raise ConfigError('a sweep (%d beams x ~time_increment %r s = %.4f s) must fit in ~scan_time (%r s)'
                          % (beam_count(cfg), cfg['time_increment'], sweep, cfg['scan_time']))
    values, weights = cfg['error_code_values'], cfg['error_code_weights']
    if not values or len(values) != len(weights) or sum(weights) <= 0:
        raise ConfigError('~error_code_values (%r) and ~error_code_weights (%r) must be lists of one length, '
                          'not empty, with a positive sum of weights' % (values, weights))
    if not all(v < cfg['range_min'] for v in values):
        raise ConfigError('~error_code_values (%r m) must each lie in [0, ~range_min) (%r m) so that consumers '
                          'drop them' % (values, cfg['range_min']))


# The rows of SCANNERS a scanner model file (config/scanners/*.yaml) gives, and the key it may add.
MODEL_ROWS = [row for row in SCANNERS if row.name not in ('laser_left_pose', 'laser_right_pose',
                                                          'laser_left_frame', 'laser_right_frame',
                                                          'laser_left_phase', 'laser_right_phase', 'range_noise')]
_MODEL_TEXT_KEYS = {'description'}


def resolve_scanner_model(model, scanners_dir=None):
    """Absolute path of scanner model `model`: as given if absolute, else under config/scanners/."""
    path = os.path.expanduser(model)
    if os.path.isabs(path):
        return path
    if scanners_dir is None:
        from laser_node.pipeline import config_dir
        scanners_dir = os.path.join(config_dir(), 'scanners')
    return os.path.join(scanners_dir, path)


def load_scanner_model(model, scanners_dir=None):
    """{row name: value} of a scanner model YAML (every MODEL_ROWS name), checked; ConfigError says what is wrong."""
    path = resolve_scanner_model(model, scanners_dir)
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError('scanner model %r: cannot read %s (%s); the models are in config/scanners/'
                          % (model, path, exc))
    names = [row.name for row in MODEL_ROWS]
    if not isinstance(data, dict):
        raise ConfigError('scanner model %s must be a mapping of %s' % (path, ', '.join(names)))
    unknown = params.unknown_names(sorted(set(data) - _MODEL_TEXT_KEYS), names)
    missing = [name for name in names if name not in data]
    if unknown or missing:
        raise ConfigError('scanner model %s: %s' % (path, '; '.join(
            (['unknown keys %s' % _with_guesses(unknown)] if unknown else [])
            + (['missing %s' % ', '.join(missing)] if missing else []))))
    try:
        values = params.check_values(MODEL_ROWS, {name: data[name] for name in names}, ConfigError)
        check_scanner_rules(values)
    except ConfigError as exc:
        raise ConfigError('scanner model %s: %s' % (path, exc))
    return values


def beam_count(cfg):
    """Beams per scan, as hokuyo_node derives it from the angle span."""
    return int(round((float(cfg['angle_max']) - float(cfg['angle_min'])) / float(cfg['angle_increment']))) + 1

"""Bad input without a ROS master: scan, cloud and parameter checks, the runner's refusals, run.sh.

The nodes' side (alive, still processing, logging once, no motion) is
bad_input_check.py under rostest; these are the pure checks it relies on.
"""
import math
import subprocess
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from sensor_msgs.msg import PointField
from std_msgs.msg import Header

from laser_node import cloud, files, scan
from laser_node.params import ParameterError, check_values, unknown_names
from laser_node.pipeline import flatten
from rostest_util import PACKAGE_ROOT, ros_env

CONFIG = PACKAGE_ROOT / 'config'


def urg_scan(**fields):
    """An URG-04LX scan as hokuyo_node publishes it, with `fields` replaced."""
    values = dict(angle_min=-2.08621, angle_max=2.09235, angle_increment=0.00613592, range_min=0.02,
                  range_max=5.6, ranges=[1.0] * 682)
    values.update(fields)
    return SimpleNamespace(**values)


# ------------------------------------------------------------------ LaserScan (laser_node.scan.check_scan)
def test_a_good_scan_passes_and_a_reversed_one_too():
    assert scan.check_scan(urg_scan()) is None
    assert scan.check_scan(urg_scan(angle_min=2.09235, angle_max=-2.08621, angle_increment=-0.00613592)) is None


@pytest.mark.parametrize('fields, words', [
    (dict(angle_min=math.nan), 'angle_min is nan'),
    (dict(angle_max=math.inf), 'angle_max is inf'),
    (dict(angle_max=-math.inf), 'angle_max is -inf'),
    (dict(angle_increment=math.nan), 'angle_increment is nan'),
    (dict(angle_increment=0.0), 'angle_increment is 0'),
    (dict(angle_increment=-0.00613592), 'does not step from angle_min'),
    (dict(angle_increment=1e-300), 'gives'),              # a span of 1e300 beams
    (dict(range_min=math.nan), 'range_min is nan'),
    (dict(range_max=math.nan), 'not below range_max'),
    (dict(range_min=6.0), 'not below range_max'),
    (dict(ranges=[1.0] * 500), 'has 500 ranges'),
    (dict(ranges=[]), 'no ranges'),
])
def test_a_bad_scan_is_named_never_raised(fields, words):
    problem = scan.check_scan(urg_scan(**fields))
    assert problem is not None and words in problem, problem


# ------------------------------------------------------------------ PointCloud2 (laser_node.cloud)
def labelled_cloud():
    return cloud.points_to_cloud(np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]), Header(frame_id='base_footprint'),
                                 scanner=np.array([0, 1, 1]))


def field(msg, name):
    return next(f for f in msg.fields if f.name == name)


def test_a_good_labelled_cloud_reads_back():
    msg = labelled_cloud()
    assert cloud.cloud_to_points(msg).shape == (3, 3)
    assert cloud.cloud_scanners(msg) == {0, 1}


@pytest.mark.parametrize('spoil, reader, words', [
    (lambda m: setattr(field(m, 'x'), 'datatype', 42), cloud.cloud_to_points, 'datatype 42'),
    (lambda m: setattr(field(m, 'y'), 'offset', 14), cloud.cloud_to_points, 'does not fit'),
    (lambda m: setattr(m, 'data', m.data[:20]), cloud.cloud_to_points, 'bytes of data'),
    (lambda m: setattr(field(m, 'scanner'), 'datatype', 0), cloud.cloud_scanners, 'datatype 0'),
    (lambda m: setattr(field(m, 'scanner'), 'datatype', PointField.FLOAT32), cloud.cloud_scanners, 'integer'),
    (lambda m: setattr(field(m, 'scanner'), 'offset', 200), cloud.cloud_scanners, 'does not fit'),
    (lambda m: setattr(m, 'data', m.data[:20]), cloud.cloud_scanners, 'bytes of data'),
])
def test_a_bad_cloud_raises_value_error_saying_what(spoil, reader, words):
    msg = labelled_cloud()
    spoil(msg)
    with pytest.raises(ValueError, match=words):
        reader(msg)


# ------------------------------------------------------------------ transform.txt
def test_a_mirrored_or_absurd_transform_is_never_written(tmp_path):
    path = tmp_path / 'transform.txt'
    path.write_text('the user made this\n')
    for m in (np.diag([1.0, -1.0, 1.0, 1.0]), np.array([[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])):
        with pytest.raises(ValueError):
            files.write_transform(str(path), m)
    assert path.read_text() == 'the user made this\n'


# ------------------------------------------------------------------ parameter tables and ranges
def node_tables():
    from laser_node import pipeline
    from laser_node.sim.config import SIMULATOR
    return {'scan_combiner.yaml': pipeline.SCAN_COMBINER, 'aligner.yaml': pipeline.ALIGNER,
            'calibration.yaml': pipeline.CALIBRATION, 'controller.yaml': pipeline.controller_table('precise'),
            'controller_thesis.yaml': pipeline.controller_table('thesis'), 'simulator.yaml': SIMULATOR}


@pytest.mark.parametrize('yaml_name', ['scan_combiner.yaml', 'aligner.yaml', 'calibration.yaml', 'controller.yaml',
                                       'controller_thesis.yaml', 'simulator.yaml'])
def test_every_yaml_key_is_a_known_parameter_inside_its_range(yaml_name):
    rows = node_tables()[yaml_name]
    values = flatten(yaml.safe_load((CONFIG / yaml_name).read_text()))
    assert unknown_names(values, [r.name for r in rows]) == []
    check_values(rows, values)   # raises ParameterError naming the first value out of range


@pytest.mark.parametrize('yaml_name', ['scan_combiner.yaml', 'aligner.yaml', 'calibration.yaml', 'controller.yaml',
                                       'simulator.yaml'])
def test_every_yaml_comment_states_the_range_of_the_table(yaml_name):
    rows = {r.name.rsplit('/', 1)[-1]: r for r in node_tables()[yaml_name]}
    for line in (CONFIG / yaml_name).read_text().splitlines():
        key = line.split(':', 1)[0].strip()
        row = rows.get(key)
        if line.lstrip().startswith('#') or row is None or row.range_text() in ('any', 'numbers'):
            continue
        if isinstance(row.default, (str, bool)) and row.choices is None:
            continue
        assert '(%s)' % row.range_text() in line, (line, row.range_text())


def test_the_precise_yaml_and_the_core_defaults_agree():
    """rosrun (no YAML loaded) and roslaunch (YAML loaded) run the same precise profile."""
    from laser_node.controller import PreciseParams
    from laser_node.params import table
    # A pose is a tuple in the code, a list in YAML.
    defaults = {r.name: list(r.default) if isinstance(r.default, tuple) else r.default
                for r in table(PreciseParams)}
    precise = yaml.safe_load((CONFIG / 'controller.yaml').read_text())
    assert {k: v for k, v in precise.items() if k in defaults} == {k: defaults[k] for k in precise if k in defaults}


def test_the_thesis_profile_selects_the_thesis_values_as_defaults():
    from laser_node import pipeline
    thesis = {r.name: r.default for r in pipeline.controller_table('thesis')}
    assert thesis['profile'] == 'thesis' and thesis['fitness_threshold'] == 0.01
    assert check_values(pipeline.controller_table('thesis'), {})['fitness_threshold'] == 0.01


def refusal(rows, values):
    with pytest.raises(ParameterError) as err:
        check_values(rows, values)
    return str(err.value)


@pytest.mark.parametrize('node, values, words', [
    ('controller.yaml', {'rate': 0.0}, ['~rate', '> 0.0', '0.0']),
    ('controller.yaml', {'rate': -5.0}, ['~rate', '> 0.0', '-5.0']),
    ('controller.yaml', {'profile': 'fast'}, ['~profile', "'precise'", "'thesis'", "'fast'"]),
    ('controller.yaml', {'fitness_threshold': -0.01}, ['~fitness_threshold', '> 0.0']),
    ('controller.yaml', {'min_angular_speed': 1.0}, ['~min_angular_speed', '~max_angular_speed']),
    ('scan_combiner.yaml', {'crop_radius': -1.0}, ['~crop_radius', '> 0.0', '-1.0']),
    ('scan_combiner.yaml', {'self_filter_radius': 3.0}, ['~self_filter_radius', '~crop_radius', '3.0', '2.0']),
    ('scan_combiner.yaml', {'pair_slop': -0.1}, ['~pair_slop']),
    ('aligner.yaml', {'min_inlier_fraction': 2.0}, ['~min_inlier_fraction', '<= 1.0', '2.0']),
    ('aligner.yaml', {'lost_fitness': -1.0}, ['~lost_fitness']),
    ('aligner.yaml', {'icp/max_correspondence_distance': 0.0}, ['~icp/max_correspondence_distance']),
    ('aligner.yaml', {'icp_refine/metric': 'point_to_plane'}, ['~icp_refine/metric', 'point_to_line']),
    ('calibration.yaml', {'cycles': -1}, ['~cycles', '>= 2']),
    ('calibration.yaml', {'cycles': 1}, ['~cycles', '1 can never succeed']),
    ('calibration.yaml', {'max_rms': -0.01}, ['~max_rms']),
    ('calibration.yaml', {'initial_translation': [0.1]}, ['~initial_translation', '0 or 2 numbers']),
    ('calibration.yaml', {'self_filter_radius': 0.9}, ['~self_filter_radius', '~reference_radius']),
    ('calibration.yaml', {'icp_coarse/coarse_distances': [0.2, -0.1]}, ['~icp_coarse/coarse_distances']),
])
def test_a_value_outside_its_range_is_refused_naming_parameter_range_and_value(node, values, words):
    message = refusal(node_tables()[node], values)
    for w in words:
        assert w in message, message


def test_cycles_zero_and_two_are_accepted():
    rows = node_tables()['calibration.yaml']
    assert check_values(rows, {'cycles': 0})['cycles'] == 0
    assert check_values(rows, {'cycles': 2})['cycles'] == 2


def test_a_misspelt_parameter_gets_the_nearest_known_name():
    rows = node_tables()['scan_combiner.yaml']
    assert unknown_names(['crop_raduis', 'crop_radius', 'colour'], [r.name for r in rows]) == [
        ('crop_raduis', 'crop_radius'), ('colour', None)]


# ------------------------------------------------------------------ experiments runner: one line, no traceback
@pytest.mark.parametrize('args, words', [
    (['--world', '/nowhere/world.yaml'], ['--world', '/nowhere/world.yaml', 'does not exist', 'thesis_dock.yaml']),
    (['--world', '{bad}'], ['--world']),
    (['--config', '/nowhere/experiments.yaml'], ['--config', '/nowhere/experiments.yaml']),
    (['--config', '{bad_yaml}'], ['--config', 'not valid YAML']),
    (['--config', '{no_trials}'], ['--config', 'trials']),
    (['--config', '{one_cycle}'], ['calibration_cycles', '>= 2']),
    (['--out', '{file}/out'], ['--out', 'choose a folder']),
    (['--replay', '/nowhere/run.bag'], ['--replay', '/nowhere/run.bag', 'no such bag']),
])
def test_the_runner_refuses_bad_arguments_in_one_line(tmp_path, capsys, args, words):
    from laser_node_ros import experiments
    (tmp_path / 'bad.yaml').write_text('walls: [[0, 0]\n')
    (tmp_path / 'bad_yaml.yaml').write_text('families: {near: [\n')
    good = yaml.safe_load((CONFIG / 'experiments.yaml').read_text())
    (tmp_path / 'no_trials.yaml').write_text(yaml.safe_dump({k: v for k, v in good.items() if k != 'trials'}))
    (tmp_path / 'one_cycle.yaml').write_text(yaml.safe_dump(dict(good, calibration_cycles=1)))
    (tmp_path / 'file').write_text('a file, not a folder\n')
    args = [a.format(bad=tmp_path / 'bad.yaml', bad_yaml=tmp_path / 'bad_yaml.yaml', file=tmp_path / 'file',
                     no_trials=tmp_path / 'no_trials.yaml', one_cycle=tmp_path / 'one_cycle.yaml') for a in args]
    if '--out' not in args:
        args += ['--out', str(tmp_path / 'out')]
    status = experiments.run(experiments.parse(args))
    err = capsys.readouterr().err
    assert status == 2, err
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err, err
    for w in words:
        assert w in err, err


# ------------------------------------------------------------------ run.sh
def test_run_sh_shell_passes_help_to_the_command_not_to_the_setup_script():
    out = subprocess.run([str(PACKAGE_ROOT / 'run.sh'), 'shell', '/usr/bin/python3', '-c',
                          'import sys; print(sys.argv[1:])', '--help'], env=ros_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True, timeout=60)
    assert out.returncode == 0, out.stdout
    assert out.stdout.strip().splitlines()[-1] == "['--help']", out.stdout

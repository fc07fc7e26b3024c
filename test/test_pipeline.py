"""The assembly layer (laser_node.pipeline): one table per node, checked against every place that shows it.

And the scan pairing both the node and the in-process loop run (laser_node.pairing).
"""
import ast
import math
import re
from types import SimpleNamespace

import pytest
import yaml

from laser_node import pipeline
from laser_node.docking import DockingParams
from laser_node.health import ControllerHealthParams
from laser_node.pairing import ScanPairing
from laser_node.params import ParameterError
from rostest_util import PACKAGE_ROOT

CONFIG = PACKAGE_ROOT / 'config'
NODE_MODULES = {'scan_combiner': 'scan_combiner', 'aligner': 'aligner', 'controller': 'controller',
                'laser_calibration': 'calibration'}


def scan(stamp, **fields):
    values = dict(angle_min=-2.08621, angle_max=2.09235, angle_increment=0.00613592, range_min=0.02,
                  range_max=5.6, ranges=[1.0] * 682, stamp=stamp)
    values.update(fields)
    return SimpleNamespace(**values)


# ---------------------------------------------------------------- pairing
def test_scans_pair_with_the_nearest_partner_within_the_slop():
    pairing = ScanPairing(pair_slop=0.06, single_timeout=0.15)
    assert pairing.add('left', scan(1.00), 1.00, 1.01) == []
    assert pairing.add('left', scan(1.10), 1.10, 1.11) == []
    out = pairing.add('right', scan(1.08), 1.08, 1.12)
    assert [(r.left.stamp, r.right.stamp, r.stamp) for r in out] == [(1.10, 1.08, 1.10)]
    # The older left scan never found a partner: flushed alone it would be older than the pair, so dropped.
    assert pairing.flush(2.0) == []


def test_a_scan_without_partner_goes_alone_after_the_timeout_and_the_gap_is_said_once():
    pairing = ScanPairing(pair_slop=0.06, single_timeout=0.15)
    pairing.add('left', scan(1.0), 1.0, 1.0)
    assert pairing.flush(1.1) == []          # still waiting
    out = pairing.flush(1.2)
    assert [(r.left.stamp, r.right) for r in out] == [(1.0, None)]
    pairing.add('left', scan(1.1), 1.1, 1.3)
    pairing.flush(1.5)
    assert pairing.take_notices() == [('missing', 'right', 'left')]
    assert pairing.add('right', scan(1.52), 1.52, 1.53) == []
    assert pairing.take_notices() == [('back', 'right')]
    assert [r.stamp for r in pairing.add('left', scan(1.55), 1.55, 1.56)] == [1.55]


def test_while_a_scanner_is_dead_the_others_scans_go_on_alone_at_its_rate():
    pairing = ScanPairing(pair_slop=0.06, single_timeout=0.15)
    out = []
    for k in range(20):   # laser_left at 10 Hz, laser_right silent; flushed at 50 Hz as the node does
        t = 1.0 + 0.1 * k
        out += pairing.add('left', scan(t), t, t + 0.02)
        for j in range(5):
            out += pairing.flush(t + 0.02 + 0.02 * j)
    assert len(out) >= 17 and all(r.right is None for r in out)
    assert [r.stamp for r in out] == sorted(r.stamp for r in out)
    assert pairing.take_notices() == [('missing', 'right', 'left')]


def test_a_scanner_that_dies_is_known_when_its_next_scan_is_overdue_not_a_wait_later():
    pairing = ScanPairing(pair_slop=0.06, single_timeout=0.15)
    pairing.add('left', scan(1.0), 1.0, 1.01)
    assert len(pairing.add('right', scan(1.01), 1.01, 1.02)) == 1   # the last pair; laser_right then dies
    pairing.add('left', scan(1.1), 1.1, 1.11)
    assert pairing.flush(1.16) == []          # laser_right 0.14 s silent: not yet overdue
    out = pairing.flush(1.18)                 # 0.16 s: overdue, 0.07 s after the left scan came (not 0.15)
    assert [(r.left.stamp, r.right) for r in out] == [(1.1, None)]
    assert pairing.take_notices() == [('missing', 'right', 'left')]
    # While it is dead, each left scan goes at the next flush, not single_timeout after it came.
    pairing.add('left', scan(1.2), 1.2, 1.21)
    assert [r.stamp for r in pairing.flush(1.22)] == [1.2]


def test_a_refused_scan_leaves_its_partner_alone_at_once():
    pairing = ScanPairing(pair_slop=0.06, single_timeout=0.15)
    pairing.add('left', scan(1.0, angle_min=math.nan), 1.0, 1.0)
    out = pairing.add('right', scan(1.02), 1.02, 1.03)
    assert [(r.left, r.right.stamp) for r in out] == [(None, 1.02)]
    assert pairing.take_notices() == [('refused', 'left', 'scan angle_min is nan')]


def test_pairs_further_apart_than_the_slop_are_not_made():
    pairing = ScanPairing(pair_slop=0.06, single_timeout=0.15)
    pairing.add('left', scan(1.0), 1.0, 1.0)
    assert pairing.add('right', scan(1.07), 1.07, 1.08) == []


# ---------------------------------------------------------------- tables and values
@pytest.mark.parametrize('node, profile', [(n, None) for n in pipeline.NODES] + [('controller', 'thesis')])
def test_node_values_are_the_yaml_roslaunch_loads(node, profile):
    values = pipeline.node_values(node, profile=profile)
    yaml_name = pipeline.NODE_YAML.get(node, pipeline.controller_yaml(profile))
    for name, value in pipeline.flatten(yaml.safe_load((CONFIG / yaml_name).read_text())).items():
        assert values[name] == (tuple(value) if isinstance(values[name], tuple) else value), name


def code_defaults(node, profile):
    """{name: default} of `node`'s rows as the code declares them (Param rows, params dataclasses), no YAML read."""
    from laser_node.controller import REGULATORS
    from laser_node.params import table
    rows = (pipeline.CONTROLLER_NODE + table(DockingParams) + table(ControllerHealthParams)
            + table(REGULATORS[profile].params_class) if node == 'controller' else pipeline.node_table(node))
    defaults = {r.name: r.default for r in rows}
    if node == 'controller':
        defaults['profile'] = profile
    return defaults


@pytest.mark.parametrize('node, profile', [(n, 'precise') for n in pipeline.NODES] + [('controller', 'thesis')])
def test_every_yaml_value_is_the_table_default(node, profile):
    """rosrun (no YAML) and roslaunch (its YAML) start a node alike: the default is written once, in the code."""
    defaults = code_defaults(node, profile)
    yaml_name = pipeline.NODE_YAML.get(node, pipeline.CONTROLLER_PROFILES[profile])
    for name, value in pipeline.flatten(yaml.safe_load((CONFIG / yaml_name).read_text())).items():
        default = defaults[name]
        assert value == (list(default) if isinstance(default, tuple) else default), \
            '%s: %s says %r, the table %r' % (name, yaml_name, value, default)


def test_a_table_refuses_a_name_declared_twice():
    from laser_node.params import Param, node_rows
    with pytest.raises(ValueError, match=r'controller declares ~max_docking_time twice'):
        node_rows('controller', [Param('max_docking_time', 240.0, 's')], [Param('max_docking_time', 180.0, 's')])
    assert [r.name for r in node_rows('controller', [Param('a', 1.0)], [Param('b', 2.0)])] == ['a', 'b']


@pytest.mark.parametrize('node', pipeline.NODES)
def test_no_node_declares_a_name_twice(node):
    names = [r.name for r in pipeline.node_table(node)]
    assert len(names) == len(set(names))


def test_the_thesis_profile_changes_the_gates_of_both_aligner_and_controller():
    assert pipeline.node_values('aligner', profile='thesis')['lost_fitness'] == 0.01
    assert pipeline.node_values('controller', profile='thesis')['fitness_threshold'] == 0.01
    assert pipeline.node_values('aligner')['lost_fitness'] == 0.0004
    with pytest.raises(ParameterError, match="'precise', 'thesis'"):
        pipeline.node_values('controller', profile='fast')


def test_an_override_no_row_declares_is_refused():
    with pytest.raises(ParameterError, match='~crop_raduis'):
        pipeline.node_values('scan_combiner', {'crop_raduis': 1.0})


def test_a_grid_of_any_length_is_a_value_not_a_pose():
    values = pipeline.node_values('aligner', {'hypothesis_x': [0.0, 0.3, 0.6, 0.9, 1.2]})
    assert len(pipeline.make_aligner(values, [[0, 0], [1, 0], [0, 1]]).params.hypothesis_x) == 5
    assert pipeline.node_values('laser_calibration', {'initial_yaw_hypotheses': [0.0]})['initial_yaw_hypotheses'] == [0.0]


# ---------------------------------------------------------------- documentation
def source_docstring(node):
    path = PACKAGE_ROOT / 'src' / 'laser_node_ros' / (NODE_MODULES[node] + '.py')
    return ast.get_docstring(ast.parse(path.read_text()))


@pytest.mark.parametrize('node', pipeline.NODES)
def test_the_node_docstring_lists_its_table_and_names_nothing_else(node):
    import importlib
    module = importlib.import_module('laser_node_ros.' + NODE_MODULES[node])
    for row in pipeline.node_table(node):
        line = next((l for l in module.__doc__.splitlines() if l.strip().startswith('~%s (' % row.name)), None)
        assert line is not None, '~%s missing from the %s docstring' % (row.name, node)
        assert repr(list(row.default) if isinstance(row.default, tuple) else row.default) in line, line
    # Hand-written text names parameters the table knows (a renamed one leaves no stale name behind).
    known = {r.name for r in pipeline.node_table(node)} | {'state', 'set_reference', 'dock', 'undock', 'teach',
                                                          'list_docks', 'remove_dock', 'markers'}  # topics, services, actions
    for name in re.findall(r'~([a-z_]+(?:/[a-z_]+)?)', source_docstring(node)):
        assert name in known or name.rstrip('/') + '/' in {k[:len(name) + 1] for k in known}, \
            '%s docstring names ~%s, which is no parameter of it' % (node, name)


def readme_parameter_rows():
    """(name, default text) of every README table row that starts with a `~parameter`."""
    out = []
    for line in (PACKAGE_ROOT / 'README.md').read_text().splitlines():
        m = re.match(r'\| `~([a-z_/]+)`(?:, `~[a-z_/]+`)* \| ([^|]+) \|', line)
        if m:
            out.append((m.group(1), m.group(2).strip()))
    return out


def test_every_parameter_the_readme_names_exists():
    from laser_node.sim.config import SIMULATOR
    known = {r.name for node in pipeline.NODES for r in pipeline.node_table(node)}
    from laser_node.sim.navigation import NAV_STANDIN
    known |= {r.name for r in SIMULATOR + NAV_STANDIN} | {'set_pose', 'laser_left_enabled', 'laser_right_enabled', 'state',
                                           'world_markers', 'applied_command'}
    prose = {'crop_raduis', 'name'}  # its example of a misspelling; `~name` for any parameter
    text = (PACKAGE_ROOT / 'README.md').read_text()
    for name in set(re.findall(r'`~([a-z_]+)', text)):
        assert (name in known or name in prose or any(k.startswith(name + '/') for k in known)
                or name == 'true'), 'README names ~%s, which no node has' % name


def test_the_readme_parameter_tables_show_the_table_defaults():
    rows = {r.name: r for node in pipeline.NODES for r in pipeline.node_table(node)}
    assert readme_parameter_rows(), 'the README lost its parameter tables'
    for name, shown in readme_parameter_rows():
        default = rows[name].default
        first = shown.split(',')[0].split(' ')[0].strip('`') if not isinstance(default, (list, tuple)) else shown
        if isinstance(default, (list, tuple)):
            assert str(list(default)).replace(' ', '') in shown.replace(' ', '').replace('`', ''), (name, shown)
        elif isinstance(default, str):
            continue
        else:
            assert float(first) == pytest.approx(float(default)), (name, shown, default)


def test_the_parameter_reference_is_generated_from_the_tables():
    written = (PACKAGE_ROOT / 'doc' / 'parameters.md').read_text()
    assert written == pipeline.parameter_reference(), (
        'doc/parameters.md is stale: ./run.sh shell /usr/bin/python3 -m laser_node.pipeline > doc/parameters.md')


@pytest.mark.parametrize('package', ['laser_node', 'laser_node/sim', 'laser_node_ros'])
def test_each_package_docstring_says_what_every_module_of_it_is_for(package):
    """A newcomer reads the package's docstring first: each module (and subpackage) on a line of its own."""
    folder = PACKAGE_ROOT / 'src' / package
    doc = ast.get_docstring(ast.parse((folder / '__init__.py').read_text()))
    listed = {line.split()[0] for line in doc.splitlines() if line.startswith('  ') and line.split()}
    modules = {p.stem for p in folder.glob('*.py') if p.stem != '__init__'}
    modules |= {p.name for p in folder.iterdir() if (p / '__init__.py').exists()}
    assert modules <= listed, '%s/__init__.py does not list %s' % (package, sorted(modules - listed))
    assert listed <= modules, '%s/__init__.py lists modules that do not exist: %s' % (package, sorted(listed - modules))

"""Launch files: roslaunch's own check, and what each branch starts (no master needed)."""
import json
import textwrap

import pytest

from rostest_util import PACKAGE_ROOT, RosPython, ros_env

pytestmark = pytest.mark.ros  # conftest.py: the test tiers

LAUNCH = PACKAGE_ROOT / 'launch'
# Packages the robot branch names but Debian does not ship: {package: executable or None}.
STAND_INS = {'hokuyo_node': 'hokuyo_node', 'urg_node': 'urg_node', 'turtlebot_bringup': None,
             'kobuki_node': None, 'nodelet': 'nodelet', 'cob_sick_s300': 'cob_sick_s300',
             'sick_safetyscanners': 'sick_safetyscanners_node', 'sick_scan_xd': 'sick_generic_caller'}
# kobuki_node's launch/minimal.launch as upstream writes it (yujinrobot/kobuki, ROS 1): the nodes and the
# remap drivers.launch relies on (the diagnostic aggregator left out).
KOBUKI_MINIMAL = '''<launch>
  <node pkg="nodelet" type="nodelet" name="mobile_base_nodelet_manager" args="manager"/>
  <node pkg="nodelet" type="nodelet" name="mobile_base" args="load kobuki_node/KobukiNodelet mobile_base_nodelet_manager">
    <remap from="mobile_base/odom" to="odom"/>
    <remap from="mobile_base/joint_states" to="joint_states"/>
  </node>
</launch>
'''


@pytest.fixture(scope='module')
def driver_stand_ins(tmp_path_factory):
    """Empty stand-ins of the packages in STAND_INS, for roslaunch's check (no driver runs)."""
    root = tmp_path_factory.mktemp('stand_ins')
    for name, executable in STAND_INS.items():
        (root / name / 'launch').mkdir(parents=True)
        depends = '<exec_depend>nodelet</exec_depend>' if name == 'kobuki_node' else ''
        (root / name / 'package.xml').write_text(textwrap.dedent('''\
            <?xml version="1.0"?>
            <package format="2"><name>%s</name><version>0.0.0</version><description>stand-in</description>
            <maintainer email="stand-in@example.com">stand-in</maintainer><license>BSD</license>
            <buildtool_depend>catkin</buildtool_depend>%s</package>''' % (name, depends)))
        if executable:
            exe = root / name / executable
            exe.write_text('#!/bin/sh\nexit 1\n')
            exe.chmod(0o755)
    (root / 'turtlebot_bringup' / 'launch' / 'minimal.launch').write_text('<launch/>\n')
    (root / 'kobuki_node' / 'launch' / 'minimal.launch').write_text(KOBUKI_MINIMAL)
    return root


_interpreters = {}   # stand-ins folder (or None): the RosPython that sees those packages


@pytest.fixture(scope='module', autouse=True)
def stop_interpreters():
    yield
    while _interpreters:
        _interpreters.popitem()[1].close()


def in_ros(code, stand_ins=None):
    """What `code` prints last, as JSON, run in ROS's Python (with the stand-in packages on ROS_PACKAGE_PATH)."""
    if stand_ins not in _interpreters:
        env = ros_env()
        if stand_ins:
            env['ROS_PACKAGE_PATH'] = '%s:%s' % (stand_ins, env.get('ROS_PACKAGE_PATH', ''))
        _interpreters[stand_ins] = RosPython(env)
    return json.loads(_interpreters[stand_ins].run(code))


@pytest.mark.parametrize('name', ['docking.launch', 'pipeline.launch', 'calibration.launch', 'drivers.launch',
                                  'simulator.launch'])
def test_roslaunch_check_passes(name, driver_stand_ins):
    error = in_ros('import json, roslaunch.rlutil as r; print(json.dumps(r.check_roslaunch(%r)))'
                   % str(LAUNCH / name), driver_stand_ins)
    assert error is None, error


def nodes(name, args, stand_ins=None):
    code = textwrap.dedent('''
        import json, roslaunch.config
        cfg = roslaunch.config.load_config_default([(%r, %r)], 11311, verbose=False)
        print(json.dumps({'nodes': sorted('%%s/%%s %%s' %% (n.namespace.rstrip('/'), n.name, n.type) for n in cfg.nodes),
                          'params': {k: str(v.value) for k, v in cfg.params.items()}}))
        ''') % (str(LAUNCH / name), list(args))
    return in_ros(code, stand_ins)


def test_docking_robot_branch_starts_two_hokuyo_node_and_the_pipeline(driver_stand_ins):
    out = nodes('docking.launch', ['left_port:=/dev/ttyACM3'], driver_stand_ins)
    assert '/laser_left/hokuyo_node hokuyo_node' in out['nodes']
    assert '/laser_right/hokuyo_node hokuyo_node' in out['nodes']
    assert out['params']['/laser_left/hokuyo_node/port'] == '/dev/ttyACM3'
    assert out['params']['/laser_right/hokuyo_node/frame_id'] == 'laser_right'
    for node in ('/scan_combiner scan_combiner', '/aligner aligner', '/controller controller'):
        assert node in out['nodes']
    assert not any('simulator' in n for n in out['nodes'])


DRIVER_COMBINATIONS = [(scanner, base) for scanner in ('hokuyo_node', 'urg_node')
                       for base in ('turtlebot_bringup', 'kobuki_node')]


@pytest.mark.parametrize('name', ['docking.launch', 'calibration.launch', 'drivers.launch'])
@pytest.mark.parametrize('scanner, base', DRIVER_COMBINATIONS)
def test_roslaunch_check_passes_for_every_driver_choice(name, scanner, base, driver_stand_ins):
    """roslaunch's check (rostest's roslaunch_check) with the args on the command line, as roslaunch-check
    takes them: both the loader and the dependency check read them from sys.argv."""
    error = in_ros('import json, sys, roslaunch.rlutil as r; sys.argv[1:] = %r; '
                   'print(json.dumps(r.check_roslaunch(%r)))'
                   % (['scanner_driver:=' + scanner, 'base_driver:=' + base], str(LAUNCH / name)), driver_stand_ins)
    assert error is None, error


def driver_nodes(name, args, stand_ins):
    """{'/ns/name': (type, args, {from: to} remaps, launch file it comes from)} and the params."""
    code = textwrap.dedent('''
        import json, roslaunch.config
        cfg = roslaunch.config.load_config_default([(%r, %r)], 11311, verbose=False)
        print(json.dumps({'nodes': {'%%s/%%s' %% (n.namespace.rstrip('/'), n.name):
                                    [n.type, n.args, dict(n.remap_args), n.filename] for n in cfg.nodes},
                          'params': {k: v.value for k, v in cfg.params.items()}}))
        ''') % (str(LAUNCH / name), list(args))
    return in_ros(code, stand_ins)


@pytest.mark.parametrize('name', ['docking.launch', 'calibration.launch'])
@pytest.mark.parametrize('scanner, base', DRIVER_COMBINATIONS)
def test_each_driver_choice_starts_its_scanners_and_base_on_the_contract_names(name, scanner, base,
                                                                               driver_stand_ins):
    out = driver_nodes(name, ['scanner_driver:=' + scanner, 'base_driver:=' + base, 'left_port:=/dev/ttyACM3',
                              'right_port:=/dev/ttyUSB7'], driver_stand_ins)
    nodes, params = out['nodes'], out['params']
    # Each driver names the same settings its own way (hokuyo_node's wiki, urg_node's urg_node_driver.cpp / URG.cfg).
    names = {'hokuyo_node': ('port', 'min_ang', 'max_ang'), 'urg_node': ('serial_port', 'angle_min', 'angle_max')}
    port, low, high = names[scanner]
    for side, device in (('left', '/dev/ttyACM3'), ('right', '/dev/ttyUSB7')):
        node = '/laser_%s/%s' % (side, scanner)
        # Both drivers publish `scan` in their namespace: /laser_<side>/scan.
        assert nodes[node][0] == scanner, nodes
        assert params[node + '/' + port] == device
        assert params[node + '/frame_id'] == 'laser_' + side
        assert (params[node + '/' + low], params[node + '/' + high]) == (-2.08621, 2.09235)
    other = ({'hokuyo_node', 'urg_node'} - {scanner}).pop()
    assert not any(other in n for n in nodes), nodes
    if base == 'kobuki_node':
        kind, node_args, remaps, source = nodes['/mobile_base']
        assert source.endswith('kobuki_node/launch/minimal.launch')
        assert node_args.startswith('load kobuki_node/KobukiNodelet')
        # The nodelet `mobile_base` subscribes mobile_base/commands/velocity (the controller's default
        # ~cmd_vel) and publishes mobile_base/odom, remapped to /odom.
        assert remaps['mobile_base/odom'] == 'odom'
        assert 'mobile_base/commands/velocity' not in remaps
    other_base = ({'turtlebot_bringup', 'kobuki_node'} - {base}).pop()
    assert not any('/%s/launch/' % other_base in v[3] for v in nodes.values()), nodes
    assert not any('simulator' in n for n in nodes)


@pytest.mark.parametrize('args, choices', [
    (['scanner_driver:=urg'], 'hokuyo_node, urg_node'),
    (['base_driver:=kobuki'], 'turtlebot_bringup, kobuki_node'),
    (['robot:=agv'], 'turtlebot, industrial'),
    (['robot:=industrial', 'scanner_driver:=hokuyo_node'], 'cob_sick_s300, sick_safetyscanners, sick_scan_xd, urg_node')])
def test_an_unknown_driver_stops_the_launch_naming_the_choices(args, choices, driver_stand_ins):
    code = textwrap.dedent('''
        import json, roslaunch.config, roslaunch.core
        try:
            roslaunch.config.load_config_default([(%r, %r)], 11311, verbose=False)
            print(json.dumps(None))
        except roslaunch.core.RLException as exc:
            print(json.dumps(str(exc)))
        ''') % (str(LAUNCH / 'docking.launch'), args)
    error = in_ros(code, driver_stand_ins)
    assert error and args[-1] in error and choices in error, error


INDUSTRIAL_DRIVERS = ('cob_sick_s300', 'sick_safetyscanners', 'sick_scan_xd', 'urg_node')


def test_roslaunch_check_passes_for_the_industrial_robot(driver_stand_ins):
    """The default driver; package.xml declares every other (test_packaging.py), and each one's nodes load below."""
    error = in_ros('import json, sys, roslaunch.rlutil as r; sys.argv[1:] = %r; '
                   'print(json.dumps(r.check_roslaunch(%r)))'
                   % (['robot:=industrial'], str(LAUNCH / 'docking.launch')), driver_stand_ins)
    assert error is None, error


@pytest.fixture(scope='module')
def industrial_extras(tmp_path_factory):
    """A base driver's launch file (a node obeying cmd_vel) and a YAML of a driver's other settings."""
    root = tmp_path_factory.mktemp('industrial')
    (root / 'base.launch').write_text('<launch><node pkg="nodelet" type="nodelet" name="mecanum_base"/></launch>\n')
    (root / 'scanner_params.yaml').write_text('scan_id: 8\ninverted: true\nframe_id: wrong_frame\n')
    return root


@pytest.mark.parametrize('scanner', INDUSTRIAL_DRIVERS)
def test_docking_industrial_robot_starts_a_driver_per_scanner_on_the_combiners_topics(scanner, driver_stand_ins,
                                                                                     industrial_extras):
    """robot:=industrial sim:=false: for every scanner of the combiner's ~scanners (config/
    scan_combiner_industrial.yaml) the chosen driver publishing the topic the combiner subscribes, in the
    frame it expects, on that scanner's device; the base driver obeying the controller's cmd_vel; no simulator."""
    from laser_node import pipeline
    out = driver_nodes('docking.launch', ['robot:=industrial', 'scanner_driver:=' + scanner,
                                          'front_right_port:=/dev/ttyS7', 'rear_left_ip:=192.168.1.44',
                                          'scanner_params:=%s' % (industrial_extras / 'scanner_params.yaml'),
                                          'base_launch:=%s' % (industrial_extras / 'base.launch')], driver_stand_ins)
    nodes, params = out['nodes'], out['params']
    assert not any('simulator' in n for n in nodes), nodes
    combiner = {k[len('/scan_combiner/'):]: v for k, v in params.items() if k.startswith('/scan_combiner/')}
    scanners = pipeline.check_values(pipeline.SCAN_COMBINER, combiner)['scanners']
    assert [s['name'] for s in scanners] == ['laser_front_left', 'laser_front_right', 'laser_rear_right',
                                             'laser_rear_left']
    devices = {'laser_front_left': ('/dev/ttyUSB0', '192.168.1.11'), 'laser_front_right': ('/dev/ttyS7', '192.168.1.12'),
               'laser_rear_right': ('/dev/ttyUSB2', '192.168.1.13'), 'laser_rear_left': ('/dev/ttyUSB3', '192.168.1.44')}
    executable = {'cob_sick_s300': 'cob_sick_s300', 'sick_safetyscanners': 'sick_safetyscanners_node',
                  'sick_scan_xd': 'sick_generic_caller', 'urg_node': 'urg_node'}[scanner]
    for entry in scanners:
        name = entry['name']
        node = '/%s/%s' % (name, scanner)
        assert nodes[node][0] == executable, nodes
        port, ip = devices[name]
        # Where each driver reads its settings and what it publishes (its source): cob_sick_s300 reads its
        # namespace's parameters; the others their private ones.
        where = '/%s/' % name if scanner == 'cob_sick_s300' else node + '/'
        assert params[where + 'frame_id'] == entry['frame'] == name   # over scanner_params' frame_id
        if scanner == 'cob_sick_s300':
            assert (params[where + 'port'], params[where + 'scan_id']) == (port, 8)
        elif scanner == 'sick_safetyscanners':
            assert (params[where + 'sensor_ip'], params[where + 'host_ip']) == (ip, '192.168.1.9')
        elif scanner == 'sick_scan_xd':
            assert (params[where + 'hostname'], params[where + 'scanner_type']) == (ip, 'sick_tim_7xxS')
            assert params[where + 'tf_publish_rate'] == 0.0
        else:
            assert params[where + 'ip_address'] == ip
        # sick_scan_xd is told its whole topic; the others publish `scan` in their namespace.
        published = params[where + 'laserscan_topic'] if scanner == 'sick_scan_xd' else '/%s/scan' % name
        assert published == '/' + entry['topic'], (published, entry)
    drivers = [n for n in nodes if n.count('/') == 2 and n.split('/')[2] in INDUSTRIAL_DRIVERS]
    assert len(drivers) == 4, nodes
    controller_topic = nodes['/controller'][2]['cmd_vel']
    assert controller_topic == '/mobile_base/commands/velocity'
    assert nodes['/mecanum_base'][2] == {'cmd_vel': controller_topic}


def test_the_industrial_args_of_docking_launch_and_its_include_have_the_same_defaults():
    """docking.launch passes the industrial robot's args on; a user of the includes alone gets the same values."""
    import re
    from xml.etree import ElementTree

    def defaults(path):
        return {a.get('name'): a.get('default') for a in ElementTree.parse(str(path)).getroot().iter('arg')
                if a.get('default') is not None}
    docking, include = defaults(LAUNCH / 'docking.launch'), defaults(LAUNCH / 'includes' / 'industrial.launch.xml')
    # {the include's arg: docking.launch's arg it is given}
    passed = {a.get('name'): re.fullmatch(r'\$\(arg (\w+)\)', a.get('value')).group(1)
              for i in ElementTree.parse(str(LAUNCH / 'docking.launch')).getroot().iter('include')
              if i.get('file').endswith('industrial.launch.xml') for a in i.iter('arg')}
    assert len(passed) > 15 and passed['world'] == 'industrial_world', passed
    # scanner_driver's default in docking.launch is the robot's (hokuyo_node for the TurtleBot).
    assert {n: docking[source] for n, source in passed.items() if n != 'scanner_driver'} == \
        {n: include[n] for n in passed if n != 'scanner_driver'}
    assert include['scanner_driver'] == 'cob_sick_s300'
    assert "'cob_sick_s300' if robot == 'industrial' else 'hokuyo_node'" in docking['scanner_driver']
    # industrial.launch.xml passes all its args to its drivers' include (pass_all_args).
    drivers = defaults(LAUNCH / 'includes' / 'industrial_drivers.launch.xml')
    assert len(drivers) == 14 and drivers == {n: include[n] for n in drivers}


def test_docking_sim_branch_starts_the_simulator_instead():
    out = nodes('docking.launch', ['sim:=true'])
    assert '/simulator simulator' in out['nodes']
    assert not any('hokuyo' in n for n in out['nodes'])
    assert out['params']['/controller/profile'] == 'precise'
    assert out['params']['/controller/fitness_threshold'] == '0.0001'


def test_drivers_false_starts_only_the_pipeline_and_thesis_profile_switches_gate():
    out = nodes('docking.launch', ['drivers:=false', 'profile:=thesis'])
    assert sorted(n.split()[1] for n in out['nodes']) == ['aligner', 'controller', 'scan_combiner']
    assert out['params']['/controller/profile'] == 'thesis'
    assert out['params']['/controller/fitness_threshold'] == '0.01'
    assert out['params']['/aligner/lost_fitness'] == '0.01'


def test_use_tf_and_publish_tf_reach_the_nodes():
    docking = nodes('docking.launch', ['sim:=true', 'use_tf:=true'])['params']
    assert docking['/scan_combiner/use_tf'] == 'True'
    calibration = nodes('calibration.launch', ['sim:=true', 'use_tf:=true', 'publish_tf:=true'])['params']
    assert (calibration['/laser_calibration/use_tf'], calibration['/laser_calibration/publish_tf']) == ('True', 'True')


def test_calibration_launch_passes_the_contract_args():
    out = nodes('calibration.launch', ['sim:=true', 'cycles:=5', 'left_to_base:=[0.2, 0.1, 1.0]'])
    assert out['params']['/laser_calibration/cycles'] == '5'
    assert out['params']['/laser_calibration/left_to_base'] == '[0.2, 0.1, 1.0]'
    assert '/simulator simulator' in out['nodes']


def test_calibration_launch_robot_industrial_calibrates_the_four_scanners_together():
    """robot:=industrial loads config/calibration_industrial.yaml last: the scanner list and the hall's radii win."""
    from laser_node import pipeline
    params = launched_params('calibration.launch', ['sim:=true', 'robot:=industrial', 'mountings_file:=/tmp/m.yaml'])
    node = {key[len('/laser_calibration/'):]: value for key, value in params.items()
            if key.startswith('/laser_calibration/')}
    assert [s['name'] for s in node['scanners']] == ['laser_front_left', 'laser_front_right', 'laser_rear_right',
                                                     'laser_rear_left']
    assert (node['reference_radius'], node['poses'], node['mountings_file']) == (12.0, 3, '/tmp/m.yaml')
    assert pipeline.check_values(pipeline.CALIBRATION, node)['scanners'][1]['topic'] == 'laser_front_right/scan'
    assert launched_params('calibration.launch', ['sim:=true'])['/laser_calibration/scanners'] == []


def test_calibration_launch_robot_industrial_starts_the_industrial_robot_side(driver_stand_ins):
    """robot:=industrial: sim:=true the simulator as the four-scanner robot in the hall, sim:=false a driver per
    scanner on the calibration's topics; neither the TurtleBot's simulator nor its hokuyo_node drivers."""
    sim = driver_nodes('calibration.launch', ['robot:=industrial', 'sim:=true'], driver_stand_ins)
    assert sorted(sim['nodes']) == ['/laser_calibration', '/simulator'], sim['nodes']
    assert len(sim['params']['/simulator/scanners']) == 4
    assert sim['params']['/simulator/world_file'].endswith('industrial_hall.yaml')
    robot = driver_nodes('calibration.launch', ['robot:=industrial', 'front_right_port:=/dev/ttyS7'], driver_stand_ins)
    drivers = {name: node for name, node in robot['nodes'].items() if name != '/laser_calibration'}
    assert sorted(drivers) == ['/laser_front_left/cob_sick_s300', '/laser_front_right/cob_sick_s300',
                               '/laser_rear_left/cob_sick_s300', '/laser_rear_right/cob_sick_s300'], robot['nodes']
    from laser_node import pipeline
    node = {key[len('/laser_calibration/'):]: value for key, value in robot['params'].items()
            if key.startswith('/laser_calibration/')}
    topics = sorted(s['topic'] for s in pipeline.check_values(pipeline.CALIBRATION, node)['scanners'])
    assert topics == sorted(name.split('/')[1] + '/scan' for name in drivers)
    assert robot['params']['/laser_front_right/port'] == '/dev/ttyS7'


def launched_params(name, args):
    """{param: value} as roslaunch resolves `name` with `args` (values as Python, not text)."""
    code = textwrap.dedent('''
        import json, roslaunch.config
        cfg = roslaunch.config.load_config_default([(%r, %r)], 11311, verbose=False)
        print(json.dumps({k: v.value for k, v in cfg.params.items()}))
        ''') % (str(LAUNCH / name), list(args))
    return in_ros(code)


@pytest.mark.parametrize('name, args, profile', [
    ('pipeline.launch', [], None), ('pipeline.launch', ['profile:=thesis'], 'thesis'),
    ('docking.launch', ['sim:=true'], None), ('docking.launch', ['drivers:=false', 'profile:=thesis'], 'thesis'),
    ('calibration.launch', ['sim:=true'], None)])
def test_the_launch_defaults_start_every_node_with_its_table(name, args, profile):
    """Launch arg defaults, the YAML each launch loads and laser_node.pipeline's tables say the same."""
    import os
    from laser_node import pipeline
    params = launched_params(name, args)
    started = [n for n in pipeline.NODES if any(k.startswith('/%s/' % n) for k in params)]
    assert started, params
    assert_params_are(params, {node: pipeline.node_values(node, profile=profile) for node in started},
                      '%s %s' % (name, ' '.join(args)))


def test_docking_launch_industrial_starts_its_simulator_and_pipeline_with_their_yamls():
    """robot:=industrial sim:=true: the simulator as the four-scanner mecanum robot (its config kept over
    simulator.yaml's base_type), the nodes with the values laser_node.sim.loop runs them with."""
    from laser_node import pipeline
    out = nodes('docking.launch', ['robot:=industrial', 'sim:=true'])
    assert sorted(n.split()[1] for n in out['nodes']) == ['aligner', 'controller', 'scan_combiner', 'simulator']
    params = launched_params('docking.launch', ['robot:=industrial', 'sim:=true'])
    assert params['/simulator/base_type'] == 'omni' and len(params['/simulator/scanners']) == 4
    assert params['/simulator/world_file'].endswith('industrial_hall.yaml')
    controller = pipeline.node_values('controller', pipeline.robot_rows('industrial', 'controller'), 'holonomic')
    assert_params_are(params, {'scan_combiner': pipeline.node_values('scan_combiner', profile='industrial'),
                               'aligner': pipeline.node_values('aligner', profile='industrial'),
                               'controller': controller}, 'docking.launch robot:=industrial')
    assert params['/controller/turning_radius'] == 1.12 and params['/aligner/min_scanners'] == 2
    cfg = in_ros(textwrap.dedent('''
        import json, roslaunch.config
        cfg = roslaunch.config.load_config_default([(%r, ['robot:=industrial', 'sim:=true'])], 11311, verbose=False)
        print(json.dumps([list(r) for n in cfg.nodes if n.name == 'controller' for r in n.remap_args]))
        ''') % str(LAUNCH / 'docking.launch'))
    assert ['cmd_vel', '/mobile_base/commands/velocity'] in cfg


def test_the_industrial_launch_files_load_the_yamls_of_the_pipelines_robot_table():
    """docking.launch robot:=industrial (launch/includes/industrial.launch.xml) loads for each node its own YAML,
    then the industrial robot's of pipeline.ROBOT_YAML, the rows laser_node.sim.loop runs in process;
    calibration.launch robot:=industrial loads the calibration's."""
    import os
    from xml.etree import ElementTree
    from laser_node import pipeline
    industrial = pipeline.ROBOT_YAML['industrial']
    root = ElementTree.parse(str(LAUNCH / 'includes' / 'industrial.launch.xml')).getroot()
    loaded = {node.get('name'): [os.path.basename(r.get('file')) for r in node.iter('rosparam') if r.get('file')]
              for node in root.iter('node')}
    own = dict(pipeline.NODE_YAML, controller=pipeline.controller_yaml('holonomic'))
    assert sorted(loaded) == ['aligner', 'controller', 'scan_combiner']
    for node, files in loaded.items():
        assert files == [own[node], industrial[node]], (node, files)
    calibration = ElementTree.parse(str(LAUNCH / 'calibration.launch')).getroot()
    conditions = {os.path.basename(r.get('file')): r.get('if') for r in calibration.iter('rosparam') if r.get('file')}
    assert "robot == 'industrial'" in conditions[industrial['laser_calibration']], conditions
    assert pipeline.robot_rows('turtlebot', 'controller') == {}
    with pytest.raises(pipeline.ParameterError, match="no robot 'agv': the robots are turtlebot, industrial"):
        pipeline.robot_rows('agv', 'controller')


def assert_params_are(params, expected_by_node, label):
    """Every launched parameter of each node in `expected_by_node` is its value there ({name: value})."""
    import os
    for node, expected in expected_by_node.items():
        for key, value in params.items():
            if not key.startswith('/%s/' % node):
                continue
            param = key[len(node) + 2:]
            want = expected[param]
            if (param.endswith('_file') or param.endswith('_dir')) and want:
                want, value = os.path.expanduser(want), os.path.expanduser(value)
            if isinstance(want, tuple):
                want = list(want)
            if isinstance(want, list) and want and isinstance(want[0], dict):
                # A list of entries (~scanners): the rows the YAML writes, the others are the table's defaults.
                want = [{k: list(w[k]) if isinstance(w[k], tuple) else w[k] for k in v} for v, w in zip(value, want)]
                assert value == want, '%s: %s is %r, the table says %r' % (label, key, value, want)
                continue
            assert value == (pytest.approx(want) if isinstance(want, (float, list)) and want else want), \
                '%s: %s is %r, the table says %r' % (label, key, value, want)

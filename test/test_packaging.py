"""The package as a ROS user gets it: rosdep can install what package.xml declares, deps/apt.txt and
package.xml name the same, catkin registers the rostest suites, and the install space docks.

package.xml's keys are checked against the rosdep database Debian ships
(python3-rosdep2's debian.yaml, the ROS packages) and deps/apt.txt (a system
key named as its Debian package); rosdep's online sources (rosdistro's
base.yaml) are out of reach here, so the two keys of theirs whose Debian
package has another name are written below.

The install test installs the workspace ./run.sh built (./run.sh install:
catkin_make install, no second compile) and docks the simulated robot once
with a shell that has sourced only the install space's setup.bash.
"""
import csv
import os
import re
import socket
import subprocess
from pathlib import Path

import pytest
import yaml
from catkin_pkg.package import parse_package

from laser_node_ros.harness import stop_group
from rostest_util import PACKAGE_ROOT

ROSDEP_DEBIAN_YAML = Path('/usr/share/python3-rosdep2/debian.yaml')
APT_LIST = PACKAGE_ROOT / 'deps' / 'apt.txt'
# rosdistro's rosdep/base.yaml keys (their Debian 12 entries) that are not the Debian package's own name
ROSDEP_BASE_KEYS = {'eigen': 'libeigen3-dev', 'libpcl-all-dev': 'libpcl-dev'}
# deps/apt.txt packages that stand for no package.xml key, and why
NOT_A_KEY = {
    'cmake': 'the C++ toolchain catkin_make drives',
    'g++': 'the C++ toolchain catkin_make drives',
    'make': 'the C++ toolchain catkin_make drives',
    'ros-core-dev': "Debian's ROS core that catkin_make and roscore run on",
    'libgl1-mesa-dri': "the rviz test's software OpenGL under Xvfb (no rosdep key)",
}
# The robot's drivers: optional (declared under conditions rosdep evaluates), as rosdep cannot resolve them on
# Debian; the README says how a robot gets them.
OPTIONAL_DRIVERS = ('hokuyo_node', 'urg_node', 'turtlebot_bringup', 'kobuki_node')
# The industrial robot's scanner drivers (urg_node is one too); its base driver is the robot's own launch file.
OPTIONAL_INDUSTRIAL_DRIVERS = ('cob_sick_s300', 'sick_safetyscanners', 'sick_scan_xd')
# What rosdep evaluates package.xml's conditions with when no driver is chosen
DEFAULT_CONDITIONS = {'ROS_VERSION': '1', 'ROS_PYTHON_VERSION': '3'}
DEPENDENCY_TAGS = ('buildtool_depends', 'build_depends', 'build_export_depends', 'exec_depends', 'test_depends',
                   'doc_depends')


def declared_keys(conditions=DEFAULT_CONDITIONS):
    """{rosdep key: [the package.xml tags that name it]} whose condition holds under `conditions`, as rosdep
    reads them (<depend> counts as build, build_export and exec)."""
    package = parse_package(str(PACKAGE_ROOT / 'package.xml'))
    package.evaluate_conditions(conditions)
    keys = {}
    for tag in DEPENDENCY_TAGS:
        for dependency in getattr(package, tag):
            if dependency.evaluated_condition:
                keys.setdefault(dependency.name, []).append(tag)
    return keys


def apt_packages():
    """The Debian packages of deps/apt.txt, as run.sh reads them (one a line; '#' lines are comments)."""
    lines = [line.strip() for line in APT_LIST.read_text().splitlines()]
    return [line for line in lines if line and not line.startswith('#')]


@pytest.fixture(scope='module')
def rosdep_debian():
    """{key: [Debian packages]} of rosdep's Debian database."""
    if not ROSDEP_DEBIAN_YAML.is_file():
        pytest.skip('%s is absent: install python3-rosdep2 (./run.sh build installs it, deps/apt.txt)'
                    % ROSDEP_DEBIAN_YAML)
    with open(str(ROSDEP_DEBIAN_YAML)) as f:
        database = yaml.safe_load(f)
    return {key: rules['debian'] for key, rules in database.items() if isinstance(rules, dict) and 'debian' in rules}


def debian_packages_of(key, rosdep_debian):
    """The Debian packages rosdep installs for `key`, or None when neither source here resolves it."""
    if key in rosdep_debian:
        return list(rosdep_debian[key])
    if key in ROSDEP_BASE_KEYS:
        return [ROSDEP_BASE_KEYS[key]]
    if key in apt_packages():
        return [key]  # a system key named as its Debian package (rosdistro's base.yaml / python.yaml)
    return None


def test_every_key_of_package_xml_resolves_to_debian_packages(rosdep_debian):
    unresolved = {key: tags for key, tags in declared_keys().items()
                  if debian_packages_of(key, rosdep_debian) is None}
    assert not unresolved, (
        'package.xml keys rosdep cannot resolve on Debian 12: %s. Use a key of %s, or name the Debian package '
        'and add it to deps/apt.txt' % (unresolved, ROSDEP_DEBIAN_YAML))


def test_run_sh_installs_every_key_of_package_xml(rosdep_debian):
    apt = set(apt_packages())
    missing = {key: packages for key, packages in
               ((key, debian_packages_of(key, rosdep_debian)) for key in declared_keys())
               if packages is not None and not apt.intersection(packages)}
    assert not missing, ('package.xml keys none of whose Debian packages deps/apt.txt lists (run.sh would not '
                         'install them): %s' % missing)


def test_every_package_of_apt_txt_stands_for_a_key_of_package_xml(rosdep_debian):
    named = set()
    for key in declared_keys():
        named.update(debian_packages_of(key, rosdep_debian) or [])
    stray = [p for p in apt_packages() if p not in named and p not in NOT_A_KEY]
    assert not stray, ('deps/apt.txt packages no package.xml key stands for: %s. Declare the key that needs '
                       'them in package.xml, or drop them from deps/apt.txt' % stray)
    assert set(NOT_A_KEY) <= set(apt_packages()), 'NOT_A_KEY names packages deps/apt.txt no longer lists'


def test_rosdep_installs_a_driver_only_when_the_robot_chooses_it():
    assert not [d for d in OPTIONAL_DRIVERS + OPTIONAL_INDUSTRIAL_DRIVERS if d in declared_keys()], \
        'a driver is a dependency by default: rosdep install --from-paths would fail on Debian'
    for scanner, base in (('hokuyo_node', 'turtlebot_bringup'), ('urg_node', 'kobuki_node')):
        chosen = declared_keys(dict(DEFAULT_CONDITIONS, LASER_NODE_SCANNER_DRIVER=scanner,
                                    LASER_NODE_BASE_DRIVER=base))
        assert [d for d in OPTIONAL_DRIVERS if d in chosen] == [scanner, base]
        assert chosen[scanner] == chosen[base] == ['exec_depends']
    for scanner in OPTIONAL_INDUSTRIAL_DRIVERS:
        chosen = declared_keys(dict(DEFAULT_CONDITIONS, LASER_NODE_SCANNER_DRIVER=scanner))
        assert [d for d in OPTIONAL_DRIVERS + OPTIONAL_INDUSTRIAL_DRIVERS if d in chosen] == [scanner]
    # roslaunch-check (test_launch.py) counts every exec_depend, whatever its condition: the launch files'
    # driver packages are all declared.
    package = parse_package(str(PACKAGE_ROOT / 'package.xml'))
    assert set(OPTIONAL_DRIVERS + OPTIONAL_INDUSTRIAL_DRIVERS) <= {d.name for d in package.exec_depends}


@pytest.fixture(scope='module')
def private_rosdep(tmp_path_factory, rosdep_debian):
    """Environment of a rosdep that knows Debian's database and, for the system keys, deps/apt.txt (the
    online base.yaml stands-in): `rosdep update` from local files only."""
    root = tmp_path_factory.mktemp('rosdep')
    system = {key: {'debian': [key]} for key in apt_packages()}
    system.update({key: {'debian': [package]} for key, package in ROSDEP_BASE_KEYS.items()})
    (root / 'system.yaml').write_text(yaml.safe_dump(system))
    (root / 'sources.list.d').mkdir()
    (root / 'sources.list.d' / '10-local.list').write_text(
        'yaml file://%s debian\nyaml file://%s\n' % (ROSDEP_DEBIAN_YAML, root / 'system.yaml'))
    (root / 'index.yaml').write_text('type: index\nversion: 4\ndistributions: {}\n')
    env = {k: v for k, v in os.environ.items() if not k.startswith('LASER_NODE_')}
    env.update({'ROSDEP_SOURCE_PATH': str(root / 'sources.list.d'), 'ROS_HOME': str(root / 'home'),
                'ROSDISTRO_INDEX_URL': 'file://%s' % (root / 'index.yaml'), 'PATH': '/usr/bin:/bin'})
    update = subprocess.run(['rosdep', 'update'], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            universal_newlines=True, timeout=60)
    assert update.returncode == 0, update.stdout
    return env


@pytest.mark.ros
def test_rosdep_resolves_every_key_and_finds_what_the_package_uses_installed(private_rosdep, rosdep_debian):
    keys = subprocess.run(['rosdep', 'keys', '--from-paths', str(PACKAGE_ROOT)], env=private_rosdep,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True, timeout=60)
    assert keys.returncode == 0, keys.stdout
    assert sorted(keys.stdout.split()) == sorted(declared_keys()), 'rosdep reads package.xml otherwise than this test'
    check = subprocess.run(['rosdep', 'check', '--from-paths', str(PACKAGE_ROOT), '--ignore-src'],
                           env=private_rosdep, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=120)
    # A key rosdep cannot resolve is an ERROR; a package it would install is an 'apt <package>' line.
    assert 'ERROR' not in check.stdout, check.stdout
    not_installed = re.findall(r'^apt\s+(\S+)$', check.stdout, re.MULTILINE)
    assert check.returncode == 0 or not_installed, check.stdout
    # rosdep would add only the parts of a key the package does not use (its C++ half, catkin's gtest),
    # never a key of which deps/apt.txt installs nothing.
    apt = set(apt_packages())
    for package in not_installed:
        owners = [key for key in declared_keys() if package in (debian_packages_of(key, rosdep_debian) or [])]
        assert owners and all(apt.intersection(debian_packages_of(key, rosdep_debian)) for key in owners), \
            (package, owners, check.stdout)


def workspace():
    ws = os.environ.get('LASER_NODE_WS')
    if not ws or not (Path(ws) / 'build').is_dir():
        pytest.skip('no catkin workspace: run the tests through ./run.sh (it exports LASER_NODE_WS)')
    return Path(ws)


def test_catkin_run_tests_runs_every_rostest_suite():
    targets = subprocess.run(['make', '-C', str(workspace() / 'build'), 'help'], stdout=subprocess.PIPE,
                             universal_newlines=True, check=True).stdout
    suites = sorted(p.name for p in (PACKAGE_ROOT / 'test').glob('*.test'))
    assert suites
    missing = [s for s in suites if 'run_tests_laser_node_rostest_test_%s' % s not in targets]
    assert not missing, 'rostest suites catkin_make run_tests does not run: %s (CMakeLists.txt add_rostest)' % missing


def free_port():
    with socket.socket() as s:
        s.bind(('localhost', 0))
        return s.getsockname()[1]


def in_install_space(install, command, base, timeout):
    """(exit status, stdout, stderr) of `command` in bash after sourcing only `install`/setup.bash: no devel
    space, no source tree."""
    env = {'HOME': str(base / 'home'), 'PATH': '/usr/bin:/bin', 'LANG': 'C.UTF-8',
           'ROS_MASTER_URI': 'http://localhost:%d' % free_port(),
           'ROS_HOME': str(base / 'ros_home'), 'ROS_LOG_DIR': str(base / 'ros_log')}
    proc = subprocess.Popen(['bash', '-c', 'source "$0/setup.bash" && ' + command, str(install)], env=env,
                            cwd=str(base), stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            universal_newlines=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc)  # SIGINT: experiments stops the master and nodes it started
        out, err = proc.communicate()
        pytest.fail('%r did not end within %g s:\n%s\n%s' % (command, timeout, out[-4000:], err[-4000:]))
    return proc.returncode, out, err


@pytest.mark.ros
@pytest.mark.slow
def test_the_install_space_docks_the_simulated_robot(tmp_path):
    ws = workspace()
    build = subprocess.run([str(PACKAGE_ROOT / 'run.sh'), 'install'], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, universal_newlines=True, timeout=900)
    assert build.returncode == 0, build.stdout[-4000:]
    install = ws / 'install'
    (tmp_path / 'home').mkdir()

    # Everything comes from the install space: the package, its Python (the binding, the messages).
    code, out, err = in_install_space(install, 'rospack find laser_node && python3 -c "import laser_node._icp, '
                                 'laser_node.msg, laser_node.cfg.ControllerConfig as c; '
                                 'print(laser_node._icp.__file__); print(c.__file__)"', tmp_path, 60)
    assert code == 0, out + err
    share, icp, cfg = out.split()
    for path in (share, icp, cfg):
        assert Path(path).resolve().is_relative_to(install.resolve()), (path, out)

    # One docking from ~1 m after the unattended calibration at the goal (experiments --demo).
    code, out, err = in_install_space(install, 'rosrun laser_node experiments --demo --out demo', tmp_path, 300)
    assert code == 0, out[-4000:] + err[-4000:]
    with open(str(tmp_path / 'demo' / 'trials.csv'), newline='') as f:
        (trial,) = list(csv.DictReader(f))
    assert trial['result'] == 'docked', trial
    assert float(trial['position_error_mm']) < 5.0, trial
    assert float(trial['heading_error_deg']) < 0.5, trial

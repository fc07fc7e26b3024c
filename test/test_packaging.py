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
# The robot's drivers: optional, the README says how a robot gets them; rosdep cannot resolve them on Debian.
OPTIONAL_DRIVERS = ('hokuyo_node', 'urg_node', 'turtlebot_bringup', 'kobuki_node')


def declared_keys():
    """{rosdep key: [the package.xml tags that name it]} (<depend> counts as build, build_export and exec)."""
    package = parse_package(str(PACKAGE_ROOT / 'package.xml'))
    keys = {}
    for tag in ('buildtool_depends', 'build_depends', 'build_export_depends', 'exec_depends', 'test_depends',
                'doc_depends'):
        for dependency in getattr(package, tag):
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


def test_the_drivers_are_optional_and_the_launch_files_still_name_them():
    keys = declared_keys()
    assert not [d for d in OPTIONAL_DRIVERS if d in keys], 'a driver is declared: rosdep install would fail'
    launch = (PACKAGE_ROOT / 'launch' / 'drivers.launch').read_text() + \
        (PACKAGE_ROOT / 'launch' / 'includes' / 'scanner.launch.xml').read_text()
    assert all(d in launch for d in OPTIONAL_DRIVERS)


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
    """Run `command` in bash after sourcing only `install`/setup.bash: no devel space, no source tree."""
    env = {'HOME': str(base / 'home'), 'PATH': '/usr/bin:/bin', 'LANG': 'C.UTF-8',
           'ROS_MASTER_URI': 'http://localhost:%d' % free_port(),
           'ROS_HOME': str(base / 'ros_home'), 'ROS_LOG_DIR': str(base / 'ros_log')}
    proc = subprocess.Popen(['bash', '-c', 'source "$0/setup.bash" && ' + command, str(install)], env=env,
                            cwd=str(base), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            universal_newlines=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc)  # SIGINT: experiments stops the master and nodes it started
        out, _ = proc.communicate()
        pytest.fail('%r did not end within %g s:\n%s' % (command, timeout, out[-4000:]))
    return proc.returncode, out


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
    code, out = in_install_space(install, 'rospack find laser_node && python3 -c "import laser_node._icp, '
                                 'laser_node.msg, laser_node.cfg.ControllerConfig as c; '
                                 'print(laser_node._icp.__file__); print(c.__file__)"', tmp_path, 60)
    assert code == 0, out
    share, icp, cfg = out.split()[-3:]
    for path in (share, icp, cfg):
        assert Path(path).resolve().is_relative_to(install.resolve()), (path, out)

    # One docking from ~1 m after the unattended calibration at the goal (experiments --demo).
    code, out = in_install_space(install, 'rosrun laser_node experiments --demo --out demo', tmp_path, 300)
    assert code == 0, out[-4000:]
    with open(str(tmp_path / 'demo' / 'trials.csv'), newline='') as f:
        (trial,) = list(csv.DictReader(f))
    assert trial['result'] == 'docked', trial
    assert float(trial['position_error_mm']) < 5.0, trial
    assert float(trial['heading_error_deg']) < 0.5, trial

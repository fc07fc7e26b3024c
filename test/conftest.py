"""Test tiers, as pytest markers, and the fixtures the ROS tests share.

unit  numpy, the binding and the simulator core, no ROS master or tool: every test not marked ros
ros   a ROS tool or master (rostest suites, roslaunch, rosrun): modules say `pytestmark = pytest.mark.ros`
slow  more than a few seconds: closed-loop dockings, long calibrations, and the rostests that run either

The tiers, each a `-m` expression (`./run.sh test -m "..."`):
  "unit and not slow"  the quick tier, well under a minute
  "ros and not slow"   the ROS smoke tier, under 3 minutes: the launch files, the simulator node, the
                       calibration node and a pipeline that must not move without its dock
  (none)               everything, what CI runs

`./run.sh test` runs two pytest-xdist workers (`-n`, `--dist loadgroup`). Every ros test but the
launch-file checks (roslaunch's parser, no master) is in one xdist group, so the ROS suites run one
after another on one worker, in file order with the closed-loop ones last (CLOSED_LOOP_SUITES;
docking.test calibrates what health.test docks on; one master at a time, their simulated clocks
paced against the wall as on a robot), while the unit tests, a module at a time, and the launch-file
checks share out the other worker's time.
"""
import sys
from pathlib import Path

import pytest

# test helpers (rostest_util) import as top-level modules
sys.path.insert(0, str(Path(__file__).resolve().parent))


def pytest_configure(config):
    config.addinivalue_line('markers', 'unit: no ROS master or ROS tool needed (the default)')
    config.addinivalue_line('markers', 'ros: needs ROS tools or a master (rostest, roslaunch)')
    config.addinivalue_line('markers', 'slow: takes more than a few seconds')


LAUNCH_FILE_CHECKS = 'test/test_launch.py'
# The ROS suites whose closed-loop dockings need the pipeline's full rate: last in the ROS queue, so that they run
# once the unit tests on the other worker are done (in file order among themselves: docking.test calibrates what
# health.test docks on).
CLOSED_LOOP_SUITES = ('test/test_docking_navigation_ros.py', 'test/test_calibration_industrial_ros.py',
                      'test/test_docking_ros.py', 'test/test_health_ros.py', 'test/test_docking_server_ros.py')


@pytest.hookimpl(tryfirst=True)   # before pytest-xdist's own, which reads the xdist_group marks
def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker('ros') is None:
            item.add_marker(pytest.mark.unit)
            # A module's tests on one worker: its module-scoped fixtures (a calibrated simulator) are built once.
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split('::')[0]))
        elif item.nodeid.startswith(LAUNCH_FILE_CHECKS):
            # roslaunch's parser in one ROS interpreter, no master, no clock: beside the ROS suites.
            item.add_marker(pytest.mark.xdist_group(LAUNCH_FILE_CHECKS))
        else:
            item.add_marker(pytest.mark.xdist_group('ros'))
    items.sort(key=lambda item: item.nodeid.startswith(CLOSED_LOOP_SUITES))   # stable: file order otherwise


@pytest.fixture(scope='session')
def thesis_robot_calibration(tmp_path_factory):
    """A calibration folder for the rostests that run the thesis' dock with simulator seed 11
    (docking.test, health.test), passed as their `calibration_dir:=`: the first suite calibrates
    into it with the calibration node, the others dock on that calibration."""
    return tmp_path_factory.mktemp('thesis_robot_calibration')

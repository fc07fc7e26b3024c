"""The docking server in closed loop through ROS, judged by its rostest result XML."""
import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


@pytest.mark.slow
def test_docking_server_goals(tmp_path):
    """Two docks taught and docked onto by name, undocking between; a cancel stops the robot within
    0.2 s; unknown, stale and uncalibrated docks, already docked and not docked answered without motion."""
    run_rostest(PACKAGE_ROOT / 'test' / 'docking_server.test', tmp_path, timeout=900, min_cases=6)

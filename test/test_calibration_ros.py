"""The unattended calibration through ROS, judged by the rostest result XML."""
import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


def test_calibration_contract(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'calibration.test', tmp_path, timeout=400, min_cases=4)

"""The joint calibration of the industrial robot's four scanners through ROS, judged by the rostest result XML."""
import pytest

from rostest_util import PACKAGE_ROOT, assert_cases_ran, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


def test_the_four_scanners_of_a_robot_not_as_told_are_calibrated_together(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'calibration_industrial.test', tmp_path, timeout=240)
    assert_cases_ran(tmp_path, [
        'test_1_four_s300_scanners_are_calibrated_together_to_2_mm_and_0_05_deg_and_the_loop_closes'])

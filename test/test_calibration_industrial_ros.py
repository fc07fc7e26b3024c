"""The industrial robot's chain through ROS, judged by the rostest result XML: the joint calibration of its four
scanners, then a dock taught and docked onto from six sides on the mountings it saved."""
import pytest

from rostest_util import PACKAGE_ROOT, assert_cases_ran, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


def test_a_robot_not_as_told_is_calibrated_and_docks_from_six_sides_to_millimetres(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'calibration_industrial.test', tmp_path, timeout=420)
    assert_cases_ran(tmp_path, [
        'test_1_four_s300_scanners_are_calibrated_together_to_2_mm_and_0_05_deg_and_the_loop_closes',
        'test_2_a_dock_is_taught_on_the_saved_mountings_not_the_told_ones',
        'test_3_holonomic_dockings_from_six_sides_reach_millimetres_on_the_ground_truth'])

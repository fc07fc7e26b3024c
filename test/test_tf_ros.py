"""~use_tf and the calibration's mounting on TF through ROS, judged by the rostest result XML."""
import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # conftest.py: the test tiers


def test_use_tf_and_the_calibrated_mounting_on_tf(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'tf_mounting.test', tmp_path, timeout=400, min_cases=3)

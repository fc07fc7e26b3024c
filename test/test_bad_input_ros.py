"""Bad input through ROS: scans, clouds, Targets, parameters, files. Judged by the rostest XML."""
import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


@pytest.mark.slow
def test_bad_input(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'bad_input.test', tmp_path, timeout=700, min_cases=10)

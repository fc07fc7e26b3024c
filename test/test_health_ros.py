"""/diagnostics and dynamic_reconfigure of the running pipeline, judged by the rostest XML."""
import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


@pytest.mark.slow
def test_health_and_live_tuning(tmp_path, thesis_robot_calibration):
    """Both scanners OK, then the silenced right one an ERROR naming it; the controller's speeds tuned in
    range, clamped or refused outside it, and the next Dock goal drives no faster than the tuned speed."""
    run_rostest(PACKAGE_ROOT / 'test' / 'health.test', tmp_path,
                args=['calibration_dir:=%s' % thesis_robot_calibration], timeout=700, min_cases=3)

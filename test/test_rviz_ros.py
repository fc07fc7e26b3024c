"""rviz with launch/docking.rviz in a real X server (Xvfb) shows the docking, by its rostest XML."""
import shutil

import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


@pytest.mark.slow
@pytest.mark.skipif(not (shutil.which('rviz') and shutil.which('Xvfb')),
                    reason='rviz or Xvfb is not installed: ./run.sh build installs them (deps/apt.txt)')
def test_rviz_shows_the_docking_markers(tmp_path):
    """rviz draws the world before the pipeline and none of the marker colours; the idle markers put the
    goal where the ground truth has it; during a Dock goal the screenshot shows goal, staging and outline."""
    run_rostest(PACKAGE_ROOT / 'test' / 'rviz.test', tmp_path, timeout=600, min_cases=3)
    assert (tmp_path / 'docking_rviz.png').stat().st_size > 10000

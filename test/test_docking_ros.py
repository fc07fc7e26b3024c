"""Closed-loop rostest suites, judged by their result XML (see rostest_util)."""
from rostest_util import PACKAGE_ROOT, run_rostest


def test_docking_closed_loop(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'docking.test', tmp_path, timeout=600, min_cases=2)


def test_no_dock_no_motion(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'no_dock.test', tmp_path, timeout=300, min_cases=1)

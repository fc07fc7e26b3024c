"""Closed-loop rostest suites, judged by their result XML (see rostest_util)."""
import json
import math

import pytest

from rostest_util import PACKAGE_ROOT, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers


@pytest.mark.slow
def test_docking_closed_loop_same_at_real_time_and_three_times_faster(tmp_path, thesis_robot_calibration):
    """Docks from 0.5 m, stops on a dead scanner; at speed factor 1 and 3 (the simulator's
    recommended one) the final poses agree within the noise of docking itself. Both dock on one
    calibration (made at factor 3 unless a suite before made it), so that the comparison is the docking's."""
    finals = {}
    for factor in (3.0, 1.0):
        folder = tmp_path / ('factor_%g' % factor)
        run_rostest(PACKAGE_ROOT / 'test' / 'docking.test', folder,
                    args=['speed_factor:=%g' % factor, 'calibration_dir:=%s' % thesis_robot_calibration],
                    timeout=600, min_cases=2)
        finals[factor] = json.loads((folder / 'docking_result.json').read_text())
    a, b = finals[1.0], finals[3.0]
    assert math.hypot(a['dx'] - b['dx'], a['dy'] - b['dy']) < 0.003, finals
    assert abs(math.degrees(a['dyaw'] - b['dyaw'])) < 0.5, finals


def test_no_dock_no_motion(tmp_path):
    run_rostest(PACKAGE_ROOT / 'test' / 'no_dock.test', tmp_path, timeout=300, min_cases=1)


@pytest.mark.slow
def test_inexact_robot_docks_from_the_left_board(tmp_path):
    """Mountings told 5 mm / 1 deg wrong, a turning centre off base_footprint: docked within 2 mm
    at the goal heading (the old fine stage ended such starts turned 160-175 deg away)."""
    run_rostest(PACKAGE_ROOT / 'test' / 'docking_inexact.test', tmp_path, timeout=600, min_cases=1)

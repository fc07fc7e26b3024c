"""Docks on the map, navigation to the staging pose and contacts confirmed, through ROS."""
import pytest

from rostest_util import PACKAGE_ROOT, assert_cases_ran, run_rostest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # conftest.py: the test tiers


def test_docks_on_the_map_navigation_and_charging(tmp_path):
    """Taught on the map; from 10 m out of view docked and charging; Undock once charging ended; bay_4
    FAILED_TO_CHARGE at its staging pose; a refusing navigation stack FAILED_TO_STAGE without motion."""
    run_rostest(PACKAGE_ROOT / 'test' / 'docking_navigation.test', tmp_path, timeout=600, min_cases=5)
    assert_cases_ran(tmp_path, ('test_1_teach_stores_each_docks_pose_on_the_map',
                                'test_2_from_10_m_out_of_view_docked_by_name_and_charging',
                                'test_3_undock_while_charging_succeeds_only_once_charging_ended',
                                'test_4_contacts_too_narrow_fail_to_charge_after_the_retries_at_the_staging_pose',
                                'test_5_a_refusing_navigation_stack_fails_to_stage_at_once_without_motion'))

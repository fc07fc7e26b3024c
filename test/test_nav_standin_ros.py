"""The floor simulator with the move_base stand-in under rostest (a master, real topics and actions)."""
from pathlib import Path

import pytest

from rostest_util import assert_cases_ran, run_rostest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # conftest.py: the test tiers; ~30 s

TEST_FILE = Path(__file__).resolve().parent / 'nav_standin.test'


def test_contacts_map_frame_and_the_move_base_stand_in(tmp_path):
    run_rostest(TEST_FILE, tmp_path, timeout=150)
    assert_cases_ran(tmp_path, ('test_1_on_the_contacts_charging_5_mm_across_not',
                                'test_2_map_to_base_footprint_is_the_ground_truth',
                                'test_3_a_goal_inside_a_pillar_is_aborted_without_motion',
                                'test_4_the_refusing_stand_in_aborts_at_once',
                                'test_5_out_of_the_dock_to_a_pose_2_5_m_away',
                                'test_6_a_cancelled_goal_is_preempted_and_the_robot_stops'))

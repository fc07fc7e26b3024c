"""The simulator node as the industrial robot under rostest (a master, real topics)."""
from pathlib import Path

import pytest

from rostest_util import assert_cases_ran, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers

TEST_FILE = Path(__file__).resolve().parent / 'simulator_industrial.test'


def test_the_industrial_robot_publishes_four_scanners_and_obeys_linear_y(tmp_path):
    run_rostest(TEST_FILE, tmp_path, timeout=120)
    assert_cases_ran(tmp_path, ('test_1_four_s300_scanners_each_on_its_own_clock_in_its_own_frame',
                                'test_2_tf_carries_the_told_mountings_and_the_true_ones_differ',
                                'test_3_linear_y_moves_the_robot_sideways',
                                'test_4_the_combiner_merges_the_four_scanners_stamped_with_the_newest_scan'))

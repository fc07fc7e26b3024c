"""The simulator node under rostest (a master, real topics), judged by the result XML."""
import json
import math
from pathlib import Path

from laser_node.sim.clock import RECOMMENDED_SPEED_FACTOR
import pytest

from rostest_util import assert_cases_ran, run_rostest

pytestmark = pytest.mark.ros  # conftest.py: the test tiers

TEST_FILE = Path(__file__).resolve().parent / 'simulator.test'


def test_simulator_publishes_and_obeys_what_the_drivers_do(tmp_path):
    run_rostest(TEST_FILE, tmp_path, args=['check:=topics'], timeout=120)
    assert_cases_ran(tmp_path, ('test_scans_at_10_hz_shaped_as_hokuyo_node_publishes_them',
                                'test_odom_and_ground_truth_at_50_hz', 'test_set_pose_moves_the_ground_truth',
                                'test_a_command_moves_the_robot_and_odometry_follows',
                                'test_without_commands_the_base_stops_after_the_timeout',
                                'test_a_silenced_scanner_stops_publishing',
                                'test_tf_world_odom_base_is_the_ground_truth_and_lasers_are_mounted'))


def test_boxes_come_and_go_in_the_scans_and_the_body_stops_at_one_with_contact_reported(tmp_path):
    run_rostest(TEST_FILE.with_name('simulator_box.test'), tmp_path, timeout=150)
    assert_cases_ran(tmp_path, ('test_1_a_box_put_down_is_seen_and_drawn_and_gone_once_taken_away',
                                'test_2_impossible_requests_are_refused_with_the_reason',
                                'test_3_driving_into_a_box_stops_the_robot_there_and_reports_the_contact'))


def scripted_run(tmp_path, factor):
    result = tmp_path / ('factor_%g.json' % factor)
    run_rostest(TEST_FILE, tmp_path / ('run_%g' % factor),
                args=['check:=script', 'speed_factor:=%g' % factor, 'result_file:=%s' % result],
                timeout=120)
    with open(str(result)) as f:
        return json.load(f)


def test_motion_and_scans_are_the_same_at_real_time_and_the_recommended_speed_factor(tmp_path):
    assert RECOMMENDED_SPEED_FACTOR > 1.0
    slow = scripted_run(tmp_path, 1.0)
    fast = scripted_run(tmp_path, RECOMMENDED_SPEED_FACTOR)
    assert fast['achieved_speed_factor'] > 0.85 * RECOMMENDED_SPEED_FACTOR
    # Each run ended where the core puts the commands as they took effect (checked
    # in the node to 3 mm / 3 mrad); the two runs differ from each other by no more
    # than that plus what their commands differ by (a client or delivery that was late).
    (x1, y1, a1), (x2, y2, a2) = slow['pose'], fast['pose']
    (p1, q1, b1), (p2, q2, b2) = slow['predicted_pose'], fast['predicted_pose']
    wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    assert math.hypot(x2 - x1, y2 - y1) < 2 * 0.003 + math.hypot(p2 - p1, q2 - q1), (slow['pose'], fast['pose'])
    assert abs(wrap(a2 - a1)) < 2 * 0.003 + abs(wrap(b2 - b1)), (slow['pose'], fast['pose'])
    # on a quiet machine the commands go out on time and the predictions coincide
    if max(slow['max_command_lateness'], fast['max_command_lateness']) < 0.02:
        assert math.hypot(p2 - p1, q2 - q1) < 0.01
    # The scan taken at rest at the end is, at either factor, the exact scan at
    # that pose plus the range noise (z: range error in noise sigmas).
    for run in (slow, fast):
        assert run['scan_median_abs_z'] < 1.0 and abs(run['scan_median_z']) < 0.3, run
    assert abs(fast['scan_median_abs_z'] - slow['scan_median_abs_z']) < 0.25


def test_simulator_launch_parses_with_and_without_rviz():
    import roslaunch.config
    launch = Path(__file__).resolve().parents[1] / 'launch' / 'simulator.launch'
    for argv in ([], ['rviz:=true', 'publish_clock:=true', 'initial_pose:=[1.0, 2.0, 0.5]',
                      'world:=no_dock.yaml', 'params:={seed: 3}']):
        config = roslaunch.config.load_config_default([(str(launch), argv)], None, verbose=False)
        nodes = {(n.package, n.type) for n in config.nodes}
        assert ('laser_node', 'simulator') in nodes
        assert (('rviz', 'rviz') in nodes) == ('rviz:=true' in argv)
        params = {k: p.value for k, p in config.params.items()}
        if argv:
            assert params['/use_sim_time'] is True
            assert params['/simulator/initial_pose'] == [1.0, 2.0, 0.5]
            assert params['/simulator/world_file'] == 'no_dock.yaml'
            assert params['/simulator/seed'] == 3
        else:
            assert '/use_sim_time' not in params
            assert params['/simulator/range_noise'] is True


def test_rviz_config_shows_world_scans_robot_and_pipeline_clouds():
    import yaml
    rviz = yaml.safe_load((Path(__file__).resolve().parents[1] / 'launch' / 'docking.rviz').read_text())
    manager = rviz['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'world'
    topics = {d.get('Topic') or d.get('Marker Topic') for d in manager['Displays']}
    for topic in ('/simulator/world_markers', '/laser_left/scan', '/laser_right/scan',
                  '/combined_cloud', '/aligned_reference', '/ground_truth/pose'):
        assert topic in topics, topic
    assert 'rviz/TF' in {d['Class'] for d in manager['Displays']}

#!/usr/bin/python3
"""rostest node: docks on the map, navigation to the staging pose, contacts confirmed (test/docking_navigation.test).

A calibration taken in process at bay_1 of the floor world (the exact robot, as the simulator runs it);
pipeline.launch with the simulator's battery_state as the charging signal; bay_1 and bay_4 taught by
name (each with its map pose), then Dock goals that navigate from out of view: bay_1 docked and
charging, Undock succeeding once the charging ended, bay_4 (contacts narrower than the fine tolerance)
FAILED_TO_CHARGE at its staging pose, and a refusing navigation stack FAILED_TO_STAGE without motion.
"""
import math
import os
import sys
import tempfile
import time
import unittest

import actionlib
import rospy
import rostest
from geometry_msgs.msg import Twist
from sensor_msgs.msg import BatteryState

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from laser_node import files, geometry, icp, pipeline  # noqa: E402
from laser_node.motion import staging_pose  # noqa: E402
from laser_node.msg import DockAction, DockFeedback, DockGoal, DockResult, TeachAction, TeachGoal  # noqa: E402
from laser_node.msg import UndockAction, UndockGoal  # noqa: E402
from laser_node.sim import scenarios  # noqa: E402
from laser_node.sim.world import load_world  # noqa: E402
from laser_node.srv import ListDocks  # noqa: E402
from laser_node_ros.harness import Harness, Processes  # noqa: E402

WORLD = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'floor.yaml'))
PRESS = (0.002, 0.005)
BAY_1 = WORLD.contacts[0].mated_pose(PRESS)
BAY_4 = next(c for c in WORLD.contacts if c.name == 'bay_4').mated_pose(PRESS)
STAGING = 0.7     # [m] the flat bays dock reliably from about 0.7 m straight in front
CONTROLLER = '{staging_distance: %.2f, max_retries: 1, charge_timeout: 3.0}' % STAGING
CHARGING = BatteryState.POWER_SUPPLY_STATUS_CHARGING


class DockingNavigationCheck(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('docking_navigation_check')
        cls.out = tempfile.mkdtemp(prefix='laser_node_docking_navigation_')
        os.makedirs(os.path.join(cls.out, 'logs'))
        cls.processes = Processes(os.path.join(cls.out, 'logs'))
        cls.addClassCleanup(cls.processes.stop_all)
        cls.h = Harness(cls.out, cls.processes, init_node=False)
        # The simulator's exact robot, calibrated in process at bay_1: the same transform and reference.
        _, calibrator, _ = scenarios.calibrated_sim(world='floor.yaml', seed=5, sim_overrides={'exact': True},
                                                    for_docking=True)
        reference, right_to_left = scenarios.reference_of(calibrator)
        cls.transform, cls.reference = os.path.join(cls.out, 'transform.txt'), os.path.join(cls.out, 'reference.pcd')
        files.write_transform(cls.transform, right_to_left)
        icp.write_pcd(cls.reference, reference)
        cls.battery = []    # (ROS time of receipt, charging)
        rospy.Subscriber('/battery_state', BatteryState, lambda m: cls.battery.append(
            (rospy.get_time(), m.power_supply_status == CHARGING)), queue_size=20)
        cls.commands = []   # (ROS time, v, w) of every cmd_vel
        rospy.Subscriber('/mobile_base/commands/velocity', Twist, lambda m: cls.commands.append(
            (rospy.get_time(), m.linear.x, m.angular.z)), queue_size=50)
        cls.h.wait_ground_truth(60.0)
        cls.start_pipeline('move_base')

    @classmethod
    def start_pipeline(cls, move_base):
        if getattr(cls, 'pipeline', None) is not None:
            cls.processes.stop(cls.pipeline)
        params = CONTROLLER[:-1] + ', move_base_action: %s}' % move_base
        cls.pipeline = cls.h.start_pipeline(cls.transform, cls.reference, autostart=False, extra=[
            'docks_dir:=' + os.path.join(cls.out, 'docks'), 'charging_topic:=/battery_state',
            'controller_params:=' + params])
        cls.clients = {}
        for name, action in (('dock', DockAction), ('undock', UndockAction), ('teach', TeachAction)):
            cls.clients[name] = actionlib.SimpleActionClient('controller/' + name, action)
            if not cls.clients[name].wait_for_server(rospy.Duration(60.0)):
                raise RuntimeError('no controller/%s action server' % name)

    def send(self, name, goal, timeout=300.0, feedback=None):
        client = self.clients[name]
        client.send_goal(goal, feedback_cb=feedback)
        self.assertTrue(client.wait_for_result(rospy.Duration(timeout)), '%s goal never ended' % name)
        return client.get_result()

    def dock(self, dock_id):
        """(result, feedback states seen) of a Dock goal that navigates."""
        states = []
        result = self.send('dock', DockGoal(dock_id=dock_id, navigate_to_staging_pose=True),
                           feedback=lambda f: states.append(f.state))
        return result, states

    def test_1_teach_stores_each_docks_pose_on_the_map(self):
        for name, goal in (('bay_1', BAY_1), ('bay_4', BAY_4)):
            self.h.place(goal)
            result = self.send('teach', TeachGoal(dock_id=name, scans=30))
            self.assertTrue(result.success, result.error_msg)
            self.assertTrue(result.on_map, result.error_msg)
            self.assertLess(math.hypot(result.map_pose.x - goal[0], result.map_pose.y - goal[1]), 0.01)
            self.assertIn(' in map', result.error_msg)
        listed = rospy.ServiceProxy('controller/list_docks', ListDocks)()
        self.assertEqual(list(listed.dock_ids), ['bay_1', 'bay_4'])
        self.assertEqual(list(listed.on_map), [True, True])
        self.assertEqual(list(listed.map_frame), ['map', 'map'])
        self.assertAlmostEqual(listed.map_pose[1].theta, BAY_4[2], delta=0.02)

    def test_2_from_10_m_out_of_view_docked_by_name_and_charging(self):
        self.h.place(WORLD.initial_pose)
        result, states = self.dock('bay_1')
        self.assertTrue(result.success, result.error_msg)
        self.assertEqual(result.error_code, DockResult.NONE)
        self.assertTrue(result.navigated and result.charging, result)
        self.assertIn(DockFeedback.NAVIGATING, states)
        self.assertTrue(all(math.isfinite(v) for v in (result.final_x, result.final_y, result.final_yaw)))
        self.assertTrue(0.0 < result.final_spread < 0.002 and result.docking_time > 10.0, result)
        self.assertIn('charging', result.error_msg)
        dx, dy, _ = geometry.relative_se2(BAY_1, self.h.mean_pose(0.5))
        self.assertLess(math.hypot(dx, dy), 0.003)
        self.assertTrue(self.battery and self.battery[-1][1], 'battery_state does not say charging')

    def test_3_undock_while_charging_succeeds_only_once_charging_ended(self):
        started = rospy.get_time()
        result = self.send('undock', UndockGoal())
        ended = rospy.get_time()
        self.assertTrue(result.success, result.error_msg)
        self.assertAlmostEqual(result.distance, 0.5, delta=0.03)
        said = [charging for t, charging in self.battery if started <= t <= ended]
        self.assertTrue(said and said[0], 'battery_state did not say charging when the Undock began')
        self.assertFalse(said[-1], 'the Undock succeeded while battery_state still said charging')

    def test_4_contacts_too_narrow_fail_to_charge_after_the_retries_at_the_staging_pose(self):
        result, states = self.dock('bay_4')
        self.assertFalse(result.success)
        self.assertEqual(result.error_code, DockResult.FAILED_TO_CHARGE, result.error_msg)
        self.assertEqual(result.num_retries, 1)
        self.assertTrue(result.navigated and not result.charging)
        self.assertIn(DockFeedback.BACKING_OFF, states)
        dx, dy, dyaw = geometry.relative_se2(staging_pose(BAY_4, STAGING), self.h.mean_pose(0.5))
        self.assertLess(math.hypot(dx, dy), 0.05, (dx, dy, dyaw))
        self.assertLess(abs(dyaw), 0.1)

    def test_5_a_refusing_navigation_stack_fails_to_stage_at_once_without_motion(self):
        self.start_pipeline('/refusing/move_base')
        self.h.place(WORLD.initial_pose)
        before = self.h.mean_pose(0.3)
        sent = rospy.get_time()
        wall = time.monotonic()
        result, states = self.dock('bay_1')
        self.assertFalse(result.success)
        self.assertEqual(result.error_code, DockResult.FAILED_TO_STAGE, result.error_msg)
        self.assertLess(time.monotonic() - wall, 15.0)
        dx, dy, _ = geometry.relative_se2(before, self.h.mean_pose(0.3))
        self.assertLess(math.hypot(dx, dy), 0.001)
        self.assertFalse([c for c in self.commands if c[0] >= sent and (c[1] or c[2])], 'a motion was commanded')


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'docking_navigation_check', DockingNavigationCheck)

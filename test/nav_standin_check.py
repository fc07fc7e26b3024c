#!/usr/bin/python3
"""rostest node: the floor simulator's charging contacts and map frame, and the move_base stand-in.

Started by test/nav_standin.test next to the simulator (robot put down on bay_1's contacts) and
two nav_standin servers: move_base, and refusing/move_base with refuse_goals.
"""
import math
import time
import unittest

import actionlib
import rospy
import rostest
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose2D, PoseStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from sensor_msgs.msg import BatteryState

from laser_node.sim import messages
from laser_node_ros.harness import wait_for
from simulator_topics_check import Recorder, yaw_of

CHARGING = BatteryState.POWER_SUPPLY_STATUS_CHARGING
DISCHARGING = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING


def goal_at(x, y, yaw, frame='map'):
    return MoveBaseGoal(target_pose=messages.pose_stamped(rospy.Time.now(), frame, (x, y, yaw)))


class NavStandinCheck(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('nav_standin_check')
        cls.battery = Recorder('/battery_state', BatteryState)
        cls.truth = Recorder('/ground_truth/pose', PoseStamped)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.set_pose = rospy.Publisher('/simulator/set_pose', Pose2D, queue_size=1)
        cls.move_base = actionlib.SimpleActionClient('/move_base', MoveBaseAction)
        cls.refusing = actionlib.SimpleActionClient('/refusing/move_base', MoveBaseAction)
        wait_for(lambda: cls.battery.last() is not None and cls.truth.last() is not None, 20.0,
                 'battery_state and ground_truth/pose')
        wait_for(lambda: cls.set_pose.get_num_connections(), 10.0, 'the simulator to subscribe to set_pose')
        for client in (cls.move_base, cls.refusing):
            assert client.wait_for_server(rospy.Duration(30.0)), 'no move_base action server'

    def truth_pose(self):
        msg = self.truth.last().pose
        return msg.position.x, msg.position.y, yaw_of(msg.orientation)

    def put_down(self, x, y, yaw):
        self.set_pose.publish(Pose2D(x=x, y=y, theta=yaw))
        wait_for(lambda: math.hypot(self.truth_pose()[0] - x, self.truth_pose()[1] - y) < 0.002, 5.0,
                 'the robot put down at [%.3f, %.3f]' % (x, y))

    def battery_at(self, x, y, yaw):
        """(the last battery_state, how many came per second) 0.5 s after the robot is put down there."""
        self.put_down(x, y, yaw)
        start = time.time()
        time.sleep(0.5)
        msgs = self.battery.since(start)
        self.assertTrue(msgs, 'no battery_state after the robot was put down')
        return msgs[-1], len(msgs) / (time.time() - start)

    def test_1_on_the_contacts_charging_5_mm_across_not(self):
        msg, rate = self.battery_at(14.73, 3.0, 0.0)
        self.assertEqual((msg.power_supply_status, msg.location), (CHARGING, 'bay_1'))
        self.assertGreater(rate, 3.0, 'battery_state at ~5 Hz')
        msg, _ = self.battery_at(14.73, 3.005, 0.0)
        self.assertEqual((msg.power_supply_status, msg.location), (DISCHARGING, ''))

    def test_2_map_to_base_footprint_is_the_ground_truth(self):
        tf = self.tf_buffer.lookup_transform('map', 'base_footprint', rospy.Time(0), rospy.Duration(5.0))
        x, y, yaw = self.truth_pose()
        t = tf.transform.translation
        self.assertLess(math.hypot(t.x - x, t.y - y), 0.003)
        self.assertLess(abs(math.remainder(yaw_of(tf.transform.rotation) - yaw, 2 * math.pi)), 0.003)

    def test_3_a_goal_inside_a_pillar_is_aborted_without_motion(self):
        before = self.truth_pose()
        self.move_base.send_goal(goal_at(6.0, 3.0, 0.0))
        self.assertTrue(self.move_base.wait_for_result(rospy.Duration(10.0)))
        self.assertEqual(self.move_base.get_state(), GoalStatus.ABORTED)
        self.assertIn('inside an obstacle', self.move_base.get_goal_status_text())
        after = self.truth_pose()
        self.assertLess(math.hypot(after[0] - before[0], after[1] - before[1]), 0.002)

    def test_4_the_refusing_stand_in_aborts_at_once(self):
        before = self.truth_pose()
        start = time.time()
        self.refusing.send_goal(goal_at(12.0, 3.0, math.pi))
        self.assertTrue(self.refusing.wait_for_result(rospy.Duration(10.0)))
        self.assertEqual(self.refusing.get_state(), GoalStatus.ABORTED)
        self.assertLess(time.time() - start, 2.0)
        self.assertIn('refuse_goals', self.refusing.get_goal_status_text())
        after = self.truth_pose()
        self.assertLess(math.hypot(after[0] - before[0], after[1] - before[1]), 0.002)

    def test_5_out_of_the_dock_to_a_pose_2_5_m_away(self):
        self.put_down(14.73, 3.0, 0.0)
        goal = (12.2, 3.6, math.pi)
        self.move_base.send_goal(goal_at(*goal))
        self.assertTrue(self.move_base.wait_for_result(rospy.Duration(60.0)), 'not reached in 60 s')
        self.assertEqual(self.move_base.get_state(), GoalStatus.SUCCEEDED, self.move_base.get_goal_status_text())
        time.sleep(0.3)
        x, y, yaw = self.truth_pose()
        self.assertLess(math.hypot(x - goal[0], y - goal[1]), 0.03)
        self.assertLess(abs(math.remainder(yaw - goal[2], 2 * math.pi)), 0.035)
        msg = self.battery.last()
        self.assertEqual(msg.power_supply_status, DISCHARGING)

    def test_6_a_cancelled_goal_is_preempted_and_the_robot_stops(self):
        self.move_base.send_goal(goal_at(9.0, 4.5, 0.0))
        time.sleep(2.0)
        self.move_base.cancel_goal()
        self.assertTrue(self.move_base.wait_for_result(rospy.Duration(5.0)))
        self.assertEqual(self.move_base.get_state(), GoalStatus.PREEMPTED)
        time.sleep(1.0)   # the base ramps down
        before = self.truth_pose()
        time.sleep(1.0)
        after = self.truth_pose()
        self.assertLess(math.hypot(after[0] - before[0], after[1] - before[1]), 0.002)
        self.assertLess(abs(math.remainder(after[2] - before[2], 2 * math.pi)), 0.005)
        self.assertGreater(math.hypot(before[0] - 9.0, before[1] - 4.5), 0.5, 'it stopped on the way')


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'nav_standin_check', NavStandinCheck)

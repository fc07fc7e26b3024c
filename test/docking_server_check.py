#!/usr/bin/python3
"""rostest node: the docking server's goals against the simulator (test/docking_server.test).

Calibrated at the east dock, the pipeline started without autostart: two docks taught by name, docked
onto by name with undocking in between, cancelled mid-approach, and every refusal (unknown id, stale
reference, not calibrated, already docked, undock when not docked) answered with its code and no motion.
"""
import math
import os
import shutil
import time
import unittest

import actionlib
import rospy
import rostest
from geometry_msgs.msg import Twist
from std_msgs.msg import Bool, String

from laser_node import files, geometry
from laser_node.msg import DockAction, DockGoal, DockResult, TeachAction, TeachGoal, UndockAction, UndockGoal
from laser_node.msg import UndockResult
from laser_node.srv import ListDocks, PutBox, RemoveBox
from laser_node_ros.harness import wait_for

from docking_check import CalibratedAtTheGoal

EAST = (4.73, 2.1, 0.0)
WEST = (1.27, 2.6, math.pi)


class DockingServerCheck(CalibratedAtTheGoal):
    node_name = 'docking_server_check'

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.docks_dir = os.path.join(cls.out, 'docks')
        cls.pipeline = cls.h.start_pipeline(cls.transform, cls.reference, autostart=False,
                                            extra=['docks_dir:=' + cls.docks_dir])
        cls.clients = {}
        for name, action in (('dock', DockAction), ('undock', UndockAction), ('teach', TeachAction)):
            cls.clients[name] = actionlib.SimpleActionClient('controller/' + name, action)
            if not cls.clients[name].wait_for_server(rospy.Duration(60.0)):
                raise RuntimeError('no controller/%s action server' % name)
        cls.commands = []   # (wall time, v, w) of every cmd_vel
        rospy.Subscriber('mobile_base/commands/velocity', Twist, lambda m: cls.commands.append(
            (time.monotonic(), m.linear.x, m.angular.z)), queue_size=50)

    def send(self, name, goal, timeout=240.0):
        client = self.clients[name]
        client.send_goal(goal)
        self.assertTrue(client.wait_for_result(rospy.Duration(timeout)), '%s goal never ended' % name)
        return client.get_result()

    def still_during(self, name, goal):
        """The goal's result, and how far the robot moved meanwhile [m] (ground truth, averaged)."""
        before = self.h.mean_pose(0.3)
        result = self.send(name, goal)
        after = self.h.mean_pose(0.3)
        dx, dy, _ = geometry.relative_se2(before, after)
        return result, math.hypot(dx, dy)

    def estimate_error(self, goal_pose, result):
        """|package's own final estimate - ground truth| [m] (the exact robot: base_footprint is the body)."""
        truth = geometry.relative_se2(self.h.mean_pose(0.5), goal_pose)
        return math.hypot(result.final_x - truth[0], result.final_y - truth[1])

    def test_1_an_unknown_dock_is_refused_without_motion(self):
        result, moved = self.still_during('dock', DockGoal(dock_id='nowhere'))
        self.assertFalse(result.success)
        self.assertEqual(result.error_code, DockResult.UNKNOWN_DOCK, result.error_msg)
        self.assertIn('teach', result.error_msg)
        self.assertLess(moved, 0.001)

    def test_2_two_docks_taught_docked_by_name_with_undocking_between(self):
        for name, goal in (('east', EAST), ('west', WEST)):
            self.h.place(goal)
            result = self.send('teach', TeachGoal(dock_id=name, scans=50))
            self.assertTrue(result.success, result.error_msg)
            self.assertGreater(result.points, 200)
        result = self.send('teach', TeachGoal(dock_id='east', scans=50))
        self.assertFalse(result.success)
        self.assertIn('exists', result.error_msg)
        listed = rospy.ServiceProxy('controller/list_docks', ListDocks)()
        self.assertEqual(list(listed.dock_ids), ['east', 'west'])
        self.assertEqual(list(listed.stale), [False, False])
        for name, goal in (('west', WEST), ('east', EAST)):
            self.h.place(geometry.compose_se2(goal, (-0.7, 0.05, 0.1)))
            result = self.send('dock', DockGoal(dock_id=name))
            self.assertTrue(result.success, result.error_msg)
            self.assertEqual(result.error_code, DockResult.NONE)
            final = self.h.mean_pose(0.5)
            dx, dy, dyaw = geometry.relative_se2(goal, final)
            self.assertLess(math.hypot(dx, dy), 0.003, '%s: %.1f mm from the goal' % (name, math.hypot(dx, dy) * 1e3))
            self.assertLess(self.estimate_error(goal, result), 0.001)
            self.assertTrue(math.isfinite(result.final_spread) and result.docking_time > 0.0)
            # Docked already: success at once, no motion.
            again, moved = self.still_during('dock', DockGoal(dock_id=name))
            self.assertTrue(again.success, again.error_msg)
            self.assertLess(moved, 0.0005)
            out = self.send('undock', UndockGoal())
            self.assertTrue(out.success, out.error_msg)
            dx, _, _ = geometry.relative_se2(goal, self.h.mean_pose(0.3))
            self.assertAlmostEqual(dx, -0.5, delta=0.03)
            # Out already: Undock refuses without a move.
            out, moved = self.still_during('undock', UndockGoal())
            self.assertFalse(out.success)
            self.assertEqual(out.error_code, UndockResult.NOT_DOCKED, out.error_msg)
            self.assertLess(moved, 0.0005)

    def test_3_a_cancel_mid_approach_stops_the_robot_within_a_fifth_of_a_second(self):
        self.h.place(geometry.compose_se2(EAST, (-0.9, 0.0, 0.05)))
        client = self.clients['dock']
        client.send_goal(DockGoal(dock_id='east'))
        start = self.h.ground_truth[1]
        wait_for(lambda: math.hypot(*geometry.relative_se2(start, self.h.ground_truth[1])[:2]) > 0.05, 120.0,
                 'the robot to drive 5 cm')
        cancelled = time.monotonic()
        client.cancel_goal()
        wait_for(lambda: any(t >= cancelled and v == 0.0 and w == 0.0 for t, v, w in list(self.commands)), 2.0,
                 'a zero Twist after the cancel')
        first_zero = min(t for t, v, w in list(self.commands) if t >= cancelled and v == 0.0 and w == 0.0)
        self.assertLess(first_zero - cancelled, 0.2)
        client.wait_for_result(rospy.Duration(10.0))
        self.assertEqual(client.get_result().error_code, DockResult.CANCELLED)
        self.h.watch(0.5)   # the base's latency and deceleration
        before = self.h.mean_pose(0.3)
        self.h.watch(1.0)
        dx, dy, _ = geometry.relative_se2(before, self.h.mean_pose(0.3))
        self.assertLess(math.hypot(dx, dy), 0.001, 'moving after the cancel')

    def test_4_the_dock_hidden_for_two_seconds_mid_approach_costs_a_retry_and_no_motion(self):
        self.h.place(geometry.compose_se2(EAST, (-0.9, 0.05, 0.1)))
        client = self.clients['dock']
        client.send_goal(DockGoal(dock_id='east'))
        start = self.h.ground_truth[1]
        wait_for(lambda: math.hypot(*geometry.relative_se2(start, self.h.ground_truth[1])[:2]) > 0.1, 120.0,
                 'the robot to drive 10 cm')
        scanners = [rospy.Publisher('simulator/laser_%s_enabled' % side, Bool, queue_size=1, latch=True)
                    for side in ('left', 'right')]
        hidden = self.h.now()
        for pub in scanners:
            pub.publish(Bool(data=False))
        try:
            self.h.watch(hidden + 1.0 - self.h.now())   # the controller's stale stop and the base's latency
            before = self.h.mean_pose(0.3)
            self.h.watch(hidden + 1.7 - self.h.now())
            after = self.h.mean_pose(0.3)
        finally:
            for pub in scanners:
                pub.publish(Bool(data=True))
        dx, dy, _ = geometry.relative_se2(before, after)
        self.assertLess(math.hypot(dx, dy), 0.001, 'moved while the dock was hidden')
        self.assertTrue(client.wait_for_result(rospy.Duration(240.0)))
        result = client.get_result()
        if result.success:
            self.assertGreaterEqual(result.num_retries, 1, 'the lost dock should cost a retry')
            dx, dy, _ = geometry.relative_se2(EAST, self.h.mean_pose(0.5))
            self.assertLess(math.hypot(dx, dy), 0.003)
        else:
            self.assertEqual(result.error_code, DockResult.LOST, result.error_msg)

    def test_5_a_box_in_the_path_stops_the_robot_before_contact_and_removed_the_dock_completes(self):
        put = rospy.ServiceProxy('simulator/put_box', PutBox)
        remove = rospy.ServiceProxy('simulator/remove_box', RemoveBox)
        contacts = []
        rospy.Subscriber('simulator/contact', String, lambda m: contacts.append(m.data) if m.data else None)
        self.h.place(geometry.compose_se2(EAST, (-1.0, 0.0, 0.0)))
        box = geometry.compose_se2(EAST, (-0.5, 0.0, 0.0))
        self.assertTrue(put(name='box', x=box[0], y=box[1], yaw=0.0, size_x=0.1, size_y=0.1).success)
        client = self.clients['dock']
        client.send_goal(DockGoal(dock_id='east'))
        try:
            wait_for(lambda: self.h.last_state(('waiting',)) == 'waiting', 60.0, 'the robot to stop for the box')
            self.h.watch(1.0)
            before = self.h.mean_pose(0.3)
            self.h.watch(2.0)
            after = self.h.mean_pose(0.3)
            dx, dy, _ = geometry.relative_se2(before, after)
            self.assertLess(math.hypot(dx, dy), 0.001, 'moving while the box is in the path')
            gap = math.hypot(after[0] - box[0], after[1] - box[1]) - 0.177 - 0.05
            self.assertGreater(gap, 0.0, 'the robot stopped %.0f mm from the box' % (gap * 1e3))
        finally:
            remove(name='box')
        self.assertTrue(client.wait_for_result(rospy.Duration(240.0)))
        result = client.get_result()
        self.assertTrue(result.success, result.error_msg)
        dx, dy, _ = geometry.relative_se2(EAST, self.h.mean_pose(0.5))
        self.assertLess(math.hypot(dx, dy), 0.003)
        self.assertEqual(contacts, [], 'the robot touched %s' % contacts)

    def test_6_stale_reference_and_not_calibrated_are_refused_without_motion(self):
        saved = self.transform + '.kept'
        shutil.copy(self.transform, saved)
        try:
            # Calibrated again (slightly otherwise): the docks taught before are stale.
            files.write_transform(self.transform, geometry.se2_to_matrix(0.001, 0.0, 0.0)
                                  @ files.read_transform(saved))
            result, moved = self.still_during('dock', DockGoal(dock_id='east'))
            self.assertEqual(result.error_code, DockResult.STALE_REFERENCE, result.error_msg)
            self.assertLess(moved, 0.001)
            os.remove(self.transform)
            result, moved = self.still_during('dock', DockGoal(dock_id=''))
            self.assertEqual(result.error_code, DockResult.NOT_CALIBRATED, result.error_msg)
            self.assertIn('calibration', result.error_msg)
            self.assertLess(moved, 0.001)
        finally:
            shutil.move(saved, self.transform)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'docking_server_check', DockingServerCheck)

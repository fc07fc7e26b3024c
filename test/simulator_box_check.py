#!/usr/bin/python3
"""rostest node: boxes put down and taken away at run time, and contact, over ROS.

Started by test/simulator_box.test next to a running simulator (thesis_dock world).
"""
import math
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Pose2D, PoseStamped, Twist
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from laser_node.srv import PutBox, RemoveBox
from simulator_topics_check import OPEN_POSE, Recorder, wait_for

# In front of the robot at OPEN_POSE (2.0, 2.5, facing +x): its near face at x = 2.7,
# 0.6 m ahead of laser_left (at x 2.1, y 2.6); without it that beam reads ~2.6 m (the dock).
BOX = dict(name='box_1', x=2.8, y=2.5, yaw=0.0, size_x=0.2, size_y=0.4)
BOX_RANGE = 0.6
RADIUS = 0.178          # the simulator's ~robot_radius
TRUTH_NOISE = 0.002     # [m] a few sigma of ground_truth/pose's noise


class SimulatorBoxes(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('simulator_box_check')
        cls.scans = Recorder('/laser_left/scan', LaserScan)
        cls.truth = Recorder('/ground_truth/pose', PoseStamped)
        cls.contact = Recorder('/simulator/contact', String)
        cls.markers = Recorder('/simulator/world_markers', MarkerArray)
        cls.cmd = rospy.Publisher('/mobile_base/commands/velocity', Twist, queue_size=10)
        cls.place = rospy.Publisher('/simulator/set_pose', Pose2D, queue_size=10)
        for name in ('/simulator/put_box', '/simulator/remove_box'):
            rospy.wait_for_service(name, timeout=20.0)
        cls.put_box = rospy.ServiceProxy('/simulator/put_box', PutBox)
        cls.remove_box = rospy.ServiceProxy('/simulator/remove_box', RemoveBox)
        wait_for(lambda: cls.scans.last() and cls.truth.last() and cls.contact.last() and cls.markers.last(),
                 20.0, 'the first scan, ground truth, contact and markers')
        wait_for(lambda: cls.cmd.get_num_connections() and cls.place.get_num_connections(), 10.0,
                 'the simulator to subscribe')

    # ------------------------------------------------------------ helpers
    def put_down(self, x, y, yaw):
        self.place.publish(Pose2D(x=x, y=y, theta=yaw))
        wait_for(lambda: math.hypot(self.truth_x() - x, self.truth.last().pose.position.y - y) < 0.002, 5.0,
                 'the ground truth at the new pose')

    def truth_x(self):
        return self.truth.last().pose.position.x

    def ahead_range_after(self, stamp, accept, what):
        """Range of the laser_left beam pointing along the robot's heading, in the first scan
        taken after `stamp` for which accept(range) holds, within a deadline."""
        def ahead(msg):
            # laser_left is turned 1.1781 rad from base_footprint: the robot's heading is at -1.1781.
            return msg.ranges[int(round((-1.1781 - msg.angle_min) / msg.angle_increment))]
        found = []
        wait_for(lambda: found.extend(ahead(m) for m in self.scans.since(0.0)
                                      if m.header.stamp > stamp and accept(ahead(m))) or found, 5.0, what)
        return found[0]

    def box_markers(self):
        return {m.ns: m for m in self.markers.last().markers if m.ns.startswith('boxes/')}

    def drive(self, v, until, timeout, rate=20.0):
        """Command v [m/s] at `rate` until until() holds or `timeout` [s] has passed; True if it held."""
        end = time.time() + timeout
        msg = Twist()
        msg.linear.x = v
        while time.time() < end and not until():
            self.cmd.publish(msg)
            time.sleep(1.0 / rate)
        self.cmd.publish(Twist())
        return until()

    # ------------------------------------------------------------ tests
    def test_1_a_box_put_down_is_seen_and_drawn_and_gone_once_taken_away(self):
        self.put_down(*OPEN_POSE)
        asked = rospy.get_rostime()
        reply = self.put_box(**BOX)
        self.assertTrue(reply.success, reply.message)
        seen = self.ahead_range_after(asked, lambda r: abs(r - BOX_RANGE) < 0.05, 'the box in /laser_left/scan')
        self.assertAlmostEqual(seen, BOX_RANGE, delta=0.05)
        wait_for(lambda: 'boxes/box_1' in self.box_markers(), 5.0, 'the box in ~world_markers')
        cube = self.box_markers()['boxes/box_1']
        self.assertEqual((cube.type, cube.action), (Marker.CUBE, Marker.ADD))
        self.assertAlmostEqual(cube.pose.position.x, BOX['x'])
        self.assertAlmostEqual(cube.scale.y, BOX['size_y'])

        asked = rospy.get_rostime()
        reply = self.remove_box(name='box_1')
        self.assertTrue(reply.success, reply.message)
        gone = self.ahead_range_after(asked, lambda r: r > 1.5, 'the box gone from /laser_left/scan')
        self.assertGreater(gone, 1.5)
        wait_for(lambda: self.box_markers().get('boxes/box_1', Marker()).action == Marker.DELETE, 5.0,
                 'the box deleted from ~world_markers')

    def test_2_impossible_requests_are_refused_with_the_reason(self):
        self.put_down(*OPEN_POSE)
        reply = self.remove_box(name='ghost')
        self.assertFalse(reply.success)
        self.assertIn("no box 'ghost'", reply.message)
        reply = self.put_box(name='on_the_robot', x=OPEN_POSE[0] + 0.1, y=OPEN_POSE[1], yaw=0.0,
                             size_x=0.2, size_y=0.2)
        self.assertFalse(reply.success)
        self.assertIn('overlap the robot body', reply.message)
        reply = self.put_box(name='flat', x=1.0, y=1.0, yaw=0.0, size_x=0.0, size_y=0.2)
        self.assertFalse(reply.success)
        self.assertIn('positive', reply.message)
        reply = self.put_box(name='dock', x=1.0, y=1.0, yaw=0.0, size_x=0.2, size_y=0.2)
        self.assertFalse(reply.success)
        self.assertIn('part of the world', reply.message)

    def test_3_driving_into_a_box_stops_the_robot_there_and_reports_the_contact(self):
        self.put_down(*OPEN_POSE)
        self.assertEqual(self.contact.last().data, '')
        self.assertTrue(self.put_box(**BOX).success)
        touch_x = BOX['x'] - 0.5 * BOX['size_x'] - RADIUS
        touched = self.drive(0.2, lambda: self.contact.last().data == 'box_1', timeout=10.0)
        self.assertTrue(touched, 'no contact reported; robot at x %.3f, the box face at %.3f'
                        % (self.truth_x(), touch_x + RADIUS))
        self.assertLess(abs(self.truth_x() - touch_x), TRUTH_NOISE)
        # Told to drive on for 1 s, it stays where it touches.
        self.drive(0.2, lambda: False, timeout=1.0)
        wait_for(lambda: self.truth.last().header.stamp > rospy.get_rostime() - rospy.Duration(0.05), 2.0,
                 'a fresh ground truth')
        self.assertLess(abs(self.truth_x() - touch_x), TRUTH_NOISE)
        self.assertEqual(self.contact.last().data, 'box_1')
        wait_for(lambda: self.markers.last() and next(m for m in self.markers.last().markers
                                                      if m.ns == 'robot').color.r > 0.8, 5.0,
                 'the robot body drawn red while it touches')
        # Backing away frees it.
        freed = self.drive(-0.1, lambda: self.contact.last().data == '', timeout=5.0)
        self.assertTrue(freed, 'the contact did not end when the robot backed away')
        self.assertTrue(self.remove_box(name='box_1').success)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'simulator_box', SimulatorBoxes)

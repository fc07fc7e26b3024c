#!/usr/bin/python3
"""rostest node: the simulator publishes and obeys what the real drivers do.

Started by test/simulator.test (check:=topics) next to a running simulator.
"""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import Pose2D, PoseStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool

from laser_node.geometry import wrap_angle
from laser_node_ros.harness import wait_for

SCAN_TOPICS = ('/laser_left/scan', '/laser_right/scan')
# An open spot of the default world (thesis_dock.yaml), facing free floor.
OPEN_POSE = (2.0, 2.5, 0.0)


def yaw_of(q):
    return 2.0 * math.atan2(q.z, q.w)


class Recorder(object):
    """Every message of a topic with its receipt time."""

    def __init__(self, topic, msg_type):
        self.lock = threading.Lock()
        self.items = []
        self.sub = rospy.Subscriber(topic, msg_type, self.callback, queue_size=100)

    def callback(self, msg):
        with self.lock:
            self.items.append((time.time(), msg))

    def since(self, wall):
        with self.lock:
            return [m for t, m in self.items if t >= wall]

    def last(self):
        with self.lock:
            return self.items[-1][1] if self.items else None

    def last_time(self):
        with self.lock:
            return self.items[-1][0] if self.items else -math.inf


class SimulatorTopics(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('simulator_topics_check')
        cls.scans = {t: Recorder(t, LaserScan) for t in SCAN_TOPICS}
        cls.odom = Recorder('/odom', Odometry)
        cls.truth = Recorder('/ground_truth/pose', PoseStamped)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.cmd = rospy.Publisher('/mobile_base/commands/velocity', Twist, queue_size=10)
        cls.place = rospy.Publisher('/simulator/set_pose', Pose2D, queue_size=10)
        cls.right_enabled = rospy.Publisher('/simulator/laser_right_enabled', Bool, queue_size=10)
        wait_for(lambda: all(r.last() is not None for r in [cls.odom, cls.truth] + list(cls.scans.values())),
                 20.0, 'the first message on every topic')
        wait_for(lambda: cls.cmd.get_num_connections() and cls.place.get_num_connections()
                 and cls.right_enabled.get_num_connections(), 10.0, 'the simulator to subscribe')

    # ------------------------------------------------------------ helpers
    def put_down(self, x, y, yaw):
        self.place.publish(Pose2D(x=x, y=y, theta=yaw))
        wait_for(lambda: self.truth_distance(x, y) < 0.002, 5.0, 'the ground truth at the new pose')
        placed = time.time()
        wait_for(lambda: self.odom.since(placed), 2.0, 'odometry from the new pose')

    def truth_pose(self):
        p = self.truth.last().pose
        return p.position.x, p.position.y, yaw_of(p.orientation)

    def truth_distance(self, x, y):
        px, py, _ = self.truth_pose()
        return math.hypot(px - x, py - y)

    def drive(self, v, w, duration, rate=20.0):
        end = time.time() + duration
        while time.time() < end:
            msg = Twist()
            msg.linear.x, msg.angular.z = v, w
            self.cmd.publish(msg)
            time.sleep(1.0 / rate)  # a controller's command rate, not a wait
        self.cmd.publish(Twist())

    def at_rest(self, window=0.2):
        """Odometry (the wheels, 50 Hz) showed no motion in the last `window` [s], in 5 messages at least."""
        msgs = self.odom.since(time.time() - window)
        return len(msgs) >= 5 and not any(
            m.twist.twist.linear.x or m.twist.twist.linear.y or m.twist.twist.angular.z for m in msgs)

    def silent(self, topic, other, scans=3):
        """`topic` has published nothing while `other` (at the same rate) published `scans` scans."""
        return len(self.scans[other].since(self.scans[topic].last_time() + 1e-9)) >= scans

    def rate_check(self, recorder, expected, window=3.0):
        start = time.time()
        time.sleep(window)  # what is checked: the messages of `window` seconds
        msgs = recorder.since(start)
        stamps = np.array([m.header.stamp.to_sec() for m in msgs])
        self.assertGreater(len(stamps), 0.8 * expected * window, 'too few messages')
        self.assertLess(len(stamps), 1.2 * expected * window + 2, 'too many messages')
        stamp_rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        self.assertAlmostEqual(stamp_rate, expected, delta=0.05 * expected)
        self.assertTrue(np.all(np.diff(stamps) > 0.0), 'stamps increase')
        return msgs

    # ------------------------------------------------------------ tests
    def test_scans_at_10_hz_shaped_as_hokuyo_node_publishes_them(self):
        first = {}
        for topic in SCAN_TOPICS:
            msgs = self.rate_check(self.scans[topic], 10.0)
            frame = topic.split('/')[1]
            for m in msgs:
                self.assertEqual(m.header.frame_id, frame)
                self.assertEqual(len(m.ranges), 682)
                self.assertAlmostEqual(m.angle_min, -2.08621, places=5)
                self.assertAlmostEqual(m.angle_max, 2.09235, places=5)
                self.assertAlmostEqual(m.angle_increment, 0.00613592, places=7)
                self.assertAlmostEqual(m.time_increment, 9.765625e-05, places=10)
                self.assertAlmostEqual(m.scan_time, 0.1, places=6)
                self.assertAlmostEqual(m.range_min, 0.02, places=6)
                self.assertAlmostEqual(m.range_max, 5.6, places=6)
                r = np.asarray(m.ranges)
                self.assertTrue(np.all(np.isposinf(r[~np.isfinite(r)])))
                self.assertGreater(np.sum(np.isfinite(r)), 300)
            first[topic] = np.array([m.header.stamp.to_sec() for m in msgs])
        left, right = first[SCAN_TOPICS[0]], first[SCAN_TOPICS[1]]
        n = min(len(left), len(right))
        phase = np.abs(((right[:n] - left[:n]) + 0.05) % 0.1 - 0.05)
        self.assertTrue(np.all(phase > 0.005), 'the two scanners are not synchronised')

    def test_odom_and_ground_truth_at_50_hz(self):
        for m in self.rate_check(self.odom, 50.0):
            self.assertEqual((m.header.frame_id, m.child_frame_id), ('odom', 'base_footprint'))
        for m in self.rate_check(self.truth, 50.0):
            self.assertEqual(m.header.frame_id, 'world')

    def test_tf_world_odom_base_is_the_ground_truth_and_lasers_are_mounted(self):
        stamp = self.truth.last().header.stamp
        t = self.tf_buffer.lookup_transform('world', 'base_footprint', stamp, rospy.Duration(2.0))
        x, y, yaw = self.truth_pose()
        tr = t.transform
        self.assertLess(math.hypot(tr.translation.x - x, tr.translation.y - y), 0.003)
        self.assertLess(abs(wrap_angle(yaw_of(tr.rotation) - yaw)), 0.003)
        for frame, pose in (('laser_left', (0.10, 0.10, 1.1781)), ('laser_right', (0.10, -0.10, -1.1781))):
            t = self.tf_buffer.lookup_transform('base_footprint', frame, rospy.Time(0), rospy.Duration(2.0))
            tr = t.transform
            self.assertAlmostEqual(tr.translation.x, pose[0], places=6)
            self.assertAlmostEqual(tr.translation.y, pose[1], places=6)
            self.assertAlmostEqual(yaw_of(tr.rotation), pose[2], places=6)

    def test_set_pose_moves_the_ground_truth(self):
        for pose in ((1.5, 3.0, 1.0), (4.0, 1.0, -2.5)):
            self.put_down(*pose)
            x, y, yaw = self.truth_pose()
            self.assertLess(math.hypot(x - pose[0], y - pose[1]), 0.002)
            self.assertLess(abs(wrap_angle(yaw - pose[2])), 0.003)

    def test_a_command_moves_the_robot_and_odometry_follows(self):
        self.put_down(*OPEN_POSE)
        odom0 = self.odom.last().pose.pose.position
        self.drive(0.2, 0.0, 1.0)
        wait_for(self.at_rest, 5.0, 'the base to stop after the last command')
        x, y, yaw = self.truth_pose()
        # 1 s at 0.2 m/s (commands every 50 ms, the last one rides out its 50 ms)
        self.assertAlmostEqual(x - OPEN_POSE[0], 0.2, delta=0.03)
        self.assertLess(abs(y - OPEN_POSE[1]), 0.01)
        odom1 = self.odom.last().pose.pose.position
        self.assertAlmostEqual(math.hypot(odom1.x - odom0.x, odom1.y - odom0.y), x - OPEN_POSE[0], delta=0.01)
        # and it stays at rest: what is checked is 0.3 s more without motion
        time.sleep(0.3)
        self.assertLess(self.truth_distance(x, y), 0.002)

    def test_without_commands_the_base_stops_after_the_timeout(self):
        self.put_down(*OPEN_POSE)
        msg = Twist()
        msg.linear.x = 0.2
        self.cmd.publish(msg)
        time.sleep(2.0)  # what is checked: 2 s with no further command
        x, _, _ = self.truth_pose()
        # 0.6 s timeout + ramps: 0.12 m, not the 0.4 m of 2 s of driving
        self.assertAlmostEqual(x - OPEN_POSE[0], 0.12, delta=0.02)

    def test_a_silenced_scanner_stops_publishing(self):
        try:
            self.right_enabled.publish(Bool(data=False))
            wait_for(lambda: self.silent('/laser_right/scan', '/laser_left/scan'), 5.0, 'laser_right to fall silent')
            start = time.time()
            time.sleep(1.0)  # what is checked: 1 s of it
            self.assertEqual(len(self.scans['/laser_right/scan'].since(start)), 0)
            self.assertGreaterEqual(len(self.scans['/laser_left/scan'].since(start)), 8)
        finally:
            self.right_enabled.publish(Bool(data=True))
        start = time.time()
        wait_for(lambda: self.scans['/laser_right/scan'].since(start), 3.0, 'laser_right to resume')


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'simulator_topics', SimulatorTopics)

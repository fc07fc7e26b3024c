#!/usr/bin/python3
"""rostest node: the simulator as the industrial robot publishes four scanners and obeys linear.y; the
scan_combiner merges the four into one cloud (Teach and docking on them: test/calibration_industrial_check.py).

Started by test/simulator_industrial.test next to a running simulator.
"""
import math
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseStamped, Twist
from sensor_msgs.msg import LaserScan, PointCloud2

from laser_node import cloud, pipeline
from laser_node_ros.harness import wait_for
from simulator_topics_check import Recorder, yaw_of

INDUSTRIAL = pipeline.read_config('simulator_industrial.yaml')
NAMES = [entry['name'] for entry in INDUSTRIAL['scanners']]


class SimulatorIndustrial(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('simulator_industrial_check')
        cls.scans = {name: Recorder('/%s/scan' % name, LaserScan) for name in NAMES}
        cls.truth = Recorder('/ground_truth/pose', PoseStamped)
        cls.clouds = Recorder('/combined_cloud', PointCloud2)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.cmd = rospy.Publisher('/mobile_base/commands/velocity', Twist, queue_size=10)
        wait_for(lambda: all(r.last() is not None for r in [cls.truth] + list(cls.scans.values())),
                 20.0, 'the first message on every topic')
        wait_for(lambda: cls.cmd.get_num_connections(), 10.0, 'the simulator to subscribe')

    def test_1_four_s300_scanners_each_on_its_own_clock_in_its_own_frame(self):
        start = time.time()
        time.sleep(3.0)  # what is checked: 3 s of scans
        first = []
        for name in NAMES:
            msgs = self.scans[name].since(start)
            self.assertGreater(len(msgs), 0.8 * 25 * 3.0, name)
            stamps = np.array([m.header.stamp.to_sec() for m in msgs])
            self.assertAlmostEqual((len(stamps) - 1) / (stamps[-1] - stamps[0]), 25.0, delta=1.25)
            for m in msgs:
                self.assertEqual(m.header.frame_id, name)
                self.assertEqual(len(m.ranges), 541)
                self.assertAlmostEqual(m.angle_increment, math.radians(0.5), places=6)
                self.assertAlmostEqual(m.scan_time, 0.04, places=6)
                self.assertAlmostEqual(m.range_max, 29.0, places=6)
            first.append(stamps[0] % 0.04)
        offsets = np.diff(sorted(first))
        self.assertTrue(np.all(offsets > 1e-4), 'the scanners tick at their own phases: %r' % first)

    def test_2_tf_carries_the_told_mountings_and_the_true_ones_differ(self):
        for entry in INDUSTRIAL['scanners']:
            tf = self.tf_buffer.lookup_transform('base_footprint', entry['name'], rospy.Time(0),
                                                 rospy.Duration(5.0)).transform
            told = entry['pose']
            self.assertAlmostEqual(tf.translation.x, told[0], places=6)
            self.assertAlmostEqual(tf.translation.y, told[1], places=6)
            self.assertAlmostEqual(yaw_of(tf.rotation), told[2], places=5)
            true = rospy.get_param('/simulator/true/%s_pose' % entry['name'])
            self.assertNotEqual(true, told)
            self.assertLess(max(abs(a - b) for a, b in zip(true, told)), 0.02)
        self.assertEqual(len(rospy.get_param('/simulator/true/wheel_scale_errors')), 4)

    def test_3_linear_y_moves_the_robot_sideways(self):
        p = self.truth.last().pose
        x0, y0, yaw0 = p.position.x, p.position.y, yaw_of(p.orientation)
        end = time.time() + 3.0
        while time.time() < end:
            msg = Twist()
            msg.linear.y = 0.2
            self.cmd.publish(msg)
            time.sleep(0.05)  # a controller's command rate, not a wait
        self.cmd.publish(Twist())
        time.sleep(1.5)
        p = self.truth.last().pose
        dx, dy = p.position.x - x0, p.position.y - y0
        # in the robot's frame: sideways (+y), 0.2 m/s for 3 s less the ramps, no forward motion
        side = -math.sin(yaw0) * dx + math.cos(yaw0) * dy
        ahead = math.cos(yaw0) * dx + math.sin(yaw0) * dy
        self.assertGreater(side, 0.45)
        self.assertLess(side, 0.7)
        self.assertLess(abs(ahead), 0.05)

    def test_4_the_combiner_merges_the_four_scanners_stamped_with_the_newest_scan(self):
        start = time.time()
        time.sleep(1.0)
        msgs = self.clouds.since(start)
        self.assertGreater(len(msgs), 0.8 * 25 * 1.0)
        newest = {name: {m.header.stamp for m in self.scans[name].since(start - 1.0)} for name in NAMES}
        for m in msgs[1:]:
            self.assertEqual(cloud.cloud_scanners(m), {0, 1, 2, 3})
            self.assertEqual(m.header.frame_id, 'base_footprint')
            self.assertTrue(any(m.header.stamp in stamps for stamps in newest.values()),
                            'a cloud is stamped with one of its scans (the newest)')


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'simulator_industrial_check', SimulatorIndustrial)

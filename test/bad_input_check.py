#!/usr/bin/python3
"""rostest node: broken scans and files give clear messages, no crash and no motion."""
import math
import os
import sys
import tempfile
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from docking_fixtures import write_calibration  # noqa: E402
from rostest_util import run_captured as run  # noqa: E402
from laser_node_ros.experiments import Harness, Processes  # noqa: E402

BEAMS = 682


def scan(frame, ranges, stamp):
    msg = LaserScan()
    msg.header.frame_id, msg.header.stamp = frame, stamp
    msg.angle_min, msg.angle_max, msg.angle_increment = -2.08621, 2.09235, 0.00613592
    msg.time_increment, msg.scan_time, msg.range_min, msg.range_max = 9.765625e-05, 0.1, 0.02, 5.6
    msg.ranges = ranges
    return msg


class BadInputCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('bad_input_check')
        cls.out = tempfile.mkdtemp(prefix='laser_node_bad_input_')
        os.makedirs(os.path.join(cls.out, 'logs'))
        cls.transform, cls.reference, _ = write_calibration(cls.out)

    def test_broken_scans_no_crash_no_motion(self):
        processes = Processes(os.path.join(self.out, 'logs'))
        h = Harness(self.out, processes, init_node=False)
        commands = []
        rospy.Subscriber('/mobile_base/commands/velocity', Twist,
                         lambda m: commands.append((m.linear.x, m.angular.z)))
        pubs = {side: rospy.Publisher('/laser_%s/scan' % side, LaserScan, queue_size=2) for side in ('left', 'right')}
        odom = rospy.Publisher('/odom', Odometry, queue_size=2)
        proc = h.start_pipeline(self.transform, self.reference)
        cases = [('nan', [math.nan] * BEAMS), ('inf', [math.inf] * BEAMS), ('empty', []),
                 ('wrong length', [1.0] * 500), ('error codes', [0.0] * BEAMS),
                 ('mixed', [math.nan, math.inf, -1.0, 0.0, 1e9] * (BEAMS // 5) + [1.0, 1.0])]
        try:
            time.sleep(4.0)  # the nodes start
            for name, ranges in cases:
                end = time.time() + 1.5
                while time.time() < end:
                    stamp = rospy.Time.now()
                    o = Odometry()
                    o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, 'odom', 'base_footprint'
                    o.pose.pose.orientation.w = 1.0
                    odom.publish(o)
                    for side in pubs:
                        pubs[side].publish(scan('laser_' + side, ranges, stamp))
                    time.sleep(0.1)
            alive = proc.poll() is None
        finally:
            processes.stop(proc)
        self.assertTrue(alive, 'a pipeline node died: see %s' % os.path.join(self.out, 'logs', 'pipeline.log'))
        self.assertTrue(commands, 'the controller published nothing: a zero Twist is expected')
        self.assertEqual([c for c in commands if c != (0.0, 0.0)], [])
        with open(os.path.join(self.out, 'logs', 'pipeline.log')) as f:
            log = f.read()
        self.assertNotIn('Traceback', log)
        self.assertIn('500 ranges', log)

    def test_corrupt_reference_is_refused_clearly(self):
        corrupt = os.path.join(self.out, 'corrupt.pcd')
        with open(corrupt, 'w') as f:
            f.write('# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nthis is not a point cloud\n')
        status, output = run(['rosrun', 'laser_node', 'aligner', '_reference_file:=' + corrupt])
        self.assertEqual(status, 1, output)
        self.assertIn(corrupt, output)
        self.assertIn('calibration', output)
        self.assertNotIn('Traceback', output)

    def test_missing_transform_is_refused_clearly(self):
        missing = os.path.join(self.out, 'nowhere', 'transform.txt')
        status, output = run(['rosrun', 'laser_node', 'scan_combiner', '_transform_file:=' + missing])
        self.assertEqual(status, 1, output)
        self.assertIn('does not exist', output)
        self.assertIn('calibration', output)
        self.assertNotIn('Traceback', output)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'bad_input_check', BadInputCheck)

#!/usr/bin/python3
"""rostest node: the unattended calibration contract (interface.md) against the simulator."""
import math
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import yaml
import rospkg
import rospy
import rostest
from std_msgs.msg import Bool

from laser_node import geometry, icp
from laser_node.msg import CalibrationProgress
from laser_node_ros.harness import wait_for

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rostest_util import run_captured  # noqa: E402


def true_right_to_left():
    """laser_right -> laser_left as the simulator really mounts them (its ~true/... parameters)."""
    left = rospy.get_param('/simulator/true/laser_left_pose')
    right = rospy.get_param('/simulator/true/laser_right_pose')
    return geometry.invert(geometry.se2_to_matrix(*left)) @ geometry.se2_to_matrix(*right)


def calibration(*params, timeout=120):
    """rosrun laser_node calibration with the package's YAML; (exit status, output)."""
    config = os.path.join(rospkg.RosPack().get_path('laser_node'), 'config', 'calibration.yaml')
    subprocess.check_call(['rosparam', 'load', config, '/laser_calibration'])
    # 10-pair cycles check the contract (files, exit status, messages, progress), not the precision (measured
    # in-process): from 20 scan pairs on the yaw's 1-sigma (~0.2 deg) is within the default (docking) mode's gate.
    return run_captured(['rosrun', 'laser_node', 'calibration', '_scans_per_cycle:=10'] + list(params), timeout)


class CalibrationCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('calibration_check')
        cls.out = tempfile.mkdtemp(prefix='laser_node_calibration_')
        cls.silence = rospy.Publisher('/simulator/laser_left_enabled', Bool, queue_size=1, latch=True)
        cls.right_scans_since_left = 0   # laser_right's scans since laser_left's last: is laser_left silent?
        rospy.Subscriber('/laser_left/scan', rospy.AnyMsg, cls.on_left_scan, queue_size=5)
        rospy.Subscriber('/laser_right/scan', rospy.AnyMsg, cls.on_right_scan, queue_size=5)
        cls.progress = []   # the calibration node's ~progress messages, of every run
        rospy.Subscriber('/laser_calibration/progress', CalibrationProgress, cls.progress.append, queue_size=50)
        rospy.wait_for_message('/laser_left/scan', rospy.AnyMsg, timeout=60)

    @classmethod
    def on_left_scan(cls, _):
        cls.right_scans_since_left = 0

    @classmethod
    def on_right_scan(cls, _):
        cls.right_scans_since_left += 1

    def files(self, name):
        return (os.path.join(self.out, name, 'transform.txt'), os.path.join(self.out, name, 'reference.pcd'))

    def test_1_unattended_calibration_saves_both_files(self):
        transform, reference = self.files('good')
        del self.progress[:]
        status, output = calibration('_cycles:=8', '_transform_file:=' + transform, '_reference_file:=' + reference)
        self.assertEqual(status, 0, output[-3000:])
        # Progress after every cycle, on the topic and in the log: the 1-sigma against the mode's target, time left.
        wait_for(lambda: self.progress and self.progress[-1].state != 'averaging', 5.0, 'the last ~progress')
        self.assertEqual([m.cycle for m in self.progress], list(range(1, 9)), self.progress)
        last = self.progress[-1]
        self.assertEqual((last.state, last.mode, last.seconds_left), ('saved', 'docking', 0.0), last)
        self.assertTrue(0.0 < last.sigma_yaw < last.target_yaw * 10 and last.target_xy > 0.0, last)
        self.assertTrue(all(math.isfinite(m.seconds_left) and m.seconds_left > 0.0 for m in self.progress[1:-1]),
                        self.progress)
        self.assertIn('against the target', output)
        m = np.loadtxt(transform)
        dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(true_right_to_left()) @ m)
        self.assertLess(math.hypot(dx, dy), 0.003, output[-3000:])
        self.assertLess(abs(math.degrees(dyaw)), 0.5, output[-3000:])
        points = icp.read_pcd(reference)
        r = np.hypot(points[:, 0], points[:, 1])
        self.assertGreater(len(points), 300)
        self.assertLess(r.max(), 0.8)
        self.assertIn('accepted', output)
        # The report beside the files describes what was saved.
        with open(os.path.join(os.path.dirname(transform), 'calibration_report.yaml')) as f:
            rep = yaml.safe_load(f)
        self.assertEqual(rep['result'], 'saved', rep)
        np.testing.assert_allclose(rep['transform']['matrix'], m, atol=1e-9)
        self.assertGreater(rep['uncertainty']['sigma_yaw_rad'], 0.0)
        self.assertLess(rep['uncertainty']['sigma_yaw_rad'], 0.01)
        self.assertIn('calibration saved', output)

    def test_4_reference_only_keeps_the_transform(self):
        transform, reference = self.files('good')
        self.assertTrue(os.path.exists(transform), 'test_1 makes the calibration this one reuses')
        with open(transform, 'rb') as f:
            before = f.read()
        new_reference = os.path.join(self.out, 'good', 'reference_only.pcd')
        status, output = calibration('_cycles:=2', '_save_transform:=false', '_transform_file:=' + transform,
                                     '_reference_file:=' + new_reference)
        self.assertEqual(status, 0, output[-3000:])
        with open(transform, 'rb') as f:
            self.assertEqual(f.read(), before)
        self.assertGreater(len(icp.read_pcd(new_reference)), 300)

    def test_2_silent_scanner_fails_with_its_name_and_keeps_old_files(self):
        transform, reference = self.files('silent')
        os.makedirs(os.path.dirname(transform))
        for path in (transform, reference):
            with open(path, 'w') as f:
                f.write('made by the user\n')
        self.silence.publish(Bool(data=False))
        wait_for(lambda: self.right_scans_since_left >= 3, 20.0, 'laser_left to fall silent (3 laser_right scans '
                 'without one of laser_left)')
        try:
            status, output = calibration('_cycles:=3', '_scan_timeout:=3.0', '_transform_file:=' + transform,
                                         '_reference_file:=' + reference)
        finally:
            self.silence.publish(Bool(data=True))
        self.assertNotEqual(status, 0, output)
        self.assertIn('/laser_left/scan', output)
        for path in (transform, reference):
            with open(path) as f:
                self.assertEqual(f.read(), 'made by the user\n')

    def test_3_unwritable_output_is_refused_before_aligning(self):
        blocker = os.path.join(self.out, 'a_file')
        with open(blocker, 'w') as f:
            f.write('')
        status, output = calibration('_cycles:=3', '_transform_file:=' + os.path.join(blocker, 't.txt'),
                                     '_reference_file:=' + os.path.join(self.out, 'ok', 'reference.pcd'))
        self.assertNotEqual(status, 0)
        self.assertIn('cannot write', output)
        self.assertNotIn('cycle 1', output)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'calibration_check', CalibrationCheck)

#!/usr/bin/python3
"""rostest node: ~use_tf and the calibration's mounting on TF, against the simulator.

The simulator publishes the mountings "as the robot's description tells them"
on /tf_static (base_footprint -> laser_left, laser_right), as robot_state_publisher
does for a URDF; tf_mounting.test tells it a laser_left mounting other than
~left_to_base's default, so a node that used the parameter would be seen.
"""
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest
import xml.etree.ElementTree as ET

import numpy as np
import rospkg
import rospy
import rostest
import yaml
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage

from laser_node import cloud, files, geometry, mounting

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rostest_util import run_captured  # noqa: E402


def told(name):
    """A scanner's mounting as the simulator publishes it on TF (its ~laser_*_pose), [x, y, yaw]."""
    return rospy.get_param('/simulator/%s_pose' % name)


def true_pose(name):
    return rospy.get_param('/simulator/true/%s_pose' % name)


def rosrun(executable, *args):
    return ['rosrun', 'laser_node', executable] + list(args)


class TfMountingCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('tf_mounting_check')
        cls.out = tempfile.mkdtemp(prefix='laser_node_tf_')
        rospy.wait_for_message('/laser_left/scan', rospy.AnyMsg, timeout=60)
        # transform.txt as a calibration would measure it: the true laser_right in the true laser_left.
        cls.transform = os.path.join(cls.out, 'transform.txt')
        files.write_transform(cls.transform, geometry.invert(geometry.se2_to_matrix(*true_pose('laser_left')))
                              @ geometry.se2_to_matrix(*true_pose('laser_right')))

    def test_1_without_the_transform_on_tf_the_node_refuses_naming_the_frames_and_the_fix(self):
        # The simulator's /tf_static hidden from this node: a robot without the mountings on TF.
        started = time.monotonic()
        status, output = run_captured(rosrun('scan_combiner', '__name:=combiner_without_tf', '_use_tf:=true',
                                             '_tf_timeout:=1.5', '_transform_file:=' + self.transform,
                                             '/tf_static:=/nothing_static', '/tf:=/nothing'), timeout=60)
        self.assertEqual(status, 1, output)
        self.assertIn('no transform base_footprint -> laser_left on TF within 1.5 s', output)
        self.assertIn('robot_state_publisher', output)
        self.assertIn('~use_tf false', output)
        self.assertNotIn('Traceback', output)
        self.assertLess(time.monotonic() - started, 30.0)

    def test_2_scan_combiner_with_use_tf_builds_the_cloud_of_the_mounting_on_tf(self):
        """Two scan_combiners on the same scans: one given laser_left's TF mounting as ~left_to_base, one
        with ~use_tf and a wrong ~left_to_base. Their clouds are the same."""
        clouds = {'tf': {}, 'param': {}}
        lock = threading.Lock()

        def keep(msg, which):
            with lock:
                clouds[which][msg.header.stamp.to_nsec()] = cloud.cloud_to_points(msg)
        subs = [rospy.Subscriber('/%s_cloud' % which, PointCloud2, keep, which, queue_size=20) for which in clouds]
        left = told('laser_left')
        procs = [subprocess.Popen(rosrun('scan_combiner', '__name:=combiner_tf', '_use_tf:=true',
                                         '_left_to_base:=[0.0, 0.0, 0.0]', '_transform_file:=' + self.transform,
                                         'combined_cloud:=/tf_cloud'),
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True),
                 subprocess.Popen(rosrun('scan_combiner', '__name:=combiner_param',
                                         '_left_to_base:=[%r, %r, %r]' % tuple(left),
                                         '_transform_file:=' + self.transform, 'combined_cloud:=/param_cloud'),
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)]
        try:
            deadline = time.monotonic() + 60.0
            same = []
            while time.monotonic() < deadline and len(same) < 5:
                with lock:
                    common = sorted(set(clouds['tf']) & set(clouds['param']))
                    same = [s for s in common if clouds['tf'][s].shape == clouds['param'][s].shape]
                time.sleep(0.1)
        finally:
            for sub in subs:
                sub.unregister()
            outputs = []
            for proc in procs:
                proc.terminate()
                outputs.append(proc.communicate(timeout=30)[0])
        self.assertGreaterEqual(len(same), 5, '%d tf clouds, %d param clouds, %d common stamps\n%s'
                                % (len(clouds['tf']), len(clouds['param']), len(common), '\n'.join(outputs)))
        for stamp in same:
            np.testing.assert_allclose(clouds['tf'][stamp], clouds['param'][stamp], atol=1e-6)
        self.assertGreater(len(clouds['tf'][same[0]]), 100)
        self.assertIn('laser_left mounting from TF', outputs[0])

    def test_3_calibration_with_use_tf_publishes_and_writes_laser_right_in_base_footprint(self):
        published = []

        def keep(msg):
            if msg._connection_header.get('callerid') == '/laser_calibration':
                published.extend(msg.transforms)
        sub = rospy.Subscriber('/tf_static', TFMessage, keep, queue_size=10)
        transform = os.path.join(self.out, 'calibrated', 'transform.txt')
        config = os.path.join(rospkg.RosPack().get_path('laser_node'), 'config', 'calibration.yaml')
        subprocess.check_call(['rosparam', 'load', config, '/laser_calibration'])
        # Short cycles with the uncertainty gate opened, as calibration_check.py: the files and the
        # frames are checked here, not the precision.
        status, output = run_captured(rosrun('calibration', '_scans_per_cycle:=10', '_max_sigma_yaw:=0.01',
                                             '_max_sigma_xy:=0.005', '_cycles:=8', '_use_tf:=true',
                                             '_publish_tf:=true', '_left_to_base:=[0.0, 0.0, 0.0]',
                                             '_transform_file:=' + transform,
                                             '_reference_file:=' + os.path.join(self.out, 'calibrated', 'ref.pcd')),
                                      timeout=200)
        sub.unregister()
        self.assertEqual(status, 0, output[-3000:])
        # Where laser_right is in base_footprint for the robot's description: laser_left as told (TF)
        # followed by what the calibration measured (the true right -> left).
        expected = geometry.se2_to_matrix(*told('laser_left')) @ geometry.invert(
            geometry.se2_to_matrix(*true_pose('laser_left'))) @ geometry.se2_to_matrix(*true_pose('laser_right'))
        ex, ey, eyaw = geometry.matrix_to_se2(expected)

        def close(matrix, what):
            x, y, yaw = geometry.matrix_to_se2(matrix)
            self.assertLess(math.hypot(x - ex, y - ey), 0.003, '%s: %r vs %r' % (what, (x, y, yaw), (ex, ey, eyaw)))
            self.assertLess(abs(math.degrees(geometry.wrap_angle(yaw - eyaw))), 0.5, what)

        # On /tf_static: laser_right only (laser_left is the description's, on TF already).
        self.assertEqual(sorted({(t.header.frame_id, t.child_frame_id) for t in published}),
                         [('base_footprint', 'laser_right')], output[-3000:])
        t = published[-1].transform
        close(mounting.pose_matrix((t.translation.x, t.translation.y, t.translation.z),
                                   (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)), '/tf_static')
        # The URDF joint beside the transform file places it there too, and the report names it.
        urdf, static_tf = mounting.mounting_files(transform)
        origin = ET.fromstring(open(urdf).read().split('-->')[-1]).find('origin')
        x, y, _ = [float(v) for v in origin.get('xyz').split()]
        yaw = float(origin.get('rpy').split()[2])
        close(geometry.se2_to_matrix(x, y, yaw), urdf)
        self.assertIn('static_transform_publisher', open(static_tf).read())
        with open(os.path.join(os.path.dirname(transform), 'calibration_report.yaml')) as f:
            report = yaml.safe_load(f)
        self.assertEqual(report['laser_right_mounting']['urdf_file'], urdf)
        self.assertEqual(report['laser_right_mounting']['laser_left_from'], 'TF')
        self.assertTrue(report['laser_right_mounting']['published_on_tf_static'])


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'tf_mounting_check', TfMountingCheck)

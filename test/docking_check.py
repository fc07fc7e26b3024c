#!/usr/bin/python3
"""rostest node: the docking pipeline against the simulator, closed loop.

Calibrates at the goal with the real calibration node at its default (docking mode), then runs
pipeline.launch from several starts and checks the robot on the ground truth.
"""
import json
import math
import os
import tempfile
import unittest

import yaml

import rospy
import rostest
from geometry_msgs.msg import Twist
from std_msgs.msg import Bool

from laser_node.geometry import compose_se2, relative_se2
from laser_node_ros.harness import FINISHED, Harness, Processes, wait_for, wait_until

GOAL = (4.73, 2.1, 0.0)


class CalibratedAtTheGoal(unittest.TestCase):
    """Calibrated with the real calibration node at GOAL before the first test (node `node_name`).

    `~calibration_dir` (optional): a folder shared by the suites that run the same simulated robot
    (world and seed): the first one calibrates into it, the later ones dock on that calibration.
    """
    node_name = 'docking_check'

    @classmethod
    def setUpClass(cls):
        rospy.init_node(cls.node_name)
        cls.out = tempfile.mkdtemp(prefix='laser_node_%s_' % cls.node_name)
        os.makedirs(os.path.join(cls.out, 'logs'))
        cls.processes = Processes(os.path.join(cls.out, 'logs'))
        # Runs even when setUpClass fails after starting processes (tearDownClass would not).
        cls.addClassCleanup(cls.processes.stop_all)
        cls.h = Harness(cls.out, cls.processes, init_node=False)
        cls.h.wait_ground_truth(60.0)
        shared = rospy.get_param('~calibration_dir', '')
        folder = shared or cls.out
        cls.transform = os.path.join(folder, 'transform.txt')
        cls.reference = os.path.join(folder, 'reference.pcd')
        # Written last, once both files are: a folder without it holds no calibration.
        goal_file = os.path.join(folder, 'goal.json')
        cls.h.place(GOAL)
        if os.path.exists(goal_file):
            with open(goal_file) as f:
                cls.goal = tuple(json.load(f)['goal'])
            return
        # The calibration as an integrator runs it: the node's default (docking mode, until its target 1-sigma).
        started = cls.h.now()
        cls.goal = cls.h.calibrate(cls.transform, cls.reference, 0)
        cls.calibration_seconds = cls.h.now() - started
        with open(os.path.join(folder, 'calibration_report.yaml')) as f:
            cls.calibration_report = yaml.safe_load(f)
        if shared:
            with open(goal_file + '.tmp', 'w') as f:
                json.dump({'goal': list(cls.goal), 'calibrated_by': cls.node_name}, f)
            os.replace(goal_file + '.tmp', goal_file)

    def wait_state(self, wanted, timeout):
        """The controller's last state of those `wanted`, once it has said one within `timeout` [s ROS], or None."""
        return wait_until(lambda: self.h.last_state(wanted), timeout, clock=self.h.now, period=0.05)


class DockingCheck(CalibratedAtTheGoal):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.silence = rospy.Publisher('/simulator/laser_right_enabled', Bool, queue_size=1, latch=True)
        cls.commands = []   # (ROS time of receipt, linear.x [m/s]): when the controller said stop
        rospy.Subscriber('/mobile_base/commands/velocity', Twist,
                         lambda m: cls.commands.append((rospy.get_time(), m.linear.x)), queue_size=50)

    def test_0_the_default_calibration_ends_within_two_minutes_saved(self):
        """The default calibration at the thesis dock: saved, at its mode's target, in under 2 min of ROS time
        (node start and scanning); the dockings after it (the tests below) meet the accuracy."""
        report = getattr(self, 'calibration_report', None)
        if report is None:
            self.skipTest('docking on the calibration another suite made (~calibration_dir)')
        self.assertEqual(report['result'], 'saved', report['reason'])
        self.assertEqual(report['mode']['precision'], 'docking', report['mode'])
        self.assertLess(self.calibration_seconds, 120.0, report['cycles'])
        targets, weakest = report['uncertainty']['targets'], report['uncertainty']['weakest_translation']
        self.assertLessEqual(weakest['sigma_m'], targets['sigma_xy_m'])
        self.assertLessEqual(report['uncertainty']['sigma_yaw_rad'], targets['sigma_yaw_rad'])
        self.assertTrue(os.path.exists(self.transform) and os.path.exists(self.reference))

    def start_at(self, start_in_goal):
        start = compose_se2(self.goal, start_in_goal)
        self.h.place(start)
        self.h.states = []
        return start, self.h.start_pipeline(self.transform, self.reference)

    def test_1_docks_from_half_a_metre_within_a_centimetre(self):
        _, proc = self.start_at((-0.5, 0.04, 0.12))
        try:
            state = self.wait_state(FINISHED, 90.0)
            self.h.wait_at_rest()
            final = self.h.mean_pose(0.5)
        finally:
            self.processes.stop(proc)
        dx, dy, dyaw = relative_se2(self.goal, final)
        results = os.environ.get('ROS_TEST_RESULTS_DIR')
        if results:  # for the speed-factor comparison in test_docking_ros.py
            with open(os.path.join(results, 'docking_result.json'), 'w') as f:
                json.dump({'state': state, 'dx': dx, 'dy': dy, 'dyaw': dyaw}, f)
        self.assertEqual(state, 'docked', self.h.states)
        self.assertLess(math.hypot(dx, dy), 0.01)
        self.assertLess(abs(math.degrees(dyaw)), 1.0)

    def test_2_silenced_scanner_stops_the_robot_within_half_a_second(self):
        _, proc = self.start_at((-1.0, 0.0, 0.05))
        try:
            self.assertEqual(self.wait_state(('driving',), 30.0), 'driving', self.h.states)
            # Silenced in full drive, not as it sets off: 5 cm on, it is at the drive speed.
            driving_from = self.h.ground_truth[1]
            wait_for(lambda: math.hypot(*relative_se2(driving_from, self.h.ground_truth[1])[:2]) > 0.05, 10.0,
                     'the robot to drive 5 cm', clock=self.h.now)
            self.silence.publish(Bool(data=False))
            silenced = self.h.now()
            # What is checked: where the robot is 0.5 s after the silencing, and that it stays there 1.5 s more.
            # Each a mean over the next 60 ms (3 ground-truth poses): one pose is 0.3 mm noisy per axis.
            self.h.watch(0.5)
            at_half_second = self.h.mean_pose(0.06)
            self.h.watch(1.4)
            later = self.h.mean_pose(0.06)
        finally:
            self.silence.publish(Bool(data=True))
            self.processes.stop(proc)
        dx, dy, dyaw = relative_se2(at_half_second, later)
        stop = next((t for t, v in self.commands if t >= silenced and v == 0.0), None)
        said = 'the first zero command %s' % ('%.3f s after the silencing' % (stop - silenced) if stop else 'never came')
        if stop:
            moving = [t - silenced for t, v in self.commands if stop < t < silenced + 2.0 and v != 0.0]
            if moving:
                said += '; %d moving commands after it, from %.3f s' % (len(moving), moving[0])
        rospy.loginfo('docking_check: silenced; %s; %.1f mm moved after 0.5 s', said, math.hypot(dx, dy) * 1e3)
        # 1.5 s more at the drive speed would be 10 cm; stopped means under a millimetre (ground-truth noise).
        self.assertLess(math.hypot(dx, dy), 0.002, 'still moving %.1f mm after 0.5 s (%s)' % (
            math.hypot(dx, dy) * 1e3, said))
        self.assertLess(abs(dyaw), 0.005)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'docking_check', DockingCheck)

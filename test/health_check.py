#!/usr/bin/python3
"""rostest node: the pipeline's health on /diagnostics and its live tuning (test/health.test).

Calibrated at the goal, the pipeline started without autostart: both scanners OK, the fit OK; the right
scanner silenced is an ERROR naming it and comes back OK; the controller's speeds changed through
dynamic_reconfigure's client are taken in range, refused or clamped outside it, and a Dock goal then
drives no faster than the new speed.
"""
import math
import threading
import time
import unittest

import actionlib
import dynamic_reconfigure.client
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from std_msgs.msg import Bool

from laser_node import geometry
from laser_node.msg import DockAction, DockGoal
from laser_node_ros.harness import wait_for

from docking_check import CalibratedAtTheGoal

LEFT, RIGHT = 'scan_combiner: laser_left', 'scan_combiner: laser_right'


class HealthCheck(CalibratedAtTheGoal):
    node_name = 'health_check'

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.lock = threading.Lock()
        cls.statuses = {}    # name -> (wall time received, DiagnosticStatus)
        rospy.Subscriber('/diagnostics', DiagnosticArray, cls.on_diagnostics, queue_size=20)
        cls.silence = rospy.Publisher('/simulator/laser_right_enabled', Bool, queue_size=1, latch=True)
        cls.pipeline = cls.h.start_pipeline(cls.transform, cls.reference, autostart=False)

    @classmethod
    def on_diagnostics(cls, msg):
        with cls.lock:
            for status in msg.status:
                cls.statuses[status.name] = (time.monotonic(), status)

    def status_since(self, name, since):
        """The last status `name` received after wall time `since`, or None."""
        with self.lock:
            received, status = self.statuses.get(name, (None, None))
        return status if received is not None and received > since else None

    def wait_status(self, name, wanted, timeout, what):
        """The first status `name` published from now on for which wanted(status) holds; a failure saying
        `what` was waited for and the last status seen."""
        since = time.monotonic()

        def found():
            status = self.status_since(name, since)
            return status if status is not None and wanted(status) else None
        try:
            return wait_for(found, timeout, what)
        except RuntimeError:
            last = self.status_since(name, 0.0)
            self.fail('%s: no %s in %g s; last: %s' % (
                name, what, timeout, None if last is None else '%d %s' % (last.level, last.message)))

    def wait_level(self, name, level, timeout):
        return self.wait_status(name, lambda s: s.level == level, timeout, 'level %d' % level)

    def test_1_both_scanners_and_the_fit_are_ok(self):
        for name in (LEFT, RIGHT, 'aligner: fit', 'controller: docking'):
            status = self.wait_level(name, DiagnosticStatus.OK, 60.0)
            self.assertTrue(status.message, name)
        rate = {v.key: v.value for v in self.status_since(LEFT, 0.0).values}['rate [Hz]']
        self.assertAlmostEqual(float(rate), 10.0, delta=1.5)
        for name in ('scan_combiner: pairing', 'aligner: latency'):
            status = self.status_since(name, 0.0)
            self.assertIsNotNone(status, name)
            self.assertNotEqual(status.level, DiagnosticStatus.ERROR, '%s: %s' % (name, status.message))
        self.assertIsNone(self.pipeline.poll())

    def test_2_a_silenced_scanner_is_an_error_that_names_it(self):
        try:
            self.silence.publish(Bool(data=False))
            status = self.wait_level(RIGHT, DiagnosticStatus.ERROR, 30.0)
            self.assertIn('laser_right: no scan for', status.message)
            left = self.status_since(LEFT, 0.0)
            self.assertEqual(left.level, DiagnosticStatus.OK, left.message)
            # Never OK on one scanner: its clouds are untrusted (WARN), or none come at all (ERROR: the
            # pairing publishes a lone scanner only when it waited past single_timeout).
            fit = self.wait_status('aligner: fit', lambda s: s.level != DiagnosticStatus.OK, 30.0, 'WARN or ERROR')
            self.assertTrue('one scanner only' in fit.message or 'no combined cloud' in fit.message, fit.message)
        finally:
            self.silence.publish(Bool(data=True))
        self.wait_level(RIGHT, DiagnosticStatus.OK, 30.0)

    def test_3_controller_speeds_tuned_live_within_their_ranges(self):
        from laser_node import pipeline
        fine_speed = pipeline.node_values('controller')['fine_speed']   # the precise profile's, in force
        client = dynamic_reconfigure.client.Client('controller', timeout=30.0)
        # In range: taken.
        config = client.update_configuration({'drive_speed': 0.05, 'far_drive_speed': 0.08, 'backoff_speed': 0.08})
        self.assertEqual((config['drive_speed'], config['far_drive_speed'], config['backoff_speed']),
                         (0.05, 0.08, 0.08))
        self.assertEqual(rospy.get_param('/controller/far_drive_speed'), 0.08)
        # Above the cfg's max (the table's <= 0.3): clamped to it by dynamic_reconfigure, which is in range.
        self.assertEqual(client.update_configuration({'far_drive_speed': 1.0})['far_drive_speed'], 0.3)
        # Clamped to the cfg's min 0, which '> 0' excludes: refused, the old value kept.
        self.assertEqual(client.update_configuration({'fine_speed': -1.0})['fine_speed'], fine_speed)
        # Against the table's order (min_angular_speed < max_angular_speed): both kept.
        config = client.update_configuration({'min_angular_speed': 0.7})
        self.assertEqual((config['min_angular_speed'], config['max_angular_speed']), (0.06, 0.6))
        # The server answers still, and the parameter server holds what is in force.
        self.assertEqual(client.update_configuration({'far_drive_speed': 0.08})['far_drive_speed'], 0.08)
        self.assertEqual(rospy.get_param('/controller/fine_speed'), fine_speed)
        self.assertEqual(rospy.get_param('/controller/min_angular_speed'), 0.06)
        aligner = dynamic_reconfigure.client.Client('aligner', timeout=30.0)
        self.assertEqual(aligner.update_configuration({'min_inlier_fraction': 0.7})['min_inlier_fraction'], 0.7)
        self.assertEqual(aligner.update_configuration({'lost_fitness': -1.0})['lost_fitness'], 0.0004)
        self.assertEqual(aligner.update_configuration({'min_inlier_fraction': 0.6})['min_inlier_fraction'], 0.6)
        self.assertIsNone(self.pipeline.poll(), 'the pipeline stopped after a refused reconfigure')

        # The next goal docks with the speeds now in force: never faster forward than 0.08 m/s
        # (the default far_drive_speed, faster, drives from 0.7 m out).
        commands = []
        sub = rospy.Subscriber('mobile_base/commands/velocity', Twist, lambda m: commands.append(m.linear.x),
                               queue_size=50)
        self.h.place(geometry.compose_se2(self.goal, (-0.7, 0.03, 0.05)))
        dock = actionlib.SimpleActionClient('controller/dock', DockAction)
        self.assertTrue(dock.wait_for_server(rospy.Duration(30.0)))
        dock.send_goal(DockGoal())
        self.assertTrue(dock.wait_for_result(rospy.Duration(300.0)), 'the Dock goal never ended')
        sub.unregister()
        result = dock.get_result()
        self.assertTrue(result.success, result.error_msg)
        self.assertTrue(commands and max(commands) > 0.0, 'no forward motion at all')
        self.assertLessEqual(max(commands), 0.08 + 1e-9)
        dx, dy, _ = geometry.relative_se2(self.goal, self.h.mean_pose(0.5))
        self.assertLess(math.hypot(dx, dy), 0.005)
        self.wait_level('controller: docking', DiagnosticStatus.OK, 10.0)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'health_check', HealthCheck)

#!/usr/bin/python3
"""rostest node: with the dock gone, the pipeline keeps the robot still and says it is searching.

The autostart goal is a Dock goal: after ~acquire_timeout without a fit it retries (nothing to back off
from: it looks again, and says 'retrying'), and fails after its last retry, past the 15 s watched here.
"""
import math
import os
import sys
import tempfile
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from docking_fixtures import write_calibration  # noqa: E402
from laser_node.geometry import relative_se2  # noqa: E402
from laser_node_ros.harness import Harness, Processes, wait_until  # noqa: E402


class NoDockCheck(unittest.TestCase):
    def test_robot_does_not_move(self):
        rospy.init_node('no_dock_check')
        out = tempfile.mkdtemp(prefix='laser_node_nodock_')
        os.makedirs(os.path.join(out, 'logs'))
        transform, reference, _ = write_calibration(out)
        processes = Processes(os.path.join(out, 'logs'))
        h = Harness(out, processes, init_node=False)
        commands = []
        rospy.Subscriber('/mobile_base/commands/velocity', Twist,
                         lambda m: commands.append((m.linear.x, m.angular.z)))
        h.wait_ground_truth(60.0)
        start = h.mean_pose(0.5)
        proc = h.start_pipeline(transform, reference)
        try:
            # Starting three nodes takes seconds on a busy machine: watch from the controller's first state.
            wait_until(lambda: h.states or proc.poll() is not None, 60.0, period=0.05)
            self.assertTrue(h.states, 'the controller never said its state: see %s' % os.path.join(out, 'logs'))
            h.watch(15.0)  # what is checked: 15 s without the dock, and the robot does not move
            end = h.mean_pose(0.5)
        finally:
            processes.stop(proc)
        dx, dy, dyaw = relative_se2(start, end)
        self.assertLess(math.hypot(dx, dy), 0.002)
        self.assertLess(abs(dyaw), 0.005)
        self.assertTrue(commands, 'the controller published no Twist at all: zero commands are expected')
        self.assertEqual([c for c in commands if c != (0.0, 0.0)], [])
        said = {s for _, s in h.states}
        self.assertIn('searching', said)
        self.assertLessEqual(said, {'searching', 'retrying'})


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'no_dock_check', NoDockCheck)

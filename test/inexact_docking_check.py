#!/usr/bin/python3
"""rostest node: docking from along the left board on a robot that is not as told.

The simulator (docking_inexact.test) mounts the scanners millimetres and a
degree from `~left_to_base` and turns about a point off base_footprint. The
real calibration and pipeline nodes must still dock within 2 mm at the goal
heading, and never end turned away from it.
"""
import math

import rospy
import rostest

from docking_check import CalibratedAtTheGoal
from laser_node.geometry import compose_se2, relative_se2
from laser_node_ros.harness import FINISHED

LEFT_BOARD_START = (-0.7, 0.65, -0.45)   # in the goal's frame [m, m, rad]


class InexactDockingCheck(CalibratedAtTheGoal):
    node_name = 'inexact_docking_check'

    def test_docks_from_the_left_board_within_two_millimetres(self):
        true_left = rospy.get_param('/simulator/true/laser_left_pose')
        self.assertGreater(abs(true_left[2] - 1.1781), 0.015, 'the simulator runs the inexact robot')
        self.h.place(compose_se2(self.goal, LEFT_BOARD_START))
        self.h.states = []
        proc = self.h.start_pipeline(self.transform, self.reference)
        try:
            self.wait_state(FINISHED, 120.0)
            self.h.wait_at_rest()
            final = self.h.mean_pose(0.5)
        finally:
            self.processes.stop(proc)
        states = [s for _, s in self.h.states]
        dx, dy, dyaw = relative_se2(self.goal, final)
        self.assertIn('docked', states, self.h.states)
        self.assertLess(abs(math.degrees(dyaw)), 0.5, 'ended %.2f deg from the goal heading' % math.degrees(dyaw))
        self.assertLess(math.hypot(dx, dy), 0.002, 'ended %.2f mm from the goal' % (math.hypot(dx, dy) * 1e3))


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'inexact_docking_check', InexactDockingCheck)

#!/usr/bin/python3
"""rostest node: rviz with launch/docking.rviz, in a real X server (Xvfb), draws the docking (test/rviz.test).

Xvfb on a display it picks itself (-displayfd: free among other developers' servers), rviz with the
package's config on it, against the simulator. Before the pipeline runs, rviz has drawn the world and
none of the controller's marker colours; with the pipeline (calibrated in-process, no autostart), the
controller's ~markers say idle with the goal where the ground truth has it; then, during a Dock goal,
screenshots (PIL's ImageGrab of the display) are taken until each marker colour shows. The last one is
saved as docking_rviz.png in ROS_TEST_RESULTS_DIR.

Rendering: Mesa's GLX in Xvfb (software, llvmpipe), as Debian installs it; no GPU, no LIBGL_* variable.
"""
import math
import os
import select
import subprocess
import sys
import tempfile
import time
import unittest

import actionlib
import numpy as np
import rospy
import rostest
from nav_msgs.msg import Odometry
from PIL import ImageGrab
from visualization_msgs.msg import Marker, MarkerArray

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from docking_fixtures import write_calibration  # noqa: E402
from laser_node import files, markers  # noqa: E402
from laser_node.geometry import compose_se2, quaternion_yaw, relative_se2  # noqa: E402
from laser_node.msg import DockAction, DockGoal  # noqa: E402
from laser_node.sim.messages import _COLOURS as WORLD_COLOURS  # noqa: E402
from laser_node_ros.harness import Harness, Processes, package_path, stop_group, wait_for  # noqa: E402

SCREEN = (1200, 846)     # the window geometry launch/docking.rviz asks for, at (0, 0)
COLOUR_TOLERANCE = 40    # per channel [0-255]: antialiased edges and rviz's shading stay within
MIN_MARKER_PIXELS = 30   # of each marker colour: an arrow 0.3 m long at the view's 150 px/m is hundreds
MIN_COLOURS = 64         # distinct colours of a drawn rviz window (a blank or one-colour screen has a few)
START_IN_GOAL = (-1.0, 0.1, 0.1)   # [m, m, rad]: the robot's body clear of the staging arrow, 0.5 m out


def pose_of(marker):
    p = marker.pose
    return p.position.x, p.position.y, quaternion_yaw(p.orientation)


def colour_pixels(image, colour):
    """How many pixels of `image` show `colour` (RGBA in [0, 1]) within COLOUR_TOLERANCE."""
    rgb = np.asarray(image.convert('RGB'), dtype=int)
    target = np.array([round(255 * c) for c in colour[:3]])
    return int(np.all(np.abs(rgb - target) <= COLOUR_TOLERANCE, axis=2).sum())


def distinct_colours(image):
    return len(image.convert('RGB').getcolors(maxcolors=1 << 24))


MARKER_COLOURS = {'goal': markers.GOAL_COLOUR, 'staging': markers.STAGING_COLOUR,
                  'dock_outline': markers.OUTLINE_COLOUR}


def start_xvfb(log_dir, timeout=20.0):
    """(process, display) of an Xvfb that chose a free display itself and said so on a pipe."""
    read_end, write_end = os.pipe()
    log = open(os.path.join(log_dir, 'xvfb.log'), 'ab')
    proc = subprocess.Popen(['Xvfb', '-displayfd', str(write_end), '-screen', '0', '%dx%dx24' % SCREEN,
                             '-nolisten', 'tcp'], stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            pass_fds=(write_end,), start_new_session=True)
    os.close(write_end)
    said = b''
    deadline = time.monotonic() + timeout
    while not said.endswith(b'\n'):
        ready, _, _ = select.select([read_end], [], [], max(0.0, deadline - time.monotonic()))
        chunk = os.read(read_end, 16) if ready else b''
        if not chunk:
            stop_group(proc)
            raise RuntimeError('Xvfb said no display within %g s: see %s' % (timeout, log.name))
        said += chunk
    os.close(read_end)
    return proc, ':' + said.decode().strip()


class RvizCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('rviz_check')
        cls.out = tempfile.mkdtemp(prefix='laser_node_rviz_')
        cls.logs = os.path.join(cls.out, 'logs')
        os.makedirs(cls.logs)
        cls.processes = Processes(cls.logs)
        cls.addClassCleanup(cls.processes.stop_all)
        cls.h = Harness(cls.out, cls.processes, init_node=False)
        cls.markers = {}   # ns: the last Marker of the controller's ~markers
        cls.robot = None   # the last odometry pose (odom frame)
        rospy.Subscriber('/controller/markers', MarkerArray, cls.on_markers, queue_size=5)
        rospy.Subscriber('/odom', Odometry, cls.on_odom, queue_size=5)
        cls.transform, cls.reference, cls.goal = write_calibration(cls.out)
        cls.h.wait_ground_truth(60.0)
        cls.h.place(compose_se2(cls.goal, START_IN_GOAL))
        xvfb, cls.display = start_xvfb(cls.logs)
        cls.processes.children.insert(0, xvfb)   # stopped last, after rviz
        os.environ['DISPLAY'] = cls.display   # for rviz, started next
        cls.rviz = cls.processes.start('rviz', ['rviz', '-d', package_path('launch', 'docking.rviz')])
        cls.pipeline = None
        cls.started = time.monotonic()

    @classmethod
    def on_markers(cls, msg):
        for m in msg.markers:
            cls.markers[m.ns] = m

    @classmethod
    def on_odom(cls, msg):
        p = msg.pose.pose
        cls.robot = (p.position.x, p.position.y, quaternion_yaw(p.orientation))

    def screenshot(self):
        self.assertIsNone(self.rviz.poll(), 'rviz exited (%s): see %s' % (self.rviz.returncode, self.logs))
        return ImageGrab.grab(xdisplay=self.display)

    def shown(self, ns_state=None):
        """The markers of every namespace, drawn (ADD), when the state text starts with one of `ns_state`."""
        found = dict(self.markers)
        if not all(ns in found and found[ns].action == Marker.ADD for ns in ('goal', 'staging', 'dock_outline',
                                                                               'state')):
            return None
        if ns_state and not found['state'].text.startswith(ns_state):
            return None
        return found

    def test_1_rviz_draws_the_world_before_the_pipeline_and_no_marker_colour(self):
        def drawn():
            image = self.screenshot()
            dock = colour_pixels(image, WORLD_COLOURS['dock'] + (1.0,))   # the simulator's wooden dock
            return image if distinct_colours(image) >= MIN_COLOURS and dock >= MIN_MARKER_PIXELS else None

        image = wait_for(drawn, 120.0, 'rviz to draw the simulated world on %s (see %s)' % (self.display, self.logs),
                         period=0.5)
        print('rviz drew the world %.1f s after it started' % (time.monotonic() - self.started))
        for ns, colour in MARKER_COLOURS.items():
            self.assertLess(colour_pixels(image, colour), MIN_MARKER_PIXELS,
                            '%s colour on screen before any controller ran' % ns)

    def test_2_idle_markers_put_the_goal_where_the_ground_truth_has_it(self):
        type(self).pipeline = self.h.start_pipeline(self.transform, self.reference, autostart=False)
        found = wait_for(lambda: self.shown(('idle',)), 90.0, "the controller's markers with the state idle")
        self.h.wait_at_rest()
        robot, goal = self.robot, pose_of(self.markers['goal'])
        seen = relative_se2(robot, goal)
        truth = relative_se2(self.h.mean_pose(0.3), self.goal)
        # The package's base_footprint is not quite the simulated body's (its robot's mounting errors).
        self.assertLess(math.hypot(seen[0] - truth[0], seen[1] - truth[1]), 0.02, (seen, truth))
        self.assertLess(abs(seen[2] - truth[2]), 0.03, (seen, truth))
        staging = relative_se2(goal, pose_of(found['staging']))
        self.assertEqual(tuple(round(v, 6) for v in staging), (-0.5, 0.0, 0.0))
        self.assertGreater(len(found['dock_outline'].points), 40)
        self.assertEqual(found['state'].header.frame_id, 'base_footprint')

    def test_3_during_a_dock_goal_rviz_shows_every_marker(self):
        if self.pipeline is None:
            self.skipTest('the pipeline did not start (test_2)')
        client = actionlib.SimpleActionClient('controller/dock', DockAction)
        self.assertTrue(client.wait_for_server(rospy.Duration(30.0)), 'no controller/dock action server')
        client.send_goal(DockGoal())
        try:
            wait_for(lambda: self.shown(('searching', 'turning', 'driving', 'fine')), 30.0,
                     'markers of a running Dock goal')

            def all_colours():
                image = self.screenshot()
                counts = {ns: colour_pixels(image, c) for ns, c in MARKER_COLOURS.items()}
                return (image, counts) if min(counts.values()) >= MIN_MARKER_PIXELS else None

            image, counts = wait_for(all_colours, 60.0, 'rviz to draw the goal, staging and outline markers',
                                     period=0.5)
        finally:
            client.cancel_goal()
        print('marker pixels %s, %d colours, %.1f s after rviz started' % (
            counts, distinct_colours(image), time.monotonic() - self.started))
        self.assertGreaterEqual(distinct_colours(image), MIN_COLOURS)
        path = os.path.join(os.environ.get('ROS_TEST_RESULTS_DIR', self.out), 'docking_rviz.png')
        files.atomic_write(path, lambda tmp: image.save(tmp, 'PNG'))
        print('screenshot: %s' % path)


if __name__ == '__main__':
    rostest.rosrun('laser_node', 'rviz_check', RvizCheck)

"""controller: drives the robot onto the goal; the docking server (Dock, Undock, Teach actions).

Two parts in one node: the regulation (laser_node_ros.regulation: the
session it steps, cmd_vel, ~state, the obstacle check) and the docking server
(laser_node_ros.docking_server: the actions and the dock database services).
With ~autostart it sends itself a Dock goal onto the default dock at start,
as in the thesis' experiment, with every rule of a Dock goal (its deadline
~autostart_max_time); then, as without it, it waits for goals. Each goal is
one laser_node.docking session (retries from the staging pose, a timeout on
every phase, waits for a lost dock or something in the path); a named dock's
reference is handed to the aligner (its set_reference service) before the
robot moves. Cancelling a goal publishes a zero Twist at once. Between goals
the node publishes nothing, so that teleop can drive the robot.

Action servers (actionlib, in this node's namespace: /controller/dock, ...)
  ~dock (laser_node/Dock)          dock_id ('' = the calibration's reference), max_time [s]
  ~undock (laser_node/Undock)      straight back out along the dock's axis, on odometry
  ~teach (laser_node/Teach)        average still scans at the goal into a named dock's reference

Services
  ~list_docks (laser_node/ListDocks), ~remove_dock (laser_node/RemoveDock)

Subscribed topics
  target (laser_node/Target)       where the goal is, seen from the robot
  odom (nav_msgs/Odometry)         the base's odometry, to bridge the Targets' latency
  combined_cloud, aligned_reference (sensor_msgs/PointCloud2)  paired by stamp: what is in the path
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan)    only while teaching
                                   (or each topic of the scan_combiner's scanner list)

Published topics
  cmd_vel (geometry_msgs/Twist)    remap to /mobile_base/commands/velocity for a TurtleBot 2;
                                   zero whenever in doubt (no fresh good Target), silent between goals
  ~state (std_msgs/String, latched) searching, turning, driving, fine, final_turn, docked, failed,
                                   waiting, backing_off, undocking, teaching, idle
  ~markers (visualization_msgs/MarkerArray)  for rviz at ~marker_rate: goal, staging pose, dock outline, state
                                   (laser_node_ros.markers)

Diagnostics (/diagnostics, laser_node_ros.health): the state and its detail, lost while a goal runs.
Live tuning (dynamic_reconfigure, cfg/Controller.cfg): the speeds, gains, tolerances and the fitness
gate (laser_node.tuning.TUNABLE), checked against their ranges below (a refused value keeps the old
one); the running controller's next step uses them, and every goal after.

Services used
  aligner/set_reference (laser_node/SetReference)  to dock onto a named dock

Parameters (laser_node.pipeline.controller_table; config/controller.yaml: the 'precise' profile,
config/controller_thesis.yaml: the thesis', config/controller_holonomic.yaml: the holonomic one, which
commands linear.y and needs ~base holonomic). ~profile picks the regulator (laser_node.controller.REGULATORS),
whose parameter dataclass gives its rows and their defaults, so that `rosrun laser_node controller
_profile:=thesis` runs the thesis' values (gate 0.01 m^2) as `pipeline.launch profile:=thesis` does; a
parameter set explicitly still wins. The precise profile's:
%s
A value outside its range refuses the node at start, an unknown private parameter is warned about.
A Target with a NaN or inf field counts as untrusted and odometry with one is dropped (one warning
per fault every 10 s).
"""
import rospy

from laser_node import pipeline
from laser_node_ros.common import read_params, run_node
from laser_node_ros.docking_server import DockingServer
from laser_node_ros.health import ControllerTuning
from laser_node_ros.markers import DockingMarkers
from laser_node_ros.regulation import Regulation

__doc__ %= pipeline.parameter_doc(pipeline.controller_table('precise'))


class ControllerNode:
    def __init__(self):
        values = read_params(pipeline.controller_table(rospy.get_param('~profile', None)))
        self.regulation = Regulation(values)
        self.server = DockingServer(self.regulation)
        # rviz's view of all this, on a timer of its own
        self.markers = DockingMarkers(self.regulation, lambda: self.server.reference_in_use, values['marker_rate'])
        self.tuning = ControllerTuning(self.regulation)
        rospy.loginfo('controller: profile %s, fitness threshold %.3g m^2, %.0f Hz, %s', values['profile'],
                      values['fitness_threshold'], values['rate'],
                      'docking now (autostart)' if values['autostart'] else 'waiting for Dock goals')


def main():
    run_node('controller', ControllerNode)
    rospy.spin()

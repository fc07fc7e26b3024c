"""controller: drives the robot onto the goal from the aligner's Targets.

Subscribed topics
  target (laser_node/Target)       where the goal is, seen from the robot
  odom (nav_msgs/Odometry)         the base's odometry, to bridge the Targets' latency

Published topics
  cmd_vel (geometry_msgs/Twist)    remap to /mobile_base/commands/velocity for a TurtleBot 2;
                                   zero whenever in doubt (no fresh good Target), silent once docked
  ~state (std_msgs/String, latched) searching, turning, driving, fine, final_turn, docked, failed

Parameters (config/controller.yaml: the 'precise' profile; config/controller_thesis.yaml: the thesis')
  ~profile (str, precise)          precise or thesis (anything else is refused). The profile's YAML
                                   gives the defaults of every other parameter, so that
                                   `rosrun laser_node controller _profile:=thesis` runs the thesis'
                                   values (gate 0.01 m^2) as `pipeline.launch profile:=thesis` does;
                                   a parameter set explicitly still wins
  ~fitness_threshold (m^2, 0.0001) no motion while the Target's fitness score is above it (1 cm RMS)
  ~stale_timeout (s, 0.35)         a Target older than this stops the robot
  ~rate (Hz, 50, > 0 and <= 1000)  control loop rate
  ~turn_tolerance (rad, 0.02), ~turn_kp (1/s, 1.2), ~turn_ki (1/s^2, 0.3), ~turn_integral_limit (rad s, 0.3)
  ~max_angular_speed (rad/s, 0.6), ~min_angular_speed (rad/s, 0.06)
  ~odometry_turn_kp (1/s, 3.0), ~far_drive_speed (m/s, 0.15, <= 0.3), ~slow_distance (m, 0.3)
  ~drive_speed (m/s, 0.07), ~drive_heading_kp (1/s, 1.0), ~retarget_bearing (rad, 0.2)
  ~approach_tolerance (m, 0.02), ~fine_speed (m/s, 0.02), ~fine_tolerance (m, 0.001)
  ~approach_staging_distance (m, 0.25), ~approach_corridor (rad, 0.05),
  ~max_direct_turn (rad, 0.2), ~backoff_distance (m, 0.08),
  ~backoff_speed (m/s, 0.04), ~max_fine_turn_total (rad, 1.5)
  ~turning_centre ([m, m], [0, 0]) prior of the point the base turns about, in base_footprint;
  ~turning_centre_prior_sigma (m, 0.01), ~still_measurement_sigma (m, 0.0007), ~max_turning_centre (m, 0.05)
  ~final_tolerance (rad, 0.003), ~settle_time (s, 0.3), ~measure_frames (int, 10)
  ~max_fine_iterations (int, 8), ~stop_lead_time (s, 0.05), ~max_docking_time (s, 180)
Ranges: laser_node.controller.ControllerParams (tolerances, gains, speeds and times > 0 or >= 0,
counts >= 1, ~min_angular_speed < ~max_angular_speed); a value outside refuses the node at start, an
unknown private parameter is warned about. A Target with a NaN or inf field counts as untrusted and
odometry with one is dropped (one warning per fault every 10 s).
"""
import math
import os

import rospkg
import rospy
import yaml
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import String

from laser_node.controller import DOCKED, FAILED, ControllerParams, DockingController, Target
from laser_node.geometry import quaternion_yaw
from laser_node.msg import Target as TargetMsg
from laser_node.params import Param, build, table
from laser_node_ros.common import ParameterError, ThrottledLog, read_params, run_node

# The YAML of each profile, in config/: the defaults of every parameter under that profile.
PROFILE_FILES = {'precise': 'controller.yaml', 'thesis': 'controller_thesis.yaml'}
NODE_PARAMS = [Param('rate', 50.0, 'Hz', 'control loop rate', low=0.0, low_open=True, high=1000.0)]


def profile_table(profile):
    """The controller's parameter table with `profile`'s YAML values as its defaults."""
    path = os.path.join(rospkg.RosPack().get_path('laser_node'), 'config', PROFILE_FILES[profile])
    try:
        with open(path) as f:
            defaults = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError('cannot read the %s profile %s: %s' % (profile, path, exc))
    return [row.renamed(row.name, defaults.get(row.name, row.default))
            for row in NODE_PARAMS + table(ControllerParams)]


class ControllerNode:
    def __init__(self):
        profile_row = next(row for row in table(ControllerParams) if row.name == 'profile')
        profile = profile_row.check(rospy.get_param('~profile', profile_row.default))
        values = read_params(profile_table(profile))
        self.controller = DockingController(build(ControllerParams, values))
        self.warn = ThrottledLog()
        self.pub_cmd = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.pub_state = rospy.Publisher('~state', String, queue_size=1, latch=True)
        self.last_state = None
        self.still_since = None
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=5)
        rospy.Subscriber('target', TargetMsg, self.on_target, queue_size=2)
        rospy.on_shutdown(self.stop_on_shutdown)
        self.timer = rospy.Timer(rospy.Duration(1.0 / values['rate']), self.on_timer)
        rospy.loginfo('controller: profile %s, fitness threshold %.3g m^2, %.0f Hz', values['profile'],
                      values['fitness_threshold'], values['rate'])

    def stop_on_shutdown(self):
        """A last zero Twist, so that a stopped controller stops the robot at once."""
        try:
            self.pub_cmd.publish(Twist())
        except rospy.ROSException:
            pass

    def on_odom(self, msg):
        pose = msg.pose.pose
        xyyaw = (pose.position.x, pose.position.y, quaternion_yaw(pose.orientation))
        if not all(math.isfinite(v) for v in xyyaw):
            self.warn(rospy.logwarn, 'odom', 'controller: dropping odometry with a NaN or inf pose %r' % (xyyaw,))
            return
        self.controller.add_odom(msg.header.stamp.to_sec(), xyyaw)

    def on_target(self, msg):
        fitness = msg.fitness_score
        if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.angle)) or math.isnan(fitness):
            # Motion only on a Target that is a real measurement: this one is kept as untrusted.
            self.warn(rospy.logwarn, 'target', 'controller: a Target with a NaN or inf field (x %r, y %r, '
                      'angle %r, fitness %r) counts as untrusted' % (msg.x, msg.y, msg.angle, fitness))
            msg.x, msg.y, msg.angle, fitness = 0.0, 0.0, 0.0, float('inf')
        self.controller.add_target(Target(msg.x, msg.y, msg.angle, fitness, msg.header.stamp.to_sec()))

    def on_timer(self, _event):
        now = rospy.get_time()
        v, w = self.controller.step(now)
        state = self.controller.state
        if state != self.last_state:
            self.pub_state.publish(String(data=state))
            rospy.loginfo('controller: %s (%s)', state, self.controller.detail)
            self.last_state = state
        if state in (DOCKED, FAILED):
            # Zero for a second so the base surely stops, then silence so that
            # a person can take over with teleop.
            self.still_since = self.still_since or now
            if now - self.still_since > 1.0:
                return
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = v, w
        try:
            self.pub_cmd.publish(cmd)
        except rospy.ROSException:
            # rospy raises this only for a closed topic: shutting down, the
            # topic closed under the timer (is_shutdown() may not say so yet).
            # Silence stops the base too: the Kobuki's 0.6 s command timeout.
            pass


def main():
    run_node('controller', ControllerNode)
    rospy.spin()

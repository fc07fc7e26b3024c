"""controller: drives the robot onto the goal from the aligner's Targets.

Subscribed topics
  target (laser_node/Target)       where the goal is, seen from the robot
  odom (nav_msgs/Odometry)         the base's odometry, to bridge the Targets' latency

Published topics
  cmd_vel (geometry_msgs/Twist)    remap to /mobile_base/commands/velocity for a TurtleBot 2;
                                   zero whenever in doubt (no fresh good Target), silent once docked
  ~state (std_msgs/String, latched) searching, turning, driving, fine, final_turn, docked, failed

Parameters (laser_node.pipeline.controller_table; config/controller.yaml: the 'precise' profile,
config/controller_thesis.yaml: the thesis'). ~profile picks the YAML that gives the defaults of every
other parameter, so that `rosrun laser_node controller _profile:=thesis` runs the thesis' values (gate
0.01 m^2) as `pipeline.launch profile:=thesis` does; a parameter set explicitly still wins. The
precise profile's:
%s
A value outside its range refuses the node at start, an unknown private parameter is warned about.
A Target with a NaN or inf field counts as untrusted and odometry with one is dropped (one warning per fault every 10 s).
"""
import math

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import String

from laser_node import pipeline
from laser_node.controller import DOCKED, FAILED, Target
from laser_node.geometry import quaternion_yaw
from laser_node.msg import Target as TargetMsg
from laser_node_ros.common import ThrottledLog, read_params, run_node

__doc__ %= pipeline.parameter_doc(pipeline.controller_table('precise'))


class ControllerNode:
    def __init__(self):
        values = read_params(pipeline.controller_table(rospy.get_param('~profile', None)))
        self.controller = pipeline.make_controller(values)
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

"""The controller node's regulation: the session it steps, cmd_vel, ~state, the obstacle check.

Part of the controller node (laser_node_ros.controller, which documents its
topics and parameters). Whatever drives the robot is one laser_node.docking
session at a time: a Dock goal (the action server's, or the autostart goal
onto the default dock sent at start), or an Undock goal. This module feeds it
odometry, Targets and, per frame, the live cloud and the aligned reference
paired by stamp (the session judges what stands in the path) and, with
~charging_topic, the charging signal (a sensor_msgs/BatteryState's
power_supply_status or a std_msgs/Bool, by ~charging_type), steps it at
~rate and on every untrusted Target, publishes its Twist (none while the
navigation stack drives the robot to the staging pose; linear.y only with
~base holonomic) and says its state.
The docking server (laser_node_ros.docking_server) starts and cancels sessions.
"""
import math
import threading

import message_filters
import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, PointCloud2
from std_msgs.msg import Bool, String

from laser_node import cloud, docking, pipeline, tuning
from laser_node.controller import STOP, Target
from laser_node.geometry import quaternion_yaw
from laser_node.msg import Target as TargetMsg
from laser_node_ros.common import ThrottledLog
from laser_node_ros.health import ControllerHealth

# A BatteryState's power_supply_status that says the contacts carry current.
CHARGING_STATUSES = (BatteryState.POWER_SUPPLY_STATUS_CHARGING, BatteryState.POWER_SUPPLY_STATUS_FULL)


class Regulation:
    """The session stepping of the controller node; `values`: its checked parameters."""

    def __init__(self, values):
        self.values = values
        self.regulator_params = pipeline.make_regulator_params(values)
        self.docking_params = pipeline.make_docking_params(values)
        self.lock = threading.RLock()
        self.session = None            # the running laser_node.docking session, or None
        self.session_ended = None      # [s] when the session ended (zero for a second, then silence)
        self.autostart_pending = values['autostart']   # the autostart goal starts at the first tick of ROS time
        self.last_trusted = None       # the last trusted Target
        self.odom = None               # (stamp, pose) of the last odometry
        self.charging = None           # (arrival time [s], charging) of the last charging signal, with ~charging_topic
        self.warn = ThrottledLog()
        self.pub_cmd = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.pub_state = rospy.Publisher('~state', String, queue_size=1, latch=True)
        self.last_state = None
        self.health = ControllerHealth(self)
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=5)
        rospy.Subscriber('target', TargetMsg, self.on_target, queue_size=2)
        path = [message_filters.Subscriber(t, PointCloud2, buff_size=2 ** 22)
                for t in ('combined_cloud', 'aligned_reference')]
        message_filters.TimeSynchronizer(path, 4).registerCallback(self.on_path)
        if values['charging_topic']:
            if values['charging_type'] == 'bool':
                rospy.Subscriber(values['charging_topic'], Bool, lambda m: self.on_charging(m.data), queue_size=5)
            else:
                rospy.Subscriber(values['charging_topic'], BatteryState, lambda m: self.on_charging(
                    m.power_supply_status in CHARGING_STATUSES), queue_size=5)
        rospy.on_shutdown(self.stop_on_shutdown)
        self.say_state('searching' if self.autostart_pending else 'idle')
        self.timer = rospy.Timer(rospy.Duration(1.0 / values['rate']), self.on_timer)

    # ---------------------------------------------------------------- inputs
    def stop_on_shutdown(self):
        """A last zero Twist, so that a stopped controller stops the robot at once."""
        self.publish(STOP)

    def on_odom(self, msg):
        pose = msg.pose.pose
        xyyaw = (pose.position.x, pose.position.y, quaternion_yaw(pose.orientation))
        if not all(math.isfinite(v) for v in xyyaw):
            self.warn(rospy.logwarn, 'odom', 'controller: dropping odometry with a NaN or inf pose %r' % (xyyaw,))
            return
        with self.lock:
            self.odom = (msg.header.stamp.to_sec(), xyyaw)
            if self.session is not None:
                self.session.add_odom(*self.odom)

    def on_charging(self, charging):
        """The charging signal, stamped on arrival (drivers' header stamps are not all set)."""
        with self.lock:
            self.charging = (rospy.get_time(), bool(charging))
            if self.session is not None:
                self.session.add_charging(*self.charging)

    def on_target(self, msg):
        fitness = msg.fitness_score
        if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.angle)) or math.isnan(fitness):
            # Motion only on a Target that is a real measurement: this one is kept as untrusted.
            self.warn(rospy.logwarn, 'target', 'controller: a Target with a NaN or inf field (x %r, y %r, '
                      'angle %r, fitness %r) counts as untrusted' % (msg.x, msg.y, msg.angle, fitness))
            msg.x, msg.y, msg.angle, fitness = 0.0, 0.0, 0.0, float('inf')
        target = Target(msg.x, msg.y, msg.angle, fitness, msg.header.stamp.to_sec())
        trusted = fitness <= self.regulator_params.fitness_threshold
        if trusted:
            self.last_trusted = target
        with self.lock:
            if self.session is not None:
                self.session.add_target(target)
        if not trusted:
            # Doubt stops the robot now, not at the next tick: a dead scanner must
            # have it at rest within 0.5 s, and braking alone takes 0.2 s.
            self.step_and_publish()

    def on_path(self, live_msg, reference_msg):
        """A frame's live cloud and aligned reference: the session judges what stands in the path."""
        with self.lock:
            session = self.session
        if session is None:
            return
        try:
            live, seen = cloud.cloud_to_points(live_msg), cloud.cloud_to_points(reference_msg)
        except ValueError:
            return   # the aligner says so already
        with self.lock:
            session.check_path(live, seen, live_msg.header.stamp.to_sec(), rospy.get_time())

    # ---------------------------------------------------------------- sessions
    def start(self, session):
        """Drive `session` from now on (the caller checked that nothing else runs)."""
        with self.lock:
            if self.odom is not None:
                session.add_odom(*self.odom)
            if self.charging is not None:
                session.add_charging(*self.charging)
            self.session = session

    def stop_now(self):
        """No session any more; a zero Twist at once."""
        with self.lock:
            self.session, self.session_ended = None, rospy.get_time()
            self.autostart_pending = False
        self.publish(STOP)

    @property
    def busy(self):
        with self.lock:
            return self.session is not None or self.autostart_pending

    def retune(self, values):
        """Accepted live-tuning values: the running session's next step uses them, and every goal after."""
        with self.lock:
            self.regulator_params = tuning.retuned(self.regulator_params, values)
            self.values.update(values)
            if self.session is not None:
                self.session.retune(self.regulator_params)

    def dock_session(self, now, max_time=0.0, navigate=False, dock_on_map=None):
        """A Dock goal session with the node's parameters as they are now (navigate, dock_on_map: as
        laser_node.docking.DockingSession's; the charging signal when ~charging_topic is set)."""
        return docking.DockingSession(self.docking_params, self.regulator_params, now, max_time, navigate,
                                      dock_on_map, bool(self.values['charging_topic']))

    def undock_session(self, now, distance=0.0):
        """An Undock goal session with the node's parameters as they are now."""
        return docking.UndockSession(self.docking_params, now, distance, self.regulator_params.fitness_threshold,
                                     bool(self.values['charging_topic']))

    # ---------------------------------------------------------------- output
    def publish(self, twist):
        cmd = Twist()
        # linear.y only to a holonomic ~base (a differential one's regulators give 0; never sent to it).
        cmd.linear.x, cmd.angular.z = twist.vx, twist.wz
        cmd.linear.y = twist.vy if self.values['base'] == 'holonomic' else 0.0
        try:
            self.pub_cmd.publish(cmd)
        except rospy.ROSException:
            # rospy raises this only for a closed topic: shutting down, the
            # topic closed under the timer (is_shutdown() may not say so yet).
            # Silence stops the base too: the Kobuki's 0.6 s command timeout.
            pass

    def say_state(self, state, detail=''):
        self.health.on_state(state, detail)
        if state != self.last_state:
            self.pub_state.publish(String(data=state))
            rospy.loginfo('controller: %s%s', state, ' (%s)' % detail if detail else '')
            self.last_state = state

    def on_timer(self, _event):
        self.step_and_publish()

    def step_and_publish(self):
        """The session's command for now, published; its state said."""
        now = rospy.get_time()
        with self.lock:
            if self.autostart_pending and now > 0.0:
                # The autostart goal: a Dock goal onto the default dock, with every rule of one.
                self.autostart_pending = False
                self.start(self.dock_session(now, self.values['autostart_max_time']))
            session = self.session
            if session is None:
                if self.session_ended is not None and now - self.session_ended <= 1.0:
                    self.publish(STOP)   # a second of zero so the base surely stops; then silence
                return
            twist = session.step(now)
            self.say_state(session.label, session.message)
            if session.done:
                self.session, self.session_ended = None, now
                self.publish(STOP)
                return
            # Under the lock: a step on a Target (on_target) and one on the timer publish in the order they stepped.
            if session.steering:   # else the navigation stack drives the robot: no command of ours
                self.publish(twist)

"""simulator: a TurtleBot 2 with two Hokuyo URG-04LX in front of the dock, or the industrial robot.

By default the TurtleBot; with ~footprint, ~base_type omni and ~scanners
(config/simulator_industrial.yaml) the industrial robot: a 2.0 x 1.0 m
mecanum base with four scanners at its corners, each publishing
<name>/scan in frame <name> on its own clock (models in config/scanners/).

One node in place of two hokuyo_node instances and kobuki_node: it publishes
and subscribes what they do, plus a ground truth (the Vicon stand-in), ways
to put the robot down, to kill a scanner and to put boxes in its way, and
what its body touches. The physics is the rospy-free laser_node.sim; this
module only wires it to ROS.

Frames: world -> odom -> base_footprint -> laser_left / laser_right.
world -> odom is published so that world -> base_footprint equals the ground
truth: rviz (fixed frame `world`) then shows the walls, both scans, the robot
and the pipeline's clouds together. Odometry drifts, so world -> odom moves
slowly, and jumps when the robot is put down with ~set_pose (odometry runs on
from where it was, as a real base's does when it is carried).

Published topics
  laser_left/scan (sensor_msgs/LaserScan)   10 Hz, frame laser_left, as hokuyo_node
      publishes an URG-04LX-UG01: 682 beams, angle_min -2.08621, angle_max 2.09235,
      angle_increment 0.00613592 rad, time_increment 9.765625e-05 s, scan_time 0.1 s,
      range_min 0.02 m, range_max 5.6 m, ranges in 1 mm steps; no return is +inf
      (or a raw error code below range_min with ~error_codes). The stamp is the
      first beam's time; beam i is taken at stamp + i * time_increment, from where
      the robot is then.
  laser_right/scan (sensor_msgs/LaserScan)  the same for laser_right, on its own clock
  <name>/scan (sensor_msgs/LaserScan)       with ~scanners: one per scanner listed, frame <name>
      (or its frame), with its model's figures (config/scanners/), on its own clock
  odom (nav_msgs/Odometry)                  50 Hz, odom -> base_footprint, integrated from
      the wheel speeds (drifts), twist in base_footprint
  ground_truth/pose (geometry_msgs/PoseStamped)  50 Hz, true pose in world with
      sub-millimetre noise
  tf (tf2_msgs/TFMessage)                   50 Hz: odom -> base_footprint, world -> odom (with
      ~map_frame: map -> odom instead, a perfect localizer)
  tf_static (tf2_msgs/TFMessage)            base_footprint -> each scanner, as told; with ~map_frame
      world -> map, the identity
  battery_state (sensor_msgs/BatteryState)  only in a world whose docks declare contacts, at
      ~battery_state_rate and on every change: power_supply_status CHARGING while base_footprint
      lies in a dock's mating window (~contacts_*; the dock's own window wins), location the
      contacts' name; else DISCHARGING, location "". A world without contacts has no charger:
      nothing is published
  ~world_markers (visualization_msgs/MarkerArray)  latched: walls, goal, robot body (red
      while it touches something), the boxes put down with ~put_box (namespace boxes/NAME),
      the docks' contacts (namespace contacts/NAME, green while mated); sent again whenever a
      box comes or goes, the contact changes or contacts mate or part
  ~contact (std_msgs/String)                latched: what the robot body touches, the
      names sorted and joined by ", " (world groups such as "room" or "dock", box names);
      "" while it touches nothing. Sent at start and on every change, with a log line.
      The body (a disc of ~robot_radius) cannot enter a wall or a box: the base stalls
      where it touches (wheels and odometry stop) and can only drive away
  ~applied_command (geometry_msgs/TwistStamped)  each velocity command as the base took
      it (after limits and dead band), stamped when it took effect: the latency seen
      end to end (a debugging aid; kobuki_node has no such topic)
  /clock (rosgraph_msgs/Clock)              only with ~publish_clock

Subscribed topics
  mobile_base/commands/velocity (geometry_msgs/Twist)  linear.x [m/s], angular.z
      [rad/s] (and linear.y [m/s] with ~base_type omni, a mecanum base), as kobuki_node takes it
  ~set_pose (geometry_msgs/Pose2D)          put the robot down at [x, y, theta] in world,
      at rest
  ~<scanner>_enabled (std_msgs/Bool), ~laser_left_enabled, ~laser_right_enabled: false, that scanner
      stops publishing (a dead scanner); true: it resumes

Services
  ~put_box (laser_node/PutBox)  put a box down: name, centre x, y [m] and yaw [rad] in
      world, size_x, size_y [m]; a name already down moves that box. The scanners see it
      from the beam taken at the request's time on; the body collides with it. Refused
      (success false, message why) for a size that is not positive, a world group's
      name, or a box that would overlap the robot where it stands
  ~remove_box (laser_node/RemoveBox)  take the box called name away; refused if there
      is none

Parameters (laser_node.sim.config.SIMULATOR; config/simulator.yaml)
%s
A value outside its range refuses the node at start, naming it; an unknown private parameter is warned about.
"""
import math
import signal
import threading
import time
import warnings

import genpy
import rospkg
import rospy
import tf2_ros
from geometry_msgs.msg import Pose2D, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage
from sensor_msgs.msg import BatteryState, LaserScan
from std_msgs.msg import Bool, String

from laser_node.pipeline import parameter_doc
from laser_node.sim import messages
from laser_node.sim.clock import PacedClock
from laser_node.sim.config import GROUPS, SIMULATOR, check_config
from laser_node.sim.simulation import ObstacleError, Simulation
from laser_node.sim.world import WorldFileError, load_world, resolve_world_file
from laser_node.srv import PutBox, PutBoxResponse, RemoveBox, RemoveBoxResponse
from laser_node_ros.common import ParameterError, read_params

__doc__ %= '\n'.join('  %s\n%s' % (heading, parameter_doc(rows, '    ')) for heading, rows in GROUPS)

# Longest the loop sleeps [wall s] before looking at the clock and shutdown again.
_MAX_SLEEP = 0.05
# Longest a ~put_box / ~remove_box call waits [wall s] for the loop to take it.
_SERVICE_WAIT = 2.0


class _Request(object):
    """A box request on its way from a service thread to the loop, and the loop's answer."""

    def __init__(self):
        self.lock = threading.Lock()
        self.done = threading.Event()
        self.cancelled = False
        self.error = None


class SimulatorNode(object):

    def __init__(self, stop):
        self.stop = stop
        self.cfg = cfg = read_params(SIMULATOR)
        check_config(cfg)
        config_dir = rospkg.RosPack().get_path('laser_node') + '/config'
        self.world = load_world(resolve_world_file(cfg['world_file'], config_dir + '/worlds'))
        self.sim = Simulation(self.world, cfg, scanners_dir=config_dir + '/scanners')
        self.sim.report_commands = True
        self._pending = []
        self._lock = threading.Lock()
        self.publish_clock = cfg['publish_clock']
        if not self.publish_clock and cfg['speed_factor'] != 1.0:
            rospy.logwarn('~speed_factor %.3g is ignored without ~publish_clock: the simulator '
                          'follows ROS time', cfg['speed_factor'])

        pub = self._publisher
        self.scan_pubs = {s.name: pub(s.name + '/scan', LaserScan, 5) for s in self.sim.scanners}
        self.odom_pub = pub('odom', Odometry, 10)
        self.truth_pub = pub('ground_truth/pose', PoseStamped, 10)
        self.applied_pub = pub('~applied_command', TwistStamped, 20)
        # What tf2_ros.TransformBroadcaster sends, through a publisher of our kind.
        self.tf_pub = pub('/tf', TFMessage, 100)
        self.marker_pub = None
        try:
            from visualization_msgs.msg import MarkerArray
            self.marker_pub = rospy.Publisher('~world_markers', MarkerArray, queue_size=1, latch=True)
        except ImportError:
            rospy.logwarn('visualization_msgs is not installed (Debian: python3-visualization-msgs): '
                          'no ~world_markers for rviz')
        self.clock_pub = pub('/clock', Clock, 10) if self.publish_clock else None
        self.contact_pub = rospy.Publisher('~contact', String, queue_size=1, latch=True)
        self.contact_pub.publish(String(data=', '.join(self.sim.touching)))
        # The docks' charging contacts: a world without them has no charger and no battery_state.
        self.battery_pub = pub('battery_state', BatteryState, 5) if self.world.contacts else None
        self._battery_period = 1.0 / float(cfg['battery_state_rate'])
        self._next_battery = 0.0
        self._mated = None
        self._boxes_drawn = set()
        self._markers_version = None
        self.static_tf = tf2_ros.StaticTransformBroadcaster()

        self._start_clock()
        rospy.Subscriber('mobile_base/commands/velocity', Twist, self._on_velocity, queue_size=10)
        rospy.Subscriber('~set_pose', Pose2D, self._on_set_pose, queue_size=10)
        for s in self.sim.scanners:
            rospy.Subscriber('~%s_enabled' % s.name, Bool, self._on_enabled, callback_args=s.name,
                             queue_size=10)
        rospy.Service('~put_box', PutBox, self._on_put_box)
        rospy.Service('~remove_box', RemoveBox, self._on_remove_box)
        self._publish_fixed()
        errors = self.sim.robot_errors
        for name, value in ([(scanner + '_pose', pose) for scanner, pose in errors.mounts.items()]
                            + [('turning_centre', errors.turning_centre),
                               ('wheel_scale_errors', errors.wheel_scales)]):
            rospy.set_param('~true/' + name, [float(v) for v in value])
        rospy.loginfo('simulator: %s robot: %s', 'exact' if cfg['exact'] else 'inexact', errors.describe())
        x, y, yaw = self.sim.true_pose()
        rospy.loginfo('simulator: world %s (%d segments), robot at [%.3f, %.3f, %.3f], %s base%s',
                      self.world.path, self.world.segments.shape[0], x, y, yaw, cfg['base_type'],
                      ', publishing /clock at %gx real time' % cfg['speed_factor']
                      if self.publish_clock else '')

    def _publisher(self, topic, msg_type, queue_size):
        """A rospy publisher, synchronous with ~synchronous_publish.

        rospy's queued publishers hand every message to a thread per
        subscriber; at ~200 messages/s that hand-off costs more CPU than the
        simulation itself. rospy warns about queue_size=None; here it is meant.
        """
        if not self.cfg['synchronous_publish']:
            return rospy.Publisher(topic, msg_type, queue_size=queue_size)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            return rospy.Publisher(topic, msg_type, queue_size=None)

    # ------------------------------------------------------------ time
    def _start_clock(self):
        self._set_own_time = None
        if self.publish_clock:
            wall = time.time()
            self.origin = genpy.Time.from_sec(wall)
            self.clock = PacedClock(wall, float(self.cfg['speed_factor']))
            self._drop_own_clock_subscription()
            return
        # ROS time: wall time, or an outside /clock when /use_sim_time is set.
        self.origin = rospy.get_rostime()
        while self.origin.is_zero() and not (self.stop.is_set() or rospy.is_shutdown()):
            rospy.sleep(0.01)
            self.origin = rospy.get_rostime()

    def _drop_own_clock_subscription(self):
        """With /use_sim_time, rospy subscribes this node to the /clock it publishes.

        Receiving its own 100 Hz clock over TCP costs CPU in proportion to the
        speed and brings nothing; instead the loop sets rospy's time directly, as that
        subscription would (so log stamps are simulated time all the same).
        These are rospy internals: if they are not there, keep the subscription.
        """
        try:
            import rospy.impl.simtime as simtime
            from rospy.rostime import _set_rostime
        except ImportError:
            return
        sub = getattr(simtime, '_clock_sub', None)
        if sub is None:
            return
        sub.unregister()
        simtime._clock_sub = None
        self._set_own_time = _set_rostime

    def _now(self):
        """Simulated time [s since start] of an event happening now."""
        if self.publish_clock:
            return self.clock.now(time.time())
        return (rospy.get_rostime() - self.origin).to_sec()

    def _stamp(self, t):
        return messages.stamp_of(self.origin, t)

    # ------------------------------------------------------------ inputs
    def _queue(self, item):
        with self._lock:
            self._pending.append(item)

    def _on_velocity(self, msg):
        self._queue(('command', self._now(), (msg.linear.x, msg.linear.y, msg.angular.z)))

    def _on_set_pose(self, msg):
        if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.theta)):
            rospy.logwarn('~set_pose ignored: not finite (%r, %r, %r)', msg.x, msg.y, msg.theta)
            return
        rospy.loginfo('robot put down at [%.3f, %.3f, %.3f]', msg.x, msg.y, msg.theta)
        self._queue(('place', self._now(), (msg.x, msg.y, msg.theta)))

    def _on_enabled(self, msg, name):
        rospy.loginfo('%s %s', name, 'enabled' if msg.data else 'silenced')
        self._queue(('enable', self._now(), (name, msg.data)))

    def _ask_loop(self, kind, args):
        """Hand a box request to the loop; None when it took it, else why not."""
        request = _Request()
        self._queue((kind, self._now(), (request,) + args))
        if not request.done.wait(_SERVICE_WAIT):
            with request.lock:
                if not request.done.is_set():
                    request.cancelled = True
                    return ('the simulator did not get to the request within %.0f s (with /use_sim_time: '
                            'is /clock running?); nothing was changed' % _SERVICE_WAIT)
        return request.error

    def _on_put_box(self, req):
        error = self._ask_loop('put_box', (req.name, (req.x, req.y), (req.size_x, req.size_y), req.yaw))
        if error:
            rospy.logwarn('~put_box refused: %s', error)
            return PutBoxResponse(success=False, message=error)
        message = ('box %r put down at [%.3f, %.3f, %.3f], size [%.3f, %.3f]'
                   % (req.name, req.x, req.y, req.yaw, req.size_x, req.size_y))
        rospy.loginfo(message)
        return PutBoxResponse(success=True, message=message)

    def _on_remove_box(self, req):
        error = self._ask_loop('remove_box', (req.name,))
        if error:
            rospy.logwarn('~remove_box refused: %s', error)
            return RemoveBoxResponse(success=False, message=error)
        message = 'box %r taken away' % req.name
        rospy.loginfo(message)
        return RemoveBoxResponse(success=True, message=message)

    def _feed_inputs(self):
        with self._lock:
            pending, self._pending = self._pending, []
        for kind, t, args in pending:
            if kind == 'command':
                self.sim.command(t, *args)
            elif kind == 'place':
                self.sim.set_pose(t, *args)
            elif kind in ('put_box', 'remove_box'):
                request, args = args[0], args[1:]
                with request.lock:
                    if request.cancelled:
                        continue
                    try:
                        getattr(self.sim, kind)(t, *args)
                    except ObstacleError as exc:
                        request.error = str(exc)
                    request.done.set()
            else:
                self.sim.set_scanner_enabled(t, *args)

    # ------------------------------------------------------------ outputs
    def _publish_fixed(self):
        cfg = self.cfg
        stamp = self._stamp(0.0)
        # The mountings as the robot's description tells them (a URDF), not the true ones:
        # what the package knows of this robot must come from measuring it.
        fixed = [messages.transform(stamp, cfg['base_frame'], s.frame_id, s.told_mount) for s in self.sim.scanners]
        if cfg['map_frame']:
            fixed.append(messages.transform(stamp, cfg['world_frame'], cfg['map_frame'], (0.0, 0.0, 0.0)))
        self.static_tf.sendTransform(fixed)
        self._publish_markers()

    def _publish_markers(self):
        """The latched world markers as the world is now: its boxes, the body touching or not."""
        if self.marker_pub is None:
            return
        cfg, sim = self.cfg, self.sim
        self.marker_pub.publish(messages.world_markers(
            self.world, cfg['world_frame'], cfg['base_frame'], float(cfg['robot_radius']), genpy.Time(),
            boxes=sim.boxes, removed=self._boxes_drawn - set(sim.boxes), touching=sim.in_contact,
            footprint=cfg['footprint'] or None, mated=self._mated))
        self._boxes_drawn |= set(sim.boxes)
        self._markers_version = (sim.geometry_version, sim.touching, self._mated)

    def _publish(self, outputs):
        cfg = self.cfg
        for out in outputs:
            stamp = self._stamp(out.stamp)
            if out.kind == 'scan':
                self.scan_pubs[out.name].publish(messages.laser_scan(out.scanner, stamp, out.ranges))
            elif out.kind == 'odom':
                self.odom_pub.publish(messages.odometry(stamp, cfg['odom_frame'], cfg['base_frame'],
                                                        out.pose, out.twist))
                transforms = []
                if cfg['publish_odom_tf']:
                    transforms.append(messages.transform(stamp, cfg['odom_frame'], cfg['base_frame'], out.pose))
                if cfg['publish_world_tf']:
                    transforms.append(messages.transform(stamp, cfg['map_frame'] or cfg['world_frame'],
                                                         cfg['odom_frame'], out.world_to_odom))
                if transforms:
                    self.tf_pub.publish(TFMessage(transforms=transforms))
            elif out.kind == 'ground_truth':
                self.truth_pub.publish(messages.pose_stamped(stamp, cfg['world_frame'], out.pose))
            elif out.kind == 'contact':
                self._report_contact(out)
            elif self.applied_pub.get_num_connections():
                self.applied_pub.publish(messages.twist_stamped(stamp, cfg['base_frame'], out.twist))
        if self._markers_version != (self.sim.geometry_version, self.sim.touching, self._mated):
            self._publish_markers()
        if self.battery_pub is not None:
            self._publish_battery()

    def _publish_battery(self):
        """battery_state when its period is due or the contacts mated or parted, stamped with the sim time."""
        sim = self.sim
        mated = sim.mated_contacts()
        if mated != self._mated:
            x, y, yaw = sim.true_pose()
            if mated:
                rospy.loginfo('simulator: contacts %s mated at [%.4f, %.4f, %.5f]: charging', mated, x, y, yaw)
            else:
                rospy.loginfo('simulator: contacts %s parted at [%.4f, %.4f, %.5f]: not charging',
                              self._mated, x, y, yaw)
        elif sim.time < self._next_battery:
            return
        self._mated = mated
        self.battery_pub.publish(messages.battery_state(self._stamp(sim.time), self.cfg['base_frame'], mated))
        while self._next_battery <= sim.time:
            self._next_battery += self._battery_period

    def _report_contact(self, out):
        self.contact_pub.publish(String(data=', '.join(out.touching)))
        x, y, yaw = out.pose
        if out.touching:
            rospy.logwarn('simulator: the robot body touches %s at [%.3f, %.3f, %.3f] (stamp %.3f)',
                          ', '.join(out.touching), x, y, yaw, self._stamp(out.stamp).to_sec())
        else:
            rospy.loginfo('simulator: the robot body touches nothing any more, at [%.3f, %.3f, %.3f]', x, y, yaw)

    # ------------------------------------------------------------ loop
    def spin(self):
        """Run until self.stop (a threading.Event) is set or ROS shuts down."""
        stop = self.stop
        clock_period = 1.0 / float(self.cfg['clock_rate'])
        next_tick = 0.0
        # An outside /clock: sleep on it. Otherwise sleep on the wall clock, where
        # a stop request also wakes the loop.
        outside_clock = not self.publish_clock and rospy.get_param('/use_sim_time', False)
        while not (stop.is_set() or rospy.is_shutdown()):
            if self.publish_clock:
                target = self.clock.target(time.time())
            else:
                target = self._now()
            self._feed_inputs()
            self._publish(self.sim.advance_to(target))
            wake = self.sim.next_output_time()
            if self.battery_pub is not None:
                wake = min(wake, self._next_battery)
            if self.publish_clock:
                self.clock.reached(target)
                # After the outputs: a node that sees the clock pass a stamp has that message.
                now = self._stamp(target)
                self.clock_pub.publish(Clock(clock=now))
                if self._set_own_time is not None:
                    self._set_own_time(now)
                while next_tick <= target:
                    next_tick += clock_period
                wake = min(wake, next_tick)
                delay = self.clock.wall_at(wake) - time.time()
            else:
                delay = wake - self._now()
            delay = min(delay, _MAX_SLEEP)
            if delay <= 0.0:
                continue
            if outside_clock:
                try:
                    rospy.sleep(delay)
                except rospy.ROSInterruptException:
                    break
            else:
                stop.wait(delay)


def main():
    # rospy's own handlers shut down inside the signal handler, which can
    # deadlock when the signal lands while this loop is inside a publish; here
    # a signal only asks the loop to stop, and the loop shuts rospy down.
    rospy.init_node('simulator', disable_signals=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        node = SimulatorNode(stop)
    except (ParameterError, WorldFileError, OSError, rospkg.ResourceNotFound) as exc:
        rospy.logfatal('%s: %s', rospy.get_name(), exc)
        rospy.signal_shutdown(str(exc))
        raise SystemExit(1)
    try:
        node.spin()
    finally:
        rospy.signal_shutdown('simulator stopped')

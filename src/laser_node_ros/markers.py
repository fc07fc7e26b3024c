"""The controller's rviz markers: goal, staging pose, dock outline and state, on ~markers.

Part of the controller node (laser_node_ros.controller builds one DockingMarkers); the geometry is
laser_node.markers'.

Published topic
  ~markers (visualization_msgs/MarkerArray)  at ~marker_rate, whether a goal runs or not:
      ns goal          ARROW in odom: the goal pose, the one a running goal steers to; between goals
                       where the last trusted Target put it
      ns staging       ARROW in odom: the staging pose, ~staging_distance out from the goal on its axis (~dock_side)
      ns dock_outline  LINE_LIST in odom: the reference the aligner tracks, laid at the goal
      ns state         TEXT_VIEW_FACING above the robot (base_footprint, frame locked): the state, and
                       the distance to the goal
      A marker of something not known (no Target trusted yet, no reference) is deleted.

Subscribed topics
  odom (nav_msgs/Odometry)    to lay a Target (robot frame, its cloud's time) into odom
  target (laser_node/Target)  where the goal is; only trusted ones (fitness within ~fitness_threshold)
"""
import threading

import rospy
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from laser_node import icp, markers
from laser_node.controller import OdomHistory
from laser_node.docking import away_from_dock
from laser_node.geometry import compose_se2, quaternion_yaw
from laser_node.msg import Target as TargetMsg
from laser_node.sim.messages import pose_msg
from laser_node_ros.common import ThrottledLog, path_value

MARKER_Z = 0.15    # [m] above the robot body the simulator draws (0.1 m) and its goal arrow: rviz draws these on top
TEXT_Z = 0.45      # [m] the state text's height above base_footprint (over the TurtleBot's top plate)
ARROW_SIZE = (0.3, 0.04, 0.04)   # [m] length, shaft and head width of the pose arrows
OUTLINE_WIDTH = 0.015            # [m]
TEXT_HEIGHT = 0.12               # [m]


class DockingMarkers:
    """Publishes the controller's markers at `rate` [Hz] from a timer of its own.

    `regulation`: the node's laser_node_ros.regulation.Regulation; `reference_in_use()`: the reference file the
    docking server handed the aligner, or None (the default's).
    """

    def __init__(self, regulation, reference_in_use, rate):
        self.regulation = regulation
        self.reference_in_use = reference_in_use
        self.lock = threading.Lock()    # odometry comes in, Targets and the timer read it: three threads
        self.odom = OdomHistory()
        self.odom_frame, self.base_frame = 'odom', 'base_footprint'
        self.seen_goal = None            # the goal in odom from the last trusted Target
        self.reference = (None, None)    # (path, points) of the reference the outline is drawn from
        self.warn = ThrottledLog(60.0)
        self.pub = rospy.Publisher('~markers', MarkerArray, queue_size=1)
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=5)
        rospy.Subscriber('target', TargetMsg, self.on_target, queue_size=2)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate), self.on_timer)

    def on_odom(self, msg):
        self.odom_frame = msg.header.frame_id or self.odom_frame
        self.base_frame = msg.child_frame_id or self.base_frame
        pose = msg.pose.pose
        with self.lock:
            self.odom.add(msg.header.stamp.to_sec(),
                          (pose.position.x, pose.position.y, quaternion_yaw(pose.orientation)))

    def on_target(self, msg):
        if not msg.fitness_score <= self.regulation.regulator_params.fitness_threshold:   # NaN and inf too
            return
        with self.lock:
            robot = self.odom.at(msg.header.stamp.to_sec())
        if robot is not None:
            self.seen_goal = compose_se2(robot, (msg.x, msg.y, msg.angle))

    def goal(self):
        """The goal in odom: the running goal's (its regulator's, of the turning centre), or the last seen."""
        with self.regulation.lock:
            session = self.regulation.session
            goal = session.goal_odom if session is not None else None
        return goal if goal is not None else self.seen_goal

    def reference_points(self):
        """The points of the reference the aligner tracks (this node's last set_reference, or the default)."""
        path = self.reference_in_use() or path_value(self.regulation.values, 'reference_file')
        if path != self.reference[0]:
            try:
                points = icp.read_pcd(path)
            except (OSError, ValueError) as exc:
                self.warn(rospy.logwarn, path, 'controller: no dock outline on ~markers, the reference %s is '
                          'unreadable: %s' % (path, exc))
                points = None
            self.reference = (path, points)
        return self.reference[1]

    def on_timer(self, _event):
        goal = self.goal()
        stamp = rospy.Time.now()
        out = MarkerArray()
        if goal is None:
            out.markers += [self.deleted(ns) for ns in ('goal', 'staging', 'dock_outline')]
        else:
            out.markers.append(self.arrow('goal', goal, markers.GOAL_COLOUR, stamp))
            params = self.regulation.docking_params
            staging = markers.staging_pose(goal, away_from_dock(params, params.staging_distance))
            out.markers.append(self.arrow('staging', staging, markers.STAGING_COLOUR, stamp))
            reference = self.reference_points()
            if reference is None:
                out.markers.append(self.deleted('dock_outline'))
            else:
                out.markers.append(self.outline(markers.dock_outline(reference, goal), stamp))
        text = self.marker('state', Marker.TEXT_VIEW_FACING, self.base_frame, markers.TEXT_COLOUR, rospy.Time(0))
        text.frame_locked = True   # follows the robot between publications
        text.pose.position.z = TEXT_Z
        text.scale.z = TEXT_HEIGHT
        with self.lock:
            robot = self.odom.latest()
        text.text = markers.state_text(self.regulation.last_state or 'idle', robot, goal)
        out.markers.append(text)
        try:
            self.pub.publish(out)
        except rospy.ROSException:
            pass   # the topic closed under the timer: shutting down

    def marker(self, ns, kind, frame, colour, stamp):
        m = Marker(header=Header(stamp=stamp, frame_id=frame), ns=ns, id=0, type=kind, action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.color = ColorRGBA(*colour)
        return m

    def arrow(self, ns, pose, colour, stamp):
        m = self.marker(ns, Marker.ARROW, self.odom_frame, colour, stamp)
        m.pose = pose_msg(*pose)
        m.pose.position.z = MARKER_Z
        m.scale.x, m.scale.y, m.scale.z = ARROW_SIZE
        return m

    def outline(self, segments, stamp):
        m = self.marker('dock_outline', Marker.LINE_LIST, self.odom_frame, markers.OUTLINE_COLOUR, stamp)
        m.scale.x = OUTLINE_WIDTH
        m.points = [Point(x, y, MARKER_Z) for segment in segments for x, y in segment]
        return m

    def deleted(self, ns):
        return Marker(header=Header(frame_id=self.odom_frame), ns=ns, id=0, action=Marker.DELETE)

"""nav_standin: the navigation stack's stand-in in the simulator, a move_base_msgs/MoveBaseAction server.

Not part of the package's runtime: on a robot, move_base (or any server of
the same action) with its map and localizer takes this place. In the
simulator it lets a Dock goal be brought to a staging pose from anywhere on
the floor: it plans on the world file's walls (laser_node.sim.navigation:
straight lines with turns in place, keeping ~clearance from walls where it
can) and drives the robot along the plan on TF map -> base_footprint. The
simulator publishes that with its ~map_frame set (map -> odom, a perfect
localizer); simulator.launch nav_standin:=true sets both.

It knows the world's walls, not the boxes put down while the simulator runs,
and does not avoid them: a goal through one ends against it, aborted after
~max_goal_time.

Action server
  move_base (move_base_msgs/MoveBaseAction)  goal: target_pose in ~map_frame (or any frame TF
      relates to it; an empty frame_id is ~map_frame). Succeeded when base_footprint is within
      ~xy_goal_tolerance and ~yaw_goal_tolerance of it (of it moved by an offset drawn within
      ~arrival_error_max, a navigation stack's imprecision, when that is not zero); aborted, with the reason as the result
      text, for a goal inside an obstacle (nearer a wall than ~robot_radius + ~min_clearance),
      off the map or without a free path, no TF, a goal not reached in ~max_goal_time, and every
      goal with ~refuse_goals (at once, without motion); preempted on cancel (the robot stops).
      Feedback: base_position, the robot's pose in ~map_frame

Published topics
  mobile_base/commands/velocity (geometry_msgs/Twist)  linear.x, angular.z at ~control_rate
      while a goal runs, a zero when it ends; nothing while idle (the docking controller drives then)
  ~plan (nav_msgs/Path, latched)  the corners of the last plan, in ~map_frame

Parameters (laser_node.sim.navigation.NAV_STANDIN)
%s
"""
import math

import actionlib
import rospkg
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseFeedback, MoveBaseResult
from nav_msgs.msg import Path

from laser_node.geometry import compose_se2, quaternion_yaw
from laser_node.pipeline import parameter_doc
from laser_node.sim import messages
from laser_node.sim.navigation import NAV_STANDIN, ArrivalOffsets, NavigationError, PathFollower, Planner
from laser_node.sim.world import WorldFileError, load_world, resolve_world_file
from laser_node_ros.common import ParameterError, read_params

__doc__ %= parameter_doc(NAV_STANDIN, '  ')

# Longest a TF lookup waits [s] before the goal is aborted.
_TF_WAIT = 2.0


def planar_yaw(q):
    """Heading [rad] of a quaternion, or None when it is not a rotation about z of unit length (a goal on the
    floor turns about z only)."""
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not 0.99 < norm < 1.01 or abs(q.x) > 1e-3 * norm or abs(q.y) > 1e-3 * norm:
        return None
    return quaternion_yaw(q)


def pose_of(transform):
    """(x, y, yaw) of a geometry_msgs/Transform (planar)."""
    return (transform.translation.x, transform.translation.y, quaternion_yaw(transform.rotation))


class NavStandin(object):

    def __init__(self):
        self.cfg = cfg = read_params(NAV_STANDIN)
        config_dir = rospkg.RosPack().get_path('laser_node') + '/config'
        self.world = load_world(resolve_world_file(cfg['world_file'], config_dir + '/worlds'))
        started = rospy.get_time()
        self.planner = Planner(self.world, cfg)
        self.arrival = ArrivalOffsets(cfg)
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.cmd_pub = rospy.Publisher('mobile_base/commands/velocity', Twist, queue_size=1)
        self.plan_pub = rospy.Publisher('~plan', Path, queue_size=1, latch=True)
        self.server = actionlib.SimpleActionServer('move_base', MoveBaseAction, self.execute, auto_start=False)
        self.server.start()
        rospy.loginfo('nav_standin: world %s on a %d x %d grid of %.3f m (%.1f s)%s', self.world.path,
                      self.planner.shape[0], self.planner.shape[1], self.planner.resolution,
                      rospy.get_time() - started, '; refusing every goal (~refuse_goals)'
                      if cfg['refuse_goals'] else '')

    def robot_pose(self):
        tf = self.tf_buffer.lookup_transform(self.cfg['map_frame'], self.cfg['base_frame'], rospy.Time(0),
                                             rospy.Duration(_TF_WAIT))
        return pose_of(tf.transform)

    def goal_in_map(self, target):
        """(x, y, yaw) of a PoseStamped in ~map_frame; raises NavigationError saying what is wrong."""
        p = target.pose
        yaw = planar_yaw(p.orientation)
        if yaw is None or not all(math.isfinite(v) for v in (p.position.x, p.position.y)):
            raise NavigationError('goal pose must be finite with a unit quaternion about z, got position [%r, %r], '
                                  'orientation %r' % (p.position.x, p.position.y, p.orientation))
        pose = (p.position.x, p.position.y, yaw)
        frame = target.header.frame_id.lstrip('/') or self.cfg['map_frame']
        if frame == self.cfg['map_frame']:
            return pose
        try:
            tf = self.tf_buffer.lookup_transform(self.cfg['map_frame'], frame, rospy.Time(0),
                                                 rospy.Duration(_TF_WAIT))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as exc:
            raise NavigationError('goal in frame %r, which TF does not relate to %s: %s'
                                  % (frame, self.cfg['map_frame'], exc))
        return compose_se2(pose_of(tf.transform), pose)

    def abort(self, text):
        rospy.logwarn('nav_standin: goal aborted: %s', text)
        self.server.set_aborted(MoveBaseResult(), text)

    def stop(self):
        self.cmd_pub.publish(Twist())

    def execute(self, goal):
        cfg = self.cfg
        if cfg['refuse_goals']:
            self.abort('refusing every goal (~refuse_goals is true)')
            return
        try:
            target = self.arrival.aim(self.goal_in_map(goal.target_pose))
            start = self.robot_pose()
            corners = self.planner.plan(start, target)
        except NavigationError as exc:
            self.abort(str(exc))
            return
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as exc:
            self.abort('no TF %s -> %s (does the simulator run with ~map_frame %s?): %s'
                       % (cfg['map_frame'], cfg['base_frame'], cfg['map_frame'], exc))
            return
        self.publish_plan(corners, target[2])
        rospy.loginfo('nav_standin: to [%.3f, %.3f, %.3f] from [%.3f, %.3f, %.3f] by %d corners', *(
            tuple(target) + tuple(start) + (len(corners) - 2,)))
        follower = PathFollower(corners, target[2], cfg)
        deadline = rospy.get_time() + float(cfg['max_goal_time'])
        rate = rospy.Rate(float(cfg['control_rate']))
        while not rospy.is_shutdown():
            if self.server.is_preempt_requested():
                self.stop()
                rospy.loginfo('nav_standin: goal cancelled; stopped')
                self.server.set_preempted(MoveBaseResult(), 'cancelled')
                return
            try:
                pose = self.robot_pose()
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as exc:
                self.stop()
                self.abort('lost TF %s -> %s: %s' % (cfg['map_frame'], cfg['base_frame'], exc))
                return
            v, w, status = follower.step(pose)
            if status != 'active':
                self.stop()
                error = math.hypot(pose[0] - target[0], pose[1] - target[1])
                if status == 'arrived':
                    rospy.loginfo('nav_standin: goal reached, %.3f m and %.4f rad from it', error,
                                  abs(math.remainder(pose[2] - target[2], 2.0 * math.pi)))
                    self.server.set_succeeded(MoveBaseResult(), 'reached')
                else:
                    self.abort('the goal was missed by %.3f m after the retries' % error)
                return
            if rospy.get_time() > deadline:
                self.stop()
                self.abort('not reached within ~max_goal_time %.0f s (%.3f m from it)'
                           % (cfg['max_goal_time'], math.hypot(pose[0] - target[0], pose[1] - target[1])))
                return
            cmd = Twist()
            cmd.linear.x, cmd.angular.z = v, w
            self.cmd_pub.publish(cmd)
            self.server.publish_feedback(MoveBaseFeedback(base_position=messages.pose_stamped(
                rospy.Time.now(), cfg['map_frame'], pose)))
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                break
        self.stop()

    def publish_plan(self, corners, goal_yaw):
        path = Path()
        path.header.frame_id = self.cfg['map_frame']
        path.header.stamp = rospy.Time.now()
        headings = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(corners, corners[1:])] + [goal_yaw]
        path.poses = [messages.pose_stamped(path.header.stamp, self.cfg['map_frame'], (x, y, yaw))
                      for (x, y), yaw in zip(corners, headings)]
        self.plan_pub.publish(path)


def main():
    rospy.init_node('nav_standin')
    try:
        NavStandin()
    except (ParameterError, WorldFileError, OSError, rospkg.ResourceNotFound) as exc:
        rospy.logfatal('%s: %s', rospy.get_name(), exc)
        raise SystemExit(1)
    rospy.spin()

"""ROS messages of the simulator's outputs, shaped as the real drivers shape them.

Only genpy message classes (no rospy). Stamps are genpy.Time: the caller maps
simulated seconds to a stamp with `stamp_of(origin, t)`.
"""
import math
import sys

import genpy
from geometry_msgs.msg import Pose, PoseStamped, Quaternion, TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, LaserScan
from std_msgs.msg import Header

# kobuki_node's odometry covariance: 0.1 m^2 in x and y, a huge value for the
# unobservable z, roll and pitch, 0.05 rad^2 in yaw (gyro heading).
_BIG = sys.float_info.max
KOBUKI_COVARIANCE = [0.0] * 36
for _i, _v in enumerate((0.1, 0.1, _BIG, _BIG, _BIG, 0.05)):
    KOBUKI_COVARIANCE[7 * _i] = _v


def stamp_of(origin, t):
    """genpy.Time `t` simulated seconds after `origin` (a genpy.Time)."""
    return origin + genpy.Duration.from_sec(t)


def yaw_quaternion(yaw):
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def pose_msg(x, y, yaw):
    p = Pose()
    p.position.x, p.position.y = x, y
    p.orientation = yaw_quaternion(yaw)
    return p


def laser_scan(scanner, stamp, ranges, seq=0):
    """sensor_msgs/LaserScan as hokuyo_node publishes it for this scanner's sweep."""
    msg = LaserScan()
    msg.header = Header(seq=seq, stamp=stamp, frame_id=scanner.frame_id)
    msg.angle_min = scanner.angle_min
    msg.angle_max = scanner.angle_max
    msg.angle_increment = scanner.angle_increment
    msg.time_increment = scanner.time_increment
    msg.scan_time = scanner.scan_time
    msg.range_min = scanner.range_min
    msg.range_max = scanner.range_max
    msg.ranges = ranges.tolist() if hasattr(ranges, 'tolist') else list(ranges)
    msg.intensities = []
    return msg


def odometry(stamp, odom_frame, base_frame, pose, twist):
    """nav_msgs/Odometry as kobuki_node publishes it: pose in odom, twist in the base frame."""
    msg = Odometry()
    msg.header = Header(stamp=stamp, frame_id=odom_frame)
    msg.child_frame_id = base_frame
    msg.pose.pose = pose_msg(*pose)
    msg.pose.covariance = list(KOBUKI_COVARIANCE)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = twist[0], twist[1]
    msg.twist.twist.angular.z = twist[2]
    msg.twist.covariance = list(KOBUKI_COVARIANCE)
    return msg


def pose_stamped(stamp, frame, pose):
    return PoseStamped(header=Header(stamp=stamp, frame_id=frame), pose=pose_msg(*pose))


def twist_stamped(stamp, frame, twist):
    """TwistStamped of a planar twist (vx, vy, wz)."""
    msg = TwistStamped(header=Header(stamp=stamp, frame_id=frame))
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = twist
    return msg


def battery_state(stamp, frame, mated):
    """sensor_msgs/BatteryState of the dock contacts: CHARGING while `mated` (the contacts' name, then in
    `location`), else DISCHARGING; what the simulator does not model is NaN, as the message asks."""
    nan = float('nan')
    return BatteryState(header=Header(stamp=stamp, frame_id=frame), voltage=nan, temperature=nan, current=nan,
                        charge=nan, capacity=nan, design_capacity=nan, percentage=nan,
                        power_supply_status=(BatteryState.POWER_SUPPLY_STATUS_CHARGING if mated
                                             else BatteryState.POWER_SUPPLY_STATUS_DISCHARGING),
                        power_supply_health=BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN,
                        power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN,
                        present=True, location=mated or '')


def transform(stamp, parent, child, pose):
    """TransformStamped of a planar pose of `child` in `parent`."""
    msg = TransformStamped()
    msg.header = Header(stamp=stamp, frame_id=parent)
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y = pose[0], pose[1]
    msg.transform.rotation = yaw_quaternion(pose[2])
    return msg


# One colour per top-level world group; rviz shows walls grey, the dock wooden.
_COLOURS = {'room': (0.6, 0.6, 0.6), 'dock': (0.8, 0.6, 0.3)}
_OTHER_COLOURS = [(0.3, 0.6, 0.9), (0.5, 0.8, 0.4), (0.9, 0.4, 0.4)]


# Boxes put down at run time; the body while it touches something.
_BOX_COLOUR = (0.9, 0.5, 0.1)
_CONTACTS_COLOUR = (0.95, 0.85, 0.1)   # a dock's contacts, not mated
_MATED_COLOUR = (0.1, 0.9, 0.2)
_BODY_COLOUR, _BODY_CONTACT_COLOUR = (0.2, 0.2, 0.2), (0.9, 0.1, 0.1)
_BOX_HEIGHT = 0.3  # [m] drawn only: the world is 2D


def world_markers(world, world_frame, base_frame, robot_radius, stamp, boxes=None, removed=(),
                  touching=False, footprint=None, mated=None):
    """visualization_msgs/MarkerArray of the walls, the goal, the boxes, the robot body and the docks' contacts.

    boxes: {name: (centre, size, yaw)} put down at run time, one marker each
    (namespace boxes/NAME); removed: names of boxes taken away, whose markers
    are deleted. touching: the body is drawn red. footprint: [length, width] [m] of
    a rectangular body, drawn as a block instead of the disc of robot_radius. Each of world.contacts is
    an arrow (namespace contacts/NAME) where base_footprint is when they touch, pointing the way they are
    pressed, green while `mated` names them, else yellow. Raises ImportError when
    visualization_msgs is not installed (the caller then does without markers).
    """
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    markers = MarkerArray()
    others = iter(_OTHER_COLOURS * 10)
    for marker_id, label in enumerate(sorted(set(world.labels))):
        m = Marker(header=Header(stamp=stamp, frame_id=world_frame), ns='walls/' + label, id=marker_id,
                   type=Marker.LINE_LIST, action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.scale.x = 0.02
        r, g, b = _COLOURS.get(label) or next(others)
        m.color = ColorRGBA(r, g, b, 1.0)
        for seg, seg_label in zip(world.segments, world.labels):
            if seg_label == label:
                m.points.append(Point(seg[0], seg[1], 0.0))
                m.points.append(Point(seg[2], seg[3], 0.0))
        markers.markers.append(m)
    goal = Marker(header=Header(stamp=stamp, frame_id=world_frame), ns='goal', id=0,
                  type=Marker.ARROW, action=Marker.ADD)
    goal.pose = pose_msg(*world.goal)
    goal.scale.x, goal.scale.y, goal.scale.z = 0.3, 0.03, 0.03
    goal.color = ColorRGBA(0.1, 0.8, 0.1, 0.8)
    markers.markers.append(goal)
    # frame_locked: rviz re-transforms the latched body marker as the robot moves.
    body = Marker(header=Header(stamp=stamp, frame_id=base_frame), ns='robot', id=0,
                  type=Marker.CYLINDER if footprint is None else Marker.CUBE, action=Marker.ADD, frame_locked=True)
    body.pose.position.z = 0.05
    body.pose.orientation.w = 1.0
    if footprint is None:
        body.scale.x = body.scale.y = 2.0 * robot_radius
    else:
        body.scale.x, body.scale.y = footprint
    body.scale.z = 0.1
    body.color = ColorRGBA(*((_BODY_CONTACT_COLOUR if touching else _BODY_COLOUR) + (0.6,)))
    markers.markers.append(body)
    for name, (center, size, yaw) in sorted((boxes or {}).items()):
        box = Marker(header=Header(stamp=stamp, frame_id=world_frame), ns='boxes/' + name, id=0,
                     type=Marker.CUBE, action=Marker.ADD)
        box.pose = pose_msg(center[0], center[1], yaw)
        box.pose.position.z = 0.5 * _BOX_HEIGHT
        box.scale.x, box.scale.y, box.scale.z = size[0], size[1], _BOX_HEIGHT
        box.color = ColorRGBA(*(_BOX_COLOUR + (0.9,)))
        markers.markers.append(box)
    for contacts in world.contacts:
        arrow = Marker(header=Header(stamp=stamp, frame_id=world_frame), ns='contacts/' + contacts.name, id=0,
                       type=Marker.ARROW, action=Marker.ADD)
        arrow.pose = pose_msg(*contacts.pose[:2], contacts.pose[2] + (0.0 if contacts.press_sign > 0 else math.pi))
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.12, 0.02, 0.02
        arrow.color = ColorRGBA(*(_MATED_COLOUR if mated == contacts.name else _CONTACTS_COLOUR) + (0.9,))
        markers.markers.append(arrow)
    for name in sorted(set(removed) - set(boxes or {})):
        markers.markers.append(Marker(header=Header(stamp=stamp, frame_id=world_frame), ns='boxes/' + name,
                                      id=0, action=Marker.DELETE))
    return markers

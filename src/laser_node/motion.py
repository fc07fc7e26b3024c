"""Moves on odometry alone: turns in place and straight lines, and the staging geometry. No ROS.

A plan is a list of moves in the odometry frame, ('turn', yaw [rad]),
('move', (x, y) [m]) or, for a holonomic base, ('pose', (x, y, yaw)); a move
along a line goes forward or back along the current heading to the
projection of its point on it; a pose move goes in a straight line (in the
odometry frame) onto the pose, turning on the way so that the heading
arrives with the position. One executor
(`OdomMoves`) runs every plan of the package: the fine stage's corrections
(laser_node.controller) and the back-offs and undocking of the docking
sessions (laser_node.docking). They differ only in their `MoveLimits`.

A move ends when what is left, less what the base still covers after a stop
command (`stop_lead_time` x the speed odometry measures: the actuation
latency; plus the odometry's age at the step, as the base has gone on since
the pose it read), is within its tolerance, or when the base has already gone past
the target by less than `overshoot` tolerances (going back would cost more
than it wins). With `settle_between_moves` the executor waits for the base
to stop before the next move reads where it is. `twist` gives the command
of any plan as (vx, vy, wz); `step`, for the turns and lines a differential
base drives, as (v, w).
"""
import math
from dataclasses import dataclass

from laser_node.geometry import compose_se2, relative_se2, wrap_angle

TURN, MOVE, POSE = 'turn', 'move', 'pose'


@dataclass(frozen=True)
class MoveLimits:
    """How an odometry plan is driven: gains, speeds, tolerances."""
    turn_kp: float                  # [1/s] turn rate per radian still to turn
    drive_kp: float                 # [1/s] speed per metre still to drive
    max_turn_speed: float           # [rad/s]
    min_turn_speed: float           # [rad/s] smaller turn commands are raised to this (the wheels' dead band)
    speed: float                    # [m/s] top speed of the last move of a plan, when short
    long_move_speed: float          # [m/s] top speed of a move that is not the plan's last, or longer than long_move
    long_move: float                # [m] see long_move_speed
    min_speed: float                # [m/s] the slowest a move drives while not done
    turn_tolerance: float           # [rad] a turn ends this close
    move_tolerance: float           # [m] a straight move ends this close
    overshoot: float = 0.0          # [tolerances] past the target by less than this many tolerances: done
    stop_lead_time: float = 0.0     # [s] stop this early: the base's actuation latency
    settle_between_moves: bool = False   # wait for the base to stop before the next move
    lateral_speed: float = math.inf     # [m/s] pose moves: top speed sideways (the base's linear.y)


class OdomMoves:
    """Runs a plan on odometry: step(odom, limits) -> (v [m/s], w [rad/s]) until `done`."""

    def __init__(self, plan):
        self.plan = list(plan)
        self.waiting = False   # the last move ended; waiting for the base to stop

    @property
    def done(self):
        """Every move done, and (with settle_between_moves) the base at rest after the last."""
        return not self.plan and not self.waiting

    def step(self, odom, limits, now=None):
        """(v [m/s], w [rad/s]) of a plan of turns and lines (a differential base's); see `twist`."""
        vx, vy, wz = self.twist(odom, limits, now)
        if vy:
            raise ValueError('a pose move commands linear.y: run it with OdomMoves.twist on a holonomic base')
        return vx, wz

    def twist(self, odom, limits, now=None):
        """(vx [m/s], vy [m/s], wz [rad/s]) for the first unfinished move; `odom` a controller.OdomHistory,
        `now` [s] the step's time (None: the latest odometry's)."""
        robot = odom.latest()
        p = limits
        lead = p.stop_lead_time + odom.age(now)
        self.waiting = False
        while self.plan:
            kind, target = self.plan[0]
            vx_now, vy_now, w_now = odom.twist()
            if kind == TURN:
                error = wrap_angle(target - robot[2])
                remaining = abs(error) - abs(w_now) * lead
                past = error * w_now < 0 and abs(error) < p.overshoot * p.turn_tolerance
                if remaining > p.turn_tolerance and not past:
                    return 0.0, 0.0, turn_rate(p.turn_kp * error, p.max_turn_speed, p.min_turn_speed)
            elif kind == MOVE:
                along = relative_se2(robot, (target[0], target[1], robot[2]))[0]
                remaining = abs(along) - abs(vx_now) * lead
                past = along * vx_now < 0 and abs(along) < p.overshoot * p.move_tolerance
                if remaining > p.move_tolerance and not past:
                    return math.copysign(self.move_speed(p, abs(along)), along), 0.0, 0.0
            else:
                command = self.pose_move(robot, target, (vx_now, vy_now, w_now), p, lead)
                if command is not None:
                    return command
            self.plan.pop(0)
            if p.settle_between_moves and (math.hypot(vx_now, vy_now) > 1e-4 or abs(w_now) > 1e-3):
                self.waiting = True
                return 0.0, 0.0, 0.0
        return 0.0, 0.0, 0.0

    def move_speed(self, p, distance):
        """[m/s] of a straight move `distance` [m] from its end: slowing into it, never below min_speed."""
        top = p.long_move_speed if len(self.plan) > 1 or distance > p.long_move else p.speed
        return min(top, max(p.min_speed, distance * p.drive_kp))

    def pose_move(self, robot, target, moving, p, lead):
        """(vx, vy, wz) of a straight holonomic move onto the pose `target`, or None when it is done; `lead` [s]
        how long the base goes on at its speed `moving` before a stop command takes hold."""
        ex, ey, eyaw = relative_se2(robot, target)
        distance = math.hypot(ex, ey)
        vx_now, vy_now, w_now = moving
        travel = distance - math.hypot(vx_now, vy_now) * lead
        past = ex * vx_now + ey * vy_now < 0 and distance < p.overshoot * p.move_tolerance
        arrived = travel <= p.move_tolerance or past
        turning = abs(eyaw) - abs(w_now) * lead > p.turn_tolerance and not (
            eyaw * w_now < 0 and abs(eyaw) < p.overshoot * p.turn_tolerance)
        if arrived and not turning:
            return None
        vx = vy = w = 0.0
        if not arrived:
            speed = self.move_speed(p, distance)
            vx, vy = speed * ex / distance, speed * ey / distance
            if abs(vy) > p.lateral_speed:   # slower along the same line
                vx, vy = vx * p.lateral_speed / abs(vy), math.copysign(p.lateral_speed, vy)
        if turning:
            # The heading arrives with the position: turning at least at the rate the line's time leaves.
            rate = p.turn_kp * abs(eyaw)
            if not arrived:
                rate = max(rate, abs(eyaw) * math.hypot(vx, vy) / distance)
            w = turn_rate(math.copysign(rate, eyaw), p.max_turn_speed, p.min_turn_speed)
        return vx, vy, w


def turn_rate(w, max_speed, min_speed=0.0):
    """`w` [rad/s] bounded by `max_speed`, and raised to `min_speed` when smaller but not zero."""
    w = max(-max_speed, min(max_speed, w))
    if 0.0 < abs(w) < min_speed:
        w = math.copysign(min_speed, w)
    return w


def turns_in(plan, yaw):
    """[rad] all turns of `plan` added up, starting from heading `yaw`."""
    total = 0.0
    for kind, target in plan:
        if kind in (TURN, POSE):
            heading = target if kind == TURN else target[2]
            total += abs(wrap_angle(heading - yaw))
            yaw = heading
    return total


def staging_pose(goal, distance):
    """`distance` [m] behind `goal` on its axis, heading as the goal."""
    return compose_se2(goal, (-distance, 0.0, 0.0))


def staging_plan(robot, goal, distance, backwards=False):
    """Moves from `robot` to the staging pose `distance` behind `goal`: turn, line, turn to the goal heading.

    The line runs backwards when the staging point lies behind the robot (the
    dock, ahead, stays in view), or always with `backwards`. A robot already
    at the staging point (within 1 mm) only turns, unless `backwards`.
    """
    staging = staging_pose(goal, distance)
    sx, sy, _ = relative_se2(robot, staging)
    if not backwards and math.hypot(sx, sy) < 1e-3:
        return [(TURN, goal[2])]
    bearing = math.atan2(sy, sx)
    facing = wrap_angle(robot[2] + bearing + (math.pi if backwards or abs(bearing) > math.pi / 2 else 0.0))
    return [(TURN, facing), (MOVE, staging[:2]), (TURN, goal[2])]

"""Moves on odometry alone: turns in place and straight lines, and the staging geometry. No ROS.

A plan is a list of moves in the odometry frame, ('turn', yaw [rad]) or
('move', (x, y) [m]); a move along a line goes forward or back along the
current heading to the projection of its point on it. One executor
(`OdomMoves`) runs every plan of the package: the fine stage's corrections
(laser_node.controller) and the back-offs and undocking of the docking
sessions (laser_node.docking). They differ only in their `MoveLimits`.

A move ends when what is left, less what the base still covers after a stop
command (`stop_lead_time` x the speed odometry measures: the actuation
latency), is within its tolerance, or when the base has already gone past
the target by less than `overshoot` tolerances (going back would cost more
than it wins). With `settle_between_moves` the executor waits for the base
to stop before the next move reads where it is.
"""
import math
from dataclasses import dataclass

from laser_node.geometry import compose_se2, relative_se2, wrap_angle

TURN, MOVE = 'turn', 'move'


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


class OdomMoves:
    """Runs a plan on odometry: step(odom, limits) -> (v [m/s], w [rad/s]) until `done`."""

    def __init__(self, plan):
        self.plan = list(plan)
        self.waiting = False   # the last move ended; waiting for the base to stop

    @property
    def done(self):
        """Every move done, and (with settle_between_moves) the base at rest after the last."""
        return not self.plan and not self.waiting

    def step(self, odom, limits):
        """The command for the first unfinished move; `odom` a laser_node.controller.OdomHistory."""
        robot = odom.latest()
        p = limits
        self.waiting = False
        while self.plan:
            kind, target = self.plan[0]
            v_now, w_now = odom.velocity()
            if kind == TURN:
                error = wrap_angle(target - robot[2])
                remaining = abs(error) - abs(w_now) * p.stop_lead_time
                past = error * w_now < 0 and abs(error) < p.overshoot * p.turn_tolerance
                if remaining > p.turn_tolerance and not past:
                    return 0.0, turn_rate(p.turn_kp * error, p.max_turn_speed, p.min_turn_speed)
            else:
                along = relative_se2(robot, (target[0], target[1], robot[2]))[0]
                remaining = abs(along) - abs(v_now) * p.stop_lead_time
                past = along * v_now < 0 and abs(along) < p.overshoot * p.move_tolerance
                if remaining > p.move_tolerance and not past:
                    top = p.long_move_speed if len(self.plan) > 1 or abs(along) > p.long_move else p.speed
                    speed = min(top, max(p.min_speed, abs(along) * p.drive_kp))
                    return math.copysign(speed, along), 0.0
            self.plan.pop(0)
            if p.settle_between_moves and (abs(v_now) > 1e-4 or abs(w_now) > 1e-3):
                self.waiting = True
                return 0.0, 0.0
        return 0.0, 0.0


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
        if kind == TURN:
            total += abs(wrap_angle(target - yaw))
            yaw = target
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

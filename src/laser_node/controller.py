"""The docking regulation (thesis 4.4) as a state machine without ROS.

The aligner says where the goal is, seen from the robot, ten times a second,
from clouds that are already tens of milliseconds old. The controller anchors
each such measurement in the odometry frame at the cloud's time, so that
between measurements (and for their latency) it steers on odometry, which is
smooth and precise over centimetres, while the laser keeps it honest over
metres.

Two profiles share the machine:

thesis   the thesis' regulation: turn to the goal with a PI on the bearing to
         `turn_tolerance` (0.02 rad), drive at `drive_speed` (0.07 m/s) until
         within `approach_tolerance` (2 cm), correct x to `fine_tolerance`
         (1 cm), then turn to the final angle.
precise  the same approach, then a measure-still / move-on-odometry loop:
         stop, average `measure_frames` alignments of the static scene (no
         motion skew, noise down by sqrt(n)), move to the averaged goal on
         odometry alone at creep speed, and repeat until within
         `fine_tolerance` (1.5 mm); then the final turn, checked the same way.

Safety is the same in both: no motion without a fresh (younger than
`stale_timeout`) and good (fitness below `fitness_threshold`) Target; once
docked the robot stays still.
"""
import math
from collections import deque
from dataclasses import dataclass

from laser_node.geometry import compose_se2, relative_se2, wrap_angle
from laser_node.params import param_field

SEARCHING, TURNING, DRIVING, FINE, FINAL_TURN, DOCKED, FAILED = (
    'searching', 'turning', 'driving', 'fine', 'final_turn', 'docked', 'failed')


@dataclass
class ControllerParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    profile: str = param_field('precise', '', 'the regulation; its config/controller*.yaml gives the defaults',
                               choices=('precise', 'thesis'))
    fitness_threshold: float = param_field(0.0001, 'm^2', 'PCL fitness score above which nothing moves (1 cm RMS)',
                                           low=0.0, low_open=True)
    stale_timeout: float = param_field(0.35, 's', 'a Target older than this stops the robot', low=0.0, low_open=True)
    turn_tolerance: float = param_field(0.02, 'rad', 'bearing error that ends the turn to the goal',
                                        low=0.0, low_open=True)
    turn_kp: float = param_field(1.2, '1/s', 'PI on the angle: proportional gain', low=0.0, low_open=True)
    turn_ki: float = param_field(0.3, '1/s^2', 'integral gain', low=0.0)
    turn_integral_limit: float = param_field(0.3, 'rad s', 'anti-windup bound of the integral', low=0.0)
    max_angular_speed: float = param_field(0.6, 'rad/s', 'fastest turn', low=0.0, low_open=True)
    min_angular_speed: float = param_field(0.06, 'rad/s', "below the base's wheel dead band nothing turns",
                                           low=0.0, below='max_angular_speed')
    drive_speed: float = param_field(0.07, 'm/s', 'approach speed', low=0.0, low_open=True)
    drive_heading_kp: float = param_field(1.0, '1/s', 'steering on the bearing while driving (0: none)', low=0.0)
    retarget_bearing: float = param_field(0.2, 'rad', 'bearing error that stops the drive for a new turn',
                                          low=0.0, low_open=True)
    approach_tolerance: float = param_field(0.02, 'm', 'distance that ends the approach', low=0.0, low_open=True)
    fine_speed: float = param_field(0.02, 'm/s', 'creep speed of the fine corrections', low=0.0, low_open=True)
    fine_tolerance: float = param_field(0.0015, 'm', 'position error that ends the fine stage',
                                        low=0.0, low_open=True)
    max_fine_turn: float = param_field(0.5, 'rad', 'the largest turn of a fine correction',
                                       low=0.0, low_open=True, high=math.pi)
    accept_tolerance: float = param_field(0.003, 'm', 'error accepted when correcting it needs a larger turn',
                                          low=0.0, low_open=True)
    final_tolerance: float = param_field(0.004, 'rad', 'heading error that ends the final turn',
                                         low=0.0, low_open=True)
    settle_time: float = param_field(0.3, 's', 'wait after stopping before measuring (precise)', low=0.0)
    measure_frames: int = param_field(10, '', 'alignments averaged per still measurement (precise)', low=1)
    max_fine_iterations: int = param_field(8, '', 'measure / move rounds before giving up (precise)', low=1)
    stop_lead_time: float = param_field(0.05, 's', "stop this early on odometry: the base's actuation latency",
                                        low=0.0)
    max_docking_time: float = param_field(180.0, 's', 'failed when not docked by then', low=0.0, low_open=True)


@dataclass
class Target:
    x: float            # [m] goal in the robot frame at `stamp`
    y: float            # [m]
    angle: float        # [rad] final heading at the goal, relative to the robot's at `stamp`
    fitness: float      # [m^2]
    stamp: float        # [s] time of the cloud it came from


class OdomHistory:
    """Recent odometry poses, to look up where the robot was at a cloud's time."""

    def __init__(self, horizon=3.0):
        self.horizon = horizon
        self.poses = deque()

    def add(self, stamp, pose):
        self.poses.append((stamp, pose))
        while self.poses and self.poses[0][0] < stamp - self.horizon:
            self.poses.popleft()

    def latest(self):
        return self.poses[-1][1] if self.poses else None

    def velocity(self, window=0.06):
        """(forward speed [m/s], turn rate [rad/s]) over the last `window` seconds of odometry."""
        if len(self.poses) < 2:
            return 0.0, 0.0
        t1, p1 = self.poses[-1]
        t0, p0 = next(((t, p) for t, p in reversed(self.poses) if t <= t1 - window), self.poses[0])
        if t1 <= t0:
            return 0.0, 0.0
        dx, _, dyaw = relative_se2(p0, p1)
        return dx / (t1 - t0), dyaw / (t1 - t0)

    def at(self, stamp):
        """Pose interpolated at `stamp`; None outside the history."""
        if not self.poses or stamp < self.poses[0][0] - 0.05 or stamp > self.poses[-1][0] + 0.1:
            return None
        previous = None
        for t, pose in self.poses:
            if t >= stamp:
                if previous is None or t == previous[0]:
                    return pose
                a = (stamp - previous[0]) / (t - previous[0])
                p0 = previous[1]
                return (p0[0] + a * (pose[0] - p0[0]), p0[1] + a * (pose[1] - p0[1]),
                        wrap_angle(p0[2] + a * wrap_angle(pose[2] - p0[2])))
            previous = (t, pose)
        return self.poses[-1][1]


class DockingController:
    """step() gives (linear, angular) velocity for the latest inputs."""

    def __init__(self, params):
        self.p = params
        self.state = SEARCHING
        self.detail = 'waiting for a good fit'
        self.odom = OdomHistory()
        self.goal_odom = None          # goal pose in the odom frame, from the last good Target
        self.target_stamp = None
        self.target_fitness = math.inf
        self.integral = 0.0
        self.started = None            # time of the first motion
        self.fine_phase = None         # precise profile: 'settle', 'measure', 'turn', 'move'
        self.phase_since = 0.0
        self.measurements = []
        self.move_goal = None          # precise: odom pose to reach in the current move
        self.pending_goal = None       # precise: averaged goal the current turn prepares for
        self.fine_iterations = 0
        self.after_final = False

    # ---------------------------------------------------------------- inputs
    def add_odom(self, stamp, pose):
        self.odom.add(stamp, pose)

    def add_target(self, target):
        """Anchor a Target in the odom frame at its cloud's time."""
        self.target_stamp = target.stamp
        self.target_fitness = target.fitness
        if not self.good_fit(target.fitness):
            return
        pose = self.odom.at(target.stamp)
        if pose is None:
            return
        self.goal_odom = compose_se2(pose, (target.x, target.y, target.angle))
        if self.fine_phase == 'measure' and target.stamp > self.phase_since:
            self.measurements.append(self.goal_odom)

    def good_fit(self, fitness):
        return math.isfinite(fitness) and fitness <= self.p.fitness_threshold

    # ---------------------------------------------------------------- output
    def step(self, now):
        """(v [m/s], w [rad/s]) for time `now`; zero whenever in doubt."""
        if self.state in (DOCKED, FAILED):
            return 0.0, 0.0
        robot = self.odom.latest()
        fresh = (self.target_stamp is not None and now - self.target_stamp <= self.p.stale_timeout
                 and self.good_fit(self.target_fitness))
        if robot is None or self.goal_odom is None or not fresh:
            self.integral = 0.0
            if self.started is None:
                self.state, self.detail = SEARCHING, 'waiting for a good fit'
            else:
                self.detail = 'stopped: %s' % ('no odometry' if robot is None else
                                               'Target stale or fit poor')
                if self.fine_phase in ('measure', 'turn', 'move'):
                    self.enter_fine('settle', now)
            return 0.0, 0.0
        if self.started is None:
            self.started = now
            self.state = TURNING
        if now - self.started > self.p.max_docking_time:
            self.state, self.detail = FAILED, 'not docked within %.0f s' % self.p.max_docking_time
            return 0.0, 0.0

        gx, gy, gangle = relative_se2(robot, self.goal_odom)
        distance = math.hypot(gx, gy)
        bearing = math.atan2(gy, gx)
        if self.state == TURNING:
            if distance < self.p.approach_tolerance:
                return self.begin_fine(now)
            if abs(bearing) < self.p.turn_tolerance:
                self.state, self.integral = DRIVING, 0.0
                return 0.0, 0.0
            return 0.0, self.pi_turn(bearing)
        if self.state == DRIVING:
            if distance < self.p.approach_tolerance or gx < 0.0:
                return self.begin_fine(now)
            if abs(bearing) > self.p.retarget_bearing:
                self.state = TURNING
                return 0.0, 0.0
            return self.p.drive_speed, self.clamp_w(self.p.drive_heading_kp * bearing, allow_small=True)
        if self.state in (FINE, FINAL_TURN):
            if self.p.profile == 'thesis':
                return self.thesis_fine(gx, gangle)
            return self.precise_fine(now, robot)
        return 0.0, 0.0

    # ---------------------------------------------------------------- pieces
    def clamp_w(self, w, allow_small=False):
        w = max(-self.p.max_angular_speed, min(self.p.max_angular_speed, w))
        if not allow_small and 0.0 < abs(w) < self.p.min_angular_speed:
            w = math.copysign(self.p.min_angular_speed, w)
        return w

    def pi_turn(self, error):
        self.integral = max(-self.p.turn_integral_limit,
                            min(self.p.turn_integral_limit, self.integral + error * 0.02))
        return self.clamp_w(self.p.turn_kp * error + self.p.turn_ki * self.integral)

    def begin_fine(self, now):
        self.state, self.integral = FINE, 0.0
        if self.p.profile != 'thesis':
            self.enter_fine('settle', now)
        return 0.0, 0.0

    def thesis_fine(self, gx, gangle):
        if self.state == FINE:
            if abs(gx) > self.p.fine_tolerance:
                return math.copysign(self.p.fine_speed, gx), 0.0
            self.state, self.integral = FINAL_TURN, 0.0
            return 0.0, 0.0
        if abs(gangle) > self.p.final_tolerance:
            return 0.0, self.pi_turn(gangle)
        self.state, self.detail = DOCKED, 'docked'
        return 0.0, 0.0

    def enter_fine(self, phase, now):
        self.fine_phase, self.phase_since = phase, now
        if phase == 'measure':
            self.measurements = []

    def precise_fine(self, now, robot):
        p = self.p
        if self.fine_phase == 'settle':
            if now - self.phase_since >= p.settle_time:
                self.enter_fine('measure', now)
            return 0.0, 0.0
        if self.fine_phase == 'measure':
            if len(self.measurements) < p.measure_frames:
                return 0.0, 0.0
            goal = average_poses(self.measurements)
            return self.plan_move(now, robot, goal)
        if self.fine_phase in ('turn', 'move'):
            return self.odom_move(now, robot)
        return 0.0, 0.0

    def plan_move(self, now, robot, goal):
        """After a still measurement: the next odometry move, or done."""
        p = self.p
        gx, gy, gangle = relative_se2(robot, goal)
        distance = math.hypot(gx, gy)
        self.detail = 'measured goal at %.1f mm, %.2f deg' % (distance * 1e3, math.degrees(gangle))
        if distance > p.approach_tolerance * 2.0:
            # Far from where the approach ended: the approach was wrong, start it again.
            self.state, self.fine_phase = TURNING, None
            return 0.0, 0.0
        # Face the goal point, or its opposite when it lies behind: a turn of
        # at most 90 deg, then a straight move forward or back.
        heading = math.atan2(gy, gx)
        if abs(heading) > math.pi / 2:
            heading = wrap_angle(heading + math.pi)
        if abs(gy) <= p.fine_tolerance * 0.5:
            heading = 0.0
        # A small error mostly sideways would take a large turn at the goal,
        # where the turned robot sees less of the dock: accept it instead.
        sideways_only = abs(heading) > p.max_fine_turn and distance <= p.accept_tolerance
        if distance <= p.fine_tolerance or sideways_only:
            if abs(gangle) <= p.final_tolerance:
                self.state, self.detail = DOCKED, 'docked: %.1f mm, %.2f deg from the goal' % (
                    distance * 1e3, math.degrees(gangle))
                return 0.0, 0.0
            self.state = FINAL_TURN
            self.start_move(now, 'turn', (robot[0], robot[1], goal[2]))
            return 0.0, 0.0
        self.fine_iterations += 1
        if self.fine_iterations > p.max_fine_iterations:
            self.state, self.detail = FAILED, ('still %.1f mm from the goal after %d corrections'
                                               % (distance * 1e3, p.max_fine_iterations))
            return 0.0, 0.0
        self.state = FINE
        # Turns are bounded: the move along a bounded heading still shortens
        # the error (by its projection), and the next round goes on from there.
        heading = max(-p.max_fine_turn, min(p.max_fine_turn, heading))
        face = (robot[0], robot[1], wrap_angle(robot[2] + heading))
        self.pending_goal = goal
        self.start_move(now, 'turn', face)
        return 0.0, 0.0

    def start_move(self, now, kind, pose):
        self.move_goal = pose
        self.enter_fine(kind, now)

    def odom_move(self, now, robot):
        """Turn or move on odometry to self.move_goal, stopping early by the base's latency."""
        p = self.p
        gx, gy, gangle = relative_se2(robot, self.move_goal)
        v_now, w_now = self.odom.velocity()
        if self.fine_phase == 'turn':
            # What is still to turn, less what the base turns anyway after a stop command.
            remaining = abs(gangle) - abs(w_now) * p.stop_lead_time
            if remaining <= p.final_tolerance * 0.25 or (gangle * w_now < 0 and abs(gangle) < p.final_tolerance):
                if self.state == FINAL_TURN:
                    self.enter_fine('settle', now)
                    return 0.0, 0.0
                # Now facing the goal (or its opposite): move straight onto it.
                self.move_goal = (self.pending_goal[0], self.pending_goal[1], robot[2])
                self.enter_fine('move', now)
                return 0.0, 0.0
            return 0.0, self.clamp_w(p.turn_kp * gangle)
        # 'move': along the current heading only.
        remaining = abs(gx) - abs(v_now) * p.stop_lead_time
        if remaining <= p.fine_tolerance * 0.25 or (gx * v_now < 0 and abs(gx) < p.fine_tolerance):
            self.enter_fine('settle', now)
            return 0.0, 0.0
        speed = min(p.fine_speed, max(p.fine_speed * 0.5, abs(gx) * 2.0))
        return math.copysign(speed, gx), 0.0


def average_poses(poses):
    """Mean of SE(2) poses that are close together (angles averaged on the circle)."""
    n = len(poses)
    x = sum(q[0] for q in poses) / n
    y = sum(q[1] for q in poses) / n
    s = sum(math.sin(q[2]) for q in poses)
    c = sum(math.cos(q[2]) for q in poses)
    return x, y, math.atan2(s, c)

"""The docking regulation (thesis 4.4) without ROS: regulators behind one interface.

The aligner says where the goal is, seen from the robot, ten times a second,
from clouds that are already tens of milliseconds old. A regulator anchors
each such measurement in the odometry frame at the cloud's time, so that
between measurements (and for their latency) it steers on odometry, which is
smooth and precise over centimetres, while the laser keeps it honest over
metres.

Every regulator takes add_odom(stamp, (x, y, yaw)) and add_target(Target),
and step(now) gives (Twist, Status): the command and where the regulation
stands (Status is string-valued: the controller's ~state). The pieces they
share live in `Regulator`: the goal anchored in odometry, the gate (no motion
without a fresh, younger than `stale_timeout`, and good, fitness below
`fitness_threshold`, Target; once docked the robot stays still) and the
approach (turn to where it aims with a PI on the bearing to `turn_tolerance`,
then drive, steering on the bearing, to `approach_tolerance`). Each regulator
has its own parameter dataclass, so each reads all of its own parameters;
~profile picks one (REGULATORS).

ThesisRegulator (thesis)  the thesis' regulation: turn to the goal, drive at
         `drive_speed` (0.07 m/s) to within `approach_tolerance` (2 cm),
         correct x to `fine_tolerance` (1 cm), then turn to the final angle.
PreciseRegulator (precise)  a robot outside a narrow corridor along the
         dock's axis first drives to a staging point on the axis and turns
         there, so that it arrives along the axis, heading nearly as at the
         goal, and the final turn is small.
         Then a measure-still / move-on-odometry loop: stop, average
         `measure_frames` alignments of the static scene (no motion skew,
         noise down by sqrt(n)), move to the averaged goal on odometry alone
         at creep speed (laser_node.motion), and repeat until within
         `fine_tolerance` (1 mm); then the final turn, checked the same way.
         A correction whose straight line would need a turn above
         `max_direct_turn` backs off along the dock axis and comes in again
         instead (a sideways error cannot be driven out by turning at the
         goal: every turn there costs position, and a robot turned far sees
         less of the dock). The turns of the fine stage are bounded in total;
         when it gives up it turns to the goal heading first and says how far
         it is.
HolonomicRegulator (holonomic)  a holonomic base (linear.y): the approach
         moves in x, y and yaw at once onto the goal, wherever it lies (no
         turn first, no staging), within speed and acceleration limits; then
         the precise fine stage, each correction one straight move onto the
         goal pose in x, y and yaw together (laser_node.motion's pose move).
Each regulator says which `~base` it drives (`bases`): the thesis' only a
differential one, the holonomic only a holonomic one, the precise either
(on a holonomic base as on a differential one, linear.y 0).

Turning centre (precise). No base turns exactly about the point its
integrator told the package (base_footprint, where `~left_to_base` is
measured from): the axle's midpoint, the caster, a ruler's millimetres. A
turn by a about a centre c away from base_footprint moves base_footprint by
2 |c| sin(a/2). Odometry, like kobuki_node's, integrates as if the robot
turned about the point it really turns about; so the regulator steers that
point, not base_footprint, and learns where it is (`TurningCentreEstimator`)
from every pair of still measurements around a motion: the laser says how
base_footprint moved, odometry how the turning centre moved, and the
difference is (I - R(a)) c. The estimate starts from `~turning_centre` (a
prior, e.g. measured before) and is refined over the docking.

A regulator has no deadline of its own: the docking session that runs it
(laser_node.docking) has the goal's.
"""
import math
from collections import deque
from dataclasses import dataclass, field
from enum import Enum
from typing import Optional

import numpy as np

from laser_node.geometry import compose_se2, invert_se2, relative_se2, wrap_angle
from laser_node.motion import MOVE, POSE, TURN, MoveLimits, OdomMoves, staging_plan, staging_pose, turn_rate, turns_in
from laser_node.params import param_field


class Status(str, Enum):
    """Where a regulation stands; the value is the controller's ~state."""
    SEARCHING = 'searching'
    TURNING = 'turning'
    DRIVING = 'driving'
    FINE = 'fine'
    FINAL_TURN = 'final_turn'
    DOCKED = 'docked'
    FAILED = 'failed'

    def __str__(self):
        return self.value

    def __format__(self, spec):
        return format(self.value, spec)


SEARCHING, TURNING, DRIVING, FINE, FINAL_TURN, DOCKED, FAILED = Status


@dataclass(frozen=True)
class Twist:
    """A velocity command in base_footprint: what the base is told (geometry_msgs/Twist's planar part)."""
    vx: float = 0.0    # [m/s] forward
    vy: float = 0.0    # [m/s] to the left (a holonomic base; a differential one is given 0)
    wz: float = 0.0    # [rad/s] turn, counter-clockwise


STOP = Twist()


@dataclass
class RegulatorParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    # What every regulator reads: the gate and the approach. The defaults are the precise regulator's.
    fitness_threshold: float = param_field(0.0001, 'm^2', 'PCL fitness score (mean squared distance) above which '
                                           'nothing moves', low=0.0, low_open=True)
    stale_timeout: float = param_field(0.35, 's', 'a Target older than this stops the robot', low=0.0, low_open=True)
    turn_tolerance: float = param_field(0.02, 'rad', 'bearing error that ends the turn to the goal',
                                        low=0.0, low_open=True)
    turn_kp: float = param_field(1.2, '1/s', 'PI on the angle: proportional gain', low=0.0, low_open=True)
    turn_ki: float = param_field(0.3, '1/s^2', 'integral gain', low=0.0)
    turn_integral_limit: float = param_field(0.3, 'rad s', 'anti-windup bound of the integral', low=0.0)
    max_angular_speed: float = param_field(0.6, 'rad/s', 'fastest turn', low=0.0, low_open=True)
    min_angular_speed: float = param_field(0.06, 'rad/s', "below the base's wheel dead band nothing turns",
                                           low=0.0, below='max_angular_speed')
    drive_speed: float = param_field(0.07, 'm/s', 'approach speed near where it aims (the thesis\' speed)',
                                     low=0.0, low_open=True)
    drive_heading_kp: float = param_field(1.0, '1/s', 'steering on the bearing while driving (0: none)', low=0.0)
    retarget_bearing: float = param_field(0.2, 'rad', 'bearing error that stops the drive for a new turn',
                                          low=0.0, low_open=True)
    approach_tolerance: float = param_field(0.03, 'm', 'distance that ends the approach', low=0.0, low_open=True)
    fine_speed: float = param_field(0.04, 'm/s', 'creep speed of the fine corrections', low=0.0, low_open=True)
    fine_tolerance: float = param_field(0.001, 'm', 'position error that ends the fine stage',
                                        low=0.0, low_open=True)
    final_tolerance: float = param_field(0.003, 'rad', 'heading error that ends the final turn',
                                         low=0.0, low_open=True)


def default_of(cls, name, value):
    """The field `name` of the params dataclass `cls` (its unit, doc and range) with another default `value`."""
    return field(default=value, metadata=cls.__dataclass_fields__[name].metadata)


@dataclass
class ThesisParams(RegulatorParams):
    # The thesis' values where they differ from the shared defaults (config/controller_thesis.yaml holds them all).
    fitness_threshold: float = default_of(RegulatorParams, 'fitness_threshold', 0.01)   # 10 cm RMS
    min_angular_speed: float = default_of(RegulatorParams, 'min_angular_speed', 0.12)
    drive_heading_kp: float = default_of(RegulatorParams, 'drive_heading_kp', 0.0)      # straight, no steering
    retarget_bearing: float = default_of(RegulatorParams, 'retarget_bearing', 0.1)
    approach_tolerance: float = default_of(RegulatorParams, 'approach_tolerance', 0.02)
    fine_speed: float = default_of(RegulatorParams, 'fine_speed', 0.02)
    fine_tolerance: float = default_of(RegulatorParams, 'fine_tolerance', 0.01)         # x to 1 cm
    final_tolerance: float = default_of(RegulatorParams, 'final_tolerance', 0.02)


@dataclass
class PreciseParams(RegulatorParams):
    # config/controller.yaml holds the same.
    far_drive_speed: float = param_field(0.2, 'm/s', 'approach speed farther than slow_distance from where it aims',
                                         low=0.0, low_open=True, high=0.3)
    slow_distance: float = param_field(0.2, 'm', 'where the approach begins to slow, in proportion to the '
                                       'distance left, down to drive_speed', low=0.0)
    approach_staging_distance: float = param_field(
        0.25, 'm', 'outside the corridor, aim first at the dock axis this far behind the goal (0: at the goal)',
        low=0.0)
    approach_corridor: float = param_field(0.05, 'rad', 'half-angle, seen from the goal, of the corridor along its axis',
                                           low=0.0, high=1.5)
    odometry_turn_kp: float = param_field(4.0, '1/s', "gain of the fine stage's turns on odometry (no laser lag)",
                                          low=0.0, low_open=True)
    odometry_drive_kp: float = param_field(4.0, '1/s', "gain of the fine stage's straight moves on odometry "
                                           '(between fine_speed / 2 and the move\'s top speed)', low=0.0, low_open=True)
    max_direct_turn: float = param_field(0.2, 'rad', 'a fine correction needing a larger turn backs off instead',
                                         low=0.0, low_open=True, high=1.5)
    backoff_distance: float = param_field(0.06, 'm', 'how far behind the goal, on its axis, a back-off goes',
                                          low=0.0, low_open=True)
    backoff_speed: float = param_field(0.1, 'm/s', 'speed of the back-off and of fine moves longer than '
                                       'approach_tolerance', low=0.0, low_open=True)
    max_fine_turn_total: float = param_field(1.5, 'rad', 'turn budget of the fine stage (all its turns added up)',
                                             low=0.0, low_open=True)
    turning_centre: tuple = param_field((0.0, 0.0), 'm', 'prior of the point the base turns about, in base_footprint')
    turning_centre_prior_sigma: float = param_field(0.01, 'm', 'how far that prior may be off (1 sigma)',
                                                    low=0.0, low_open=True)
    still_measurement_sigma: float = param_field(0.0007, 'm', "noise of one still measurement's motion (1 sigma)",
                                                 low=0.0, low_open=True)
    max_turning_centre: float = param_field(0.05, 'm', 'an estimate farther than this from base_footprint is refused',
                                            low=0.0, low_open=True)
    settle_time: float = param_field(0.2, 's', 'wait after stopping before measuring', low=0.0)
    measure_frames: int = param_field(10, '', 'alignments averaged per still measurement', low=1)
    max_fine_iterations: int = param_field(8, '', 'measure / move rounds before giving up', low=1)
    stop_lead_time: float = param_field(0.05, 's', "stop this early on odometry: the base's actuation latency",
                                        low=0.0)


@dataclass
class HolonomicParams(RegulatorParams):
    # config/controller_holonomic.yaml holds the same. The approach moves in x, y and yaw at once (turn_kp on the
    # heading error, no turn first: turn_ki, turn_integral_limit, drive_heading_kp and retarget_bearing are not
    # read), slowing on braking curves (slow_distance is not read); the fine stage is the precise one's, each
    # correction one straight move in x, y and yaw.
    final_tolerance: float = default_of(RegulatorParams, 'final_tolerance', 0.001)    # 0.06 deg
    # A mecanum wheel turns the base with the lever (track + wheelbase) / 2: its dead band is a slower turn.
    min_angular_speed: float = default_of(RegulatorParams, 'min_angular_speed', 0.03)
    far_drive_speed: float = default_of(PreciseParams, 'far_drive_speed', 0.3)
    slow_distance: float = default_of(PreciseParams, 'slow_distance', 0.2)
    max_lateral_speed: float = param_field(0.3, 'm/s', 'fastest sideways (linear.y; a line needing more is driven '
                                           'slower along the same line)', low=0.0, low_open=True, high=0.3)
    linear_acceleration: float = param_field(0.5, 'm/s^2', 'the approach changes its speed at most this fast '
                                             '(x and y together; the base\'s own limit or below)',
                                             low=0.0, low_open=True)
    angular_acceleration: float = param_field(1.5, 'rad/s^2', 'and its turn rate at most this fast',
                                              low=0.0, low_open=True)
    odometry_turn_kp: float = default_of(PreciseParams, 'odometry_turn_kp', 4.0)
    odometry_drive_kp: float = default_of(PreciseParams, 'odometry_drive_kp', 4.0)
    long_fine_speed: float = param_field(0.1, 'm/s', 'speed of fine moves longer than approach_tolerance',
                                         low=0.0, low_open=True)
    max_fine_turn_total: float = default_of(PreciseParams, 'max_fine_turn_total', 1.5)
    turning_centre: tuple = default_of(PreciseParams, 'turning_centre', (0.0, 0.0))
    turning_centre_prior_sigma: float = default_of(PreciseParams, 'turning_centre_prior_sigma', 0.01)
    still_measurement_sigma: float = default_of(PreciseParams, 'still_measurement_sigma', 0.0007)
    max_turning_centre: float = default_of(PreciseParams, 'max_turning_centre', 0.05)
    settle_time: float = default_of(PreciseParams, 'settle_time', 0.2)
    measure_frames: int = default_of(PreciseParams, 'measure_frames', 6)
    max_fine_iterations: int = default_of(PreciseParams, 'max_fine_iterations', 8)
    stop_lead_time: float = default_of(PreciseParams, 'stop_lead_time', 0.05)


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

    def age(self, now):
        """[s] how old the latest pose is at `now` (0.0 without odometry or `now`)."""
        if now is None or not self.poses:
            return 0.0
        return max(0.0, now - self.poses[-1][0])

    def twist(self, window=0.06):
        """(forward [m/s], leftward [m/s], turn rate [rad/s]) over the last `window` seconds of odometry,
        in the robot frame at the window's start."""
        if len(self.poses) < 2:
            return 0.0, 0.0, 0.0
        t1, p1 = self.poses[-1]
        t0, p0 = next(((t, p) for t, p in reversed(self.poses) if t <= t1 - window), self.poses[0])
        if t1 <= t0:
            return 0.0, 0.0, 0.0
        dx, dy, dyaw = relative_se2(p0, p1)
        return dx / (t1 - t0), dy / (t1 - t0), dyaw / (t1 - t0)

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


class TurningCentreEstimator:
    """Where the base really turns, in base_footprint, from still measurements around motions.

    Each still measurement gives the goal's pose as the laser sees it from
    base_footprint (T) and the odometry pose of the turning centre (O). Between
    two of them base_footprint moved by T1 T2^-1 and the turning centre by
    O1^-1 O2; for a rigid body turning by a, their translations differ by
    (I - R(a)) c. Least squares over all pairs, with the prior as one more
    measurement; a turn of a few degrees says little, and is weighted so.
    """

    def __init__(self, prior, prior_sigma, measurement_sigma, max_offset):
        self.max_offset = max_offset
        self.information = np.eye(2) / prior_sigma ** 2
        self.weighted = self.information @ np.asarray(prior, dtype=float)
        self.measurement_weight = 1.0 / (2.0 * measurement_sigma ** 2)
        self.centre = tuple(float(v) for v in prior)
        self.pairs = 0
        self.last = None          # (odom pose, target) of the last still measurement
        self.refused = None       # the last pair's estimate, when refused as implausible

    def add(self, odom_pose, target):
        """A still measurement: odometry pose (x, y, yaw) and the goal seen from base_footprint."""
        self.refused = None
        if self.last is not None:
            o1, t1 = self.last
            moved_base = compose_se2(t1, invert_se2(target))   # base_footprint 2 in base_footprint 1
            moved_centre = relative_se2(o1, odom_pose)          # turning centre 2 in turning centre 1
            a = moved_centre[2]
            c, s = math.cos(a), math.sin(a)
            A = np.array([[1.0 - c, s], [-s, 1.0 - c]])
            y = np.array([moved_base[0] - moved_centre[0], moved_base[1] - moved_centre[1]])
            info = self.information + self.measurement_weight * A.T @ A
            weighted = self.weighted + self.measurement_weight * A.T @ y
            estimate = np.linalg.solve(info, weighted)
            if math.hypot(*estimate) > self.max_offset:
                self.refused = tuple(estimate)
            else:
                self.information, self.weighted = info, weighted
                self.centre = tuple(float(v) for v in estimate)
                self.pairs += 1
        self.last = (odom_pose, target)

    def forget_last(self):
        """The next measurement is not paired with the previous one (odometry between them is not trusted)."""
        self.last = None

    def sigma(self):
        """1-sigma of the estimate [m], per axis."""
        return tuple(float(v) for v in np.sqrt(np.diag(np.linalg.inv(self.information))))


class Regulator:
    """What every regulator shares: the goal anchored in odometry, the gate, the approach.

    A subclass gives `fine` (the regulation from the end of the approach on)
    and may change where the approach aims (`aim_point`), how fast it drives
    (`approach_speed`) and which point of the robot it steers (`centre`).
    Poses it steers (odometry's, the goal's) are those of that point, so that
    a turn in place leaves them where they are. `odom`: the OdomHistory to
    read (a docking session's, shared by its attempts); a new one if None.
    """
    params_class = RegulatorParams
    bases = ('differential', 'holonomic')   # the ~base values (BASES) it may drive (a holonomic base obeys vx and wz too)

    def __init__(self, params, odom=None):
        self.p = params
        self.odom = odom if odom is not None else OdomHistory()
        self.status = SEARCHING
        self.detail = 'waiting for a good fit'
        self.goal_odom = None          # goal pose (of the steered point) in the odom frame, from the last good Target
        self.target_stamp = None
        self.target_fitness = math.inf
        self.integral = 0.0
        self.started = None            # time of the first motion
        self.last_step = None          # [s] time of the last step()
        self.step_period = 0.0         # [s] since the step before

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
        seen = (target.x, target.y, target.angle)
        self.goal_odom = self.centre_goal(pose, seen)
        self.on_trusted(target, seen)

    def on_trusted(self, target, seen):
        """A trusted Target was anchored; `seen`: its (x, y, angle)."""

    def centre(self):
        """(x, y) [m] of the point steered, in base_footprint."""
        return 0.0, 0.0

    def centre_goal(self, odom_pose, seen):
        """The goal of the steered point in odom, from a Target `seen` from base_footprint at `odom_pose`."""
        cx, cy = self.centre()
        return compose_se2(compose_se2(compose_se2(odom_pose, (-cx, -cy, 0.0)), seen), (cx, cy, 0.0))

    def good_fit(self, fitness):
        return math.isfinite(fitness) and fitness <= self.p.fitness_threshold

    @property
    def last_still(self):
        """((x, y, angle) of the goal in base_footprint, 1-sigma [m]) of the last still measurement, or None."""
        return None

    # ---------------------------------------------------------------- output
    def step(self, now):
        """(Twist, Status) for time `now`; zero whenever in doubt."""
        # [s] since the last step, bounded: a first step or a pause is not a long integration.
        self.step_period = min(max(now - self.last_step, 0.0), 0.1) if self.last_step is not None else 0.0
        self.last_step = now
        if self.status in (DOCKED, FAILED):
            return STOP, self.status
        robot = self.odom.latest()
        fresh = (self.target_stamp is not None and now - self.target_stamp <= self.p.stale_timeout
                 and self.good_fit(self.target_fitness))
        if robot is None or self.goal_odom is None or not fresh:
            self.integral = 0.0
            if self.started is None:
                self.status, self.detail = SEARCHING, 'waiting for a good fit'
            else:
                self.detail = 'stopped: %s' % ('no odometry' if robot is None else
                                               'Target stale or fit poor')
                self.on_doubt(now)
            return STOP, self.status
        if self.started is None:
            self.started = now
            self.status = TURNING
        return self.regulate(now, robot), self.status

    def regulate(self, now, robot):
        """The Twist once the gate lets the robot move; `robot` its odometry pose."""
        gx, gy, gangle = relative_se2(robot, self.goal_odom)
        if self.status in (TURNING, DRIVING):
            v, w = self.approach(now, robot, math.hypot(gx, gy), gx)
        else:
            v, w = self.fine(now, robot, gx, gangle)
        return Twist(vx=v, wz=w)

    def on_doubt(self, now):
        """The robot was stopped for doubt (no odometry, a stale or poor Target) after it had moved."""

    def retreat_plan(self, robot, goal, distance):
        """The odometry plan from `robot` back to the staging pose `distance` [m] behind `goal` (a failed
        attempt's back-off): turn, straight back along the line, turn to the goal heading (the dock stays ahead)."""
        return staging_plan(robot, goal, distance)

    # ---------------------------------------------------------------- the approach
    def approach(self, now, robot, distance, gx):
        """(v, w) of the turn to where it aims and the drive there, until within approach_tolerance."""
        p = self.p
        ax, ay, _ = relative_se2(robot, self.aim_point(robot))
        bearing = math.atan2(ay, ax)
        if self.status == TURNING:
            if distance < p.approach_tolerance:
                return self.begin_fine(now)
            if abs(bearing) < p.turn_tolerance:
                self.status, self.integral = DRIVING, 0.0
                return 0.0, 0.0
            return 0.0, self.pi_turn(bearing)
        if distance < p.approach_tolerance or gx < 0.0:
            return self.begin_fine(now)
        if abs(bearing) > p.retarget_bearing:
            self.status = TURNING
            return 0.0, 0.0
        return self.approach_speed(math.hypot(ax, ay)), self.clamp_w(p.drive_heading_kp * bearing, allow_small=True)

    def aim_point(self, robot):
        """Where the approach steers (odom): the goal."""
        return self.goal_odom

    def approach_speed(self, aim_distance):
        """[m/s] of the drive `aim_distance` [m] from where it aims."""
        return self.p.drive_speed

    def begin_fine(self, now):
        self.status, self.integral = FINE, 0.0
        return 0.0, 0.0

    def fine(self, now, robot, gx, gangle):
        """(v, w) from the end of the approach on (status FINE or FINAL_TURN)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- pieces
    def clamp_w(self, w, allow_small=False):
        return turn_rate(w, self.p.max_angular_speed, 0.0 if allow_small else self.p.min_angular_speed)

    def pi_turn(self, error):
        # The integral grows by error x the time since the last step: the gain
        # does not change with the caller's rate.
        self.integral = max(-self.p.turn_integral_limit,
                            min(self.p.turn_integral_limit, self.integral + error * self.step_period))
        return self.clamp_w(self.p.turn_kp * error + self.p.turn_ki * self.integral)


class ThesisRegulator(Regulator):
    """The thesis' staged law: approach, correct x at creep speed, turn to the final angle (PI)."""
    params_class = ThesisParams
    # Its law is the thesis' differential one, kept as the documented baseline: a holonomic base runs the
    # holonomic profile (pipeline.make_regulator_params refuses the pair at start).
    bases = ('differential',)

    def fine(self, now, robot, gx, gangle):
        if self.status == FINE:
            if abs(gx) > self.p.fine_tolerance:
                return math.copysign(self.p.fine_speed, gx), 0.0
            self.status, self.integral = FINAL_TURN, 0.0
            return 0.0, 0.0
        if abs(gangle) > self.p.final_tolerance:
            return 0.0, self.pi_turn(gangle)
        self.status, self.detail = DOCKED, 'docked'
        return 0.0, 0.0


class FinePhase(str, Enum):
    """Where a round of the precise fine stage stands."""
    SETTLE = 'settle'      # stopped, waiting settle_time before measuring
    MEASURE = 'measure'    # averaging measure_frames alignments of the still scene
    MOVE = 'move'          # running the planned odometry moves


@dataclass
class FineStage:
    """The precise regulator's fine stage, whole: its phase and what its rounds have found."""
    phase: Optional[FinePhase] = None   # None: not in the fine stage (the approach)
    since: float = 0.0                  # [s] when the phase began
    measurements: list = field(default_factory=list)   # raw Targets (x, y, angle) of the current still measurement
    moves: OdomMoves = field(default_factory=lambda: OdomMoves([]))   # the odometry moves still to do
    iterations: int = 0                 # correction rounds so far
    turned: float = 0.0                 # [rad] all its turns added up
    giving_up: Optional[str] = None     # the failure message once it gives up
    best: Optional[tuple] = None        # (distance [m], odom pose) of the best still measurement
    # ((x, y, angle) of the goal in base_footprint, 1-sigma [m] of the frames' positions) of the last still
    # measurement: when docked, the package's own estimate of its final error.
    last_still: Optional[tuple] = None

    def enter(self, phase, now):
        self.phase, self.since = phase, now
        if phase == FinePhase.MEASURE:
            self.measurements = []


class PreciseRegulator(Regulator):
    """Staging on the dock's axis, then measure still / move on odometry to a millimetre (module docstring)."""
    params_class = PreciseParams

    def __init__(self, params, odom=None):
        super().__init__(params, odom)
        self.turning_centre = TurningCentreEstimator(params.turning_centre, params.turning_centre_prior_sigma,
                                                     params.still_measurement_sigma, params.max_turning_centre)
        self.use_staging = None        # this approach goes through the staging point (None: not decided yet)
        self.stage = FineStage()

    def centre(self):
        return self.turning_centre.centre

    @property
    def last_still(self):
        return self.stage.last_still

    def on_trusted(self, target, seen):
        if self.stage.phase == FinePhase.MEASURE and target.stamp > self.stage.since:
            self.stage.measurements.append(seen)

    def on_doubt(self, now):
        if self.stage.phase in (FinePhase.MEASURE, FinePhase.MOVE):
            # What was measured or moved may be off: measure again, plan again.
            self.stage.moves = OdomMoves([])
            self.stage.enter(FinePhase.SETTLE, now)

    def aim_point(self, robot):
        """Where the approach steers: the goal, or first a staging point on the dock's axis.

        A robot outside the corridor around the axis, and farther out than
        the staging point `approach_staging_distance` behind the goal, drives
        there first, turns there, and comes in along the axis: the turn
        happens where the steered drive after it corrects what it costs, and
        the robot arrives heading almost as the goal wants, so the final turn
        is small. A robot nearer than that goes straight at the goal: the
        staging point would be behind it, out of the scanners' view of the dock.
        """
        p = self.p
        ex, ey, _ = relative_se2(self.goal_odom, robot)
        staging = p.approach_staging_distance
        in_corridor = abs(ey) <= math.tan(p.approach_corridor) * abs(ex)
        if self.use_staging is None:   # decided once per approach
            self.use_staging = staging > 0.0 and not in_corridor and ex < -1.5 * staging
        if self.use_staging and not (in_corridor or ex >= -0.5 * staging):
            return staging_pose(self.goal_odom, staging)
        # Once in the corridor, the goal it is: turning at the staging point
        # moves the robot a little, and must not send it back there.
        self.use_staging = False
        return self.goal_odom

    def approach_speed(self, aim_distance):
        # Slowing in proportion to the distance left, not in one step, down to drive_speed.
        p = self.p
        if aim_distance >= p.slow_distance:
            return p.far_drive_speed
        return max(p.drive_speed, p.far_drive_speed * aim_distance / p.slow_distance)

    def begin_fine(self, now):
        self.stage.enter(FinePhase.SETTLE, now)
        return super().begin_fine(now)

    def fine(self, now, robot, gx, gangle):
        p, stage = self.p, self.stage
        if stage.phase == FinePhase.SETTLE:
            if now - stage.since >= p.settle_time:
                stage.enter(FinePhase.MEASURE, now)
            return 0.0, 0.0
        if stage.phase == FinePhase.MEASURE:
            if len(stage.measurements) < p.measure_frames:
                return 0.0, 0.0
            seen = average_poses(stage.measurements)
            stage.last_still = (seen, float(np.hypot(*np.std(np.array(stage.measurements)[:, :2], axis=0))))
            self.turning_centre.add(robot, seen)
            return self.plan_correction(now, robot, self.centre_goal(robot, seen))
        if stage.phase == FinePhase.MOVE:
            v, w = stage.moves.step(self.odom, fine_move_limits(p), now)
            if stage.moves.done:
                stage.enter(FinePhase.SETTLE, now)
            return v, w
        return 0.0, 0.0

    def plan_correction(self, now, robot, goal):
        """After a still measurement: the next odometry moves, or done."""
        p, stage = self.p, self.stage
        gx, gy, gangle = relative_se2(robot, goal)
        distance = math.hypot(gx, gy)
        cx, cy = self.turning_centre.centre
        refused = self.turning_centre.refused
        self.detail = 'measured goal at %.1f mm, %.2f deg (turning centre [%.1f, %.1f] mm%s)' % (
            distance * 1e3, math.degrees(gangle), cx * 1e3, cy * 1e3,
            '; an estimate at [%.1f, %.1f] mm refused as implausible' % (refused[0] * 1e3, refused[1] * 1e3)
            if refused else '')
        if stage.best is None or distance < stage.best[0]:
            stage.best = (distance, robot)
        if stage.giving_up:
            if distance <= p.fine_tolerance and abs(gangle) <= p.final_tolerance:
                # The way back to the best pose ended within both tolerances: that is docked, whatever
                # the rounds before it measured.
                self.status, self.detail = DOCKED, 'docked: %.1f mm, %.2f deg from the goal (%s)' % (
                    distance * 1e3, math.degrees(gangle), stage.giving_up)
                return 0.0, 0.0
            if abs(gangle) <= p.final_tolerance:
                self.status, self.detail = FAILED, '%s; stopped %.1f mm from the goal at its heading' % (
                    stage.giving_up, distance * 1e3)
                return 0.0, 0.0
            return self.start_plan(now, FINE, robot, [(TURN, goal[2])])
        if distance > p.approach_tolerance * 2.0:
            # Far from where the approach ended: the approach was wrong, start it again. Odometry
            # over a whole approach drifts by millimetres: no turning-centre pair across it.
            self.status, stage.phase = TURNING, None
            self.use_staging = None
            self.turning_centre.forget_last()
            return 0.0, 0.0
        if distance <= p.fine_tolerance:
            if abs(gangle) <= p.final_tolerance:
                self.status, self.detail = DOCKED, 'docked: %.1f mm, %.2f deg from the goal' % (
                    distance * 1e3, math.degrees(gangle))
                return 0.0, 0.0
            return self.start_plan(now, FINAL_TURN, robot, [(TURN, goal[2])])
        stage.iterations += 1
        if stage.iterations > p.max_fine_iterations or stage.turned > p.max_fine_turn_total:
            stage.giving_up = 'still %.1f mm from the goal after %d corrections (%.0f deg turned)' % (
                distance * 1e3, stage.iterations - 1, math.degrees(stage.turned))
            # Back to the best position measured, then the goal heading: never left turned away.
            best_distance, best_pose = stage.best
            if best_distance + p.fine_tolerance < distance:
                return self.start_plan(now, FINE, robot, self.route(robot, (best_pose[0], best_pose[1], goal[2])))
            return self.start_plan(now, FINE, robot, [(TURN, goal[2])])
        return self.start_plan(now, FINE, robot, self.route(robot, goal))

    def route(self, robot, goal):
        """Odometry moves from `robot` onto `goal`'s position, with small turns only.

        Straight onto it, forward or back, when that needs a turn of at most
        `max_direct_turn`; otherwise back off along the goal's axis to
        `backoff_distance` behind it, turn to its heading and come in again.
        The turning centre does not move in a turn, so the plan holds however
        far base_footprint is from it.
        """
        p = self.p
        gx, gy, _ = relative_se2(robot, goal)
        heading = math.atan2(gy, gx)
        if abs(heading) > math.pi / 2:
            heading = wrap_angle(heading + math.pi)
        if abs(gy) <= p.fine_tolerance * 0.5:
            heading = 0.0
        if abs(heading) <= p.max_direct_turn:
            return [(TURN, wrap_angle(robot[2] + heading)), (MOVE, goal[:2])]
        return staging_plan(robot, goal, p.backoff_distance, backwards=True) + [(MOVE, goal[:2])]

    def start_plan(self, now, status, robot, plan):
        self.status, self.stage.moves = status, OdomMoves(plan)
        self.stage.turned += turns_in(plan, robot[2])
        self.stage.enter(FinePhase.MOVE, now)
        return 0.0, 0.0


def fine_move_limits(p, long_move_speed=None, lateral_speed=math.inf):
    """The fine stage's MoveLimits from PreciseParams (or HolonomicParams) `p`: creep speed, to a quarter of the
    tolerances; moves longer than approach_tolerance at `long_move_speed` [m/s] (None: p.backoff_speed), sideways
    at most `lateral_speed` [m/s]."""
    return MoveLimits(turn_kp=p.odometry_turn_kp, drive_kp=p.odometry_drive_kp, max_turn_speed=p.max_angular_speed,
                      min_turn_speed=p.min_angular_speed, speed=p.fine_speed,
                      long_move_speed=p.backoff_speed if long_move_speed is None else long_move_speed,
                      long_move=p.approach_tolerance, min_speed=p.fine_speed * 0.5,
                      turn_tolerance=p.final_tolerance * 0.25, move_tolerance=p.fine_tolerance * 0.25,
                      overshoot=4.0, stop_lead_time=p.stop_lead_time, settle_between_moves=True,
                      lateral_speed=lateral_speed)


class HolonomicRegulator(PreciseRegulator):
    """A holonomic base's: x, y and yaw at once onto the goal, then the precise fine stage (module docstring).

    The approach drives the steered point straight at the goal from wherever
    it lies (ahead, beside or behind: nothing here turns to face it), turning
    to the goal heading on the way, every command ramped within the
    accelerations. It slows on braking curves (BRAKING_SHARE of the
    accelerations) onto `drive_speed` at `approach_tolerance` and onto
    `turn_kp` x `turn_tolerance` at `turn_tolerance`: it decelerates no sooner
    than the base must, where a proportional slowing crawls the last
    decimetres and radians. Within `approach_tolerance` and `turn_tolerance`
    the precise fine stage takes over, at once with a move on odometry onto
    the approach's last estimate of the goal (no still measurement where the
    approach ended: the moving estimate is a few millimetres good, and the
    move's end is measured still anyway); each correction after a still
    measurement is one straight move onto the goal pose in x, y and yaw
    together (no back-off: a sideways error is driven out sideways).
    """
    params_class = HolonomicParams
    bases = ('holonomic',)

    def __init__(self, params, odom=None):
        super().__init__(params, odom)
        self.commanded = STOP          # the approach's last command (its ramp starts there)

    def on_doubt(self, now):
        self.commanded = STOP
        super().on_doubt(now)

    def regulate(self, now, robot):
        if self.status in (TURNING, DRIVING):
            twist = self.holonomic_approach(now, robot)
            if self.status in (TURNING, DRIVING):
                return twist
        self.commanded = STOP
        stage = self.stage
        if stage.phase == FinePhase.MOVE:
            twist = Twist(*stage.moves.twist(self.odom, fine_move_limits(self.p, self.p.long_fine_speed,
                                                                     self.p.max_lateral_speed), now))
            if stage.moves.done:
                stage.enter(FinePhase.SETTLE, now)
            return twist
        gx, _, gangle = relative_se2(robot, self.goal_odom)
        v, w = self.fine(now, robot, gx, gangle)
        return Twist(vx=v, wz=w)

    def holonomic_approach(self, now, robot):
        """The Twist of the approach: toward the goal's position and heading at once."""
        p = self.p
        gx, gy, gangle = relative_se2(robot, self.goal_odom)
        distance = math.hypot(gx, gy)
        if distance < p.approach_tolerance and abs(gangle) < p.turn_tolerance:
            # On without stopping, on odometry onto the approach's last laser estimate of the goal: the fine
            # stage's first still measurement then checks a move onto the goal, not where the approach ended.
            self.begin_fine(now)
            self.start_plan(now, FINE, robot, self.route(robot, self.goal_odom))
            return STOP
        self.status = DRIVING
        vx = vy = 0.0
        if distance >= p.approach_tolerance:
            speed = self.approach_speed(distance)
            vx, vy = speed * gx / distance, speed * gy / distance
            if abs(vy) > p.max_lateral_speed:   # slower along the same line
                vx, vy = vx * p.max_lateral_speed / abs(vy), math.copysign(p.max_lateral_speed, vy)
        w = self.clamp_w(self.approach_turn_rate(gangle), allow_small=distance >= p.approach_tolerance)
        self.commanded = ramped(self.commanded, Twist(vx, vy, w), p.linear_acceleration * self.step_period,
                                p.angular_acceleration * self.step_period)
        return self.commanded

    def approach_speed(self, aim_distance):
        """[m/s] on the braking curve onto the goal: `drive_speed` at `approach_tolerance`, faster farther out as
        braking at BRAKING_SHARE of `linear_acceleration` allows, at most `far_drive_speed`."""
        p = self.p
        braking = 2.0 * BRAKING_SHARE * p.linear_acceleration * max(aim_distance - p.approach_tolerance, 0.0)
        return min(p.far_drive_speed, math.sqrt(p.drive_speed ** 2 + braking))

    def approach_turn_rate(self, gangle):
        """[rad/s] toward the heading error `gangle` [rad]: within `turn_tolerance` turn_kp on it, outside on the
        braking curve onto the tolerance (BRAKING_SHARE of `angular_acceleration`; clamp_w bounds it)."""
        p = self.p
        error = abs(gangle)
        if error <= p.turn_tolerance:
            return p.turn_kp * gangle
        braking = 2.0 * BRAKING_SHARE * p.angular_acceleration * (error - p.turn_tolerance)
        return math.copysign(math.sqrt((p.turn_kp * p.turn_tolerance) ** 2 + braking), gangle)

    def aim_point(self, robot):
        return self.goal_odom

    def route(self, robot, goal):
        """One straight move onto `goal` (x, y and heading together)."""
        return [(POSE, tuple(goal))]

    def retreat_plan(self, robot, goal, distance):
        """One straight move onto the staging pose, heading as the goal on arrival: no turn to face anything."""
        return [(POSE, staging_pose(goal, distance))]


# Share of the holonomic approach's accelerations its braking curves plan with: the rest is the ramp's margin, for
# the base's actuation latency and for a goal that moves by the next Target's correction.
BRAKING_SHARE = 0.5


def ramped(last, wanted, linear_step, angular_step):
    """The Twist `wanted`, changed from `last` by at most `linear_step` [m/s] (x and y together) and
    `angular_step` [rad/s]: within the accelerations over one step."""
    dx, dy = wanted.vx - last.vx, wanted.vy - last.vy
    change = math.hypot(dx, dy)
    if change > linear_step:
        dx, dy = dx * linear_step / change, dy * linear_step / change
    dw = max(-angular_step, min(angular_step, wanted.wz - last.wz))
    return Twist(last.vx + dx, last.vy + dy, last.wz + dw)


# ~base: the chassis a regulator may drive (Regulator.bases).
BASES = ('differential', 'holonomic')
# ~profile -> the regulator it runs.
REGULATORS = {'precise': PreciseRegulator, 'thesis': ThesisRegulator, 'holonomic': HolonomicRegulator}


def make_regulator(params, odom=None):
    """The regulator whose parameter dataclass `params` is (a PreciseParams runs a PreciseRegulator)."""
    for cls in REGULATORS.values():
        if type(params) is cls.params_class:
            return cls(params, odom)
    raise TypeError('no regulator takes %s: one of %s' % (type(params).__name__, ', '.join(
        c.params_class.__name__ for c in REGULATORS.values())))


def average_poses(poses):
    """Mean of SE(2) poses that are close together (angles averaged on the circle)."""
    n = len(poses)
    x = sum(q[0] for q in poses) / n
    y = sum(q[1] for q in poses) / n
    s = sum(math.sin(q[2]) for q in poses)
    c = sum(math.cos(q[2]) for q in poses)
    return x, y, math.atan2(s, c)

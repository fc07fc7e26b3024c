"""Docking as a task with an end: Dock and Undock goals, retries, timeouts, obstacles. No ROS.

A DockingSession runs one Dock goal (a goal sent to the action server, or
the autostart goal onto the default dock): it drives a fresh regulator
(laser_node.controller, the one its parameter dataclass names) per attempt
and watches it. An attempt ends docked
(success, with the controller's last still measurement as the final error),
or it fails: the dock never fitted (`acquire_timeout`), was lost while
driving (`lost_timeout` without a trusted Target), a phase overran its
timeout, or the controller gave up outside tolerance. A failed attempt backs
off on odometry to the staging pose, `staging_distance` behind the goal on
the dock's axis, facing the dock (the regulator's retreat_plan: a holonomic
one in one straight move, no turn), and tries again, up to `max_retries`
times; after the last it backs off there too and is left there, still, and
the result says why (a documented choice: clear of the dock, where a retry or
a person starts from, not wherever the last attempt stopped). Goal-level ends
(the deadline, an obstruction, a dock lost for good, a cancel) stop the robot
where it is.

A goal asking for navigation (`navigate`) first looks `view_check_time` for
the dock in view (a trusted Target whose goal lies within `view_map_tolerance`
of the dock's map pose, given the robot's map pose, add_map_pose: a flat
dock's reference also fits other walls; it docks from where it stands); else it
asks for the staging pose in the map frame (`navigation_goal`, from the
dock's map pose) and the server's navigation stack drives there
(`steering` False: the session's Twist is not published), telling the
session how it ended (navigation_ended): not arrived, or not within
`navigation_timeout`, is FAILED_TO_STAGE at once; arrived, it docks as
above. With a charging signal (`charging`, add_charging(stamp, charging)),
docked within tolerance waits `charge_timeout` for it to say charging; when it
does not, the attempt fails (FAILED_TO_CHARGE) and backs off to retry; and an
Undock succeeds only once the signal says the charging ended.

Something in the path that the reference does not explain
(path_obstruction) stops the robot; the path is where it travels, in
whatever direction (travel_of: odometry's, ahead, aside or behind; turning
in place, the disc it sweeps; standing, toward the goal). It waits up to
`obstacle_wait` and goes on, or fails. A goal whose robot already stands within `docked_distance` /
`docked_angle` of the goal succeeds from a still measurement without a move.
An UndockSession drives straight back out along the dock's axis on
odometry, the dock still tracked, when the robot is docked.

Both sessions are what the controller node and the in-process loop
(laser_node.sim.loop) talk to, through one interface (Session):
add_odom(stamp, (x, y, yaw)), add_target(Target), add_charging(stamp, charging), check_path(live cloud,
aligned reference, stamp, now) for each frame, cancel(now), retune(regulator
params); step(now) -> laser_node.controller.Twist until `done`; `label` (the
controller's ~state) and `detail` on the way, then `result` (an Outcome).
Zero whenever in doubt. A session owns the one odometry history of its goal;
its regulators and moves read it.
"""
import math
from dataclasses import dataclass

import numpy as np

from laser_node.controller import (DOCKED, FAILED, FINAL_TURN, FINE, SEARCHING, STOP, OdomHistory, Twist,
                                   average_poses, make_regulator)
from laser_node.geometry import compose_se2
from laser_node.motion import MOVE, MoveLimits, OdomMoves, staging_pose
from laser_node.params import param_field

# Dock.action's feedback states and result codes (action/Dock.action holds the same numbers).
(FB_SEARCHING, FB_APPROACHING, FB_FINE, FB_FINAL_TURN, FB_BACKING_OFF, FB_RETRYING, FB_WAITING, FB_NAVIGATING,
 FB_WAIT_FOR_CHARGE) = range(9)
(NONE, UNKNOWN_DOCK, DOCK_NOT_SEEN, LOST, CONTROL_FAILED, TIMEOUT, CANCELLED, NOT_CALIBRATED, STALE_REFERENCE,
 OBSTRUCTED, BUSY, FAILED_TO_STAGE, FAILED_TO_CHARGE) = range(13)
ERROR_NAMES = {NONE: 'none', UNKNOWN_DOCK: 'unknown dock', DOCK_NOT_SEEN: 'dock not seen', LOST: 'lost',
               CONTROL_FAILED: 'control failed', TIMEOUT: 'timeout', CANCELLED: 'cancelled',
               NOT_CALIBRATED: 'not calibrated', STALE_REFERENCE: 'stale reference', OBSTRUCTED: 'obstructed',
               BUSY: 'busy', FAILED_TO_STAGE: 'failed to stage', FAILED_TO_CHARGE: 'failed to charge'}
# ~state while a Dock goal runs, per feedback state (FB_APPROACHING says the regulator's: turning or driving).
FEEDBACK_LABELS = {FB_SEARCHING: 'searching', FB_APPROACHING: 'approaching', FB_FINE: 'fine',
                   FB_FINAL_TURN: 'final_turn', FB_BACKING_OFF: 'backing_off', FB_RETRYING: 'retrying',
                   FB_WAITING: 'waiting', FB_NAVIGATING: 'navigating', FB_WAIT_FOR_CHARGE: 'waiting_for_charge'}
# Undock.action's result codes.
UNDOCK_NONE, UNDOCK_NOT_DOCKED, UNDOCK_TIMEOUT, UNDOCK_CANCELLED, UNDOCK_BUSY, UNDOCK_STILL_CHARGING = range(6)


@dataclass
class DockingParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    max_retries: int = param_field(3, '', 'attempts after the first, each from the staging pose', low=0)
    acquire_timeout: float = param_field(10.0, 's', 'a trusted fit must come this soon after an attempt starts',
                                         low=0.0, low_open=True)
    lost_timeout: float = param_field(1.0, 's', 'no trusted Target this long while docking: the dock is lost '
                                      '(the robot stands still until it is back)', low=0.0, low_open=True)
    lost_wait: float = param_field(10.0, 's', 'a lost dock not back within this fails the goal (LOST); back, '
                                   'it costs a retry', low=0.0, low_open=True)
    approach_timeout: float = param_field(60.0, 's', 'turning and driving to the fine stage at most',
                                          low=0.0, low_open=True)
    fine_timeout: float = param_field(60.0, 's', 'the fine stage at most', low=0.0, low_open=True)
    final_turn_timeout: float = param_field(20.0, 's', 'the final turn at most', low=0.0, low_open=True)
    backoff_timeout: float = param_field(30.0, 's', 'a back-off to the staging pose at most', low=0.0, low_open=True)
    max_docking_time: float = param_field(240.0, 's', "a Dock goal's deadline when it gives none (max_time 0)",
                                          low=0.0, low_open=True)
    staging_distance: float = param_field(0.5, 'm', 'retries, and a navigating goal, start this far out from the '
                                          'goal, on the dock axis, on the side away from the dock (~dock_side)',
                                          low=0.05, high=1.5)
    dock_side: str = param_field('front', '', "the robot's side that meets the dock: front (it drives forward "
                                 'onto it: the staging pose and Undock lie behind the goal) or rear (it backs onto '
                                 'it: they lie ahead of the goal)', choices=('front', 'rear'))
    undock_distance: float = param_field(0.5, 'm', "Undock drives this far out when the goal gives none",
                                         low=0.05, high=1.5)
    retreat_speed: float = param_field(0.1, 'm/s', 'backing off and undocking (backwards: slow)', low=0.0,
                                       low_open=True, high=0.3)
    retreat_turn_speed: float = param_field(0.5, 'rad/s', 'turns of a back-off', low=0.0, low_open=True, high=1.5)
    retreat_kp: float = param_field(2.0, '1/s', 'gain of the back-off moves on odometry', low=0.0, low_open=True)
    retreat_tolerance: float = param_field(0.01, 'm', 'a back-off move ends this close', low=0.0, low_open=True)
    retreat_turn_tolerance: float = param_field(0.03, 'rad', 'a back-off turn ends this close', low=0.0,
                                                low_open=True)
    docked_distance: float = param_field(0.002, 'm', 'a still measurement this close to the goal is docked '
                                         '(Dock succeeds with no motion; Undock refuses farther)', low=0.0,
                                         low_open=True, below='surely_undocked')
    docked_angle: float = param_field(0.01, 'rad', 'and this close to its heading', low=0.0, low_open=True)
    undock_max_distance: float = param_field(0.05, 'm', 'Undock refuses a robot farther than this from the goal',
                                             low=0.0, low_open=True)
    still_frames: int = param_field(10, '', 'trusted Targets averaged for the already-docked measurement', low=1)
    surely_undocked: float = param_field(0.02, 'm', 'one trusted Target this far from the goal ends the '
                                         'already-docked measurement at once (the approach starts a second '
                                         'sooner)', low=0.0, low_open=True)
    obstacle_wait: float = param_field(10.0, 's', 'something in the path this long fails the goal (OBSTRUCTED)',
                                       low=0.0)
    path_half_width: float = param_field(0.22, 'm', "the path's half width: the TurtleBot 2's radius (0.177 m) "
                                         'and a margin', low=0.0, low_open=True)
    turning_radius: float = param_field(0.18, 'm', 'turning in place, the body sweeps the disc this far about '
                                        'base_footprint (its farthest point: the TurtleBot 2, round, 0.177 m, sweeps '
                                        'nothing new; a 2 x 1 m base 1.12 m)', low=0.0)
    obstacle_distance: float = param_field(0.03, 'm', 'a live point farther than this from the aligned reference '
                                           'is not the dock', low=0.0, low_open=True)
    obstacle_points: int = param_field(3, '', 'so many such points in the path are an obstacle (fewer: noise)',
                                       low=1)
    view_check_time: float = param_field(2.0, 's', 'a goal asking for navigation looks this long for the dock in '
                                         'view (a trusted Target) before it navigates', low=0.0, low_open=True)
    view_map_tolerance: float = param_field(0.5, 'm', 'with the robot on the map: a trusted Target counts as the '
                                            'dock in view only with its goal this near the dock\'s map pose (a '
                                            'flat dock\'s reference also fits other walls)', low=0.0, low_open=True)
    navigation_timeout: float = param_field(180.0, 's', 'the navigation to the staging pose at most '
                                            '(FAILED_TO_STAGE)', low=0.0, low_open=True)
    charge_timeout: float = param_field(5.0, 's', 'with a charging signal: docked, it must say charging this soon '
                                        '(else back off and retry; FAILED_TO_CHARGE at the last); Undock waits '
                                        'this long for it to end', low=0.0, low_open=True)


def away_from_dock(params, distance):
    """`distance` [m] as motion.staging_pose takes it: positive behind the goal for a robot that drives onto its
    dock front first, negative (ahead of the goal) for one that backs onto it (~dock_side rear), so that staging,
    retries and Undock always lie on the free side, never inside the station."""
    return distance if params.dock_side == 'front' else -distance


def path_obstruction(live, reference_in_robot, travel_xy, half_width, distance, robot_radius=0.0, turning_radius=0.0):
    """Points of `live` (robot frame) in the path of a travel by `travel_xy` that the aligned reference does not explain.

    The path is the band of `half_width` around the segment from the robot
    centre along `travel_xy` [m] (robot frame, any direction: ahead, aside or
    behind), ahead of the robot's own body (`robot_radius`) and on to its end
    plus half_width. `travel_xy` None is a turn in place: the path is the
    disc of `turning_radius` that the body sweeps. A point within `distance`
    of a reference point (both in the robot frame) is the dock.
    """
    live = np.asarray(live, dtype=float)[:, :2]
    if len(live) == 0:
        return live
    if travel_xy is None:
        near = live[(live ** 2).sum(axis=1) < turning_radius ** 2]
    else:
        travel = np.asarray(travel_xy, dtype=float)
        length = float(np.hypot(*travel))
        if length < 1e-6:
            return live[:0]
        axis = travel / length
        along = live @ axis
        across = np.abs(live @ np.array([-axis[1], axis[0]]))
        near = live[(along > robot_radius) & (along < length + half_width) & (across < half_width)]
    reference = np.asarray(reference_in_robot, dtype=float)[:, :2]
    if len(near) == 0 or len(reference) == 0:
        return near
    d2 = ((near[:, None, :] - reference[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    return near[d2 > distance ** 2]


# Odometry faster than these moves or turns the robot (slower: it stands, and goes next toward the goal).
MOVING_SPEED = 0.01    # [m/s]
TURNING_RATE = 0.02    # [rad/s]


def travel_of(odom, goal_xy):
    """[m] (x, y) in the robot frame of the travel the obstacle check watches: where odometry says the robot
    moves (x, y or both, for as far as the goal is), None when it turns in place (path_obstruction: the disc
    it sweeps), the goal when it stands. `odom` a controller.OdomHistory, `goal_xy` the goal in the robot frame."""
    vx, vy, wz = odom.twist()
    speed = math.hypot(vx, vy)
    if speed > MOVING_SPEED:
        reach = math.hypot(*goal_xy) / speed
        return vx * reach, vy * reach
    if abs(wz) > TURNING_RATE:
        return None
    return tuple(goal_xy)


@dataclass
class Outcome:
    """How a goal ended (Dock's and Undock's results alike)."""
    success: bool = False
    error_code: int = NONE
    error_msg: str = ''
    num_retries: int = 0
    final: tuple = (math.nan, math.nan, math.nan)   # the goal in the robot frame at the end [m, m, rad]
    final_spread: float = math.nan                  # [m] 1-sigma of the final still measurement's position
    docking_time: float = 0.0                       # [s] from the goal's start to its end (Dock and Undock)
    distance: float = 0.0                           # [m] an Undock's distance driven
    charging: bool = False                          # the charging signal said charging at the end
    navigated: bool = False                         # a Dock goal navigated to the staging pose first


def retreat_limits(p):
    """The MoveLimits of backing off and undocking from DockingParams `p`: slow, to coarse tolerances."""
    return MoveLimits(turn_kp=p.retreat_kp, drive_kp=p.retreat_kp, max_turn_speed=p.retreat_turn_speed,
                      min_turn_speed=0.0, speed=p.retreat_speed, long_move_speed=p.retreat_speed, long_move=0.0,
                      min_speed=0.0, turn_tolerance=p.retreat_turn_tolerance, move_tolerance=p.retreat_tolerance)


class Session:
    """What the node and the loop drive: one goal from its start to its Outcome (see the module docstring)."""

    def __init__(self, params, now):
        self.p = params
        self.started = now
        self.odom = OdomHistory()
        self.result = None             # the Outcome, once done
        self.detail = ''

    @property
    def done(self):
        return self.result is not None

    @property
    def label(self):
        """The controller's ~state for this session now."""
        raise NotImplementedError

    @property
    def goal_odom(self):
        """The goal pose in odom the session steers to, or None."""
        return None

    @property
    def message(self):
        """What a person should read now: the result's message once done, else the detail."""
        return (self.result.error_msg if self.result is not None else '') or self.detail

    def add_odom(self, stamp, pose):
        self.odom.add(stamp, pose)

    def add_target(self, target):
        raise NotImplementedError

    def check_path(self, live, reference_in_robot, stamp, now):
        """A frame's live cloud and aligned reference (robot frame, [m]) at cloud time `stamp`: what is in the path."""

    def retune(self, regulator_params):
        """Regulator parameters changed (live tuning): the next step uses them."""

    def add_charging(self, stamp, charging):
        """The charging / contact signal at `stamp` [s]: True while the contacts say charging."""
        self.charging_signal = (stamp, bool(charging))

    def charging_now(self):
        """What the charging signal said last during this goal: True, False, or None (nothing since the start)."""
        signal = getattr(self, 'charging_signal', None)
        if signal is None or signal[0] < self.started:
            return None
        return signal[1]

    @property
    def steering(self):
        """Whether the session's Twist drives the robot now (False while the navigation stack drives it)."""
        return True

    def step(self, now):
        raise NotImplementedError


class DockingSession(Session):
    """One Dock goal, from acceptance to result (see the module docstring).

    navigate: the goal asks to be brought to the staging pose first; `dock_on_map` is the dock's goal
    pose in the map frame (x [m], y [m], yaw [rad]), or None when it has none. charging: a charging
    signal is wired (add_charging), and docked means charging.
    """

    def __init__(self, params, regulator_params, now, max_time=0.0, navigate=False, dock_on_map=None,
                 charging=False):
        super().__init__(params, now)
        self.charging_required = charging
        self.dock_on_map = dock_on_map
        self.staging_goal = (staging_pose(dock_on_map, away_from_dock(params, params.staging_distance))
                             if dock_on_map is not None else None)
        self.view_check_until = now + params.view_check_time if navigate else None
        self.robot_on_map = None       # the robot's pose in the map frame, while the view check runs (add_map_pose)
        self.in_view = False           # a trusted Target where the map says the dock is, during the view check
        self.navigation_goal = None    # the staging pose in map while the navigation stack is to drive there
        self.navigation_started = None
        self.docked_at = None          # [s] docked, waiting for the charging signal since
        self.docked_final = None       # (final, spread) of that docking, when not the regulator's last still
        self.last_failure = None       # (code, message) of the last attempt, while backing off to end there
        self.regulator_params = regulator_params
        self.deadline = now + (max_time if max_time > 0 else params.max_docking_time)
        self.retries = 0
        self.state = FB_SEARCHING
        self.detail = 'waiting for a good fit'
        self.last_target = None        # the last Target (any fitness)
        self.last_trusted = None       # the last trusted Target
        self.last_good = None          # time of the last trusted Target
        self.still = []                # trusted Targets of the already-docked check
        self.checked_docked = False
        self.obstructed_since = None
        self.retreat = None
        self._new_attempt(now)

    # ---------------------------------------------------------------- inputs
    def add_map_pose(self, pose):
        """The robot's pose in the map frame now (x [m], y [m], yaw [rad]), or None when unknown."""
        self.robot_on_map = pose

    def add_target(self, target):
        if target.stamp < self.started:
            # From a cloud taken before the goal: perhaps aligned onto the dock the goal replaced.
            return
        self.last_target = target
        self.regulator.add_target(target)
        if self.regulator.good_fit(target.fitness):
            if self.view_check_until is not None:
                self.in_view = self.in_view or self._where_the_map_says(target)
            self.last_trusted = target
            self.last_good = target.stamp
            self.attempt_good += 1
            if not self.checked_docked:
                self.still.append((target.x, target.y, target.angle))

    def check_path(self, live, reference_in_robot, stamp, now):
        target = self.last_trusted
        if target is None or abs(target.stamp - stamp) > 1e-6:
            return   # only a frame whose Target is trusted says where the path runs
        self.set_obstruction(path_obstruction(live, reference_in_robot, travel_of(self.odom, (target.x, target.y)),
                                              self.p.path_half_width, self.p.obstacle_distance,
                                              self.p.turning_radius, self.p.turning_radius), now)

    def set_obstruction(self, points, now):
        """The obstacle points of the latest frame (path_obstruction), or None when none are there."""
        blocked = points is not None and len(points) >= self.p.obstacle_points
        if blocked and self.obstructed_since is None:
            self.obstructed_since = now
        elif not blocked:
            self.obstructed_since = None

    def cancel(self, now):
        self._finish(now, False, CANCELLED, 'cancelled: the robot was stopped')

    def retune(self, regulator_params):
        self.regulator_params = self.regulator.p = regulator_params

    # ---------------------------------------------------------------- state
    @property
    def label(self):
        if self.result is not None:
            return DOCKED.value if self.result.success else FAILED.value
        if self.state == FB_APPROACHING:
            return self.regulator.status.value   # turning or driving
        return FEEDBACK_LABELS[self.state]

    @property
    def goal_odom(self):
        return self.regulator.goal_odom

    @property
    def distance(self):
        t = self.last_target
        return math.hypot(t.x, t.y) if t is not None and math.isfinite(t.fitness) else math.nan

    @property
    def fitness(self):
        return self.last_target.fitness if self.last_target is not None else math.inf

    def _new_attempt(self, now):
        self.regulator = make_regulator(self.regulator_params, self.odom)
        self.attempt_started = now
        self.phase, self.phase_since = SEARCHING, now
        self.attempt_good = 0          # trusted Targets since this attempt began
        self.lost_since = None         # the dock is lost since (no motion until it is back)

    @property
    def steering(self):
        return self.navigation_goal is None

    def _where_the_map_says(self, target):
        """Whether a trusted Target's goal lies where the map has the dock (True without the robot's or
        the dock's map pose: the Target alone decides)."""
        if self.robot_on_map is None or self.dock_on_map is None:
            return True
        seen = compose_se2(self.robot_on_map, (target.x, target.y, target.angle))
        return math.hypot(seen[0] - self.dock_on_map[0], seen[1] - self.dock_on_map[1]) <= self.p.view_map_tolerance

    def navigation_ended(self, now, arrived, message=''):
        """The navigation to the staging pose ended: arrived there, or failed saying `message`."""
        if self.navigation_goal is None or self.result is not None:
            return
        self.navigation_goal = None
        if not arrived:
            self._finish(now, False, FAILED_TO_STAGE, 'the navigation to the staging pose failed: %s (the robot '
                         'stands where the navigation left it: check the map pose and the way there)' % message)
            return
        self.still = []               # frames seen while driving say nothing about being docked
        self._new_attempt(now)
        self.state, self.detail = FB_SEARCHING, 'at the staging pose: waiting for a good fit'

    def _finish(self, now, success, code, message, final=None):
        """End the goal; `final`: (final pose, spread) when not the regulator's last still measurement."""
        if self.result is None:
            self.result = Outcome(success, code, message, self.retries, docking_time=now - self.started,
                                  charging=self.charging_now() is True,
                                  navigated=self.navigation_started is not None)
            still = final if final is not None else self.regulator.last_still
            if still is not None:
                self.result.final, self.result.final_spread = still

    def _docked(self, now, message, final=None):
        """Within tolerance: success, or with a charging signal the wait for it."""
        if not self.charging_required:
            self._finish(now, True, NONE, message, final)
            return
        self.docked_at, self.docked_final = now, final
        self.state, self.detail = FB_WAIT_FOR_CHARGE, '%s: waiting for the charging signal' % message

    def _fail_attempt(self, now, code, message):
        """The attempt failed: retry from the staging pose, or end the goal with `code` there.

        After the last attempt the robot backs off to the staging pose too, so that it ends where a
        retry or an operator starts from, clear of the dock, not wherever the attempt stopped.
        """
        robot = self.odom.latest()
        goal = self.regulator.goal_odom
        last = self.retries >= self.p.max_retries
        if last:
            message = '%s (after %d retries)' % (message, self.retries)
            if robot is None or goal is None:
                self._finish(now, False, code, message)
                return
            self.last_failure = (code, message + '; the robot backed off to the staging pose')
            self.detail = 'backing off to the staging pose: %s' % message
        else:
            self.retries += 1
            self.detail = 'retry %d of %d: %s' % (self.retries, self.p.max_retries, message)
            if robot is None or goal is None:
                self._new_attempt(now)
                self.state = FB_RETRYING
                return
        self.retreat = OdomMoves(self.regulator.retreat_plan(robot, goal,
                                                             away_from_dock(self.p, self.p.staging_distance)))
        self.retreat_started = now
        self.state = FB_BACKING_OFF

    # ---------------------------------------------------------------- output
    def step(self, now):
        """The Twist for time `now`; zero whenever in doubt, and once done."""
        if self.result is not None:
            return STOP
        if now > self.deadline:
            self._finish(now, False, TIMEOUT, 'the goal took longer than its deadline (%.0f s): the robot was '
                         'stopped where it is' % (self.deadline - self.started))
            return STOP
        robot = self.odom.latest()
        if self.retreat is not None:
            if now - self.retreat_started > self.p.backoff_timeout:
                self._finish(now, False, TIMEOUT, 'backing off to the staging pose took over %.0f s'
                             % self.p.backoff_timeout)
                return STOP
            if robot is None:
                return STOP
            command = Twist(*self.retreat.twist(self.odom, retreat_limits(self.p), now))
            if self.retreat.done:
                self.retreat = None
                if self.last_failure is not None:
                    self._finish(now, False, *self.last_failure)
                    return STOP
                self._new_attempt(now)
                self.state = FB_RETRYING
                return STOP
            return command
        if self.docked_at is not None:
            charging = self.charging_now()
            if charging:
                self._finish(now, True, NONE, self.detail.replace('waiting for the charging signal', 'charging'),
                             self.docked_final)
            elif now - self.docked_at > self.p.charge_timeout:
                self.docked_at = None
                self._fail_attempt(now, FAILED_TO_CHARGE, 'docked, but the charging signal did not say charging '
                                   'within %.0f s: the contacts did not mate' % self.p.charge_timeout)
            return STOP
        if self.view_check_until is not None:
            if self.in_view:
                self.view_check_until = None   # the dock is in view: docking starts from here
            elif now < self.view_check_until:
                self.state, self.detail = FB_SEARCHING, 'looking for the dock in view before navigating'
                return STOP
            else:
                self.view_check_until = None
                if self.staging_goal is None:
                    self._finish(now, False, FAILED_TO_STAGE, 'the dock is not in view and has no pose on the '
                                 'map: teach it again with map -> base_footprint on TF, or bring the robot in '
                                 'front of it')
                    return STOP
                self.navigation_goal, self.navigation_started = tuple(self.staging_goal), now
                self.state, self.detail = FB_NAVIGATING, 'navigating to the staging pose'
        if self.navigation_goal is not None:
            if now - self.navigation_started > self.p.navigation_timeout:
                self.navigation_ended(now, False, 'not at the staging pose within %.0f s'
                                      % self.p.navigation_timeout)
            return STOP
        if self.obstructed_since is not None and self.regulator.status not in (SEARCHING, DOCKED, FAILED):
            self.state = FB_WAITING
            waited = now - self.obstructed_since
            self.detail = 'something in the path for %.1f s: waiting' % waited
            if waited > self.p.obstacle_wait:
                self._finish(now, False, OBSTRUCTED, 'something not in the reference stood in the path for over '
                             '%.0f s: clear the way to the dock and send the goal again' % self.p.obstacle_wait)
            return STOP
        if not self.checked_docked:
            if any(math.hypot(x, y) > self.p.surely_undocked for x, y, _ in self.still):
                # One frame's noise is a millimetre: no average of frames this far off can be docked.
                self.checked_docked = True
            elif len(self.still) < self.p.still_frames:
                if now - self.attempt_started > self.p.acquire_timeout:
                    self.checked_docked = True
                else:
                    return STOP
            else:
                self.checked_docked = True
                x, y, angle = average_poses(self.still[:self.p.still_frames])
                if math.hypot(x, y) <= self.p.docked_distance and abs(angle) <= self.p.docked_angle:
                    spread = float(np.hypot(*np.std(np.array(self.still[:self.p.still_frames])[:, :2], axis=0)))
                    self._docked(now, 'already docked: %.1f mm, %.2f deg from the goal' % (
                        math.hypot(x, y) * 1e3, math.degrees(angle)), ((x, y, angle), spread))
                    return STOP
        twist, status = self.regulator.step(now)
        if status != self.phase:
            self.phase, self.phase_since = status, now
        if status == DOCKED:
            self._docked(now, self.regulator.detail)
            return STOP
        if status == FAILED:
            self._fail_attempt(now, CONTROL_FAILED, self.regulator.detail)
            return STOP
        if status == SEARCHING:
            self.state = FB_SEARCHING if self.retries == 0 else FB_RETRYING
            if self.attempt_good == 0:
                if now - self.attempt_started > self.p.acquire_timeout:
                    self._fail_attempt(now, DOCK_NOT_SEEN, 'the dock did not fit within %.0f s: is the robot in '
                                       'front of it, the reference the right one?' % self.p.acquire_timeout)
                return STOP
        else:
            self.state = {FINE: FB_FINE, FINAL_TURN: FB_FINAL_TURN}.get(status, FB_APPROACHING)
        if self.lost_since is None and status != SEARCHING and now - self.last_good > self.p.lost_timeout:
            self.lost_since = now
        if self.lost_since is not None:
            # Still while the dock is not seen; back, the attempt starts again from the staging pose.
            if self.last_good > self.lost_since:
                self.lost_since = None
                self._fail_attempt(now, LOST, 'the dock was lost while docking')
            elif now - self.lost_since > self.p.lost_wait:
                self._finish(now, False, LOST, 'the dock was lost for over %.0f s: is something in front of it?'
                             % self.p.lost_wait)
            else:
                self.state, self.detail = FB_SEARCHING, 'the dock is lost: waiting for it'
            return STOP
        timeout = {FINE: self.p.fine_timeout, FINAL_TURN: self.p.final_turn_timeout}.get(status,
                                                                                           self.p.approach_timeout)
        if status != SEARCHING and now - self.phase_since > timeout:
            self._fail_attempt(now, TIMEOUT, 'the %s phase took over %.0f s' % (status, timeout))
            return STOP
        self.detail = self.regulator.detail
        return twist


class UndockSession(Session):
    """One Undock goal: straight back out along the dock axis to `distance`, on odometry.

    charging: a charging signal is wired (add_charging); out at the distance, the goal succeeds only once
    it says the charging ended (UNDOCK_STILL_CHARGING after `charge_timeout`).
    """

    def __init__(self, params, now, distance=0.0, fitness_threshold=0.0001, charging=False):
        super().__init__(params, now)
        self.charging_required = charging
        self.out_at = None             # [s] out at the distance since (waiting for the charging to end)
        self.fitness_threshold = fitness_threshold  # [m^2] the regulator's gate: a Target to trust
        self.distance_goal = distance if distance > 0 else params.undock_distance
        self.still = []
        self.start_pose = None
        self.retreat = None
        self.driven = 0.0
        self.deadline = now + params.acquire_timeout
        self.state = 'measuring'   # then 'undocking'
        self.detail = 'measuring where the dock is'

    @property
    def label(self):
        return self.state

    def add_target(self, target):
        if target.fitness <= self.fitness_threshold and self.retreat is None and target.stamp >= self.started:
            self.still.append((target.x, target.y, target.angle))

    def retune(self, regulator_params):
        self.fitness_threshold = regulator_params.fitness_threshold

    def cancel(self, now):
        self._end(now, False, UNDOCK_CANCELLED, 'cancelled: the robot was stopped')

    def _end(self, now, success, code, message):
        if self.result is None:
            self.result = Outcome(success, code, message, docking_time=now - self.started, distance=self.driven,
                                  charging=self.charging_now() is True)

    def step(self, now):
        """The Twist for time `now`; zero once done."""
        if self.result is not None:
            return STOP
        robot = self.odom.latest()
        if self.retreat is None:
            if len(self.still) < self.p.still_frames or robot is None:
                if now > self.deadline:
                    self._end(now, False, UNDOCK_NOT_DOCKED, 'the dock did not fit within %.0f s: the robot is not '
                              'at a dock (nothing moved)' % self.p.acquire_timeout)
                return STOP
            x, y, angle = average_poses(self.still[:self.p.still_frames])
            if math.hypot(x, y) > self.p.undock_max_distance:
                self._end(now, False, UNDOCK_NOT_DOCKED, 'the robot is %.0f mm from the goal, not docked (nothing '
                          'moved)' % (math.hypot(x, y) * 1e3))
                return STOP
            # The dock's axis in odom: the goal seen from here, then straight back along its heading.
            goal = compose_se2(robot, (x, y, angle))
            self.start_pose = robot
            self.retreat = OdomMoves([(MOVE, staging_pose(goal, away_from_dock(self.p, self.distance_goal))[:2])])
            self.deadline = now + self.p.backoff_timeout
            self.state, self.detail = 'undocking', 'backing out %.2f m' % self.distance_goal
        self.driven = math.hypot(robot[0] - self.start_pose[0], robot[1] - self.start_pose[1])
        if now > self.deadline:
            self._end(now, False, UNDOCK_TIMEOUT, 'undocking took over %.0f s' % self.p.backoff_timeout)
            return STOP
        v, w = self.retreat.step(self.odom, retreat_limits(self.p))
        if self.retreat.done:
            if not self.charging_required or self.charging_now() is False:
                self._end(now, True, UNDOCK_NONE, 'undocked %.2f m' % self.driven)
                return STOP
            if self.out_at is None:
                self.out_at = now
                self.deadline = max(self.deadline, now + self.p.charge_timeout + 1.0)
                self.state, self.detail = 'undocking', 'out %.2f m: waiting for the charging to end' % self.driven
            elif now - self.out_at > self.p.charge_timeout:
                self._end(now, False, UNDOCK_STILL_CHARGING, 'out %.2f m, but the charging signal still says '
                          'charging after %.0f s: check the contacts and the signal' % (self.driven,
                                                                                        self.p.charge_timeout))
            return STOP
        return Twist(vx=v, wz=w)

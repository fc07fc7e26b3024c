"""The whole simulated robot on a simulated clock: base, two scanners, outputs.

Time is a float in seconds since the simulation started (the ROS node adds
its start stamp). `advance_to(t)` runs the physics up to t and returns what
the drivers would have published meanwhile, in time order. Inputs (commands,
placing the robot, a scanner dying) carry the time they were received and
take effect exactly then (plus the actuation latency for commands), between
physics steps if need be, so results do not depend on how often the caller
calls `advance_to`: the basis of running faster than real time.
"""
import bisect
import heapq

import numpy as np

from laser_node.geometry import compose_se2, invert_se2, wrap_angle
from laser_node.sim.base import Base
from laser_node.sim.config import make_config
from laser_node.sim.scanner import Scanner

# Pose history kept for sweeps, beyond the longest sweep [s].
_HISTORY_MARGIN = 0.2


class ScanOutput(object):
    """A finished sweep: `stamp` is its first beam's time, `ranges` float32."""
    __slots__ = ('name', 'frame_id', 'stamp', 'ranges', 'time', 'scanner')
    kind = 'scan'

    def __init__(self, scanner, stamp, ranges, time):
        self.scanner, self.name, self.frame_id = scanner, scanner.name, scanner.frame_id
        self.stamp, self.ranges, self.time = stamp, ranges, time


class OdomOutput(object):
    """Odometry pose in odom, wheel twist in base_footprint, world -> odom, all at `stamp`."""
    __slots__ = ('stamp', 'time', 'pose', 'twist', 'world_to_odom')
    kind = 'odom'

    def __init__(self, stamp, pose, twist, world_to_odom):
        self.stamp = self.time = stamp
        self.pose, self.twist, self.world_to_odom = pose, twist, world_to_odom


class GroundTruthOutput(object):
    """Measured (noisy) true pose in world at `stamp`."""
    __slots__ = ('stamp', 'time', 'pose')
    kind = 'ground_truth'

    def __init__(self, stamp, pose):
        self.stamp = self.time = stamp
        self.pose = pose


class CommandOutput(object):
    """A velocity command as the base took it (after limits and dead band), at the
    `stamp` it took effect. Only with Simulation.report_commands."""
    __slots__ = ('stamp', 'time', 'twist')
    kind = 'command'

    def __init__(self, stamp, twist):
        self.stamp = self.time = stamp
        self.twist = twist


class RobotErrors(object):
    """How the simulated robot differs from the one the package is told about (see config)."""
    __slots__ = ('laser_left_pose', 'laser_right_pose', 'turning_centre', 'wheel_scales')

    def __init__(self, laser_left_pose, laser_right_pose, turning_centre, wheel_scales):
        self.laser_left_pose = tuple(laser_left_pose)    # true mountings [m, m, rad] in base_footprint
        self.laser_right_pose = tuple(laser_right_pose)
        self.turning_centre = tuple(turning_centre)      # [m, m] in base_footprint
        self.wheel_scales = tuple(wheel_scales)          # (left, right) ground / encoder speed - 1

    def describe(self):
        return ('true mountings laser_left [%.4f, %.4f, %.5f], laser_right [%.4f, %.4f, %.5f]; '
                'turns about [%.4f, %.4f]; wheel scale errors [%+.4f, %+.4f]'
                % (self.laser_left_pose + self.laser_right_pose + self.turning_centre + self.wheel_scales))


def draw_robot_errors(cfg, rng):
    """RobotErrors of this run: the values given in cfg, the others drawn (uniform within the maxima).

    Always draws the same numbers from rng, given or not, so that fixing one
    value does not change the others of a seed.
    """
    told = {name: np.asarray(cfg[name + '_pose'], dtype=float) for name in ('laser_left', 'laser_right')}
    limit = np.asarray(cfg['mounting_error_max'], dtype=float)
    drawn = {
        'laser_left': rng.uniform(-1.0, 1.0, 3) * limit,
        'laser_right': rng.uniform(-1.0, 1.0, 3) * limit,
        'turning_centre': rng.uniform(-1.0, 1.0, 2) * float(cfg['turning_centre_max']),
        'wheel_scales': rng.uniform(-1.0, 1.0, 2) * float(cfg['wheel_scale_error_max']),
    }
    if cfg['exact']:
        return RobotErrors(told['laser_left'], told['laser_right'], (0.0, 0.0), (0.0, 0.0))

    def given(key, default):
        return np.asarray(cfg[key], dtype=float) if len(cfg[key]) else default

    mounts = [told[n] + given(n + '_mounting_error', drawn[n]) for n in ('laser_left', 'laser_right')]
    return RobotErrors(mounts[0], mounts[1], given('turning_centre', drawn['turning_centre']),
                       given('wheel_scale_errors', drawn['wheel_scales']))


class Simulation(object):
    """World + base + scanners. `cfg`: overrides of laser_node.sim.config.DEFAULTS."""

    def __init__(self, world, cfg=None):
        self.cfg = cfg = make_config(cfg)
        seed = int(cfg['seed'])
        # One random stream per noise source: each draws in its own time order,
        # so results do not depend on how outputs of different sources interleave.
        streams = [np.random.default_rng(s)
                   for s in np.random.SeedSequence(None if seed < 0 else seed).spawn(5)]
        self.world = world
        self.robot_errors = robot_errors = draw_robot_errors(cfg, streams[4])
        initial = cfg['initial_pose'] if len(cfg['initial_pose'] or []) == 3 else world.initial_pose
        self.base = Base(cfg, initial, streams[0], robot_errors.turning_centre, robot_errors.wheel_scales)
        self._truth_rng = streams[1]
        self.scanners = [
            Scanner('laser_left', cfg['laser_left_frame'], robot_errors.laser_left_pose, cfg, streams[2],
                    cfg['laser_left_phase']),
            Scanner('laser_right', cfg['laser_right_frame'], robot_errors.laser_right_pose, cfg, streams[3],
                    cfg['laser_right_phase']),
        ]
        self.time = 0.0
        self._dt = 1.0 / float(cfg['physics_rate'])
        self._steps = 0
        self._inputs = []
        self._seq = 0
        self._odom_period = 1.0 / float(cfg['odom_rate'])
        self._gt_period = 1.0 / float(cfg['ground_truth_rate'])
        self._odom_count = 0
        self._gt_count = 0
        self._hist_t = [0.0]
        self._hist_pose = [self.base.pose]
        self._history_span = max(s.sweep_duration for s in self.scanners) + _HISTORY_MARGIN
        # Report when commands take effect (CommandOutput): for checking latency
        # end to end; off by default so that callers see only the drivers' outputs.
        self.report_commands = False
        self._reported = []

    # ------------------------------------------------------------ inputs
    def _push(self, t, kind, args):
        heapq.heappush(self._inputs, (max(float(t), self.time), self._seq, kind, args))
        self._seq += 1

    def command(self, t, vx, vy=0.0, wz=0.0):
        """A geometry_msgs/Twist received at t; acts after the actuation latency."""
        self._push(t + float(self.cfg['actuation_latency']), 'command',
                   (float(vx), float(vy), float(wz)))

    def set_pose(self, t, x, y, yaw):
        """Put the robot down at (x, y, yaw) in world at t, at rest."""
        self._push(t, 'place', (float(x), float(y), float(yaw)))

    def set_scanner_enabled(self, t, name, enabled):
        """Silence (or revive) the scanner called `name` from t on."""
        if name not in [s.name for s in self.scanners]:
            raise KeyError('no scanner %r' % name)
        self._push(t, 'enable', (name, bool(enabled)))

    def scanner(self, name):
        return next(s for s in self.scanners if s.name == name)

    # ------------------------------------------------------------ state
    def true_pose(self):
        """Exact robot pose (x, y, yaw) in world, yaw wrapped."""
        x, y, yaw = self.base.pose
        return (x, y, wrap_angle(yaw))

    def odom_pose(self):
        x, y, yaw = self.base.odom
        return (x, y, wrap_angle(yaw))

    def world_to_odom(self):
        """Pose of the odom frame in world such that world -> odom -> base is the truth."""
        return compose_se2(self.true_pose(), invert_se2(self.odom_pose()))

    def poses_at(self, times):
        """(len(times), 3) true poses interpolated from the physics steps."""
        times = np.asarray(times, dtype=float)
        # Only the steps around `times`: converting the whole history costs more than the sweep.
        lo = max(bisect.bisect_right(self._hist_t, float(times.min())) - 1, 0)
        hi = bisect.bisect_left(self._hist_t, float(times.max())) + 1
        t = np.asarray(self._hist_t[lo:hi])
        p = np.asarray(self._hist_pose[lo:hi])
        return np.column_stack([np.interp(times, t, p[:, k]) for k in range(3)])

    # ------------------------------------------------------------ running
    def _next_odom(self):
        return self._odom_count * self._odom_period

    def _next_gt(self):
        return self._gt_count * self._gt_period

    def next_output_time(self):
        """When advance_to will next have something to return."""
        return min([self._next_odom(), self._next_gt()] + [s.next_end for s in self.scanners])

    def _apply_inputs(self):
        while self._inputs and self._inputs[0][0] <= self.time:
            _, _, kind, args = heapq.heappop(self._inputs)
            if kind == 'command':
                self.base.command(self.time, *args)
                if self.report_commands:
                    self._reported.append(CommandOutput(self.time, self.base.target))
            elif kind == 'place':
                self.base.place(*args)
                # A jump, not a motion: sweeps in progress see the old then the new pose.
                self._hist_t.append(self.time)
                self._hist_pose.append(self.base.pose)
            else:
                self.scanner(args[0]).enabled = args[1]

    def _collect(self, out):
        t = self.time
        if self._reported:
            out.extend(self._reported)
            self._reported = []
        while self._next_odom() <= t + 1e-12:
            stamp = self._next_odom()
            vx, vy, wz = self.base.velocity
            out.append(OdomOutput(stamp, self.odom_pose(), (vx, vy, wz), self.world_to_odom()))
            self._odom_count += 1
        while self._next_gt() <= t + 1e-12:
            stamp = self._next_gt()
            x, y, yaw = self.true_pose()
            sxy, syaw = float(self.cfg['ground_truth_sigma_xy']), float(self.cfg['ground_truth_sigma_yaw'])
            if sxy > 0.0 or syaw > 0.0:
                nx, ny, nyaw = self._truth_rng.normal(0.0, 1.0, 3)
                x, y, yaw = x + sxy * nx, y + sxy * ny, wrap_angle(yaw + syaw * nyaw)
            out.append(GroundTruthOutput(stamp, (x, y, yaw)))
            self._gt_count += 1
        for scanner in self.scanners:
            while scanner.next_end <= t + 1e-12:
                end = scanner.next_end
                start = scanner.advance_schedule()
                if scanner.enabled:
                    poses = self.poses_at(start + scanner.beam_offsets)
                    ranges = scanner.measure(start, poses, self.world.segments, self.world.one_sided)
                    out.append(ScanOutput(scanner, start, ranges, end))

    def _next_split(self):
        """The next time the physics must stop at: grid, input, timeout or output.

        All of them follow from the simulation itself, never from the caller's
        t_end, so the same inputs give the same results however the caller
        slices time.
        """
        candidates = [(self._steps + 1) * self._dt, self.next_output_time()]
        if self._inputs:
            candidates.append(self._inputs[0][0])
        timeout = self.base.timeout_time()
        if timeout is not None and timeout > self.time:
            candidates.append(timeout)
        return max(min(candidates), self.time)

    def advance_to(self, t_end):
        """Run up to time t_end [s]; returns the outputs due by then, in time order.

        The physics stops at the last step boundary at or before t_end, so
        `time` may lag t_end by up to one physics step; every output due by
        t_end is returned all the same (outputs are step boundaries).
        """
        out = []
        while True:
            self._apply_inputs()
            self._collect(out)
            t_next = self._next_split()
            if t_next > t_end + 1e-9:
                break
            self.base.step(self.time, t_next - self.time)
            self.time = t_next
            if self.time >= (self._steps + 1) * self._dt - 1e-12:
                self._steps += 1
                self.base.update_slip(self._dt)
            self._hist_t.append(self.time)
            self._hist_pose.append(self.base.pose)
            if len(self._hist_t) > 400 and self._hist_t[0] < self.time - self._history_span:
                cut = int(np.searchsorted(self._hist_t, self.time - self._history_span)) - 1
                if cut > 0:
                    del self._hist_t[:cut]
                    del self._hist_pose[:cut]
        out.sort(key=lambda o: o.time)
        return out

"""The whole simulated robot on a simulated clock: base, scanners, outputs.

The robot is the TurtleBot (a disc, a Kobuki base, laser_left and laser_right,
two URG-04LX) unless the configuration says otherwise: ~footprint makes the
body a rectangle, ~base_type omni a mecanum base, ~scanners lists any number
of scanners of the models in config/scanners/, each on its own clock.

Time is a float in seconds since the simulation started (the ROS node adds
its start stamp). `advance_to(t)` runs the physics up to t and returns what
the drivers would have published meanwhile, in time order. Inputs (commands,
placing the robot, a scanner dying) carry the time they were received and
take effect exactly then (plus the actuation latency for commands), between
physics steps if need be, so results do not depend on how often the caller
calls `advance_to`: the basis of running faster than real time.

Boxes can be put down and taken away while it runs (`put_box`, `remove_box`):
the scanners see them from the beam taken at that time on, and the body, a
disc of robot_radius, cannot enter them nor the world's walls (base.py).
Whenever what the body touches changes, a ContactOutput says what it touches
now (also kept in `contacts`). A dock's charging contacts, which the world
file declares, are not part of the body's collisions: `mated_contacts` says
which are mated now (the node reports it as a BatteryState).
"""
import bisect
import heapq
import math

import numpy as np

from laser_node.geometry import compose_se2, invert_se2, wrap_angle
from laser_node.sim.base import Base
from laser_node.sim.body import make_body
from laser_node.sim.config import load_scanner_model, make_config
from laser_node.sim.raycast import segment_distances
from laser_node.sim.scanner import Scanner
from laser_node.sim.world import box_segments

# Pose history kept for sweeps, beyond the longest sweep [s].
_HISTORY_MARGIN = 0.2
# The body touches what lies within this of its rim [m]: a stalled base ends
# within a fraction of a micrometre of the obstacle, and a bumper closes
# before the shell itself touches.
CONTACT_DISTANCE = 1e-4
# Segments within this of the body's rim are kept at hand for the collision
# test; the set is renewed when the robot has moved half of it [m].
_NEAR_MARGIN = 0.2


class ObstacleError(ValueError):
    """A box cannot be put down or taken away as asked; the message says why."""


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


class ContactOutput(object):
    """What the body touches from `stamp` on: `touching` is a sorted tuple of names
    (the world's top-level groups, e.g. 'room' or 'dock', and box names); empty
    when it has come free. `pose` is the true pose then."""
    __slots__ = ('stamp', 'time', 'touching', 'pose')
    kind = 'contact'

    def __init__(self, stamp, touching, pose):
        self.stamp = self.time = stamp
        self.touching, self.pose = tuple(touching), tuple(pose)


class ScannerSpec(object):
    """One scanner as told: name, frame, mounting in base_footprint, model figures, phase, mounting error."""
    __slots__ = ('name', 'frame_id', 'pose', 'model', 'phase', 'mounting_error')

    def __init__(self, name, frame_id, pose, model, phase, mounting_error):
        self.name, self.frame_id, self.pose, self.model = name, frame_id, tuple(pose), model
        self.phase = phase                    # [s], None: drawn with the robot as built
        self.mounting_error = mounting_error  # [dx, dy, dyaw] true - told, [] draws it


def scanner_specs(cfg, scanners_dir=None):
    """The robot's scanners: ~scanners with their models loaded, or with [] the TurtleBot's two."""
    if not cfg['scanners']:
        return [ScannerSpec(name, cfg[name + '_frame'], cfg[name + '_pose'], cfg, cfg[name + '_phase'],
                            cfg[name + '_mounting_error']) for name in ('laser_left', 'laser_right')]
    models = {}
    specs = []
    for entry in cfg['scanners']:
        if entry['model'] not in models:
            models[entry['model']] = dict(cfg, **load_scanner_model(entry['model'], scanners_dir))
        specs.append(ScannerSpec(entry['name'], entry['frame'], entry['pose'], models[entry['model']],
                                 entry.get('phase'), entry.get('mounting_error', [])))
    return specs


class RobotErrors(object):
    """How the simulated robot differs from the one the package is told about (see config)."""
    __slots__ = ('mounts', 'phases', 'turning_centre', 'wheel_scales')

    def __init__(self, mounts, phases, turning_centre, wheel_scales):
        self.mounts = {name: tuple(pose) for name, pose in mounts.items()}  # true [m, m, rad] in base_footprint
        self.phases = dict(phases)                   # [s] start of each scanner's first sweep
        self.turning_centre = tuple(turning_centre)  # [m, m] in base_footprint
        self.wheel_scales = tuple(wheel_scales)      # per wheel, ground / encoder speed - 1

    @property
    def laser_left_pose(self):
        return self.mounts['laser_left']

    @property
    def laser_right_pose(self):
        return self.mounts['laser_right']

    def describe(self):
        return ('true mountings %s; turns about [%.4f, %.4f]; wheel scale errors [%s]'
                % (', '.join('%s [%.4f, %.4f, %.5f]' % ((name,) + tuple(pose)) for name, pose in self.mounts.items()),
                   self.turning_centre[0], self.turning_centre[1],
                   ', '.join('%+.4f' % v for v in self.wheel_scales)))


def draw_robot_errors(cfg, rng, specs):
    """RobotErrors of this run: the values given in cfg, the others drawn (uniform within the maxima).

    Always draws the same numbers from rng, given or not, so that fixing one
    value does not change the others of a seed: each scanner's mounting error
    in turn, the turning centre, each wheel's scale error, then the phase of
    each scanner ~scanners gives none.
    """
    limit = np.asarray(cfg['mounting_error_max'], dtype=float)
    mount_errors = [rng.uniform(-1.0, 1.0, 3) * limit for _ in specs]
    turning_centre = rng.uniform(-1.0, 1.0, 2) * float(cfg['turning_centre_max'])
    wheels = 4 if cfg['base_type'] == 'omni' else 2
    wheel_scales = rng.uniform(-1.0, 1.0, wheels) * float(cfg['wheel_scale_error_max'])
    phases = {s.name: (s.phase if s.phase is not None else float(rng.uniform(0.0, float(s.model['scan_time']))))
              for s in specs}
    if cfg['exact']:
        return RobotErrors({s.name: s.pose for s in specs}, phases, (0.0, 0.0), (0.0,) * wheels)

    def given(value, default):
        return np.asarray(value, dtype=float) if len(value) else default

    mounts = {s.name: np.asarray(s.pose, dtype=float) + given(s.mounting_error, drawn)
              for s, drawn in zip(specs, mount_errors)}
    return RobotErrors(mounts, phases, given(cfg['turning_centre'], turning_centre),
                       given(cfg['wheel_scale_errors'], wheel_scales))


class Simulation(object):
    """World + base + scanners. `cfg`: overrides of laser_node.sim.config.DEFAULTS.

    scanners_dir: where ~scanners' relative model names are looked up (default the package's config/scanners/).
    """

    def __init__(self, world, cfg=None, scanners_dir=None):
        self.cfg = cfg = make_config(cfg)
        seed = int(cfg['seed'])
        specs = scanner_specs(cfg, scanners_dir)
        # One random stream per noise source: each draws in its own time order,
        # so results do not depend on how outputs of different sources interleave.
        # Streams 2 and 3 are the first two scanners', 5 on the others'.
        streams = [np.random.default_rng(s) for s in
                   np.random.SeedSequence(None if seed < 0 else seed).spawn(5 + max(len(specs) - 2, 0))]
        self._world = world
        self.robot_errors = robot_errors = draw_robot_errors(cfg, streams[4], specs)
        initial = cfg['initial_pose'] if len(cfg['initial_pose'] or []) == 3 else world.initial_pose
        self.base = Base(cfg, initial, streams[0], robot_errors.turning_centre, robot_errors.wheel_scales)
        self._truth_rng = streams[1]
        self.body = make_body(cfg)
        scanner_streams = streams[2:4] + streams[5:]
        self.scanners = [Scanner(spec.name, spec.frame_id, robot_errors.mounts[spec.name], spec.model, rng,
                                 robot_errors.phases[spec.name], self.body, told_mount=spec.pose)
                         for spec, rng in zip(specs, scanner_streams)]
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
        self.boxes = {}             # name -> (centre, size, yaw) of the boxes down now
        self._box_names = set()     # the same once the queued inputs have acted
        self.geometry_version = 0   # counts the changes of boxes
        self._rebuild_geometry()
        # (since, segments, one_sided): the walls and boxes a sweep's beams see, by time.
        self._geometry_hist = [(0.0, self.segments, self.one_sided)]
        self.touching = ()
        self.contacts = []          # every ContactOutput so far
        self._update_contact(0.0)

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

    def put_box(self, t, name, center, size, yaw=0.0):
        """Put a box of `size` [sx, sy] (m) at `center` [x, y] turned by `yaw` in world down at t.

        A box of a name already down is moved. Raises ObstacleError, saying
        why, for a size that is not positive, a name of a part of the world,
        or a box that would overlap the robot where it stands now.
        """
        name = str(name)
        if not name:
            raise ObstacleError('a box needs a name, to take it away by')
        if name in self._world_labels:
            raise ObstacleError('%r names a part of the world (%s): give the box another name'
                                % (name, ', '.join(sorted(self._world_labels))))
        try:
            center = tuple(float(v) for v in center)
            size = tuple(float(v) for v in size)
            yaw = float(yaw)
        except (TypeError, ValueError):
            raise ObstacleError('box %r: center [x, y] m, size [sx, sy] m and yaw rad must be numbers, got '
                                '%r, %r, %r' % (name, center, size, yaw))
        if len(center) != 2 or not all(math.isfinite(v) for v in center + (yaw,)):
            raise ObstacleError('box %r: center must be 2 finite numbers [x, y] m and yaw finite, got %r, %r'
                                % (name, center, yaw))
        if len(size) != 2 or not all(math.isfinite(v) and v > 0.0 for v in size):
            raise ObstacleError('box %r: size must be 2 positive numbers [sx, sy] m, got %r' % (name, size))
        x, y, yaw_robot = self.true_pose()
        gap = self.body.box_gap((x, y, yaw_robot), center, size, yaw)
        if gap < 0.0:
            raise ObstacleError('box %r at [%.3f, %.3f] would overlap the robot body (%s, centre '
                                '[%.3f, %.3f]): put it %.3f m farther away or move the robot first'
                                % (name, center[0], center[1], self.body.describe(), x, y, -gap))
        self._box_names.add(name)
        self._push(t, 'put_box', (name, center, size, yaw))

    def remove_box(self, t, name):
        """Take the box called `name` away at t; ObstacleError if there is none."""
        if name not in self._box_names:
            raise ObstacleError('no box %r to take away (boxes down: %s)'
                                % (name, ', '.join(sorted(self._box_names)) or 'none'))
        self._box_names.discard(name)
        self._push(t, 'remove_box', (name,))

    def scanner(self, name):
        return next(s for s in self.scanners if s.name == name)

    @property
    def world(self):
        return self._world

    @world.setter
    def world(self, world):
        """Another world from now on (e.g. the dock taken away); the boxes stay."""
        self._world = world
        self._geometry_changed()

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

    def mated_contacts(self, pose=None):
        """Name of the dock contacts (world.contacts) mated with the robot at `pose` (default: where it is),
        or None: base_footprint within the dock's window (its own, else the ~contacts_* rows)."""
        pose = self.true_pose() if pose is None else pose
        cfg = self.cfg
        for contacts in self._world.contacts:
            if contacts.mated(pose, float(cfg['contacts_across']), float(cfg['contacts_yaw']),
                              cfg['contacts_press']):
                return contacts.name
        return None

    @property
    def in_contact(self):
        """True while the body touches a wall, the dock or a box."""
        return bool(self.touching)

    def clearance(self, pose=None):
        """Distance [m] from the body's rim to the nearest wall or box (negative: overlap), at `pose`
        (default: where the robot is)."""
        return self.body.clearance(self.base.pose if pose is None else pose, self.segments)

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
                self._update_contact(self.time)
            elif kind == 'put_box':
                name, center, size, yaw = args
                self.boxes[name] = (center, size, yaw)
                self._geometry_changed()
            elif kind == 'remove_box':
                del self.boxes[args[0]]
                self._geometry_changed()
            else:
                self.scanner(args[0]).enabled = args[1]

    # ------------------------------------------------------------ walls, boxes, contact
    def _rebuild_geometry(self):
        """segments, one_sided, labels: the world's walls, then each box's 4 sides."""
        world = self.world
        self._world_labels = set(world.labels)
        sides = [side for center, size, yaw in self.boxes.values() for side in box_segments(center, size, yaw)]
        if sides:
            self.segments = np.vstack([world.segments, np.asarray(sides, dtype=float)])
            self.one_sided = np.concatenate([world.one_sided, np.ones(len(sides), dtype=bool)])
        else:
            self.segments, self.one_sided = world.segments, world.one_sided
        self.labels = list(world.labels) + [name for name in self.boxes for _ in range(4)]
        self._near_centre = None
        self._clearance_ref = self._last_clearance = (math.nan,) * 4   # x, y, yaw, clearance

    def _geometry_changed(self):
        self._rebuild_geometry()
        self.geometry_version += 1
        hist = self._geometry_hist
        hist.append((self.time, self.segments, self.one_sided))
        # Keep the one in effect at the start of the oldest sweep that may still end.
        while len(hist) > 1 and hist[1][0] <= self.time - self._history_span:
            del hist[0]
        self._update_contact(self.time)

    def _clearance_bound(self, pose):
        """clearance(pose) for the base's collision test: exact below CONTACT_DISTANCE, else a
        lower bound of it, mostly from the last exact value and how far the robot has moved
        since (the test then costs no more than that on open floor and in front of the dock)."""
        x, y, yaw = pose
        x0, y0, yaw0, c0 = self._clearance_ref
        value = c0 - math.hypot(x - x0, y - y0)
        if not self.body.turns_freely():
            # a turn by a moves no point of the outline farther than bounding_radius * |a|
            value -= self.body.bounding_radius * abs(yaw - yaw0)
        if not value >= CONTACT_DISTANCE:   # (also after a change: nan)
            near = self._near(x, y)
            cx, cy = self._near_centre
            # what is not near lies at least this far from the rim
            value = _NEAR_MARGIN - math.hypot(x - cx, y - cy)
            if near.shape[0]:
                value = min(value, self.body.clearance(pose, near))
            self._clearance_ref = (x, y, yaw, value)
        self._last_clearance = (x, y, yaw, value)
        return value

    def _near(self, x, y):
        """The segments that can be within reach of the body near (x, y)."""
        c = self._near_centre
        if c is None or math.hypot(x - c[0], y - c[1]) > 0.5 * _NEAR_MARGIN:
            self._near_index = np.flatnonzero(segment_distances((x, y), self.segments)
                                              < self.body.bounding_radius + _NEAR_MARGIN)
            self._near_segments = self.segments[self._near_index]
            self._near_centre = (x, y)
        return self._near_segments

    def _update_contact(self, t):
        """Record a ContactOutput at t if what the body touches has changed."""
        x, y, yaw = self.base.pose
        # The base has just asked how clear it is where it ended up: mostly all there is to know.
        cx, cy, cyaw, value = self._last_clearance
        unmoved = (cx, cy) == (x, y) and (cyaw == yaw or self.body.turns_freely())
        if not self.touching and unmoved and value >= CONTACT_DISTANCE:
            return
        near = self._near(x, y)
        touching = ()
        if near.shape[0]:
            hits = self._near_index[self.body.touching(self.base.pose, near, CONTACT_DISTANCE)]
            touching = tuple(sorted({self.labels[i] for i in hits}))
        if touching != self.touching:
            self.touching = touching
            event = ContactOutput(t, touching, self.true_pose())
            self.contacts.append(event)
            self._reported.append(event)

    def _measure(self, scanner, start, poses):
        """A sweep's ranges, each beam against the walls and boxes there were at its time."""
        hist = self._geometry_hist
        if hist[-1][0] <= start:
            return scanner.measure(start, poses, hist[-1][1], hist[-1][2])
        times = start + scanner.beam_offsets
        ranges = np.full(times.shape, np.inf)
        for k, (since, segments, one_sided) in enumerate(hist):
            until = hist[k + 1][0] if k + 1 < len(hist) else math.inf
            beams = (times >= since) & (times < until)
            if beams.any():
                ranges[beams] = scanner.true_ranges(poses, segments, one_sided)[beams]
        return scanner.finish(ranges)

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
                    ranges = self._measure(scanner, start, poses)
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
            before, t_step = self.base.pose, self.time
            share = self.base.step(self.time, t_next - self.time, self._clearance_bound)
            self.time = t_next
            if self.base.pose != before:
                self._update_contact(t_step + share * (t_next - t_step))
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

"""The navigation stand-in's core: a path through the world's free space, and a diff-drive path follower.

It stands in for the navigation stack (move_base with a map and a localizer)
in the simulator, so that a Dock goal can ask to be brought to a staging
pose; it is not part of the package's runtime, and a robot uses its own
navigation. The ROS node is laser_node_ros.nav_standin (a
move_base_msgs/MoveBaseAction server).

Planning: the world's walls (the world file, not the boxes put down while
the simulator runs) on a grid of ~grid_resolution; a cell is blocked when
its centre lies within ~robot_radius + ~min_clearance of a wall, and costs
more the nearer it lies to ~robot_radius + ~clearance, so paths keep that
margin except where they must come closer (a staging pose in front of a
dock). A* on the grid, then the path shortened to straight lines between
the cells it can see without entering closer cells: straight lines with a
turn in place at each corner, as a person drives. A goal closer to a wall
than ~robot_radius + ~min_clearance (inside an obstacle) or without a free
path is refused, saying which.

Following (PathFollower): turn in place towards the next corner, drive to
it with the heading corrected on the way and the speed ramped down to
stop there, and at the goal turn to its heading; judged on the pose it is
given (the node: TF map -> base_footprint; drive_to, in process: the
simulation's true pose).
"""
import heapq
import math

import numpy as np

from laser_node.geometry import compose_se2, wrap_angle
from laser_node.params import Param
from laser_node.sim.raycast import segment_distances

# config/nav_standin.yaml repeats every default with comments for people (test/test_nav_standin.py checks it).
NAV_STANDIN = [
    Param('world_file', 'thesis_dock.yaml', '', "world YAML the simulator runs (its walls are the map); a "
          "relative path is looked up in the package's config/worlds/"),
    Param('map_frame', 'map', '', 'frame of the goals and of the map (the simulator publishes it with '
          '~map_frame)'),
    Param('base_frame', 'base_footprint', '', 'frame of the robot'),
    Param('robot_radius', 0.178, 'm', 'the disc the planner keeps clear of walls (a rectangular body: half its '
          'diagonal)', low=0.0, low_open=True, high=5.0),
    Param('clearance', 0.15, 'm', 'margin beyond ~robot_radius the paths keep from walls where they can',
          low=0.0, high=5.0),
    Param('min_clearance', 0.02, 'm', 'a goal or path nearer a wall than ~robot_radius + this is refused (inside '
          'an obstacle)', low=0.0, high=5.0, below='clearance'),
    Param('grid_resolution', 0.05, 'm', 'cell size of the planning grid', low=0.005, high=1.0),
    Param('max_linear_velocity', 0.4, 'm/s', 'top speed driving', low=0.0, low_open=True, high=5.0),
    Param('max_angular_velocity', 1.0, 'rad/s', 'top turn rate', low=0.0, low_open=True, high=10.0),
    Param('deceleration', 0.4, 'm/s^2', 'the speed is ramped down to stop at each corner at this rate', low=0.0,
          low_open=True, high=10.0),
    Param('min_linear_velocity', 0.03, 'm/s', 'slowest drive command (above the wheel dead band)', low=0.0,
          low_open=True, high=1.0),
    Param('min_angular_velocity', 0.08, 'rad/s', 'slowest turn command (above the wheel dead band)', low=0.0,
          low_open=True, high=1.0),
    Param('xy_goal_tolerance', 0.03, 'm', 'the goal is reached with base_footprint this near its position',
          low=0.001, high=1.0),
    Param('yaw_goal_tolerance', 0.035, 'rad', 'and its heading this near the goal heading', low=0.001,
          high=math.pi),
    Param('control_rate', 20.0, 'Hz', 'velocity commands while a goal runs (none while idle)', low=1.0,
          high=200.0),
    Param('arrival_error_max', [0.0, 0.0, 0.0], 'm, m, rad', 'each goal is driven to with an offset drawn up to '
          'this per component (uniform, in the goal frame: along, across, heading), as a navigation stack '
          'arrives anywhere within its tolerance; zeros: exactly', low=0.0, high=1.0, lengths=(3,)),
    Param('seed', -1, '', 'random seed of the arrival offsets; -1 draws one', low=0, also=(-1,)),
    Param('max_goal_time', 180.0, 's', 'a goal not reached in this long is aborted', low=1.0, high=3600.0),
    Param('refuse_goals', False, '', 'true: abort every goal at once, without motion (navigation failing, for '
          'the tests)'),
]
NAV_DEFAULTS = {row.name: row.default for row in NAV_STANDIN}

# A cell's cost per metre: 1 on open floor, up to 1 + this where it just escapes being blocked.
_NEAR_WALL_COST = 4.0
# Within this of a corner [m] the follower holds the segment's heading instead of aiming at the point.
_AIM_DISTANCE = 0.2
# Driving on while the heading is this far off [rad]; farther, it stops and turns in place again.
_MAX_DRIVE_HEADING_ERROR = 0.3
# Turned towards the next corner to within this before driving [rad].
_TURN_TOLERANCE = 0.02
# Gains: turn rate per heading error [1/s] turning in place and driving, speed per distance left [1/s].
_TURN_GAIN, _HEADING_GAIN, _DRIVE_GAIN = 2.0, 1.5, 1.0
# Passing an intermediate corner within this is enough [m]; then the turn puts the heading right.
_CORNER_TOLERANCE = 0.05
# Drives again at a goal missed by more than xy_goal_tolerance, at most this many times.
_GOAL_RETRIES = 3


class NavigationError(ValueError):
    """A goal the stand-in refuses: the message says why (inside an obstacle, no free path)."""


class Planner(object):
    """Paths through the free space of `world` for a disc (see the module docstring); `cfg` as NAV_STANDIN."""

    def __init__(self, world, cfg=None):
        cfg = dict(NAV_DEFAULTS, **(cfg or {}))
        self.resolution = res = float(cfg['grid_resolution'])
        self.blocked_below = float(cfg['robot_radius']) + float(cfg['min_clearance'])
        self.preferred = float(cfg['robot_radius']) + float(cfg['clearance'])
        segs = world.segments
        margin = self.preferred + res
        self.origin = (float(min(segs[:, 0].min(), segs[:, 2].min())) - margin,
                       float(min(segs[:, 1].min(), segs[:, 3].min())) - margin)
        nx = int(math.ceil((max(segs[:, 0].max(), segs[:, 2].max()) + margin - self.origin[0]) / res)) + 1
        ny = int(math.ceil((max(segs[:, 1].max(), segs[:, 3].max()) + margin - self.origin[1]) / res)) + 1
        self.shape = (nx, ny)
        xs = self.origin[0] + res * np.arange(nx)
        ys = self.origin[1] + res * np.arange(ny)
        gx, gy = np.meshgrid(xs, ys, indexing='ij')
        self.segments = segs
        self.distance = wall_distances(np.column_stack((gx.ravel(), gy.ravel())), segs).reshape(nx, ny)
        span = max(self.preferred - self.blocked_below, 1e-9)
        closeness = np.clip((self.preferred - self.distance) / span, 0.0, 1.0)
        self.cost = 1.0 + _NEAR_WALL_COST * closeness   # per metre
        self.blocked = self.distance < self.blocked_below

    def cell(self, x, y):
        i = int(round((x - self.origin[0]) / self.resolution))
        j = int(round((y - self.origin[1]) / self.resolution))
        return i, j

    def centre(self, i, j):
        return (self.origin[0] + i * self.resolution, self.origin[1] + j * self.resolution)

    def _inside(self, i, j):
        return 0 <= i < self.shape[0] and 0 <= j < self.shape[1]

    def check_goal(self, x, y):
        """Raise NavigationError when a disc at (x, y) would overlap a wall or lie off the map."""
        clearance = float(wall_distances(np.array([[x, y]]), self.segments)[0])
        if clearance < self.blocked_below:
            raise NavigationError('goal [%.3f, %.3f] is inside an obstacle: the robot there would be %.3f m from '
                                  'the nearest wall, %.3f m needed (~robot_radius + ~min_clearance)'
                                  % (x, y, clearance, self.blocked_below))
        if not self._inside(*self.cell(x, y)):
            raise NavigationError('goal [%.3f, %.3f] is off the map (the world spans [%.2f, %.2f] to [%.2f, %.2f])'
                                  % ((x, y) + self.origin + self.centre(self.shape[0] - 1, self.shape[1] - 1)))

    def plan(self, start, goal):
        """[(x, y), ...] from `start` to `goal` (positions in the world frame): straight lines between corners."""
        self.check_goal(goal[0], goal[1])
        s, g = self.cell(start[0], start[1]), self.cell(goal[0], goal[1])
        if not self._inside(*s):
            raise NavigationError('the robot at [%.3f, %.3f] is off the map' % tuple(start[:2]))
        cells = self._astar(s, g)
        if cells is None:
            raise NavigationError('no free path from [%.3f, %.3f] to [%.3f, %.3f]: the goal lies where the robot '
                                  'cannot pass (walls closer than %.3f m on the way)'
                                  % (start[0], start[1], goal[0], goal[1], self.blocked_below))
        points = [tuple(start[:2])] + [self.centre(i, j) for i, j in cells[1:-1]] + [tuple(goal[:2])]
        return self._shorten(points, cells)

    def _astar(self, start, goal):
        """Cells from start to goal (8-neighbours, cost per metre by closeness to walls), or None."""
        blocked, cost, res = self.blocked, self.cost, self.resolution
        nx, ny = self.shape
        steps = [(di, dj, math.hypot(di, dj) * res) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        best = {start: 0.0}
        parent = {start: None}
        queue = [(0.0, 0.0, start)]
        gi, gj = goal
        while queue:
            _, so_far, here = heapq.heappop(queue)
            if here == goal:
                path = [here]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return path[::-1]
            if so_far > best[here]:
                continue
            i, j = here
            for di, dj, length in steps:
                ni, nj = i + di, j + dj
                if not (0 <= ni < nx and 0 <= nj < ny) or blocked[ni, nj]:
                    continue
                if di and dj and (blocked[i, nj] or blocked[ni, j]):
                    continue   # no squeezing diagonally between two blocked cells
                total = so_far + length * 0.5 * (cost[i, j] + cost[ni, nj])
                if total < best.get((ni, nj), math.inf):
                    best[(ni, nj)] = total
                    parent[(ni, nj)] = here
                    heapq.heappush(queue, (total + math.hypot(ni - gi, nj - gj) * res, total, (ni, nj)))
        return None

    def _line_cost(self, a, b):
        """(blocked, highest cost) of the cells a straight line from a to b crosses."""
        n = max(int(math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / (0.5 * self.resolution))), 1)
        t = np.linspace(0.0, 1.0, n + 1)
        i = np.rint((a[0] + t * (b[0] - a[0]) - self.origin[0]) / self.resolution).astype(int)
        j = np.rint((a[1] + t * (b[1] - a[1]) - self.origin[1]) / self.resolution).astype(int)
        i, j = np.clip(i, 0, self.shape[0] - 1), np.clip(j, 0, self.shape[1] - 1)
        # the end cells are where the robot is and where it must go: their closeness is given
        return bool(self.blocked[i[1:-1], j[1:-1]].any()), float(self.cost[i, j].max())

    def _shorten(self, points, cells):
        """The corners of `points`: from each, the farthest point a straight line reaches without nearing
        walls more than the path does on that stretch."""
        cell_cost = [float(self.cost[c]) for c in cells]
        corners = [points[0]]
        k = 0
        while k < len(points) - 1:
            far = k + 1
            for m in range(len(points) - 1, k + 1, -1):
                blocked, worst = self._line_cost(points[k], points[m])
                if not blocked and worst <= max(cell_cost[k:m + 1]) + 1e-9:
                    far = m
                    break
            corners.append(points[far])
            k = far
        return corners


def wall_distances(points, segments, chunk=4096):
    """Distance [m] from each of `points` (N, 2) to the nearest of `segments` (S, 4)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.empty(points.shape[0])
    for lo in range(0, points.shape[0], chunk):
        p = points[lo:lo + chunk]
        out[lo:lo + chunk] = segment_distances((p[:, :1], p[:, 1:]), segments).min(axis=1)
    return out


class PathFollower(object):
    """Velocity commands (linear.x, angular.z) that drive a diff-drive robot along `corners` to `goal_yaw`.

    step(pose) with the robot's pose in the path's frame returns (v [m/s], w [rad/s], status), status
    'active', 'arrived' (then v = w = 0) or 'failed' (the goal missed after the retries; v = w = 0).
    """

    def __init__(self, corners, goal_yaw, cfg=None):
        self.cfg = cfg = dict(NAV_DEFAULTS, **(cfg or {}))
        self.corners = [tuple(c) for c in corners]
        self.goal_yaw = float(goal_yaw)
        self.index = 1 if len(self.corners) > 1 else 0
        self.phase = 'turn' if len(self.corners) > 1 else 'final_turn'
        self.retries = 0
        self._direction = None
        self._v_max, self._w_max = float(cfg['max_linear_velocity']), float(cfg['max_angular_velocity'])
        self._v_min, self._w_min = float(cfg['min_linear_velocity']), float(cfg['min_angular_velocity'])
        self._xy_tol, self._yaw_tol = float(cfg['xy_goal_tolerance']), float(cfg['yaw_goal_tolerance'])

    def _turn_rate(self, error):
        w = min(_TURN_GAIN * abs(error), self._w_max)
        return math.copysign(max(w, self._w_min), error)

    def step(self, pose):
        x, y, yaw = pose
        if self.phase == 'final_turn':
            error = wrap_angle(self.goal_yaw - yaw)
            # aims at half the tolerance: the turn's last command still acts after the latency
            if abs(error) <= 0.5 * self._yaw_tol:
                self.phase = 'arrived'
            else:
                return 0.0, self._turn_rate(error), 'active'
        if self.phase in ('arrived', 'failed'):
            return 0.0, 0.0, self.phase
        tx, ty = self.corners[self.index]
        dx, dy = tx - x, ty - y
        distance = math.hypot(dx, dy)
        last = self.index == len(self.corners) - 1
        if self.phase == 'turn':
            if last and distance <= self._xy_tol:
                self.phase = 'final_turn'
                return self.step(pose)
            error = wrap_angle(math.atan2(dy, dx) - yaw)
            if abs(error) > _TURN_TOLERANCE:
                return 0.0, self._turn_rate(error), 'active'
            self.phase = 'drive'
            self._direction = math.atan2(dy, dx)
        ux, uy = math.cos(self._direction), math.sin(self._direction)
        along = dx * ux + dy * uy
        if along <= (0.1 * self._xy_tol if last else _CORNER_TOLERANCE):
            return self._corner_reached(pose, last, distance)
        aim = math.atan2(dy, dx) if distance > _AIM_DISTANCE else self._direction
        error = wrap_angle(aim - yaw)
        if abs(error) > _MAX_DRIVE_HEADING_ERROR:
            self.phase = 'turn'
            return 0.0, 0.0, 'active'
        v = min(self._v_max, _DRIVE_GAIN * along, math.sqrt(2.0 * float(self.cfg['deceleration']) * along))
        w = max(-self._w_max, min(self._w_max, _HEADING_GAIN * error))
        return max(v, self._v_min), w, 'active'

    def _corner_reached(self, pose, last, distance):
        if not last:
            self.index += 1
            self.phase = 'turn'
            return 0.0, 0.0, 'active'
        if distance <= self._xy_tol:
            self.phase = 'final_turn'
        elif self.retries < _GOAL_RETRIES:
            self.retries += 1
            self.phase = 'turn'
        else:
            self.phase = 'failed'
            return 0.0, 0.0, 'failed'
        return 0.0, 0.0, 'active'


class DriveOutcome(object):
    """How drive_to ended: status 'arrived', 'failed' or 'timeout'; the corners driven; the closest the body
    came to a wall or box [m]; the simulated time it took [s]."""
    __slots__ = ('status', 'corners', 'closest', 'duration')

    def __init__(self, status, corners, closest, duration):
        self.status, self.corners, self.closest, self.duration = status, corners, closest, duration


class ArrivalOffsets(object):
    """The pose each goal is driven to: the goal moved by an offset drawn within ~arrival_error_max."""

    def __init__(self, cfg=None):
        cfg = dict(NAV_DEFAULTS, **(cfg or {}))
        self.limits = np.asarray(cfg['arrival_error_max'], dtype=float)
        seed = int(cfg['seed'])
        self.rng = np.random.default_rng(None if seed < 0 else seed)

    def aim(self, goal):
        """(x, y, yaw) to drive to for `goal`: the goal itself when every limit is zero."""
        if not self.limits.any():
            return tuple(goal)
        offset = self.rng.uniform(-1.0, 1.0, 3) * self.limits
        return compose_se2(goal, tuple(offset))


def drive_to(sim, planner, goal, cfg=None, timeout=300.0, arrival=None):
    """Navigate the robot of a Simulation to `goal` (x, y, yaw) in its world, in process: as nav_standin does
    with a perfect localizer (the true pose), commands at ~control_rate. arrival: an ArrivalOffsets to drive
    to the goal moved as it draws (None: exactly). Raises NavigationError for a goal the planner refuses;
    returns a DriveOutcome."""
    cfg = dict(NAV_DEFAULTS, **(cfg or {}))
    if arrival is not None:
        goal = arrival.aim(goal)
    corners = planner.plan(sim.true_pose(), goal)
    follower = PathFollower(corners, goal[2], cfg)
    period = 1.0 / float(cfg['control_rate'])
    start = t = sim.time
    closest = sim.clearance()
    while t - start < timeout:
        v, w, status = follower.step(sim.true_pose())
        if status != 'active':
            sim.command(t, 0.0, 0.0, 0.0)
            return DriveOutcome(status, corners, closest, t - start)
        sim.command(t, v, 0.0, w)
        t += period
        sim.advance_to(t)
        closest = min(closest, sim.clearance())
    sim.command(t, 0.0, 0.0, 0.0)
    return DriveOutcome('timeout', corners, closest, t - start)

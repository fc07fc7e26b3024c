"""The robot's body in the plane: a disc (the TurtleBot) or a rectangle (the industrial robot's footprint).

Both answer the same questions, at a body pose (x, y, yaw) in world:
  clearances   per wall segment, the distance [m] from the body's outline to it, negative by how deep it
               reaches into the body when they overlap (base.free_fraction then lets no step go deeper)
  ray_hits     where each beam of a scanner meets the body (self-occlusion, see raycast.disc_hits)
  box_gap      distance [m] to a solid box, negative when they overlap (put_box refuses those)
`bounding_radius` is the farthest point of the outline from base_footprint: what is farther than it
plus a margin from the centre cannot touch the body, and a turn by a moves no point of the outline by
more than bounding_radius * |a| (the collision test's bound).
"""
import math

import numpy as np

from laser_node.sim.raycast import disc_hits, segment_distances
from laser_node.sim.world import box_distance, box_segments

# A beam starting within this of the outline [m] counts as starting on it.
_ON_OUTLINE = 1e-9
# A scanner's head stands proud of a rectangular body by about this [m]: a beam from a scanner
# inside the outline (a mounting error of millimetres) that leaves the body within it is not blocked.
SCANNER_HEAD = 0.05


def make_body(cfg):
    """The body `cfg` describes: a RectangleBody with ~footprint, else the DiscBody of ~robot_radius."""
    if len(cfg['footprint']):
        return RectangleBody(*cfg['footprint'])
    return DiscBody(cfg['robot_radius'])


class DiscBody(object):
    """A disc of `radius` [m] about base_footprint (the TurtleBot 2)."""

    def __init__(self, radius):
        self.radius = self.bounding_radius = float(radius)

    def turns_freely(self):
        """True: turning in place moves no point of the outline."""
        return True

    def describe(self):
        return 'radius %.3f m' % self.radius

    def clearance(self, pose, segments):
        """Smallest of clearances(pose, segments) (segments not empty)."""
        return float(segment_distances((pose[0], pose[1]), segments).min()) - self.radius

    def touching(self, pose, segments, distance):
        """Mask of `segments` within `distance` [m] of the outline."""
        return segment_distances((pose[0], pose[1]), segments) < self.radius + distance

    def ray_hits(self, origins, angles, poses):
        return disc_hits(origins, angles, poses[:, :2], self.radius)

    def box_gap(self, pose, center, size, yaw):
        return box_distance((pose[0], pose[1]), center, size, yaw) - self.radius


class RectangleBody(object):
    """A rectangle `length` x `width` [m] centred on base_footprint, length along its x axis."""

    def __init__(self, length, width):
        self.half = (0.5 * float(length), 0.5 * float(width))
        self.bounding_radius = math.hypot(*self.half)

    def turns_freely(self):
        return False

    def describe(self):
        return '%.3f x %.3f m' % (2.0 * self.half[0], 2.0 * self.half[1])

    def _local(self, pose, xs, ys):
        """World points -> the body frame."""
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = np.asarray(xs, dtype=float) - x, np.asarray(ys, dtype=float) - y
        return c * dx + s * dy, -s * dx + c * dy

    def _outside_distance(self, px, py):
        hx, hy = self.half
        return np.hypot(np.maximum(np.abs(px) - hx, 0.0), np.maximum(np.abs(py) - hy, 0.0))

    def _depth(self, px, py):
        """How far points inside lie from the outline (negative outside)."""
        hx, hy = self.half
        return np.minimum(hx - np.abs(px), hy - np.abs(py))

    def clearances(self, pose, segments):
        seg = np.asarray(segments, dtype=float).reshape(-1, 4)
        hx, hy = self.half
        ax, ay = self._local(pose, seg[:, 0], seg[:, 1])
        bx, by = self._local(pose, seg[:, 2], seg[:, 3])
        # Apart: the nearest pair has an end of the segment or a corner of the rectangle in it.
        local = np.column_stack((ax, ay, bx, by))
        apart = np.minimum(self._outside_distance(ax, ay), self._outside_distance(bx, by))
        for cx, cy in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
            apart = np.minimum(apart, segment_distances((cx, cy), local))
        # Overlapping: the part of the segment inside (Liang-Barsky clipping) and its deepest point.
        ex, ey = bx - ax, by - ay
        t0, t1 = np.zeros(len(seg)), np.ones(len(seg))
        inside = np.ones(len(seg), dtype=bool)
        for p, q in ((-ex, ax + hx), (ex, hx - ax), (-ey, ay + hy), (ey, hy - ay)):
            parallel = p == 0.0
            inside &= ~(parallel & (q < 0.0))
            r = np.where(parallel, 0.0, q / np.where(parallel, 1.0, p))
            t0 = np.where(~parallel & (p < 0.0), np.maximum(t0, r), t0)
            t1 = np.where(~parallel & (p > 0.0), np.minimum(t1, r), t1)
        inside &= t0 <= t1
        # The depth along the segment is a minimum of linear pieces: its top is at an end of the clipped
        # part, where it crosses an axis, or where the nearest side changes (hx - |x| = hy - |y|).
        candidates = [t0, t1]
        with np.errstate(divide='ignore', invalid='ignore'):
            candidates += [-ax / ex, -ay / ey]
            for sx, sy in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
                candidates.append((hx - hy - sx * ax + sy * ay) / (sx * ex - sy * ey))
        depth = np.full(len(seg), -np.inf)
        for t in candidates:
            t = np.clip(np.where(np.isfinite(t), t, t0), t0, t1)
            depth = np.maximum(depth, self._depth(ax + t * ex, ay + t * ey))
        return np.where(inside, -np.maximum(depth, 0.0), apart)

    def clearance(self, pose, segments):
        return float(self.clearances(pose, segments).min())

    def touching(self, pose, segments, distance):
        return self.clearances(pose, segments) < distance

    def ray_hits(self, origins, angles, poses):
        """Distance along each beam to the outline, +inf where the body is not in its way.

        A beam from outside sees the near side. A beam from inside or on the outline (a scanner in a
        corner, a few mm in) is blocked where it leaves the body when it runs inside it farther than
        SCANNER_HEAD (along a side, across the body), as raycast.disc_hits does for the disc; beams
        that leave it sooner (outwards) pass.
        """
        o = np.asarray(origins, dtype=float).reshape(-1, 2)
        th = np.asarray(angles, dtype=float).reshape(-1)
        x, y, yaw = poses[:, 0], poses[:, 1], poses[:, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        rx, ry = o[:, 0] - x, o[:, 1] - y
        ox, oy = c * rx + s * ry, -s * rx + c * ry
        dx, dy = np.cos(th - yaw), np.sin(th - yaw)
        enter, leave = np.full(th.shape, -np.inf), np.full(th.shape, np.inf)
        miss = np.zeros(th.shape, dtype=bool)
        for origin, direction, half in ((ox, dx, self.half[0]), (oy, dy, self.half[1])):
            flat = np.abs(direction) < 1e-12
            miss |= flat & (np.abs(origin) > half)
            safe = np.where(flat, 1.0, direction)
            a, b = (-half - origin) / safe, (half - origin) / safe
            enter = np.where(flat, enter, np.maximum(enter, np.minimum(a, b)))
            leave = np.where(flat, leave, np.minimum(leave, np.maximum(a, b)))
        miss |= (enter > leave) | (leave <= _ON_OUTLINE)
        hit = np.where(enter > _ON_OUTLINE, enter, np.where(leave > SCANNER_HEAD, leave, np.inf))
        return np.where(miss, np.inf, hit)

    def box_gap(self, pose, center, size, yaw):
        if box_distance((pose[0], pose[1]), center, size, yaw) == 0.0:
            return -min(self.half)
        return self.clearance(pose, np.asarray(box_segments(center, size, yaw), dtype=float))

"""Vectorised 2D ray casting: every beam against every segment in one numpy pass."""
import numpy as np

# Rays nearly parallel to a segment never hit it; this also keeps the division finite.
_PARALLEL_EPS = 1e-9


def cast_rays(origins, angles, segments):
    """Distance [m] along each ray to the nearest segment, +inf where none is hit.

    origins: (B, 2) ray starts, angles: (B,) directions [rad], both in the
    segments' frame (each beam has its own origin because a moving scanner
    takes its beams from different places). segments: (S, 4) [x1, y1, x2, y2].
    The B x S work is done in float32: half the cost of float64, and its
    error (~1e-6 m at room scale) is far below the 1 mm the scanner reports.
    """
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    th = np.asarray(angles, dtype=float).reshape(-1)
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    if seg.shape[0] == 0:
        return np.full(th.shape, np.inf)
    # Relative to the first origin, so that float32 keeps its precision far from (0, 0).
    ref = o[0]
    f = np.float32
    dx, dy = np.cos(th).astype(f)[:, None], np.sin(th).astype(f)[:, None]
    ax, ay = (seg[:, 0] - ref[0]).astype(f), (seg[:, 1] - ref[1]).astype(f)
    ex, ey = (seg[:, 2] - seg[:, 0]).astype(f), (seg[:, 3] - seg[:, 1]).astype(f)
    wx = ax - (o[:, 0:1] - ref[0]).astype(f)
    wy = ay - (o[:, 1:2] - ref[1]).astype(f)
    denom = dx * ey - dy * ex
    # NaN for parallel pairs: every comparison below is then false, a miss.
    inv = f(1.0) / np.where(np.abs(denom) < _PARALLEL_EPS, f(np.nan), denom)
    t = (wx * ey - wy * ex) * inv
    u = (wx * dy - wy * dx) * inv
    t[~((t > 0.0) & (u >= 0.0) & (u <= 1.0))] = np.inf
    return t.min(axis=1).astype(float)


def facing(segments, one_sided, points):
    """Mask of the segments worth testing from any of `points` (K, 2).

    A one-sided segment (a box side, outside on its right) hides its back:
    from behind it is never the first hit, because the box's front sides are
    in the way. Two-sided segments are always kept.
    """
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    ex, ey = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
    cross = ex[None, :] * (p[:, 1:2] - seg[None, :, 1]) - ey[None, :] * (p[:, 0:1] - seg[None, :, 0])
    return ~np.asarray(one_sided, dtype=bool) | np.any(cross < 0.0, axis=0)


def disc_hits(origins, angles, centres, radius):
    """Distance along each ray to where it meets a disc's rim, +inf if it does not.

    The robot's own body: a ray from a scanner inside the disc whose closest
    approach to the centre lies ahead of the scanner is blocked by the body and
    returns where it leaves the disc (a real scanner at the rim sees the
    robot's posts there). Rays pointing away from the centre pass freely. A
    scanner outside the disc sees the near side of it.
    centres: (B, 2) disc centre at each beam's time (the robot moves during a sweep).
    """
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    th = np.asarray(angles, dtype=float).reshape(-1)
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    dx, dy = np.cos(th), np.sin(th)
    vx, vy = c[:, 0] - o[:, 0], c[:, 1] - o[:, 1]
    ahead = vx * dx + vy * dy
    perp2 = vx * vx + vy * vy - ahead * ahead
    blocked = (ahead > 0.0) & (perp2 < radius * radius)
    half = np.sqrt(np.maximum(radius * radius - perp2, 0.0))
    entry, leave = ahead - half, ahead + half
    distance = np.where(entry > 0.0, entry, leave)
    return np.where(blocked, distance, np.inf)


def segment_distances(point, segments):
    """Distance [m] from `point` (x, y) to each of `segments` (S, 4) [x1, y1, x2, y2]."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    ax, ay = seg[:, 0], seg[:, 1]
    ex, ey = seg[:, 2] - ax, seg[:, 3] - ay
    px, py = point[0] - ax, point[1] - ay
    # Where along each segment the foot of the perpendicular lies, clamped to the segment.
    # (np.clip costs several times more than this on the few segments near a robot.)
    u = np.minimum(np.maximum((px * ex + py * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0), 1.0)
    return np.hypot(px - u * ex, py - u * ey)

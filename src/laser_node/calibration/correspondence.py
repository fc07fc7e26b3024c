"""Correspondence search: which point of one scanner lies nearest a point of another, and where a
point falls among a scanner's beams.

* nearest / nearest_distances: brute force over all pairs, for the small
  clouds the overlap is measured on;
* BearingIndex: the nearest neighbour within a window, found by bearing
  from the scanner, for the fine stage that pairs every point each step;
* free_space_violations: the share of points lying where a scanner's beams
  passed through empty space, the physical check a wrong alignment fails.

Every function takes one scanner's points and another's, so N scanners use
them pair by pair. No ROS.
"""
import numpy as np


def free_space_violations(points, ranges, angle_min, angle_increment, margin, neighbours=0, point_variances=None,
                          range_variances=None, sigmas=3.0):
    """Share of `points` (in a scanner's frame) lying where that scanner saw through.

    A point at range r on beam i violates free space when beam i returned
    beyond r + margin: the scanner looked past the place where the point is.
    Points outside the field of view or on beams with no return say nothing.
    `neighbours` > 0: only when beams i - neighbours .. i + neighbours all
    did (the nearest of them counts): far from the scanner a wall seen at a
    grazing angle changes its range by decimetres from one beam to the next,
    and a point of another scanner falls between two beams.
    `point_variances` (len(points),) and `range_variances` (len(ranges),)
    [m^2]: the variances of averaged ranges (BeamAverager.mean_variances), the
    point's and the beam's (NaN: unknown, taken as 0). With them the scanner
    must have looked past the point by the margin plus `sigmas` times their
    combined 1-sigma: an average over scans that disagree (a sweep under way
    while the robot was put down, an edge the beam flickers across) has no
    surface at its mean, and its own scatter says how far off that mean may lie.
    """
    r = np.hypot(points[:, 0], points[:, 1])
    idx = np.round((np.arctan2(points[:, 1], points[:, 0]) - angle_min) / angle_increment).astype(int)
    inside = (idx >= 0) & (idx < len(ranges))
    ranges = np.where(np.isfinite(ranges), ranges, np.inf)
    spread = np.zeros(len(ranges)) if range_variances is None else np.nan_to_num(range_variances, nan=0.0)
    if neighbours > 0:
        padded = np.concatenate((np.full(neighbours, np.inf), ranges, np.full(neighbours, np.inf)))
        spread = np.concatenate((np.zeros(neighbours), spread, np.zeros(neighbours)))
        window = np.array([padded[k:k + len(ranges)] for k in range(2 * neighbours + 1)])
        nearest_beam = window.argmin(axis=0) + np.arange(len(ranges))
        ranges, spread = padded[nearest_beam], spread[nearest_beam]
    ranges = np.where(np.isfinite(ranges), ranges, np.nan)
    beam = np.full(len(points), np.nan)
    beam[inside] = ranges[idx[inside]]
    variance = np.zeros(len(points)) if point_variances is None else np.nan_to_num(point_variances, nan=0.0)
    variance[inside] += spread[idx[inside]]
    seen = np.isfinite(beam)
    if not seen.any():
        return 0.0
    return float(np.sum(seen & (beam > r + margin + sigmas * np.sqrt(variance))) / seen.sum())


def nearest(points, other):
    """(distance, index) of each point's nearest neighbour in `other` (brute force, small clouds).

    Squared distances as |a|^2 + |b|^2 - 2 a.b (one matrix product per block),
    then the exact distance to the chosen neighbour.
    """
    points = np.asarray(points, dtype=float)[:, :2]
    other = np.asarray(other, dtype=float)[:, :2]
    index = np.zeros(len(points), dtype=int)
    if len(other) == 0:
        return np.full(len(points), np.inf), index
    best = np.full(len(points), np.inf)
    squares = np.sum(points ** 2, axis=1)[:, None]
    for start in range(0, len(other), 2048):
        block = other[start:start + 2048]
        d2 = squares + np.sum(block ** 2, axis=1)[None, :] - 2.0 * points @ block.T
        k = d2.argmin(axis=1)
        value = d2[np.arange(len(points)), k]
        closer = value < best
        best[closer] = value[closer]
        index[closer] = k[closer] + start
    return np.hypot(*(points - other[index]).T), index


def nearest_distances(points, other):
    """Distance from each point to its nearest neighbour in `other`."""
    return nearest(points, other)[0]


class BearingIndex:
    """Nearest neighbours within a window among one scanner's points, found by bearing.

    A point within `window` of a query at range r lies within asin(window / r)
    of the query's bearing as seen from the scanner (the frame's origin), so
    only the points in that slice of the bearing-sorted scan are compared:
    exact, and ~100 times fewer distances than brute force.
    """

    def __init__(self, points):
        self.points = np.asarray(points, dtype=float)[:, :2]
        bearing = np.arctan2(self.points[:, 1], self.points[:, 0])
        self.order = np.argsort(bearing)
        self.bearing = bearing[self.order]

    def query(self, queries, window):
        """(distance, index) of each query's nearest point; distance inf when none is within `window`
        ([m], one for all queries or one per query)."""
        q = np.asarray(queries, dtype=float)[:, :2]
        n = len(self.points)
        dist = np.full(len(q), np.inf)
        index = np.zeros(len(q), dtype=int)
        if n == 0 or len(q) == 0:
            return dist, index
        r = np.hypot(q[:, 0], q[:, 1])
        half = np.arcsin(np.clip(window / np.maximum(r, 1e-9), 0.0, 1.0))
        theta = np.arctan2(q[:, 1], q[:, 0])
        lo = np.searchsorted(self.bearing, theta - half)
        hi = np.searchsorted(self.bearing, theta + half, side='right')
        width = int((hi - lo).max()) if len(q) else 0
        if width == 0:
            return dist, index
        slot = lo[:, None] + np.arange(width)[None, :]
        inside = slot < hi[:, None]
        candidate = self.order[np.minimum(slot, n - 1)]
        d = np.hypot(q[:, None, 0] - self.points[candidate, 0], q[:, None, 1] - self.points[candidate, 1])
        d[~inside] = np.inf
        k = d.argmin(axis=1)
        rows = np.arange(len(q))
        dist = d[rows, k]
        index = candidate[rows, k]
        dist[dist > window] = np.inf
        return dist, index


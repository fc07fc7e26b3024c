"""Extrinsic calibration of the two scanners and the reference scan (thesis 4.1).

The robot stands still at the goal in front of the dock. Scans are averaged
beam by beam for as long as the robot stays still (the range noise falls with
the square root of the number of scans; a scene that changes, because the
operator nudged the robot, restarts the average). Each cycle aligns the right
scanner's averaged cloud onto the left one's:

1. a coarse point-to-line ICP (PCL) with long correspondences, which pulls in a
   start tens of degrees off; it runs from every initial guess on every cycle
   (and from the last cycle's result), never only from the last result;
2. a fine point-to-line alignment onto each scanner's line model
   (laser_node.lines: each averaged scan cut into straight pieces, each fitted
   whole), right points onto the left model and left points onto the right
   model in one least-squares problem, with correspondence windows that
   shrink stage by stage (~fine_correspondence_distances, 4 -> 2 -> 1 cm).
   The scanners overlap only near the dock's corner; each sees its own board
   whole, and that long view is the best line the other scanner's short view
   can be aligned to.

Why the windows shrink (issue 11). The coarse stage fits local normals, which
bend at the dock's corner and battens: on a 100 deg dock with asymmetric
mountings its result lies 1-2 cm and up to 2 deg from the truth even when
started at the truth. A fine stage that only ever pairs points within 1 cm
cannot come back from there; worse, its trimmed cost has wrong minima about
8 mm apart (a shift where the points of one board fall out of the 1 cm window
and the rest fit well: 80 instead of 150 overlapping points at 1.3 mm RMS).
Warm-started cycles walked from one to the next and every check compared a
cycle only with the previous one. The wide first windows of the line model,
whose normals do not bend, bring any start within 2 cm back to the right
basin; every candidate (each initial guess, the last result and starts
perturbed by ~ambiguity_offset_xy / ~ambiguity_offset_yaw around the winner)
is scored by one truncated cost over all points, and a cycle is refused as
ambiguous when a different alignment fits about as well.

Uncertainty. At the result, every point's noise (its scanner's scatter about
its fitted lines, from the residuals) is propagated to first order through
the fit: a point moves its own pairs (as a source) and, through the line
fitted to it and its neighbours, every pair of the other direction landing
on that line. So the two directions' correlation and the lines' own fit
errors are counted: cov = H^-1 (sum sigma^2 g g^T) H^-1, H = J^T J. Over 10
seeds at the thesis' dock (1000 scan pairs) the reported 1-sigma was 0.094 /
0.090 mm and 0.0282 deg against a scatter of 0.090 / 0.096 mm and 0.0278
deg. What independent noise does not explain scales it up, never down
(_covariance): the residuals' correlation along each scanner's lines, and
the pairs' residuals against the noise's prediction (the reduced
chi-square). With several poses each pose's pairs are weighted by the
inverse of their noise. A cycle whose 1-sigma exceeds
~max_sigma_xy (along the weakest direction) or ~max_sigma_yaw is refused with
that direction named.

The default length (issue 11: every saved transform within 2 mm / 0.05 deg,
ten in a row agreeing within 1 mm / 0.05 deg). A fixed count of cycles saves
whatever its last accepted cycle says, and at 10 cycles the yaw's 1-sigma is
~0.03 deg: 0.05 deg is then 1.7 sigma, luck. stopping_decision instead goes
on averaging until an accepted cycle's 1-sigma is at ~target_sigma_xy /
~target_sigma_yaw (0.2 mm, 0.0115 deg: 0.05 deg is 4.4 sigma, and ten draws
spread less than that 95 % of the time), and refuses, saying why, when the
1-sigma's 1/sqrt(time) outlook cannot get there within ~max_cycles, at
~max_cycles, or when cycles at the target stay refused (an ambiguous scene
does not average away). DefaultLength runs it offline.

Several poses (~poses > 1). The operator (or a command) turns the robot in
place a few degrees between static batches; each batch is averaged on its
own, and one right -> left transform is fitted to the pairs of every batch at
once. The dock then crosses the two fields of view at different places, so
more of it is seen by both scanners and the weak directions of one pose are
fixed by another. The reference is taken at the first pose (the goal).

A result is judged by physics as well as by its fit: once aligned, no point of
one scanner may lie where the other scanner's beams passed through empty
space (a free-space violation), and the right scanner must sit near where its
measured mounting puts it. The right-angle dock looks much like itself turned
by 90 deg, and such a wrong alignment can fit well; it cannot pass both.

Precision is set by the overlap and the range noise: with the thesis'
mounting at the thesis' dock and URG-04LX noise (10 mm), the yaw of N
averaged scan pairs scatters by 0.82 deg / sqrt(N) (bench/bench_calibration.py:
0.025 deg after 1000, 0.011 deg after 6000), the translation by well under
1 mm.
"""
import datetime
import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from laser_node import geometry, lines
from laser_node.combiner import LEFT_TO_BASE
from laser_node.params import param_field
from laser_node.scan import beam_angles, valid_beams


@dataclass
class CalibrationParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    initial_yaw: float = param_field(3.92699, 'rad', 'ICP initial guess of the right -> left rotation')
    initial_translation: tuple = param_field((), 'm', '(x, y) of the guess in laser_left; () = mirror of '
                                             'left_to_base', lengths=(0, 2))
    left_to_base: tuple = param_field(LEFT_TO_BASE, 'm, m, rad', 'pose of laser_left in base_footprint')
    reference_radius: float = param_field(0.8, 'm', 'reference keeps points closer than this to the robot centre',
                                          low=0.0, low_open=True)
    self_filter_radius: float = param_field(0.2, 'm', 'points closer than this to the robot centre are the robot '
                                            'itself', low=0.0, below=('reference_radius', 'calibration_radius'))
    calibration_radius: float = param_field(1.5, 'm', 'only points this close to the robot take part in the '
                                            'alignment', low=0.0, low_open=True)
    max_rms: float = param_field(0.01, 'm', 'refuse a cycle whose overlap RMS is above this', low=0.0, low_open=True)
    min_overlap_points: int = param_field(60, '', 'refuse when fewer right points have a left partner', low=1)
    min_dock_points: int = param_field(100, '', 'refuse when a scanner has fewer points within reference_radius',
                                       low=1)
    overlap_distance: float = param_field(0.01, 'm', 'a right point overlaps when a left point is this close',
                                          low=0.0, low_open=True)
    free_space_margin: float = param_field(0.05, 'm', "a point this far in front of the other scanner's return "
                                           'violates free space', low=0.0)
    max_free_space_violations: float = param_field(0.02, 'share', 'share of points allowed to violate free space '
                                                   '(noise, edges)', low=0.0, high=1.0)
    max_cycle_change_xy: float = param_field(0.003, 'm', 'an accepted cycle agrees with the previous one this well',
                                             low=0.0, low_open=True)
    max_cycle_change_yaw: float = param_field(0.007, 'rad', 'an accepted cycle agrees with the previous one this '
                                              'well (0.4 deg)', low=0.0, low_open=True)
    initial_yaw_hypotheses: list = param_field([0.0, -0.35, 0.35, -0.7, 0.7], 'rad', 'tried around initial_yaw '
                                                'on cycle 1', low=-math.pi, high=math.pi)
    scene_change: float = param_field(0.003, 'm', 'a beam whose mean moved more than this (and 3 sigma) has moved',
                                      low=0.0, low_open=True)
    scene_change_share: float = param_field(0.1, 'share', 'share of moved beams that means the robot moved: a new '
                                            'average', low=0.0, low_open=True, high=1.0)
    max_translation_offset: float = param_field(0.1, 'm', 'the right scanner may sit this far from where the guess '
                                                'puts it', low=0.0, low_open=True)
    line_max_gap: float = param_field(0.03, 'm', 'the line model cuts an averaged scan where neighbours are '
                                      'farther apart', low=0.0, low_open=True)
    line_tolerance: float = param_field(0.006, 'm', '... and splits a piece where it bends more than this',
                                        low=0.0, low_open=True)
    line_min_points: int = param_field(8, '', 'pieces with fewer points fix no direction', low=2)
    fine_correspondence_distances: list = param_field([0.04, 0.02, 0.01], 'm', 'fine stage windows, widest first',
                                                       low=0.0, low_open=True)
    fine_max_iterations: int = param_field(30, '', 'Gauss-Newton steps per window at most', low=1)
    max_sigma_xy: float = param_field(0.001, 'm', 'refuse when the 1-sigma along the weakest direction is above',
                                      low=0.0, low_open=True)
    max_sigma_yaw: float = param_field(0.000582, 'rad', "refuse when the yaw's 1-sigma is above (0.0333 deg)",
                                       low=0.0, low_open=True)
    ambiguity_offset_xy: float = param_field(0.015, 'm', 'the winner is also refined from starts this far off ...',
                                             low=0.0)
    ambiguity_offset_yaw: float = param_field(0.01, 'rad', '... and this far turned', low=0.0)
    ambiguity_cost_ratio: float = param_field(1.25, '', 'a different minimum whose cost is within this factor: '
                                              'ambiguous', low=1.0)
    ambiguity_distance: float = param_field(0.001, 'm', 'minima closer than this (and 3 sigma) are the same one',
                                            low=0.0, low_open=True)
    target_sigma_xy: float = param_field(0.0002, 'm', 'the default length averages until the 1-sigma along the '
                                         'weakest direction is below this ...', low=0.0, low_open=True)
    target_sigma_yaw: float = param_field(0.0002, 'rad', "... and the yaw's below this (0.0115 deg)", low=0.0,
                                          low_open=True)
    target_patience: int = param_field(3, '', 'cycles at the target 1-sigma still refused (ambiguous, free space, '
                                       '...) that end the default length: more scans do not change the scene',
                                       low=1)
    noise_correlation_lags: int = param_field(8, 'beams', 'neighbouring beams over which the residuals\' '
                                              'correlation is counted in the covariance (0: none)', low=0)
    poses: int = param_field(1, '', 'static poses fitted together (1: the thesis\' single pose)', low=1)
    min_pose_scans: int = param_field(50, '', 'a pose averaged over fewer scans is dropped when the robot moves',
                                      low=1)


class BeamAverager:
    """Running beam-wise mean of a static scanner's scans."""

    def __init__(self):
        self.sum = self.count = self.sumsq = None
        self.scans = 0
        self.geometry = None  # (angle_min, angle_increment, range_min, range_max, beams)

    def mean_ranges(self):
        """Per-beam mean range [m], NaN where a beam was valid in fewer than half the scans."""
        keep = self.count >= max(1, math.ceil(0.5 * self.scans))
        out = np.full(len(self.sum), np.nan)
        out[keep] = self.sum[keep] / self.count[keep]
        return out

    def _ranges(self, scans):
        first = scans[0]
        shape = (first.angle_min, first.angle_increment, first.range_min, first.range_max, len(first.ranges))
        ranges = np.array([np.asarray(s.ranges, dtype=float) for s in scans if len(s.ranges) == shape[4]])
        return shape, ranges, valid_beams(ranges, first.range_min, first.range_max)

    def changed(self, scans, scene_change, scene_change_share=0.1):
        """True when this batch does not belong to the average: another scan shape, or the robot moved.

        A beam has moved when the batch's mean differs from the average's by
        more than `scene_change` [m] and 3 sigma of the difference (each
        beam's scatter measured over the scans averaged); the robot moved when
        more than `scene_change_share` of the beams seen in both have. A turn
        of 1 deg moves a quarter to a third of the beams by several mm but
        hardly changes the median beam (most beams change far less than the
        oblique ones), so the median alone let turns of 4 deg blur the average.
        """
        shape, ranges, valid = self._ranges(scans)
        if self.sum is None or not self.scans:
            return False
        if self.geometry != shape:
            return True
        n_batch = valid.sum(axis=0)
        batch = np.where(valid, ranges, 0.0).sum(axis=0) / np.maximum(n_batch, 1)
        before = self.mean_ranges()
        both = (n_batch > 0) & np.isfinite(before) & (self.count >= 2)
        if not both.any():
            return False
        n = self.count[both]
        variance = np.maximum(self.sumsq[both] / n - before[both] ** 2, 0.0) * n / (n - 1)
        sigma = np.sqrt(variance * (1.0 / n_batch[both] + 1.0 / n))
        moved = np.abs(batch[both] - before[both]) > np.maximum(scene_change, 3.0 * sigma)
        return bool(moved.mean() > scene_change_share)

    def add(self, scans, scene_change=None):
        """Add a batch of scans; restart first if the scene changed or the scan shape did.

        Returns True when the average was restarted.
        """
        restarted = scene_change is not None and self.changed(scans, scene_change)
        shape, ranges, valid = self._ranges(scans)
        if restarted or self.geometry != shape:
            restarted = restarted or self.sum is not None
            self.sum, self.count, self.scans, self.geometry = np.zeros(shape[4]), np.zeros(shape[4]), 0, shape
            self.sumsq = np.zeros(shape[4])
        self.sum += np.where(valid, ranges, 0.0).sum(axis=0)
        self.sumsq += np.where(valid, ranges ** 2, 0.0).sum(axis=0)
        self.count += valid.sum(axis=0)
        self.scans += len(ranges)
        return restarted

    def points(self):
        """(N,2) points of the averaged scan in the scanner frame."""
        r = self.mean_ranges()
        ok = np.isfinite(r)
        theta = beam_angles(self.geometry[0], self.geometry[1], len(r))[ok]
        return np.column_stack((r[ok] * np.cos(theta), r[ok] * np.sin(theta)))


def free_space_violations(points, ranges, angle_min, angle_increment, margin):
    """Share of `points` (in a scanner's frame) lying where that scanner saw through.

    A point at range r on beam i violates free space when beam i returned
    beyond r + margin: the scanner looked past the place where the point is.
    Points outside the field of view or on beams with no return say nothing.
    """
    r = np.hypot(points[:, 0], points[:, 1])
    idx = np.round((np.arctan2(points[:, 1], points[:, 0]) - angle_min) / angle_increment).astype(int)
    inside = (idx >= 0) & (idx < len(ranges))
    beam = np.full(len(points), np.nan)
    beam[inside] = ranges[idx[inside]]
    seen = np.isfinite(beam)
    if not seen.any():
        return 0.0
    return float(np.sum(seen & (beam > r + margin)) / seen.sum())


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
        """(distance, index) of each query's nearest point; distance inf when none is within `window`."""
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


def _perp(v):
    return np.column_stack((-v[:, 1], v[:, 0]))


@dataclass
class PoseClouds:
    """One static pose's averaged clouds and the line models the fine stage aligns onto."""
    left: np.ndarray          # (N, 2) alignment points of laser_left, its frame
    right: np.ndarray         # (M, 2) alignment points of laser_right, its frame
    left_model: tuple         # lines.line_pieces of `left`: (points, normals, Pieces)
    right_model: tuple
    left_index: Optional['BearingIndex'] = None   # of left_model's points (made on first use)
    right_index: Optional['BearingIndex'] = None

    def indexes(self):
        if self.left_index is None:
            self.left_index = BearingIndex(self.left_model[0])
            self.right_index = BearingIndex(self.right_model[0])
        return self.left_index, self.right_index


def _pairs(pose, se2, window):
    """Point-to-line pairs in both directions: [(r, J, source index, target index)] * 2.

    Right points onto the left line model: r = n . (R p + t - m).
    Left points onto the right line model, written in laser_left:
    r = (R n) . (q - R m - t). J: derivatives in (x, y, yaw) of right -> left.
    Pairs farther apart than `window` [m], or onto a model point without a
    line, are left out, and so are those beyond 3 robust sigma (_trimmed).
    """
    x, y, yaw = se2
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    t = np.array([x, y])
    out = []
    left_index, right_index = pose.indexes()
    # right -> left model
    rp = pose.right @ rot.T
    moved = rp + t
    model, normals = pose.left_model[:2]
    d, k = left_index.query(moved, window)
    n = normals[k]
    ok = np.isfinite(d) & np.any(n != 0.0, axis=1)
    r = np.sum(n[ok] * (moved[ok] - model[k[ok]]), axis=1)
    jac = np.column_stack((n[ok], np.sum(n[ok] * _perp(rp[ok]), axis=1)))
    out.append(_trimmed(r, jac, np.flatnonzero(ok), k[ok]))
    # left -> right model
    model, normals = pose.right_model[:2]
    back = (pose.left - t) @ rot  # R^T (q - t)
    d, k = right_index.query(back, window)
    n = normals[k]
    ok = np.isfinite(d) & np.any(n != 0.0, axis=1)
    rn = n[ok] @ rot.T
    rm = model[k[ok]] @ rot.T
    diff = pose.left[ok] - rm - t
    r = np.sum(rn * diff, axis=1)
    jac = np.column_stack((-rn, np.sum(_perp(rn) * diff, axis=1) - np.sum(rn * _perp(rm), axis=1)))
    out.append(_trimmed(r, jac, np.flatnonzero(ok), k[ok]))
    return out


def _trimmed(r, jac, source, target):
    """The pairs within 3 robust sigma of the residuals.

    The averaged points' noise is a fraction of a millimetre, so a window of
    1 cm still lets in pairs across surfaces (a batten's side onto the board's
    line, a point by the corner onto the other board): a few such pairs moved
    the yaw by 0.17 deg. The robust sigma (1.4826 x the median absolute
    residual) follows the noise, whatever the number of scans averaged.
    """
    if len(r) < 8:
        return r, jac, source, target
    spread = 1.4826 * np.median(np.abs(r))
    keep = np.abs(r) <= max(3.0 * spread, 1e-5)
    return r[keep], jac[keep], source[keep], target[keep]


def _line_noise(points, model):
    """[m^2] robust variance of one scanner's points about their fitted lines."""
    pts, normals, pieces = model
    used = pieces.piece >= 0
    if used.sum() < 8:
        return math.nan
    off = np.sum((points[used] - pts[used]) * normals[used], axis=1)
    return float((1.4826 * np.median(np.abs(off))) ** 2)


def _noise_correlation(points, model, lags):
    """Variance factor (>= 1) for one scanner's residuals correlated along its lines: 1 + 2 sum w_k rho_k.

    The first-order covariance counts every point's noise as independent.
    Averaging many scans leaves what does not average away: a range error
    that follows the surface (its colour and angle of incidence, a slightly
    bent board, the scanner's own range bias across the field of view) is
    shared by neighbouring beams, so N points on a line carry fewer than N
    independent errors. The residuals about each fitted line show it: their
    autocorrelation rho_k at lags k = 1..`lags` beams within a line, with
    Bartlett weights w_k = 1 - k / (lags + 1) (the Newey-West weights, which
    keep the estimate positive), gives the factor by which the variance of a
    sum along the line grows. Only the part beyond what independent noise
    gives by chance is counted (2 standard errors of that sum, 2 sqrt(sum
    w_k^2 / n) each): with independent noise the factor stays 1, and a
    correlation of 0.3 between neighbours (a factor ~2.6) is counted nearly whole.
    """
    pts, normals, pieces = model
    line = pieces.line
    on = line >= 0
    if lags <= 0 or on.sum() < 8 * (lags + 1):
        return 1.0
    off = np.where(on, np.sum((points - pts) * normals, axis=1), 0.0)
    spread = 1.4826 * np.median(np.abs(off[on]))
    off = np.clip(off, -3.0 * spread, 3.0 * spread)  # a corner's stray point is no correlation
    total = weights = 0.0
    for k in range(1, lags + 1):
        same = on[:-k] & (line[:-k] == line[k:])
        if same.sum() < 8:
            break
        a, b = off[:-k][same], off[k:][same]
        norm = math.sqrt(float(a @ a) * float(b @ b))
        if norm > 0.0:
            w = 1.0 - k / (lags + 1.0)
            total += w * float(a @ b) / norm
            weights += w * w
    chance = 2.0 * 2.0 * math.sqrt(weights / on.sum())
    return 1.0 + max(0.0, 2.0 * total - chance)


def _gradient_noise(n_points, source_pairs, model_pairs, pieces, cosines):
    """Sensitivity of the fit's gradient to each point's noise along its own line's normal, (n_points, 3).

    A point moves its own pairs' residuals (as a source, by the cosine between
    its own normal and its pair's, `cosines`) and, through the line fitted to
    it and its neighbours, the residuals of every pair of the other direction
    that lands on that line (as part of the model).
    """
    g = np.zeros((n_points, 3))
    _, jac, src, _ = source_pairs
    if len(src):
        np.add.at(g, src, jac * cosines[:, None])
    _, jac, _, tgt = model_pairs
    line = pieces.line[tgt]
    on = line >= 0
    if on.any() and len(pieces.count):
        a = np.zeros((len(pieces.count), 3))
        b = np.zeros((len(pieces.count), 3))
        np.add.at(a, line[on], jac[on])
        np.add.at(b, line[on], jac[on] * pieces.along[tgt[on], None])
        member = pieces.piece >= 0
        k = pieces.piece[member]
        g[member] -= a[k] / pieces.count[k, None] + pieces.along[member, None] * b[k] / np.maximum(
            pieces.spread[k, None], 1e-12)
    return g


def _predicted_pair_variance(pairs, source_var, target_var, target_pieces, cosines):
    """[m^2] each pair's residual variance if the noise were all: its source point's and its target line's."""
    _, _, _, tgt = pairs
    line = target_pieces.line[tgt]
    count = np.ones(len(tgt))
    spread = np.full(len(tgt), np.inf)
    on = line >= 0
    if on.any() and len(target_pieces.count):
        count[on] = target_pieces.count[line[on]]
        spread[on] = np.maximum(target_pieces.spread[line[on]], 1e-12)
    return source_var * cosines ** 2 + target_var * (1.0 / count + target_pieces.along[tgt] ** 2 / spread)


def _covariance(poses, blocks, se2, lags=0, weights=None):
    """(3x3 covariance of (x, y, yaw), inflation) by first-order propagation of every point's noise.

    The estimate solves sum J^T r = 0 over both directions; each point's noise
    (its scanner's scatter about its fitted lines) enters as a source in one
    direction and through its line in the other, so the two directions are
    correlated and the lines' own fit errors (shared by all the pairs on a
    line) are counted: cov = H^-1 (sum_points sigma^2 g g^T) H^-1.

    Two terms keep it honest where that noise is not all there is (issue 11:
    the 2-sigma covered x in only 94 % of the benchmark's calibrations):
    * correlation: each scanner's variance is scaled by the correlation of its
      residuals along its lines (_noise_correlation: fewer independent points);
    * model error: the pairs' residuals across the two scanners are compared
      with what the noise alone predicts for them (each source point's and
      its target line's variance); when they are larger (a surface the two
      scanners see differently, a line model that does not fit a rounded
      edge, a dock that is not quite what the lines say) the covariance is
      scaled by the ratio, the reduced chi-square of the fit (Birge ratio),
      and never shrunk by it.
    `inflation`: {'correlation_left', 'correlation_right', 'model_error'}, each >= 1.
    `weights`: each pose's least-squares weight (_pose_weights; None: all 1).
    """
    yaw = se2[2]
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    hessian = np.zeros((3, 3))
    middle = np.zeros((3, 3))
    observed = predicted = 0.0
    worst = {'left': 1.0, 'right': 1.0}
    weights = np.ones(len(poses)) if weights is None else weights
    for pose, (onto_left, onto_right), weight in zip(poses, blocks, weights):
        for _, jac, _, _ in (onto_left, onto_right):
            hessian += weight * jac.T @ jac
        # The fit solves sum weight J^T r = 0: each point moves it by weight times its unweighted sensitivity.
        onto_left_w = (onto_left[0], weight * onto_left[1], onto_left[2], onto_left[3])
        onto_right_w = (onto_right[0], weight * onto_right[1], onto_right[2], onto_right[3])
        var = {'left': _line_noise(pose.left, pose.left_model), 'right': _line_noise(pose.right, pose.right_model)}
        # right points: sources onto the left model, members of the right model's lines;
        # left points: sources onto the right model, members of the left model's lines
        for name, points, model, other, source_pairs, model_pairs in (
                ('right', pose.right, pose.right_model, pose.left_model, onto_left_w, onto_right_w),
                ('left', pose.left, pose.left_model, pose.right_model, onto_right_w, onto_left_w)):
            src, tgt = source_pairs[2], source_pairs[3]
            own, theirs = model[1][src], other[1][tgt]
            if name == 'right':
                own = own @ rot.T
            else:
                theirs = theirs @ rot.T
            cosines = np.sum(own * theirs, axis=1)
            cosines[np.all(model[1][src] == 0.0, axis=1)] = 1.0
            g = _gradient_noise(len(points), source_pairs, model_pairs, model[2], cosines)
            if not math.isfinite(var[name]):
                continue
            factor = _noise_correlation(points, model, lags)
            worst[name] = max(worst[name], factor)
            middle += factor * var[name] * g.T @ g
            target_var = var['left' if name == 'right' else 'right']
            if math.isfinite(target_var) and len(src):
                observed += float(source_pairs[0] @ source_pairs[0])
                predicted += float(np.sum(_predicted_pair_variance(source_pairs, var[name], target_var, other[2],
                                                                   cosines)))
    model_error = max(1.0, observed / predicted) if predicted > 0.0 else 1.0
    inflation = {'correlation_left': worst['left'], 'correlation_right': worst['right'], 'model_error': model_error}
    if np.linalg.cond(hessian) > 1e14:
        return np.full((3, 3), np.inf), inflation
    inverse = np.linalg.inv(hessian)
    return model_error * (inverse @ middle @ inverse), inflation


@dataclass
class FineResult:
    right_to_left: np.ndarray     # 4x4
    covariance: np.ndarray        # 3x3 of (x [m], y [m], yaw [rad]) of right -> left in laser_left
    cost: float                   # [m^2] truncated cost: sum of min(r^2, window^2) over every point, both ways
    residual_rms: float           # [m] point-to-line RMS of the pairs in the last window
    pairs: int                    # pairs in the last window, both ways, all poses
    overlap: List[int]            # right points paired within the last window, per pose
    converged: bool
    inflation: Optional[dict] = None  # factors (>= 1) the covariance was scaled by (_covariance)

    @property
    def sigma(self):
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def weakest(self):
        """(1-sigma [m], unit direction in laser_left) of the least constrained translation."""
        values, vectors = np.linalg.eigh(self.covariance[:2, :2])
        return math.sqrt(max(values[-1], 0.0)), vectors[:, -1]


def _pose_weights(poses):
    """Least-squares weight of each pose's pairs: 1 / (left + right scanner's noise variance), mean 1.

    A pair's residual carries the noise of both scanners' averaged points at
    that pose (_line_noise, which falls as 1 / scans averaged). With one pose,
    or poses averaged alike, the weights are all 1.
    """
    total = np.array([_line_noise(p.left, p.left_model) + _line_noise(p.right, p.right_model) for p in poses])
    ok = np.isfinite(total) & (total > 0.0)
    if not ok.any():
        return np.ones(len(poses))
    total[~ok] = total[ok].max()  # a pose whose noise is unknown counts as the noisiest
    weights = 1.0 / total
    return weights / weights.mean()


def fine_alignment(poses, right_to_left, windows, max_iterations, correlation_lags=0):
    """The fine stage: one right -> left transform fitted to the line-model pairs of every pose.

    Gauss-Newton on (x, y, yaw), correspondences found again each step, in
    windows that shrink (the first, wide ones bring a start within a couple
    of cm into the right basin; the last keeps only the true overlap).
    Each pose's pairs are weighted by the inverse of their noise (_pose_weights):
    a pose averaged ten times longer is ten times more precise, and an
    unweighted fit let the short poses of a turn hold the 1-sigma up.
    """
    se2 = np.array(geometry.matrix_to_se2(right_to_left), dtype=float)
    weights = _pose_weights(poses)
    converged = False
    for window in windows:
        converged = False
        for _ in range(max_iterations):
            blocks = [(b, w) for pose, w in zip(poses, weights) for b in _pairs(pose, se2, window)]
            jac = np.vstack([b[1] for b, _ in blocks])
            res = np.concatenate([b[0] for b, _ in blocks])
            weight = np.concatenate([np.full(len(b[0]), w) for b, w in blocks])
            if len(res) < 3:
                raise ValueError('fewer than 3 point-to-line pairs within %.0f mm' % (window * 1e3))
            hessian = jac.T @ (jac * weight[:, None])
            if np.linalg.cond(hessian) > 1e12:
                raise ValueError('the pairs within %.0f mm do not fix x, y and yaw' % (window * 1e3))
            step = -np.linalg.solve(hessian, jac.T @ (res * weight))
            se2 += step
            if math.hypot(step[0], step[1]) < 1e-6 and abs(step[2]) < 1e-6:  # 1 um, 1 urad
                converged = True
                break
    window = windows[-1]
    blocks = [_pairs(pose, se2, window) for pose in poses]
    covariance, inflation = _covariance(poses, blocks, se2, correlation_lags, weights)
    squares = sum(float(b[0] @ b[0]) for pair in blocks for b in pair)
    count = sum(len(b[0]) for pair in blocks for b in pair)
    cost = 0.0
    for pose, pair in zip(poses, blocks):
        for b in pair:
            cost += float(np.sum(np.minimum(b[0] ** 2, window ** 2)))
        cost += window ** 2 * (len(pose.left) + len(pose.right) - len(pair[0][0]) - len(pair[1][0]))
    return FineResult(geometry.se2_to_matrix(*se2), covariance, cost,
                      math.sqrt(squares / count) if count else math.inf, count,
                      [len(b[0][0]) for b in blocks], converged, inflation)


@dataclass
class CycleResult:
    cycle: int
    right_to_left: np.ndarray
    fitness_score: float        # [m^2] mean squared point-to-line residual of the fine stage's pairs
    rms: float                  # [m] RMS distance of the overlapping points
    overlap_points: int
    free_space_violations: float  # share of points contradicting the other scanner
    scans: int                  # scans averaged per scanner (all poses)
    change_xy: Optional[float]  # [m] from the previous cycle (None on the first)
    change_yaw: Optional[float]  # [rad]
    accepted: bool
    reason: str                 # why it was refused, or 'ok'
    reference: Optional[np.ndarray] = None  # (N,2) in base_footprint when accepted
    covariance: Optional[np.ndarray] = None  # 3x3 of (x m, y m, yaw rad) of right -> left
    weak_direction: Optional[tuple] = None   # (1-sigma m, direction deg in base_footprint) of the weakest xy
    poses: int = 1              # static poses the transform was fitted to
    pose_scans: tuple = ()      # scans averaged at each pose
    residual_rms: float = math.nan  # [m] point-to-line RMS of the fine stage's pairs
    pairs: int = 0              # fine stage pairs, both ways, all poses
    candidates: int = 0         # starts refined (initial guesses, last result, perturbed)
    inflation: Optional[dict] = None  # factors (>= 1) the covariance was scaled by: correlation, model error

    @property
    def sigma(self):
        """1-sigma (x m, y m, yaw rad), NaN without a covariance."""
        if self.covariance is None:
            return np.full(3, math.nan)
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def describe(self):
        x, y, yaw = geometry.matrix_to_se2(self.right_to_left)
        change = ('first cycle' if self.change_xy is None else
                  'change %.2f mm %.3f deg' % (self.change_xy * 1e3, math.degrees(self.change_yaw)))
        sx, sy, syaw = self.sigma
        return ('cycle %d (%d scans, %d pose%s): right->left x %.4f m y %.4f m yaw %.3f deg, '
                '1-sigma x %.2f mm y %.2f mm yaw %.4f deg, residual RMS %.2f mm, '
                'overlap RMS %.2f mm, %d overlapping points, %.1f %% free-space violations, %s: %s'
                % (self.cycle, self.scans, self.poses, '' if self.poses == 1 else 's', x, y,
                   math.degrees(yaw) % 360.0, sx * 1e3, sy * 1e3, math.degrees(syaw), self.residual_rms * 1e3,
                   self.rms * 1e3, self.overlap_points, 100.0 * self.free_space_violations, change,
                   'accepted' if self.accepted else 'refused, ' + self.reason))


class Calibrator:
    """Aligns cycle after cycle on the scans averaged so far.

    `coarse` is a laser_node.icp.IcpAligner (point-to-line with coarse-to-fine
    stages). The fine stage is fine_alignment (numpy): it fits both ways and
    every pose at once, which a pairwise ICP cannot. `fine` is accepted for
    the callers that still pass one (laser_node.sim.loop.calibrate) and unused.
    """

    def __init__(self, params, coarse, fine=None):
        self.params = params
        self.coarse = coarse
        self.left_to_base = geometry.se2_to_matrix(*params.left_to_base)
        self.left = BeamAverager()
        self.right = BeamAverager()
        self.previous_poses = []  # (left, right) BeamAverager of the earlier static poses (~poses > 1)
        self.last: Optional[CycleResult] = None
        self.history: List[CycleResult] = []

    def initial_guess(self):
        p = self.params
        if len(p.initial_translation) == 2:
            tx, ty = p.initial_translation
        else:
            # The right scanner as the mirror image of the left one: for the
            # thesis' mounting this is exactly the 225 deg of initial_yaw.
            lx, ly, lyaw = p.left_to_base
            mirror = geometry.invert(self.left_to_base) @ geometry.se2_to_matrix(lx, -ly, -lyaw)
            tx, ty = mirror[0, 3], mirror[1, 3]
        return geometry.se2_to_matrix(tx, ty, p.initial_yaw)

    def _near(self, points_sensor, sensor_to_base, radius):
        base = geometry.transform_points(sensor_to_base, points_sensor)
        r = np.hypot(base[:, 0], base[:, 1])
        return (r < radius) & (r > self.params.self_filter_radius)

    def alignment_points(self, points_sensor, sensor_to_left):
        """The points of one scanner (its frame) that take part in the alignment.

        The robot's own body and the room beyond the dock say nothing about the mounting.
        """
        return points_sensor[self._near(points_sensor, self.left_to_base @ sensor_to_left,
                                        self.params.calibration_radius)]

    def add_scans(self, left_scans, right_scans):
        """Feed one cycle's scans; True if the average restarted (the scene changed).

        The two scanners restart together: a pose is one robot pose for both.
        With ~poses > 1 the finished pose is kept (when averaged long enough)
        and fitted together with the next ones.
        """
        p = self.params
        moved = (self.left.changed(left_scans, p.scene_change, p.scene_change_share)
                 or self.right.changed(right_scans, p.scene_change, p.scene_change_share))
        if moved:
            if p.poses > 1 and min(self.left.scans, self.right.scans) >= p.min_pose_scans:
                # The first pose is the goal, whose reference is saved: never the one dropped.
                kept = self.previous_poses + [(self.left, self.right)]
                if len(kept) > p.poses - 1:
                    kept = kept[:1] + (kept[len(kept) - (p.poses - 2):] if p.poses > 2 else [])
                self.previous_poses = kept
            elif p.poses <= 1:
                self.previous_poses = []
            self.left, self.right = BeamAverager(), BeamAverager()
            if p.poses <= 1:
                self.last = None  # the robot moved: the old result says nothing any more
        self.left.add(left_scans)
        self.right.add(right_scans)
        return moved

    def all_poses(self):
        """(left, right) BeamAverager of every pose in use, the first (the goal) first."""
        return self.previous_poses + [(self.left, self.right)]

    def violations(self, right_to_left, left_points, right_points, pose=None):
        """Free-space violations both ways, the larger share."""
        p = self.params
        left, right = pose or (self.left, self.right)
        lg, rg = left.geometry, right.geometry
        right_in_left = geometry.transform_points(right_to_left, right_points)
        left_in_right = geometry.transform_points(geometry.invert(right_to_left), left_points)
        return max(free_space_violations(right_in_left, left.mean_ranges(), lg[0], lg[1], p.free_space_margin),
                   free_space_violations(left_in_right, right.mean_ranges(), rg[0], rg[1],
                                         p.free_space_margin))

    def hypotheses(self):
        return [self.initial_guess() @ geometry.se2_to_matrix(0.0, 0.0, d)
                for d in self.params.initial_yaw_hypotheses]

    def translation_offset(self, right_to_left):
        """[m] how far the right scanner sits from where the initial guess puts it.

        The scanners' positions are measured with a ruler; only the rotation is
        really unknown. The dock turned by 90 deg about its corner fits itself
        well and can respect free space, but it moves the right scanner by
        tens of centimetres.
        """
        return float(np.hypot(*(right_to_left[:2, 3] - self.initial_guess()[:2, 3])))

    def pose_clouds(self, pose, right_to_left):
        """PoseClouds of one pose: the alignment points and their line models."""
        p = self.params
        model = dict(max_gap=p.line_max_gap, tolerance=p.line_tolerance, min_points=p.line_min_points)
        left = self.alignment_points(pose[0].points(), np.eye(4))
        right = self.alignment_points(pose[1].points(), right_to_left)
        return PoseClouds(left, right, lines.line_pieces(left, **model), lines.line_pieces(right, **model))

    def refine(self, right_sel, left_sel, right_to_left):
        """The fine stage on one pose's alignment points (for callers holding the points) -> FineResult."""
        p = self.params
        model = dict(max_gap=p.line_max_gap, tolerance=p.line_tolerance, min_points=p.line_min_points)
        pose = PoseClouds(left_sel, right_sel, lines.line_pieces(left_sel, **model),
                          lines.line_pieces(right_sel, **model))
        return fine_alignment([pose], right_to_left, p.fine_correspondence_distances, p.fine_max_iterations,
                              p.noise_correlation_lags)

    def _fine(self, clouds, start):
        p = self.params
        try:
            return fine_alignment(clouds, start, p.fine_correspondence_distances, p.fine_max_iterations,
                                  p.noise_correlation_lags)
        except (ValueError, np.linalg.LinAlgError):
            return None

    def _candidates(self, clouds, current):
        """FineResult of every start: each initial guess and the last result, through the coarse stage."""
        left_sel, right_points = clouds[-1].left, current[1].points()
        starts = [(g, False) for g in self.hypotheses()]
        if self.last is not None:
            starts.append((self.last.right_to_left, True))
        out, tried = [], []
        for guess, warm in starts:
            right_sel = self.alignment_points(right_points, guess)
            try:
                coarse = self.coarse.align(right_sel, left_sel, guess, warm_start=warm).transform
            except ValueError:
                continue
            # The coarse stage's local normals bend at corners: its result is only a start, and
            # the guess itself (measured mounting, last result) is one too: on an 80 deg dock every
            # coarse result fell into an alias.
            for start in (coarse, guess) if (warm or guess is starts[0][0]) else (coarse,):
                if any(not self._distinct_transforms(start, t, 0.001, 0.0005) for t in tried):
                    continue  # the same start as one refined already
                tried.append(start)
                fine = self._fine(clouds, start)
                if fine is not None:
                    out.append(fine)
        return out

    @staticmethod
    def _distinct_transforms(a, b, xy, yaw):
        dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(a) @ b)
        return math.hypot(dx, dy) > xy or abs(dyaw) > yaw

    def _plausible(self, fine, clouds_points):
        p = self.params
        violations = max(self.violations(fine.right_to_left, l, r, pose)
                         for (l, r), pose in zip(clouds_points, self.all_poses()))
        return self.translation_offset(fine.right_to_left) <= p.max_translation_offset, violations

    def _perturbed(self, clouds, best):
        p = self.params
        dxy, dyaw = p.ambiguity_offset_xy, p.ambiguity_offset_yaw
        out = []
        for offset in ((dxy, 0, 0), (-dxy, 0, 0), (0, dxy, 0), (0, -dxy, 0), (0, 0, dyaw), (0, 0, -dyaw)):
            fine = self._fine(clouds, geometry.se2_to_matrix(*offset) @ best.right_to_left)
            if fine is not None:
                out.append(fine)
        return out

    @classmethod
    def _distinct(cls, a, b, sigma, min_distance):
        """Two minima, not one: farther apart than min_distance [m] (or its yaw at a 0.3 m lever arm) and 3 sigma."""
        return cls._distinct_transforms(a.right_to_left, b.right_to_left,
                                        max(min_distance, 3.0 * math.hypot(sigma[0], sigma[1])),
                                        max(min_distance / 0.3, 3.0 * sigma[2]))

    def cycle(self):
        """One calibration cycle on the scans averaged so far."""
        p = self.params
        number = len(self.history) + 1
        left_points, right_points = self.left.points(), self.right.points()
        left_dock = int(self._near(left_points, self.left_to_base, p.reference_radius).sum())
        poses = self.all_poses()
        pose_scans = tuple(int(l.scans) for l, _ in poses)

        def refuse(reason):
            result = CycleResult(number, np.eye(4), math.inf, math.inf, 0, math.nan, sum(pose_scans),
                                 None, None, False, reason, poses=len(poses), pose_scans=pose_scans)
            self.history.append(result)
            return result

        if left_dock < p.min_dock_points:
            return refuse('laser_left sees %d points within %.2f m of the robot (need %d): '
                          'is the robot standing in front of the dock?'
                          % (left_dock, p.reference_radius, p.min_dock_points))
        if len(right_points) < p.min_dock_points:
            return refuse('laser_right has %d valid points (need %d)' % (len(right_points), p.min_dock_points))

        # One point set per pose for every candidate, so that their costs compare.
        clouds = [self.pose_clouds(pose, self.initial_guess()) for pose in poses]
        clouds_points = [(c.left, c.right) for c in clouds]
        if any(len(c.left) < 3 or len(c.right) < 3 for c in clouds):
            return refuse('alignment impossible: too few points near the robot')
        candidates = self._candidates(clouds, poses[-1])
        if not candidates:
            return refuse('alignment impossible: too few points near the robot')
        judged = []
        for fine in candidates:
            plausible, violations = self._plausible(fine, clouds_points)
            judged.append((fine, plausible, violations))

        def key(item):
            fine, plausible, violations = item
            return (not plausible, violations > p.max_free_space_violations, fine.cost)

        best, plausible, violations = min(judged, key=key)
        # Is there another minimum near the winner that fits about as well?
        perturbed = self._perturbed(clouds, best)
        rival = None
        for fine in perturbed + [c for c, ok, v in judged if ok and v <= p.max_free_space_violations]:
            if fine.cost < best.cost and not self._distinct(fine, best, best.sigma, p.ambiguity_distance):
                continue
            if self._distinct(fine, best, best.sigma, p.ambiguity_distance):
                if fine.cost < best.cost:
                    # A start off the winner found a better fit: take it, and the old one is the rival.
                    ok, v = self._plausible(fine, clouds_points)
                    if ok and v <= p.max_free_space_violations:
                        rival, best, plausible, violations = best, fine, ok, v
                        continue
                if fine.cost <= p.ambiguity_cost_ratio * best.cost and (
                        rival is None or fine.cost < rival.cost):
                    rival = fine
        if rival is not None and (rival.cost > p.ambiguity_cost_ratio * best.cost
                                  or not self._distinct(rival, best, best.sigma, p.ambiguity_distance)):
            rival = None

        right_to_left = best.right_to_left
        right_sel = self.alignment_points(right_points, right_to_left)
        dist = nearest_distances(geometry.transform_points(right_to_left, right_sel), clouds[-1].left)
        overlap = dist < p.overlap_distance
        overlap_points = int(overlap.sum())
        rms = float(np.sqrt(np.mean(dist[overlap] ** 2))) if overlap_points else math.inf
        right_to_base = self.left_to_base @ right_to_left
        right_dock = int(self._near(right_points, right_to_base, p.reference_radius).sum())
        offset = self.translation_offset(right_to_left)
        sigma = best.sigma
        weak_sigma, weak_dir = best.weakest()
        weak_deg = math.degrees(math.atan2(weak_dir[1], weak_dir[0]) + p.left_to_base[2])
        weak_deg = (weak_deg + 90.0) % 180.0 - 90.0   # a direction, not a heading

        change_xy = change_yaw = None
        if self.last is not None:
            dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(self.last.right_to_left) @ right_to_left)
            change_xy, change_yaw = math.hypot(dx, dy), abs(dyaw)

        advice = ('turn the robot in place a few degrees between batches (~poses > 1), add a feature '
                  'with an edge across that direction (a batten), or calibrate longer (~cycles)')
        reason = 'ok'
        if right_dock < p.min_dock_points:
            reason = ('laser_right sees %d points within %.2f m of the robot (need %d): '
                      'the dock must be in view of both scanners' % (right_dock, p.reference_radius,
                                                                    p.min_dock_points))
        elif offset > p.max_translation_offset:
            reason = ('the alignment puts laser_right %.0f mm from where the mounting puts it (limit %.0f mm): '
                      'it is wrong, or ~initial_translation / ~left_to_base are '
                      % (offset * 1e3, p.max_translation_offset * 1e3))
            reason += 'wrong' if len(p.initial_translation) == 2 else 'not mirror images (set ~initial_translation)'
        elif violations > p.max_free_space_violations:
            reason = ('%.0f %% of the points lie where the other scanner sees empty space: the alignment '
                      'is wrong (started too far from the true mounting? check ~initial_yaw and '
                      '~left_to_base)' % (100.0 * violations))
        elif overlap_points < p.min_overlap_points:
            reason = ('only %d right points overlap the left cloud within %.0f mm (need %d): '
                      'the scanners do not see the same part of the dock'
                      % (overlap_points, p.overlap_distance * 1e3, p.min_overlap_points))
        elif rms > p.max_rms:
            reason = 'overlap RMS %.1f mm is above ~max_rms %.1f mm' % (rms * 1e3, p.max_rms * 1e3)
        elif rival is not None:
            dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(best.right_to_left) @ rival.right_to_left)
            reason = ('ambiguous: another alignment %.1f mm / %.3f deg away fits almost as well (cost ratio '
                      '%.2f, limit ~ambiguity_cost_ratio %.2f): the scene does not pin the mounting down; '
                      % (math.hypot(dx, dy) * 1e3, math.degrees(abs(dyaw)), rival.cost / best.cost,
                         p.ambiguity_cost_ratio)) + advice
        elif weak_sigma > p.max_sigma_xy:
            reason = ('uncertain: the translation along %.0f deg in base_footprint (0 = forward) has a 1-sigma '
                      'of %.2f mm (limit ~max_sigma_xy %.2f mm): the scene constrains that direction too '
                      'little; ' % (weak_deg, weak_sigma * 1e3, p.max_sigma_xy * 1e3)) + advice
        elif sigma[2] > p.max_sigma_yaw:
            reason = ('uncertain: the yaw has a 1-sigma of %.4f deg (limit ~max_sigma_yaw %.4f deg): '
                      'the overlap of the two scanners is too small for this noise; '
                      % (math.degrees(sigma[2]), math.degrees(p.max_sigma_yaw))) + advice
        elif change_xy is None:
            reason = 'first cycle: waiting for a second one that agrees'
        elif change_xy > p.max_cycle_change_xy or change_yaw > p.max_cycle_change_yaw:
            reason = ('not settled: moved %.2f mm / %.3f deg since the last cycle (limits %.1f mm / %.2f deg)'
                      % (change_xy * 1e3, math.degrees(change_yaw), p.max_cycle_change_xy * 1e3,
                         math.degrees(p.max_cycle_change_yaw)))
        accepted = reason == 'ok'
        cycle = CycleResult(number, right_to_left, best.residual_rms ** 2, rms, overlap_points, violations,
                            sum(pose_scans), change_xy, change_yaw, accepted, reason,
                            covariance=best.covariance, weak_direction=(weak_sigma, weak_deg),
                            poses=len(poses), pose_scans=pose_scans, residual_rms=best.residual_rms,
                            pairs=best.pairs, candidates=len(candidates) + len(perturbed),
                            inflation=best.inflation)
        if accepted:
            first_left, first_right = poses[0]
            cycle.reference = self.reference(first_left.points(),
                                             geometry.transform_points(right_to_left, first_right.points()))
        # A refused cycle still seeds the next one unless it is plainly wrong.
        if (violations <= p.max_free_space_violations and overlap_points >= p.min_overlap_points
                and offset <= p.max_translation_offset):
            self.last = cycle
        self.history.append(cycle)
        return cycle

    def reference(self, left_points, right_in_left):
        """Merged cloud in base_footprint within the reference radius, robot itself removed."""
        merged = np.vstack((left_points, right_in_left))
        base = geometry.transform_points(self.left_to_base, merged)
        r = np.hypot(base[:, 0], base[:, 1])
        return base[(r < self.params.reference_radius) & (r > self.params.self_filter_radius)]


def target_sigma(params):
    """(xy [m], yaw [rad]) 1-sigma the default length averages down to (never above the refusal limits)."""
    return min(params.target_sigma_xy, params.max_sigma_xy), min(params.target_sigma_yaw, params.max_sigma_yaw)


def at_target(result, params):
    """True when a cycle's 1-sigma (weakest translation and yaw) is at the default length's target."""
    if result.covariance is None or result.weak_direction is None:
        return False
    xy, yaw = target_sigma(params)
    return result.weak_direction[0] <= xy and result.sigma[2] <= yaw


def scans_to_target(result, params):
    """[scan pairs] the average would need for its 1-sigma to reach the target, or inf.

    The scene is static and the noise averages away, so the 1-sigma falls as
    1 / sqrt(scans averaged): the ratio squared of each 1-sigma to its target,
    times the scans so far. Optimistic when something does not average away
    (the covariance's model-error term then holds it up): it is used only to
    give up early on a target plainly out of reach.
    """
    if result.covariance is None or result.weak_direction is None or not result.scans:
        return math.inf
    xy, yaw = target_sigma(params)
    ratio = max((result.weak_direction[0] / xy) ** 2, (result.sigma[2] / yaw) ** 2)
    return result.scans * ratio if math.isfinite(ratio) else math.inf


# The outlook needs a few cycles: the 1-sigma of the first ones scatters.
OUTLOOK_CYCLES = 3
# Give up early only when the outlook is this far beyond the limit (it is a forecast).
OUTLOOK_MARGIN = 1.5


def stopping_decision(history, cycles_run, max_cycles, scans_per_cycle, params):
    """The default length after a cycle: ('save' | 'refuse' | 'continue', reason).

    Calibrate until the uncertainty is good enough: save the first accepted
    cycle whose 1-sigma is at the target (~target_sigma_xy, ~target_sigma_yaw,
    chosen so that 4 sigma is the issue's 0.05 deg and ten calibrations agree
    within it); refuse after `max_cycles`, or as soon as the 1-sigma's
    1/sqrt(time) outlook cannot reach the target within them, or when
    ~target_patience cycles at the target were all refused (ambiguous,
    free space, ...: more scans do not change the scene). `history`: the
    Calibrator's CycleResults, the last one just run; `cycles_run`: cycles of
    scans averaged so far (the node runs Calibrator.cycle on each).
    """
    p = params
    result = history[-1]
    run = cycles_run
    xy, yaw = target_sigma(p)
    if result.accepted and at_target(result, p):
        return 'save', 'ok'
    advice = ('turn the robot in place a few degrees between batches (~poses > 1), add a feature with an '
              'edge across the weak direction (a batten), or allow more time (~max_cycles)')

    def short_of_target(r):
        sx = r.weak_direction[0] if r.weak_direction else math.inf
        return ('1-sigma %.2f mm (weakest translation) / %.4f deg (yaw) against the target %.2f mm / %.4f deg'
                % (sx * 1e3, math.degrees(r.sigma[2]), xy * 1e3, math.degrees(yaw)))

    stuck = history[-p.target_patience:]
    if len(stuck) == p.target_patience and all(
            not c.accepted and at_target(c, p) and not c.reason.startswith(('not settled', 'first cycle'))
            for c in stuck):
        return 'refuse', ('%d cycles at the target 1-sigma were refused: %s' % (len(stuck), result.reason))
    if run >= max_cycles:
        if result.accepted or result.reason.startswith('uncertain'):
            why = 'the target precision was not reached: ' + short_of_target(result) + '; ' + advice
        else:
            why = result.reason
        return 'refuse', 'after %d cycles (%d scan pairs): %s' % (run, result.scans, why)
    needed = scans_to_target(result, p)
    if run >= OUTLOOK_CYCLES and math.isfinite(needed):
        cycles_needed = run + (needed - result.scans) / float(scans_per_cycle)
        if cycles_needed > OUTLOOK_MARGIN * max_cycles:
            return 'refuse', ('out of reach: the %s after %d scan pairs falls as 1/sqrt(time) and would reach the '
                              'target only after ~%.0f cycles, beyond ~max_cycles %d: the scanners are noisier '
                              'or overlap less than the target allows; %s'
                              % (short_of_target(result), result.scans, cycles_needed, max_cycles, advice))
    return 'continue', ''


class DefaultLength:
    """The default length offline (the simulator, a recording), one cycle of scans at a time.

    The node does the same from its callbacks: Calibrator.cycle on every
    cycle, then stopping_decision. `skip_forecast` (benchmarks):
    Calibrator.cycle is not run on the cycles before the first outlook
    (OUTLOOK_CYCLES) nor on those the outlook puts above the target: they
    are refused as uncertain and the default length goes on either way. Only
    the last judged cycle is then the node's "previous cycle".
    """

    def __init__(self, calibrator, max_cycles, scans_per_cycle, skip_forecast=False):
        self.calibrator, self.max_cycles, self.scans_per_cycle = calibrator, max_cycles, scans_per_cycle
        self.skip_forecast = skip_forecast
        self.judge_at = OUTLOOK_CYCLES if skip_forecast else 1
        self.number = 0
        self.outcome = None   # (decision, reason, cycles run, saved CycleResult or None) once decided

    def add(self, left_scans, right_scans):
        """Feed one cycle's scans; returns self.outcome (None while the calibration goes on)."""
        if self.outcome is not None:
            return self.outcome
        self.number += 1
        calibrator, number = self.calibrator, self.number
        calibrator.add_scans(left_scans, right_scans)
        if number < self.judge_at and number < self.max_cycles:
            return None
        calibrator.cycle()
        decision, reason = stopping_decision(calibrator.history, number, self.max_cycles, self.scans_per_cycle,
                                             calibrator.params)
        if decision != 'continue':
            self.outcome = (decision, reason, number, calibrator.history[-1] if decision == 'save' else None)
            return self.outcome
        needed = scans_to_target(calibrator.history[-1], calibrator.params)
        self.judge_at = number + 1
        if self.skip_forecast and math.isfinite(needed):
            ahead = (needed - calibrator.history[-1].scans) / float(self.scans_per_cycle)
            self.judge_at = min(self.max_cycles, max(number + 1, number + int(math.ceil(ahead)) - 1))
        return None


def calibrate_to_target(calibrator, next_batch, max_cycles, scans_per_cycle, skip_forecast=False):
    """DefaultLength fed by `next_batch(cycle)` -> (left scans, right scans) of cycle 1, 2, ...

    Returns (decision, reason, cycles run, saved CycleResult or None).
    """
    run = DefaultLength(calibrator, max_cycles, scans_per_cycle, skip_forecast)
    for number in range(1, max_cycles + 1):
        outcome = run.add(*next_batch(number))
        if outcome is not None:
            return outcome
    return 'refuse', 'no cycle ran', max_cycles, None


def _utc(seconds):
    return datetime.datetime.fromtimestamp(float(seconds), datetime.timezone.utc).isoformat(timespec='seconds')


def report(history, params, started, finished, transform_file=None, reference_file=None, saved=None,
           refusal=None):
    """The calibration report (a dict for YAML): the saved (or last) result, its uncertainty and how it was got.

    `history`: the Calibrator's CycleResults; `saved`: the CycleResult that was
    written (None when none was); `started`, `finished`: [s] wall or ROS time;
    `refusal`: why the run ended without saving (stopping_decision), when it
    is more than the last cycle's reason.
    """
    last = history[-1] if history else None
    shown = saved or last
    out = {
        'result': 'saved' if saved is not None else 'refused',
        'reason': 'ok' if saved is not None else (refusal or (last.reason if last else 'no cycle ran')),
        'time': {'started_utc': _utc(started), 'finished_utc': _utc(finished),
                 'duration_s': round(float(finished - started), 3)},
        'files': {'transform': transform_file, 'reference': reference_file},
        'cycles': {'run': len(history), 'accepted': sum(c.accepted for c in history),
                   'reported_cycle': shown.cycle if shown else None,
                   'log': [c.describe() for c in history[-20:]]},
        'mode': {'poses': int(params.poses), 'left_to_base': [float(v) for v in params.left_to_base]},
    }
    if shown is None or shown.covariance is None:
        return out
    x, y, yaw = geometry.matrix_to_se2(shown.right_to_left)
    sx, sy, syaw = (float(v) for v in shown.sigma)
    weak_sigma, weak_deg = shown.weak_direction
    out.update({
        'transform': {'frame': 'laser_right -> laser_left', 'x_m': float(x), 'y_m': float(y),
                      'yaw_rad': float(yaw), 'yaw_deg': float(math.degrees(yaw) % 360.0),
                      'matrix': [[float(v) for v in row] for row in shown.right_to_left]},
        'uncertainty': {
            'sigma_x_m': sx, 'sigma_y_m': sy, 'sigma_yaw_rad': syaw, 'sigma_yaw_deg': math.degrees(syaw),
            'two_sigma': {'x_mm': 2e3 * sx, 'y_mm': 2e3 * sy, 'yaw_deg': 2.0 * math.degrees(syaw)},
            'covariance': {'order': 'x [m], y [m], yaw [rad] of laser_right in laser_left',
                           'matrix': [[float(v) for v in row] for row in shown.covariance]},
            'weakest_translation': {'sigma_m': float(weak_sigma),
                                    'direction_deg_in_base_footprint': float(weak_deg)},
            'limits': {'max_sigma_xy_m': float(params.max_sigma_xy), 'max_sigma_yaw_rad': float(params.max_sigma_yaw)},
            'targets': dict(zip(('sigma_xy_m', 'sigma_yaw_rad'), (float(v) for v in target_sigma(params)))),
            'inflation': {k: float(v) for k, v in (shown.inflation or {}).items()}},
        'residuals': {'point_to_line_rms_m': float(shown.residual_rms), 'pairs': int(shown.pairs),
                      'overlap_rms_m': float(shown.rms)},
        'overlap': {'points': int(shown.overlap_points), 'distance_m': float(params.overlap_distance)},
        'free_space_violations': {'share': float(shown.free_space_violations),
                                  'limit': float(params.max_free_space_violations)},
        'poses_used': {'count': int(shown.poses), 'scans_per_pose': [int(s) for s in shown.pose_scans]},
        'candidates_refined': int(shown.candidates),
    })
    return out


def report_text(data):
    """A few lines for the operator from a report dict."""
    lines = ['calibration %s%s' % (data['result'], '' if data['result'] == 'saved' else ': ' + data['reason'])]
    if 'transform' in data:
        t, u = data['transform'], data['uncertainty']
        lines.append('right -> left: x %.4f m, y %.4f m, yaw %.3f deg; 2-sigma: x %.2f mm, y %.2f mm, yaw %.4f deg'
                     % (t['x_m'], t['y_m'], t['yaw_deg'], u['two_sigma']['x_mm'], u['two_sigma']['y_mm'],
                        u['two_sigma']['yaw_deg']))
        lines.append('weakest translation: 1-sigma %.2f mm along %.0f deg in base_footprint; residual RMS %.2f mm '
                     'over %d pairs; %d overlapping points; %.1f %% free-space violations; %d pose(s) %s; '
                     '%d cycles in %.0f s'
                     % (u['weakest_translation']['sigma_m'] * 1e3,
                        u['weakest_translation']['direction_deg_in_base_footprint'],
                        data['residuals']['point_to_line_rms_m'] * 1e3, data['residuals']['pairs'],
                        data['overlap']['points'], 100.0 * data['free_space_violations']['share'],
                        data['poses_used']['count'], data['poses_used']['scans_per_pose'], data['cycles']['run'],
                        data['time']['duration_s']))
    return '\n'.join(lines)

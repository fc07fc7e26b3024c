"""Joint calibration of N scanners: every mounting in base_footprint from the pairwise overlaps, at once.

The industrial robot carries four scanners at its corners; neighbouring
ones overlap on the robot's sides, opposite corners on a quadrant. Every
ordered pair (a, b) of scanners gives point-to-line pairs: a's averaged
points, moved into b's frame by the two mountings, onto b's line model
(laser_node.lines, the model fit.py aligns onto), r = (R_b n) . (R_a p + t_a
- R_b m - t_b) in base_footprint. The residuals of every pair of every pose
are stacked into one problem on one (x, y, yaw) per scanner and handed to
scipy.optimize.least_squares with a robust loss (soft_l1 whose scale
follows the residuals' robust spread, the part fit._trimmed's hard cut
plays in the two-scanner fit), correspondences found again between solves
in windows that shrink (~fine_correspondence_distances). Solved at once,
the chain of relative mountings closes by construction; the pairwise fits
(each pair alone) are what can disagree, so the loop closure reported is
theirs (loop_closure).

The gauge. Overlaps fix the scanners relative to each other, never to
base_footprint, which no scanner sees: one scanner (the first of the
list, `gauge`) is held at its measured mounting, as laser_left is held at
~left_to_base in the two-scanner calibration, and the others' mountings
are solved relative to it. Its covariance is zero: it is as measured.
The others are tied to their measured mountings by a weak prior
(~max_translation_offset, 0.35 rad), which holds what the scene leaves
free and gives it a 1-sigma the uncertainty checks refuse.

Several poses (the robot turned in place between static batches,
~poses > 1) are pairs of the same mountings seen from another robot pose:
each pose's pairs join the one problem, so a scanner one pose leaves weak
(a wall along one direction only) is fixed by another.

Uncertainty (JointFit.covariance): the two-scanner fit's first-order
propagation of every point's noise (fit._gradient_noise and its terms, see
_covariance), on the 3 (N - 1) free parameters at once, so each scanner's
3x3 block counts what its neighbours' noise does to it. Each point counts its
own noise (point_noise: its averaged beam's scatter, across its surface by
the angle of incidence), as a hall's head-on and grazing walls differ by
several times. Checked against the error: in the hall (four S300s, three
poses, 100 scans each, 11 seeds, every cycle) error / 1-sigma has an RMS of
~1.0 and 2-sigma covers ~96 % of the x, y and yaw errors. The largest seen,
3.6 (seed 16, laser_rear_right's y: 0.42 mm against 0.12 mm), is a tail draw
of the noise: the same run without noise is within microns, and the same
robot under five other draws of the noise is off by 0.03-0.16 mm in y. No ROS: numpy,
scipy and laser_node.lines.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from laser_node import files, geometry, lines
from laser_node.calibration.averaging import BeamAverager, ScanSetAverage
from laser_node.calibration.calibrator import Calibrator
from laser_node.calibration.checks import (RESULT_CHECKS, SCENE_CHECKS, WEAK_SCENE_ADVICE, ResultEvidence,
                                           SceneEvidence, first_refusal)
from laser_node.calibration.correspondence import BearingIndex, free_space_violations
from laser_node.calibration.fit import (_gradient_noise, _line_noise, _noise_correlation, _perp,
                                        _predicted_pair_variance, weakest_translation)
from laser_node.calibration.reference import near_robot


def _rotate(c, s, v):
    """Each row of v turned by its own angle (cos c, sin s)."""
    return np.column_stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]))


@dataclass
class ScannerCloud:
    """One scanner's averaged alignment points at one pose (its frame) and the line model they make."""
    points: np.ndarray        # (N, 2) [m] in the scanner's frame, in beam order
    model: tuple              # lines.line_pieces of `points`: (points on their lines, normals, Pieces)
    angle_increment: float    # [rad] between the scanner's beams
    index: Optional[BearingIndex] = None
    range_variances: Optional[np.ndarray] = None  # (N,) [m^2] of each point's averaged range (None: unknown)

    def __post_init__(self):
        if self.index is None:
            self.index = BearingIndex(self.model[0])


def mean_range_variances(averager):
    """[m^2] the variance of each averaged beam's mean range (its scatter over the scans / their count), in
    the order of averager.points()."""
    variances = averager.mean_variances()
    return variances[np.isfinite(averager.mean_ranges())]


def point_noise(cloud):
    """[m^2] (N,) each point's noise variance along its line's normal (along the beam where it is on no line).

    A range error moves a point along its beam, which crosses its surface at
    the angle of incidence: a wall seen head-on takes the range noise whole
    across it, one seen at a grazing angle a fraction cos^2 of it. With the
    averaged beams' own scatter (`range_variances`) each point counts its
    own noise: one variance for all the points of a scanner (the robust spread
    about its lines, which the many grazing walls of a hall hold down) makes
    the head-on surfaces that fix a direction look several times quieter than
    they are. Without it, that one variance (_line_noise) for every point.
    """
    if cloud.range_variances is None:
        return np.full(len(cloud.points), _line_noise(cloud.points, cloud.model))
    normals = cloud.model[1]
    ranges = np.maximum(np.hypot(cloud.points[:, 0], cloud.points[:, 1]), 1e-9)
    cosine = np.abs(np.sum(normals * cloud.points, axis=1)) / ranges
    cosine[np.all(normals == 0.0, axis=1)] = 1.0
    return cloud.range_variances * cosine ** 2


def _line_means(values, pieces):
    """Each point's line's mean of `values` (the point's own value where it is on no line)."""
    out = np.array(values, dtype=float)
    on = pieces.line >= 0
    if on.any():
        lines_count = np.bincount(pieces.line[on])
        means = np.bincount(pieces.line[on], weights=values[on]) / np.maximum(lines_count, 1)
        out[on] = means[pieces.line[on]]
    return out


def range_gaps(points, angle_increment, max_gap, beams):
    """[m] per neighbouring pair of points, the gap beyond which the line model cuts the chain.

    Neighbouring beams land r * angle_increment apart on a surface facing the
    scanner, farther on an oblique one: a wall 10 m away is a chain of
    points ~9 cm apart, which a fixed 3 cm gap would cut into single points.
    The gap is ~line_max_gap or `beams` beam spacings at the pair's range,
    whichever is larger.
    """
    r = np.hypot(points[:, 0], points[:, 1])
    near = np.minimum(r[:-1], r[1:]) if len(r) > 1 else np.zeros(0)
    return np.maximum(max_gap, beams * near * angle_increment)


@dataclass
class PairBlock:
    """The point-to-line pairs of one ordered pair of scanners at one pose, at fixed correspondences."""
    pose: int
    source: int               # scanner index of the points
    target: int               # scanner index of the line model
    points: np.ndarray        # (k, 2) source points, source frame
    model: np.ndarray         # (k, 2) target model points, target frame
    normals: np.ndarray       # (k, 2) target normals, target frame
    source_index: np.ndarray  # (k,) point indices in the source cloud
    target_line: np.ndarray   # (k,) target line ids (lines.Pieces.line)
    target_index: np.ndarray  # (k,) point indices in the target cloud (its model points)


def find_pairs(clouds, mountings, window):
    """[PairBlock] of every ordered pair of scanners at every pose: source points within `window` [m]
    of a target line, `clouds`: per pose, a ScannerCloud per scanner.

    A source point is paired with the nearest target model point on a line
    within `window` or, farther from the target scanner, within 1.5 of its
    beam spacings there (model points on a wall 10 m away are ~9 cm apart, a
    point between two of them is still on the line), and kept when its
    distance to that line is within `window`.
    """
    blocks = []
    for pose, scanners in enumerate(clouds):
        for a, source in enumerate(scanners):
            for b, target in enumerate(scanners):
                if a == b or source is None or target is None or not len(source.points):
                    continue
                to_b = geometry.invert(geometry.se2_to_matrix(*mountings[b])) @ geometry.se2_to_matrix(
                    *mountings[a])
                moved = geometry.transform_points(to_b, source.points)
                reach = np.maximum(window, 1.5 * np.hypot(moved[:, 0], moved[:, 1]) * target.angle_increment)
                d, k = target.index.query(moved, reach)
                normals = target.model[1][k]
                ok = np.isfinite(d) & np.any(normals != 0.0, axis=1)
                ok &= np.abs(np.sum(normals * (moved - target.model[0][k]), axis=1)) <= window
                if ok.sum() == 0:
                    continue
                blocks.append(PairBlock(pose, a, b, source.points[ok], target.model[0][k[ok]], normals[ok],
                                        np.flatnonzero(ok), target.model[2].line[k[ok]], k[ok]))
    return blocks


class _Stack:
    """Every block's pairs as one residual vector on the free scanners' (x, y, yaw)."""

    def __init__(self, blocks, gauge, count, present):
        self.free = [s for s in sorted(present) if s != gauge]
        self.column = {s: 3 * i for i, s in enumerate(self.free)}
        self.p = np.vstack([b.points for b in blocks])
        self.m = np.vstack([b.model for b in blocks])
        self.n = np.vstack([b.normals for b in blocks])
        self.a = np.concatenate([np.full(len(b.points), b.source) for b in blocks])
        self.b = np.concatenate([np.full(len(b.points), b.target) for b in blocks])
        self.count = count

    def mountings(self, x, fixed):
        out = np.array(fixed, dtype=float)
        for s in self.free:
            out[s] = x[self.column[s]:self.column[s] + 3]
        return out

    def residuals(self, mountings):
        """(r [m], target normals, source points and target model points turned into base_footprint, and
        source point - target model point there), one row per pair."""
        ma, mb = mountings[self.a], mountings[self.b]
        ca, sa = np.cos(ma[:, 2]), np.sin(ma[:, 2])
        cb, sb = np.cos(mb[:, 2]), np.sin(mb[:, 2])
        p_rot = _rotate(ca, sa, self.p)
        n_rot = _rotate(cb, sb, self.n)
        m_rot = _rotate(cb, sb, self.m)
        diff = p_rot + ma[:, :2] - m_rot - mb[:, :2]
        return np.sum(n_rot * diff, axis=1), n_rot, p_rot, m_rot, diff

    def jacobian(self, mountings):
        _, n_rot, p_rot, m_rot, diff = self.residuals(mountings)
        jac = np.zeros((len(self.p), 3 * len(self.free)))
        rows = np.arange(len(self.p))
        d_source = np.column_stack((n_rot, np.sum(n_rot * _perp(p_rot), axis=1)))
        d_target = np.column_stack((-n_rot, np.sum(_perp(n_rot) * diff, axis=1)
                                    - np.sum(n_rot * _perp(m_rot), axis=1)))
        for s in self.free:
            c = self.column[s]
            on = self.a == s
            jac[rows[on, None], c + np.arange(3)] += d_source[on]
            on = self.b == s
            jac[rows[on, None], c + np.arange(3)] += d_target[on]
        return jac


def robust_scale(residuals):
    """[m] the soft_l1 loss's scale: 3 robust sigma (1.4826 x the median absolute residual), at least 10 um."""
    return max(3.0 * 1.4826 * float(np.median(np.abs(residuals))), 1e-5) if len(residuals) else 1e-3


def _soft_l1_weights(r, scale):
    """The soft_l1 loss's iteratively-reweighted-least-squares weights rho'(z), z = (r / scale)^2."""
    return 1.0 / np.sqrt(1.0 + (r / scale) ** 2)


@dataclass
class JointFit:
    """The joint solve's result: one (x, y, yaw) per scanner in base_footprint."""
    mountings: np.ndarray              # (S, 3) [m, m, rad]
    covariance: np.ndarray             # (S, 3, 3) of each mounting; the gauge's is zero
    cost: float                        # [m^2] sum of min(r^2, window^2) over every point, all pairs
    residual_rms: float                # [m] RMS of the pairs in the last window
    pairs: Dict[Tuple[int, int], int]  # (source, target) -> pairs in the last window, all poses
    residuals: Dict[Tuple[int, int], np.ndarray] = field(default_factory=dict)  # [m] of those pairs
    converged: bool = False
    inflation: Optional[dict] = None   # factors (>= 1) the covariance was scaled by (_covariance)

    def sigma(self, scanner):
        """[m, m, rad] 1-sigma of one scanner's mounting."""
        return np.sqrt(np.maximum(np.diag(self.covariance[scanner]), 0.0))

    def weakest(self, scanner):
        """(1-sigma [m], unit direction in base_footprint) of the scanner's least constrained translation."""
        values, vectors = np.linalg.eigh(self.covariance[scanner][:2, :2])
        return math.sqrt(max(values[-1], 0.0)), vectors[:, -1]


def joint_alignment(clouds, mountings, gauge, windows, max_iterations, names=None, correlation_lags=8,
                    prior=None):
    """The joint solve from `mountings` ((S, 3) start, the gauge's held) -> JointFit.

    `clouds`: per pose, a ScannerCloud per scanner (None: not in view at that
    pose). Per window, correspondences are found at the current mountings and
    least_squares solves at fixed correspondences, until a solve moves no
    scanner by more than 1 um / 1 urad or `max_iterations` solves.
    `prior`: ((S, 3) measured mountings, (sigma_xy m, sigma_yaw rad)) or None:
    each free scanner tied to its measured mounting with that 1-sigma, so a
    direction the scene leaves free stays where it was measured and its
    1-sigma is the prior's (the uncertainty checks refuse it, naming it)
    instead of drifting where nothing holds it; where the scene fixes the
    mounting to a fraction of a millimetre a 10 cm prior moves it by
    nanometres.
    Raises ValueError when the pairs cannot fix every free scanner (`names`:
    the scanners' names for its message).
    """
    # scipy is imported by the joint solve alone: the two-scanner nodes start without it
    from scipy.optimize import least_squares
    fixed = np.array(mountings, dtype=float)
    count = len(fixed)
    present = {k for pose in clouds for k, cloud in enumerate(pose) if cloud is not None}
    current = fixed.copy()
    converged = False
    for window in windows:
        converged = False
        for _ in range(max_iterations):
            blocks = find_pairs(clouds, current, window)
            stack = _Stack(blocks, gauge, count, present) if blocks else None
            _require_constrained(stack, blocks, window, names)
            x0 = np.concatenate([current[s] for s in stack.free])
            scale = robust_scale(stack.residuals(current)[0])
            centre, k = _prior_rows(stack, prior, scale / 3.0)

            def residuals(x):
                return np.concatenate((stack.residuals(stack.mountings(x, fixed))[0], k * (x - centre)))

            def jacobian(x):
                return np.vstack((stack.jacobian(stack.mountings(x, fixed)), np.diag(k)))

            solved = least_squares(residuals, x0, jac=jacobian, loss='soft_l1', f_scale=scale, method='trf',
                                   x_scale='jac', xtol=1e-10, ftol=1e-10, max_nfev=50)
            step = solved.x - x0
            current = stack.mountings(solved.x, fixed)
            if (np.max(np.hypot(step[0::3], step[1::3])) < 1e-6 and np.max(np.abs(step[2::3])) < 1e-6):
                converged = True
                break
    window = windows[-1]
    blocks = find_pairs(clouds, current, window)
    stack = _Stack(blocks, gauge, count, present) if blocks else None
    _require_constrained(stack, blocks, window, names)
    sigma = robust_scale(stack.residuals(current)[0]) / 3.0
    covariance, inflation = _covariance(stack, blocks, current, count, clouds, correlation_lags,
                                        _prior_rows(stack, prior, sigma)[1], sigma)
    r = stack.residuals(current)[0]
    pairs, residuals, cost, offset = {}, {}, 0.0, 0
    for block in blocks:
        part = r[offset:offset + len(block.points)]
        offset += len(block.points)
        key = (block.source, block.target)
        pairs[key] = pairs.get(key, 0) + len(part)
        residuals[key] = np.concatenate((residuals.get(key, np.zeros(0)), part))
        cost += float(np.sum(np.minimum(part ** 2, window ** 2)))
    for pose in clouds:
        for a, cloud in enumerate(pose):
            if cloud is not None:
                cost += window ** 2 * len(cloud.points) * (count - 1)
    cost -= window ** 2 * len(r)
    return JointFit(current, covariance, cost, float(np.sqrt(np.mean(r ** 2))), pairs, residuals, converged,
                    inflation)


def _require_constrained(stack, blocks, window, names):
    """ValueError naming the scanner the pairs within `window` leave free."""
    if stack is None:
        raise ValueError('no point-to-line pairs within %.0f mm between any two scanners' % (window * 1e3))
    for s in stack.free:
        involved = sum(len(b.points) for b in blocks if s in (b.source, b.target))
        if involved < 3:
            raise ValueError('%s has %d point-to-line pairs within %.0f mm of the other scanners (need 3)'
                             % (names[s] if names else 'scanner %d' % s, involved, window * 1e3))


def _prior_rows(stack, prior, sigma):
    """(centre, weight) of the prior's residual rows k (x - centre) on the free parameters: k = sigma / the
    prior's 1-sigma, so a row weighs as a pair of noise `sigma` [m] would; no prior: weights 0."""
    width = 3 * len(stack.free)
    if prior is None:
        return np.zeros(width), np.zeros(width)
    centres, (sigma_xy, sigma_yaw) = prior
    centre = np.concatenate([np.asarray(centres[s], dtype=float) for s in stack.free])
    return centre, np.tile([sigma / sigma_xy, sigma / sigma_xy, sigma / sigma_yaw], len(stack.free))


def _covariance(stack, blocks, mountings, count, clouds, lags, prior_weights, sigma):
    """((S, 3, 3) covariance per scanner, inflation dict) by first-order propagation of every point's noise.

    fit._covariance's propagation on the stacked problem: the estimate solves
    sum w J^T r = 0 (w: the soft_l1 weights at the result); each point's
    noise (point_noise: its averaged beam's, or its scanner's scatter about
    its lines at that pose, _line_noise)
    moves its own pairs as a source and, through its line, every pair landing
    on it as a target (_gradient_noise, one column per free parameter), so
    cov = H^-1 (sum_points sigma^2 g g^T) H^-1, H = J^T W J. Scaled up, never
    down, by each scanner's correlation along its lines (_noise_correlation)
    and by the pairs' residuals over what that noise predicts for them (the
    reduced chi-square, _predicted_pair_variance). `inflation`:
    {'correlation': the largest scanner's factor, 'model_error': ...}.
    The prior's rows (`prior_weights`, each a measurement of noise `sigma`
    [m]) add their information to H and their noise to the middle term: a
    direction only the prior holds gets the prior's 1-sigma.
    """
    r, n_rot = stack.residuals(mountings)[:2]
    jac = stack.jacobian(mountings)
    w = _soft_l1_weights(r, robust_scale(r))
    hessian = jac.T @ (jac * w[:, None]) + np.diag(prior_weights ** 2)
    out = np.zeros((count, 3, 3))
    inflation = {'correlation': 1.0, 'model_error': 1.0}
    if np.linalg.cond(hessian) > 1e14:
        out[stack.free] = np.inf
        return out, inflation
    inverse = np.linalg.inv(hessian)
    weighted = jac * w[:, None]
    width = jac.shape[1]
    empty = (np.zeros(0), np.zeros((0, width)), np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    gradients, variances, noise = {}, {}, {}
    observed = predicted = 0.0
    start = 0
    for block in blocks:
        rows = slice(start, start + len(block.points))
        start = rows.stop
        source, target = clouds[block.pose][block.source], clouds[block.pose][block.target]
        for key, cloud in (((block.pose, block.source), source), ((block.pose, block.target), target)):
            if key not in gradients:
                gradients[key] = np.zeros((len(cloud.points), width))
                variances[key] = _line_noise(cloud.points, cloud.model)
                noise[key] = point_noise(cloud)
        yaw = mountings[block.source][2]
        own = source.model[1][block.source_index]
        own_rot = own @ np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
        cosines = np.sum(own_rot * n_rot[rows], axis=1)
        cosines[np.all(own == 0.0, axis=1)] = 1.0
        pairs = (r[rows], weighted[rows], block.source_index, block.target_index)
        gradients[(block.pose, block.source)] += _gradient_noise(len(source.points), pairs, empty, source.model[2],
                                                                 cosines)
        gradients[(block.pose, block.target)] += _gradient_noise(len(target.points), empty, pairs, target.model[2],
                                                                 cosines)
        source_var, target_var = variances[(block.pose, block.source)], variances[(block.pose, block.target)]
        if math.isfinite(source_var) and math.isfinite(target_var):
            observed += float(r[rows] @ r[rows])
            target_noise = _line_means(noise[(block.pose, block.target)], target.model[2])
            predicted += float(np.sum(_predicted_pair_variance(
                pairs, noise[(block.pose, block.source)][block.source_index], target_noise[block.target_index],
                target.model[2], cosines)))
    middle = np.zeros((width, width))
    for (pose, scanner), g in gradients.items():
        if not math.isfinite(variances[(pose, scanner)]):
            continue
        cloud = clouds[pose][scanner]
        factor = _noise_correlation(cloud.points, cloud.model, lags)
        inflation['correlation'] = max(inflation['correlation'], factor)
        middle += factor * (g * noise[(pose, scanner)][:, None]).T @ g
    inflation['model_error'] = max(1.0, observed / predicted) if predicted > 0.0 else 1.0
    middle = inflation['model_error'] * middle + sigma ** 2 * np.diag(prior_weights ** 2)
    full = inverse @ middle @ inverse
    for s in stack.free:
        c = stack.column[s]
        out[s] = full[c:c + 3, c:c + 3]
    return out, inflation


# ------------------------------------------------------------------ the cycle: candidates, checks, loop closure

@dataclass
class JointCycle:
    """One joint calibration cycle's outcome."""
    cycle: int
    accepted: bool
    reason: str                          # why it was refused, or 'ok'
    check: Optional[str] = None          # name of the check that refused (None: accepted or no alignment)
    scanner: Optional[str] = None        # the scanner it refused for (None: the whole rig)
    mountings: Dict[str, tuple] = field(default_factory=dict)          # name -> (x m, y m, yaw rad) in base
    covariances: Dict[str, np.ndarray] = field(default_factory=dict)   # name -> 3x3 of (x, y, yaw)
    loop_closure: Optional[tuple] = None  # (x m, y m, yaw rad) of the pairwise fits composed around the ring
    loop_sigma: Optional[tuple] = None    # (xy m, yaw rad) 1-sigma of that closure, from the pairwise fits
    loop_note: str = ''                   # why the loop closure was not measured ('' when it was)
    overlap: Dict[str, int] = field(default_factory=dict)  # name -> its pairs within ~overlap_distance
    evidence: Dict[str, dict] = field(default_factory=dict)  # name -> the figures its named checks judged
    residual_rms: float = math.nan        # [m] RMS of the joint solve's point-to-line pairs in its last window
    pairs: int = 0                        # those pairs, every ordered pair of scanners at every pose
    inflation: Optional[dict] = None      # factors (>= 1) the covariances were scaled by (JointFit.inflation)
    poses: int = 1
    pose_scans: tuple = ()
    reference: Optional[np.ndarray] = None  # (N, 2) in base_footprint, every scanner at the first pose (accepted)

    # What the stopping rule reads of a cycle (laser_node.calibration.stopping), over every scanner: the least
    # certain one decides.
    @property
    def scans(self):
        """Scans averaged per scanner, all poses (the fewest of any scanner at each pose)."""
        return int(sum(self.pose_scans))

    @property
    def sigma(self):
        """[m, m, rad] the largest 1-sigma of any scanner's x, y and yaw (NaN without an alignment)."""
        if not self.covariances:
            return np.full(3, math.nan)
        return np.max([np.sqrt(np.maximum(np.diag(c), 0.0)) for c in self.covariances.values()], axis=0)

    @property
    def weak_direction(self):
        """(1-sigma m, direction deg in base_footprint) of the least constrained translation of any scanner."""
        if not self.covariances:
            return None
        return max((weakest_translation(c) for c in self.covariances.values()), key=lambda weak: weak[0])

    @property
    def covariance(self):
        """The 3x3 of the scanner whose translation is least constrained (None without an alignment)."""
        if not self.covariances:
            return None
        return max(self.covariances.values(), key=lambda c: np.linalg.eigvalsh(c[:2, :2])[-1])

    def describe(self):
        rows = ', '.join('%s [%.4f, %.4f, %.3f deg]' % (name, x, y, math.degrees(yaw))
                         for name, (x, y, yaw) in self.mountings.items())
        return 'joint cycle %d (%d pose%s): %s; %s' % (
            self.cycle, self.poses, '' if self.poses == 1 else 's', rows or 'no alignment',
            'accepted' if self.accepted else 'refused, ' + self.reason)


class _ScannerView:
    """One scanner of a JointFit as the named checks read a fit: right_to_left (its mounting in
    base_footprint), sigma, cost, weakest()."""

    def __init__(self, fit, scanner):
        self.fit, self.scanner = fit, scanner
        self.right_to_left = geometry.se2_to_matrix(*fit.mountings[scanner])
        self.sigma = fit.sigma(scanner)
        self.cost = fit.cost

    def weakest(self):
        return self.fit.weakest(self.scanner)


def loop_closure(clouds, mountings, ring, windows, max_iterations, names=None, correlation_lags=8,
                 prior_sigma=None):
    """((x, y, yaw) of the ring's pairwise fits composed, (xy, yaw) 1-sigma) around `ring` (scanner indices).

    Each neighbouring pair (a, b) of the ring is fitted alone (b held, a free,
    from `mountings`): a's pose in b's frame. Composed around the ring they
    give the identity when the pairwise overlaps agree; the 1-sigma is the
    pair fits' own, added in quadrature (their yaw through lever arms of a
    couple of metres moves the translation by a small fraction of it).
    Raises ValueError naming the pair when one alone cannot be fitted (the
    two share no surface within `windows`, the diagonals join them).
    """
    product = np.eye(4)
    var_xy = var_yaw = 0.0
    for a, b in zip(ring, ring[1:] + ring[:1]):
        only = [[cloud if k in (a, b) else None for k, cloud in enumerate(pose)] for pose in clouds]
        try:
            fit = joint_alignment(only, mountings, b, windows, max_iterations, names, correlation_lags,
                                  None if prior_sigma is None else (mountings, prior_sigma))
        except ValueError as error:
            pair = (names[a], names[b]) if names else (a, b)
            raise ValueError('%s and %s alone: %s' % (pair + (error,)))
        a_in_b = geometry.invert(geometry.se2_to_matrix(*fit.mountings[b])) @ geometry.se2_to_matrix(
            *fit.mountings[a])
        product = a_in_b @ product
        var_xy += float(np.trace(fit.covariance[a][:2, :2]))
        var_yaw += float(fit.covariance[a][2, 2])
    return geometry.matrix_to_se2(product), (math.sqrt(var_xy), math.sqrt(var_yaw))


# The checks whose refusal means the alignment itself is wrong: it does not seed the next cycle.
PLAINLY_WRONG = ('right_sees_dock', 'near_mounting', 'free_space', 'overlap')


class JointCalibrator:
    """Calibrates every scanner's mounting in base_footprint, cycle after cycle on the scans averaged so far.

    `params`: CalibrationParams (the two-scanner calibration's table: its
    radii, windows, line model and the limits of its named checks);
    `scanners`: [(name, (x, y, yaw) measured mounting in base_footprint)],
    the gauge first (held at its measured mounting); `ring`: scanner indices
    around the robot for the loop closure (default: the list order).
    `line_gap_beams`: the line model cuts a chain where neighbours are
    farther apart than this many beam spacings at their range (range_gaps).
    `wide_windows` [m]: correspondence windows before the fine stage's
    (~fine_correspondence_distances): a mounting measured 1 deg off moves a
    wall 10 m away by 17 cm. `prior_yaw` [rad]: the 1-sigma of the prior
    tying each free scanner to its measured mounting (joint_alignment), its
    translation's ~max_translation_offset. `loop_sigmas`: the loop closure may be off by
    this many of its 1-sigma plus the limits within which two cycles agree
    (~max_cycle_change_xy / ~max_cycle_change_yaw): the pairwise fits alone
    see less than the joint one, and their 1-sigma counts their noise only.
    """

    def __init__(self, params, scanners, ring=None, line_gap_beams=3.0, wide_windows=(0.3, 0.1), loop_sigmas=3.0,
                 prior_yaw=0.35):
        if len(scanners) < 2:
            raise ValueError('a joint calibration needs at least 2 scanners, got %d' % len(scanners))
        self.params = params
        self.names = [name for name, _ in scanners]
        self.guesses = np.array([tuple(mounting) for _, mounting in scanners], dtype=float)
        if self.guesses.shape != (len(scanners), 3):
            raise ValueError('each scanner needs its measured mounting as [x m, y m, yaw rad]')
        self.gauge = 0
        self.free = [k for k in range(len(scanners)) if k != self.gauge]
        self.ring = list(range(len(scanners))) if ring is None else list(ring)
        self.line_gap_beams = line_gap_beams
        self.loop_sigmas = loop_sigmas
        self.windows = list(wide_windows) + list(params.fine_correspondence_distances)
        # every free scanner tied to its measured mounting (joint_alignment's prior)
        self.prior = (self.guesses, (params.max_translation_offset, prior_yaw))
        self.average = ScanSetAverage(len(scanners), params.scene_change, params.scene_change_share, params.poses,
                                      params.min_pose_scans)
        self.last: Optional[JointFit] = None
        self.history: List[JointCycle] = []

    def add_scans(self, *batches, drop_moved=False):
        """Feed one batch of each scanner's scans, in the order of `scanners`; True if the robot moved.

        `drop_moved` (live scans): the batch in which the robot moved is left
        out, as it holds scans from before and after the move; the new pose's
        average starts with the next batch (cycle() needs one first).
        """
        moved = self.average.add(*batches)
        if moved and self.params.poses <= 1:
            self.last = None
        if moved and drop_moved:
            self.average.current = tuple(BeamAverager() for _ in self.average.current)
        return moved

    def reference(self, mountings, pose=0):
        """(N, 2) [m] every scanner's points at `pose` (0: the goal) in base_footprint by `mountings`, within
        ~reference_radius and beyond ~self_filter_radius: the reference Teach and docking align to."""
        p = self.params
        out = []
        for k, averager in enumerate(self.average.all_poses()[pose]):
            to_base = geometry.se2_to_matrix(*mountings[k])
            points = averager.points()
            out.append(geometry.transform_points(to_base, points[near_robot(points, to_base, p.reference_radius,
                                                                            p.self_filter_radius)]))
        return np.vstack(out)

    def _in_reach(self, points, scanner, mounting=None):
        """Mask of the points of one scanner (its frame) that take part: within ~calibration_radius of the robot,
        placed by `mounting` (x, y, yaw in base_footprint; default its measured one)."""
        p = self.params
        mounting = self.guesses[scanner] if mounting is None else mounting
        return near_robot(points, geometry.se2_to_matrix(*mounting), p.calibration_radius, p.self_filter_radius)

    def _clouds(self, pose):
        p = self.params
        row = []
        for k, averager in enumerate(pose):
            points = averager.points()
            keep = self._in_reach(points, k)
            points = points[keep]
            gaps = range_gaps(points, averager.geometry[1], p.line_max_gap, self.line_gap_beams)
            row.append(ScannerCloud(points, lines.line_pieces(points, gaps, p.line_tolerance, p.line_min_points),
                                    averager.geometry[1], range_variances=mean_range_variances(averager)[keep]))
        return row

    def _fit(self, clouds, start, windows=None):
        p = self.params
        try:
            return joint_alignment(clouds, start, self.gauge, windows or self.windows, p.fine_max_iterations,
                                   self.names, p.noise_correlation_lags, self.prior)
        except (ValueError, np.linalg.LinAlgError):
            return None

    def _violations(self, fit, scanner, poses):
        """(share of points in free space, (whose points, whose free space)) of the worst of the scanner's
        pairs both ways, over every pose.

        What a scanner at the solved mountings could have seen: each scanner's
        points in reach as `fit` places them (a mounting told 5 deg wrong puts
        points 12 m away a metre off, in or out of the ring), and a point in
        the other's free space only when its beam passed beyond it by
        ~free_space_margin and 3 sigma of the two averaged ranges (an average
        that holds a sweep under way while the robot was put down has no
        surface at its mean).
        """
        p = self.params
        worst, pair = 0.0, (self.names[scanner], self.names[scanner])
        for pose in poses:
            for other in range(len(self.names)):
                if other == scanner:
                    continue
                for a, b in ((scanner, other), (other, scanner)):
                    a_to_base = geometry.se2_to_matrix(*fit.mountings[a])
                    a_in_b = geometry.invert(geometry.se2_to_matrix(*fit.mountings[b])) @ a_to_base
                    source, target = pose[a], pose[b]
                    points = source.points()
                    keep = self._in_reach(points, a, fit.mountings[a])
                    share = free_space_violations(geometry.transform_points(a_in_b, points[keep]),
                                                  target.mean_ranges(), target.geometry[0], target.geometry[1],
                                                  p.free_space_margin, 1, mean_range_variances(source)[keep],
                                                  target.mean_variances())
                    if share > worst:
                        worst, pair = share, (self.names[a], self.names[b])
        return worst, pair

    def _offset(self, fit, scanner):
        return float(np.hypot(*(fit.mountings[scanner][:2] - self.guesses[scanner][:2])))

    def _plausible(self, fit, poses):
        p = self.params
        return all(self._offset(fit, k) <= p.max_translation_offset
                   and self._violations(fit, k, poses)[0] <= p.max_free_space_violations
                   for k in range(len(self.names)) if k != self.gauge)

    def _rival(self, clouds, best):
        """A different minimum from starts off the winner (every free scanner moved alike, by
        ~ambiguity_offset_xy or ~ambiguity_offset_yaw in its own frame) that fits about as well, or None.

        The restarts skip the widest window: they start a centimetre off, not a degree.
        """
        p = self.params
        dxy, dyaw = p.ambiguity_offset_xy, p.ambiguity_offset_yaw
        rival = None
        for offset in ((dxy, 0, 0), (-dxy, 0, 0), (0, dxy, 0), (0, -dxy, 0), (0, 0, dyaw), (0, 0, -dyaw)):
            start = best.mountings.copy()
            for k in range(len(self.names)):
                if k != self.gauge:
                    start[k] = geometry.compose_se2(tuple(start[k]), offset)
            fit = self._fit(clouds, start, self.windows[1:])
            if fit is None or fit.cost > p.ambiguity_cost_ratio * best.cost:
                continue
            if any(Calibrator._distinct(_ScannerView(fit, k), _ScannerView(best, k), best.sigma(k),
                                       p.ambiguity_distance) for k in range(len(self.names)) if k != self.gauge):
                if rival is None or fit.cost < rival.cost:
                    rival = fit
        return rival

    def cycle(self):
        """One joint cycle on the scans averaged so far -> JointCycle (also appended to history).

        The scene checks per scanner, the joint solve from the measured
        mountings (and from the last cycle's result), then each free scanner's
        evidence judged by the named checks in the list's order; the search
        for a rival (restarts off the winner) runs only when every check
        before `unambiguous` passes, and the loop closure only when all do.
        """
        p = self.params
        number = len(self.history) + 1
        poses = self.average.all_poses()
        pose_scans = tuple(int(min(a.scans for a in pose)) for pose in poses)
        result = JointCycle(number, False, '', poses=len(poses), pose_scans=pose_scans)
        self.history.append(result)

        def refuse(reason, check=None, scanner=None):
            result.reason, result.check, result.scanner = reason, check, scanner
            return result

        current = poses[-1]
        gauge_dock = int(near_robot(current[self.gauge].points(), geometry.se2_to_matrix(*self.guesses[self.gauge]),
                                    p.reference_radius, p.self_filter_radius).sum())
        for k in self.free:
            failed, reason = first_refusal(SCENE_CHECKS, SceneEvidence(p, gauge_dock, len(current[k].points()),
                                                                       self.names[self.gauge], self.names[k]))
            if failed:
                return refuse(reason, failed, self.names[k])
        clouds = [self._clouds(pose) for pose in poses]
        starts = [self.guesses] + ([self.last.mountings] if self.last is not None else [])
        candidates, errors = [], []
        for start in starts:
            try:
                candidates.append(joint_alignment(clouds, start, self.gauge, self.windows, p.fine_max_iterations,
                                                  self.names, p.noise_correlation_lags, self.prior))
            except (ValueError, np.linalg.LinAlgError) as error:
                errors.append(str(error))
        if not candidates:
            return refuse('alignment impossible: %s: is that measured mounting right, and does the scanner see '
                          'what its neighbours see?' % errors[0])
        best = min(candidates, key=lambda f: (not self._plausible(f, poses), f.cost))
        result.mountings = {n: tuple(float(v) for v in best.mountings[k]) for k, n in enumerate(self.names)}
        result.covariances = {n: best.covariance[k] for k, n in enumerate(self.names)}
        result.residual_rms, result.pairs = best.residual_rms, int(sum(best.pairs.values()))
        result.inflation = best.inflation
        last, self.last = self.last, None
        evidence = {k: self._evidence(best, k, None, current, poses, last) for k in self.free}
        result.overlap = {self.names[k]: e.overlap_points for k, e in evidence.items()}
        result.evidence = {self.names[k]: {
            'dock_points': e.right_dock, 'offset_m': e.offset, 'free_space_share': e.violations,
            'free_space_pair': e.violation_pair, 'overlap_points': e.overlap_points, 'overlap_rms_m': e.rms,
            'change_xy_m': e.change_xy, 'change_yaw_rad': e.change_yaw} for k, e in evidence.items()}
        before_rival = RESULT_CHECKS[:[c.name for c in RESULT_CHECKS].index('unambiguous')]
        checks = [(before_rival, k) for k in self.free]
        if all(first_refusal(before_rival, e)[0] is None for e in evidence.values()):
            rival = self._rival(clouds, best)
            for k, e in evidence.items():
                e.rival = None if rival is None else _ScannerView(rival, k)
            checks = [(RESULT_CHECKS, k) for k in self.free]
        for names, k in checks:
            failed, reason = first_refusal(names, evidence[k])
            if failed:
                # A refused cycle still seeds the next one unless it is plainly wrong.
                if failed not in PLAINLY_WRONG:
                    self.last = best
                return refuse(reason, failed, self.names[k])
        self.last = best
        try:
            closure, sigma = loop_closure(clouds, best.mountings, self.ring, p.fine_correspondence_distances[-1:],
                                          p.fine_max_iterations, self.names, p.noise_correlation_lags,
                                          self.prior[1])
        except (ValueError, np.linalg.LinAlgError) as error:
            # A pair of neighbours that shares no surface is joined through the diagonals: the joint solve
            # and its checks stand, the ring cannot be measured.
            result.loop_note = 'loop closure not measured: %s' % error
            result.accepted, result.reason = True, 'ok'
            result.reference = self.reference(best.mountings)
            return result
        result.loop_closure, result.loop_sigma = closure, sigma
        closure_xy = math.hypot(closure[0], closure[1])
        limit_xy = self.loop_sigmas * sigma[0] + p.max_cycle_change_xy
        limit_yaw = self.loop_sigmas * sigma[1] + p.max_cycle_change_yaw
        if closure_xy > limit_xy or abs(closure[2]) > limit_yaw:
            return refuse('loop closure: the pairwise fits composed around the ring are off by %.2f mm / %.4f deg '
                          '(limit %.0f sigma and ~max_cycle_change_xy / _yaw: %.2f mm / %.4f deg): the neighbouring '
                          'scanners\' overlaps disagree (a scanner moved during the calibration, or a pair sees too '
                          'little of the same surfaces); '
                          % (closure_xy * 1e3, math.degrees(abs(closure[2])), self.loop_sigmas, limit_xy * 1e3,
                             math.degrees(limit_yaw)) + WEAK_SCENE_ADVICE, 'loop_closes')
        result.accepted, result.reason = True, 'ok'
        result.reference = self.reference(best.mountings)
        return result

    def save(self, result, path):
        """Write an accepted JointCycle's mountings and covariances to `path` (mountings.yaml) atomically.

        A refused cycle saves nothing: ValueError, naming why it was refused.
        """
        if not result.accepted:
            raise ValueError('cycle %d was refused, nothing saved: %s' % (result.cycle, result.reason))
        return files.write_mountings(path, result.mountings, result.covariances, self.names[self.gauge],
                                     (result.loop_closure, result.loop_sigma))

    def _evidence(self, best, k, rival, current, poses, last):
        p = self.params
        view = _ScannerView(best, k)
        mounting = geometry.se2_to_matrix(*best.mountings[k])
        dock = int(near_robot(current[k].points(), mounting, p.reference_radius, p.self_filter_radius).sum())
        residuals = np.concatenate([r for (a, b), r in best.residuals.items() if k in (a, b)] or [np.zeros(0)])
        overlap = np.abs(residuals) < p.overlap_distance
        rms = float(np.sqrt(np.mean(residuals[overlap] ** 2))) if overlap.any() else math.inf
        weak_sigma, weak_deg = weakest_translation(best.covariance[k])
        change_xy = change_yaw = None
        if last is not None:
            dx, dy, dyaw = geometry.relative_se2(tuple(last.mountings[k]), tuple(best.mountings[k]))
            change_xy, change_yaw = math.hypot(dx, dy), abs(dyaw)
        violations, pair = self._violations(best, k, poses)
        return ResultEvidence(p, view, None if rival is None else _ScannerView(rival, k), dock, self._offset(best, k),
                              violations, int(overlap.sum()), rms, weak_sigma, weak_deg, change_xy, change_yaw,
                              self.names[k], "%s's mounting in ~scanners" % self.names[k], pair)

"""The fine stage: a point-to-line Gauss-Newton fit of the right -> left transform, and its covariance.

Each averaged scan is cut into straight pieces, each fitted whole
(laser_node.lines: the line model). Right points are paired with the left
model and left points with the right one, every pose at once, in one
least-squares problem on (x, y, yaw), with correspondence windows that
shrink stage by stage (~fine_correspondence_distances, 4 -> 2 -> 1 cm).
The scanners overlap only near the dock's corner; each sees its own board
whole, and that long view is the best line the other scanner's short view
can be aligned to.

Why the windows shrink: the coarse ICP fits local normals, which bend at
the dock's corner and battens, so its result can lie 1-2 cm and a couple of
degrees from the truth; a fit that only ever pairs points within 1 cm cannot
come back from there, and its trimmed cost has wrong minima a few mm apart
(where one board's points fall out of the window and the rest fit well).
The line model's normals do not bend, and its wide first windows bring any
start within 2 cm into the right basin. FineResult.cost, one truncated cost
over every point, lets the caller compare fits from different starts.

Uncertainty (_covariance): at the result, every point's noise (its
scanner's scatter about its fitted lines, from the residuals) is propagated
to first order through the fit: a point moves its own pairs (as a source)
and, through the line fitted to it and its neighbours, every pair of the
other direction landing on that line, so the two directions' correlation
and the lines' own fit errors are counted: cov = H^-1 (sum sigma^2 g g^T)
H^-1, H = J^T J. What independent noise does not explain scales it up,
never down: the residuals' correlation along each scanner's lines, and the
pairs' residuals against the noise's prediction (the reduced chi-square).
With several poses each pose's pairs are weighted by the inverse of their
noise (_pose_weights).

N scanners: laser_node.calibration.joint solves every scanner's mounting in
base_footprint at once, from the same line model and the same point-to-line
residual of one overlapping pair (both ways, every ordered pair), stacked
for scipy's least_squares with a robust loss in place of _trimmed's hard
cut; this module stays the two-scanner fit, result for result.

No ROS: numpy and laser_node.lines.
"""
import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from laser_node import geometry
from laser_node.calibration.correspondence import BearingIndex


def _perp(v):
    return np.column_stack((-v[:, 1], v[:, 0]))


@dataclass
class PoseClouds:
    """One static pose's averaged clouds and the line models the fine stage aligns onto."""
    left: np.ndarray          # (N, 2) alignment points of laser_left, its frame
    right: np.ndarray         # (M, 2) alignment points of laser_right, its frame
    left_model: tuple         # lines.line_pieces of `left`: (points, normals, Pieces)
    right_model: tuple
    left_index: Optional[BearingIndex] = None   # of left_model's points (made on first use)
    right_index: Optional[BearingIndex] = None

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
    line, a point by the corner onto the other board): a few such pairs move
    the yaw by tenths of a degree. The robust sigma (1.4826 x the median absolute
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
    that lands on that line (as part of the model). One column per fitted
    parameter (3 here; 3 per free scanner in the joint solve).
    """
    width = source_pairs[1].shape[1]
    g = np.zeros((n_points, width))
    _, jac, src, _ = source_pairs
    if len(src):
        np.add.at(g, src, jac * cosines[:, None])
    _, jac, _, tgt = model_pairs
    line = pieces.line[tgt]
    on = line >= 0
    if on.any() and len(pieces.count):
        a = np.zeros((len(pieces.count), width))
        b = np.zeros((len(pieces.count), width))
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

    Two terms keep it honest where that noise is not all there is (without
    them the reported 2-sigma covers the error less often than it should):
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


def weakest_translation(covariance):
    """(1-sigma [m], direction [deg] in [-90, 90): a direction, not a heading) of the least constrained translation
    of an [x, y, yaw] covariance, in the frame the covariance is in."""
    values, vectors = np.linalg.eigh(np.asarray(covariance)[:2, :2])
    direction = (math.degrees(math.atan2(vectors[1, -1], vectors[0, -1])) + 90.0) % 180.0 - 90.0
    return math.sqrt(max(values[-1], 0.0)), direction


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
    unweighted fit would let the short poses of a turn hold the 1-sigma up.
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


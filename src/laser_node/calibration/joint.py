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

Several poses (the robot turned in place between static batches,
~poses > 1) are pairs of the same mountings seen from another robot pose:
each pose's pairs join the one problem, so a scanner one pose leaves weak
(a wall along one direction only) is fixed by another.

Uncertainty (JointFit.covariance): cov = s^2 H^-1 of the robustly weighted
residuals (H = J^T W J, s^2 their weighted variance), scaled up, never
down, to the cluster-robust sandwich H^-1 (sum_c g_c g_c^T) H^-1 with the
pairs on one target line as a cluster: that line's own fit error and a
range error that follows the surface are shared by all its pairs, which
independent noise would not count. No ROS: numpy, scipy and laser_node.lines.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np
from scipy.optimize import least_squares

from laser_node import geometry, lines
from laser_node.calibration.correspondence import BearingIndex


def _perp(v):
    return np.column_stack((-v[:, 1], v[:, 0]))


def _rotations(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return c, s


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

    def __post_init__(self):
        if self.index is None:
            self.index = BearingIndex(self.model[0])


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
                                        np.flatnonzero(ok), target.model[2].line[k[ok]]))
    return blocks


class _Stack:
    """Every block's pairs as one residual vector on the free scanners' (x, y, yaw)."""

    def __init__(self, blocks, gauge, count):
        self.free = [s for s in range(count) if s != gauge]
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
        """(r, rotated normal N, source point turned into base P_rot, target point turned M_rot, P moved)."""
        ma, mb = mountings[self.a], mountings[self.b]
        ca, sa = _rotations(ma[:, 2])
        cb, sb = _rotations(mb[:, 2])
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
        d_target = np.column_stack((-n_rot, np.sum(_perp(n_rot) * diff, axis=1) - np.sum(n_rot * _perp(m_rot), axis=1)))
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
    inflation: float = 1.0             # factor (>= 1) the cluster-robust sandwich scaled the covariance by

    def sigma(self, scanner):
        """[m, m, rad] 1-sigma of one scanner's mounting."""
        return np.sqrt(np.maximum(np.diag(self.covariance[scanner]), 0.0))

    def weakest(self, scanner):
        """(1-sigma [m], unit direction in base_footprint) of the scanner's least constrained translation."""
        values, vectors = np.linalg.eigh(self.covariance[scanner][:2, :2])
        return math.sqrt(max(values[-1], 0.0)), vectors[:, -1]


def joint_alignment(clouds, mountings, gauge, windows, max_iterations):
    """The joint solve from `mountings` ((S, 3) start, the gauge's held) -> JointFit.

    `clouds`: per pose, a ScannerCloud per scanner (None: not in view at that
    pose). Per window, correspondences are found at the current mountings and
    least_squares solves at fixed correspondences, until a solve moves no
    scanner by more than 1 um / 1 urad or `max_iterations` solves.
    Raises ValueError when the pairs cannot fix every free scanner.
    """
    fixed = np.array(mountings, dtype=float)
    count = len(fixed)
    current = fixed.copy()
    converged = False
    for window in windows:
        converged = False
        for _ in range(max_iterations):
            blocks = find_pairs(clouds, current, window)
            stack = _Stack(blocks, gauge, count) if blocks else None
            _require_constrained(stack, blocks, gauge, count, window)
            x0 = np.concatenate([current[s] for s in stack.free])
            scale = robust_scale(stack.residuals(current)[0])
            solved = least_squares(lambda x: stack.residuals(stack.mountings(x, fixed))[0], x0,
                                   jac=lambda x: stack.jacobian(stack.mountings(x, fixed)),
                                   loss='soft_l1', f_scale=scale, method='trf', x_scale='jac',
                                   xtol=1e-10, ftol=1e-10, max_nfev=50)
            step = solved.x - x0
            current = stack.mountings(solved.x, fixed)
            if (np.max(np.hypot(step[0::3], step[1::3])) < 1e-6 and np.max(np.abs(step[2::3])) < 1e-6):
                converged = True
                break
    window = windows[-1]
    blocks = find_pairs(clouds, current, window)
    stack = _Stack(blocks, gauge, count) if blocks else None
    _require_constrained(stack, blocks, gauge, count, window)
    covariance, inflation = _covariance(stack, blocks, current, count)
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


def _require_constrained(stack, blocks, gauge, count, window):
    """ValueError naming the scanner the pairs within `window` leave free."""
    if stack is None:
        raise ValueError('no point-to-line pairs within %.0f mm between any two scanners' % (window * 1e3))
    for s in stack.free:
        involved = sum(len(b.points) for b in blocks if s in (b.source, b.target))
        if involved < 3:
            raise ValueError('scanner %d has fewer than 3 point-to-line pairs within %.0f mm' % (s, window * 1e3))


def _covariance(stack, blocks, mountings, count):
    """((S, 3, 3) covariance per scanner, inflation >= 1): s^2 H^-1, scaled up to the cluster-robust sandwich."""
    r = stack.residuals(mountings)[0]
    jac = stack.jacobian(mountings)
    scale = robust_scale(r)
    w = _soft_l1_weights(r, scale)
    hessian = jac.T @ (jac * w[:, None])
    out = np.zeros((count, 3, 3))
    if np.linalg.cond(hessian) > 1e14:
        out[stack.free] = np.inf
        return out, 1.0
    inverse = np.linalg.inv(hessian)
    dof = max(len(r) - jac.shape[1], 1)
    variance = float(np.sum(w * r ** 2)) / dof
    simple = variance * inverse
    # clusters: the pairs landing on one target line of one pose
    key = np.concatenate([b.pose * 1000003 + b.target * 10007 + b.target_line for b in blocks])
    _, cluster = np.unique(key, return_inverse=True)
    scores = np.zeros((cluster.max() + 1, jac.shape[1]))
    np.add.at(scores, cluster, jac * (w * r)[:, None])
    sandwich = inverse @ (scores.T @ scores) @ inverse
    inflation = max(1.0, float(np.max(np.diag(sandwich) / np.maximum(np.diag(simple), 1e-30))))
    full = inflation * simple
    for s in stack.free:
        c = stack.column[s]
        out[s] = full[c:c + 3, c:c + 3]
    return out, inflation

"""Straight line segments of an ordered 2D scan, and the line model they make.

A laser scan of boards and walls is a chain of straight pieces. Splitting the
chain where it bends (iterative end-point fit, the "split" half of
split-and-merge) and fitting each piece by total least squares gives every
point the line of its whole piece: its normal direction and its noise-free
place are averaged over tens of points instead of the few within a local
neighbourhood, and a corner or a batten's edge does not bend the fit of its
neighbours. Point-to-line ICP onto such a model is limited by the source's
noise alone.

Points are (N, 2) in scan order (beam order: consecutive points are
neighbouring beams), in the scanner's frame.
"""
import numpy as np


def segments(points, max_gap, tolerance, min_points):
    """Index ranges (start, stop) of the straight pieces of an ordered scan.

    The chain is cut where consecutive points are more than `max_gap` [m]
    apart (an occlusion edge, a missing return), then each run is split at
    its point farthest from the chord between its ends while that point is
    more than `tolerance` [m] off it. Pieces with fewer than `min_points`
    points are dropped: they fix no direction.
    """
    p = np.asarray(points, dtype=float)[:, :2]
    if len(p) < 2:
        return []
    gaps = np.flatnonzero(np.hypot(*np.diff(p, axis=0).T) > max_gap) + 1
    bounds = np.concatenate(([0], gaps, [len(p)]))
    pending = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
    out = []
    while pending:
        a, b = pending.pop()
        if b - a < min_points:
            continue
        chord = p[b - 1] - p[a]
        length = np.hypot(*chord)
        if length <= 0.0:
            continue
        normal = np.array([-chord[1], chord[0]]) / length
        off = np.abs((p[a:b] - p[a]) @ normal)
        k = int(np.argmax(off))
        if off[k] > tolerance and 0 < k < b - a - 1:
            # The bend point ends one piece and starts the next.
            pending.append((a, a + k + 1))
            pending.append((a + k, b))
        else:
            out.append((a, b))
    return sorted(out)


def line_model(points, max_gap, tolerance, min_points):
    """(points moved onto their piece's line, unit normals) of an ordered scan.

    Each piece is fitted by total least squares without its two end points
    (either may be a corner shared with the next piece). A point farther
    than `tolerance` from its piece's line, or on no piece, keeps its place
    and gets a zero normal: it constrains nothing in point-to-line ICP.
    Normals face the scanner (the frame's origin).
    """
    model, normals, _ = line_pieces(points, max_gap, tolerance, min_points)
    return model, normals


class Pieces:
    """Which fitted line each point belongs to, for the line fits' own uncertainty.

    `piece[i]`: index of the piece whose fit used point i (-1: none);
    `line[i]`: index of the piece whose line point i was moved onto (-1: none);
    `along[i]`: its position along that line from the fit's centre [m];
    `count[k]`, `spread[k]`: points in piece k's fit and the sum of their
    squared positions along it [m^2]. A fitted line's offset then has the
    variance sigma^2 / count and its angle sigma^2 / spread.
    """

    def __init__(self, n):
        self.piece = np.full(n, -1)
        self.line = np.full(n, -1)
        self.along = np.zeros(n)
        self.count, self.spread = [], []


def line_pieces(points, max_gap, tolerance, min_points):
    """(model points, unit normals, Pieces) of an ordered scan: line_model with the pieces it used."""
    p = np.asarray(points, dtype=float)[:, :2]
    model = p.copy()
    normals = np.zeros_like(p)
    pieces = Pieces(len(p))
    for a, b in segments(p, max_gap, tolerance, min_points):
        used = np.arange(a + 1, b - 1) if b - a > 4 else np.arange(a, b)
        centre, normal = _fit(p[used])
        # Points next to a corner or a batten's edge can sit within `tolerance`
        # of the piece yet belong to the next surface; a few such points tilt
        # the fit by more than the averaged noise allows. Refit without the
        # points beyond 3 robust sigma of the residuals (twice).
        for _ in range(2):
            off = (p[used] - centre) @ normal
            spread = 1.4826 * np.median(np.abs(off - np.median(off)))
            keep = np.abs(off) <= max(3.0 * spread, 1e-4)
            if keep.all() or keep.sum() < max(3, min_points // 2):
                break
            used = used[keep]
            centre, normal = _fit(p[used])
        if normal @ centre > 0.0:
            normal = -normal
        off = (p[a:b] - centre) @ normal
        on = np.abs(off) <= tolerance
        idx = np.arange(a, b)[on]
        model[idx] = p[idx] - off[on, None] * normal
        normals[idx] = normal
        tangent = np.array([-normal[1], normal[0]])
        k = len(pieces.count)
        pieces.piece[used] = k
        pieces.line[idx] = k
        pieces.along[a:b] = (p[a:b] - centre) @ tangent
        pieces.count.append(len(used))
        pieces.spread.append(float(np.sum(pieces.along[used] ** 2)))
    pieces.count, pieces.spread = np.array(pieces.count, dtype=float), np.array(pieces.spread)
    return model, normals, pieces


def _fit(points):
    """(centre, unit normal) of the total least squares line through `points`."""
    centre = points.mean(axis=0)
    return centre, np.linalg.svd(points - centre, full_matrices=False)[2][1]

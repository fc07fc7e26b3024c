"""Extrinsic calibration of the two scanners and the reference scan (thesis 4.1).

The robot stands still at the goal in front of the dock. Scans are averaged
beam by beam for as long as the robot stays still (the range noise falls with
the square root of the number of scans; a scene that changes, because the
operator nudged the robot, restarts the average). Each cycle aligns the right
scanner's averaged cloud onto the left one's, warm-started from the previous
cycle:

1. a coarse point-to-line ICP with long correspondences, which pulls in a
   start tens of degrees off;
2. a fine point-to-line ICP with short correspondences onto the other
   scanner's line model (laser_node.lines: each averaged scan cut into
   straight pieces, each fitted whole), right onto left and left onto right,
   averaged. The scanners overlap only near the dock's corner; each sees its
   own board whole, and that long view is the best line the other scanner's
   short view can be aligned to. Local line fits would add the target's
   noise and bend at the corner and the battens (0.02 deg and 0.25 mm of bias, measured).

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
import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from laser_node import geometry, lines
from laser_node.params import param_field
from laser_node.scan import beam_angles, valid_beams


@dataclass
class CalibrationParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    initial_yaw: float = param_field(3.92699, 'rad', 'ICP initial guess of the right -> left rotation')
    initial_translation: tuple = param_field((), 'm', '(x, y) of the guess in laser_left; () = mirror of '
                                             'left_to_base', lengths=(0, 2))
    left_to_base: tuple = param_field((0.10, 0.10, 1.1781), 'm, m, rad', 'pose of laser_left in base_footprint')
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
    initial_yaw_hypotheses: tuple = param_field((0.0, -0.35, 0.35, -0.7, 0.7), 'rad', 'tried around initial_yaw '
                                                'on cycle 1', low=-math.pi, high=math.pi)
    scene_change: float = param_field(0.01, 'm', 'median beam change that restarts the scan average',
                                      low=0.0, low_open=True)
    max_translation_offset: float = param_field(0.1, 'm', 'the right scanner may sit this far from where the guess '
                                                'puts it', low=0.0, low_open=True)
    line_max_gap: float = param_field(0.03, 'm', 'the line model cuts an averaged scan where neighbours are '
                                      'farther apart', low=0.0, low_open=True)
    line_tolerance: float = param_field(0.006, 'm', '... and splits a piece where it bends more than this',
                                        low=0.0, low_open=True)
    line_min_points: int = param_field(8, '', 'pieces with fewer points fix no direction', low=2)


class BeamAverager:
    """Running beam-wise mean of a static scanner's scans."""

    def __init__(self):
        self.sum = self.count = None
        self.scans = 0
        self.geometry = None  # (angle_min, angle_increment, range_min, range_max, beams)

    def mean_ranges(self):
        """Per-beam mean range [m], NaN where a beam was valid in fewer than half the scans."""
        keep = self.count >= max(1, math.ceil(0.5 * self.scans))
        out = np.full(len(self.sum), np.nan)
        out[keep] = self.sum[keep] / self.count[keep]
        return out

    def add(self, scans, scene_change):
        """Add a batch of scans; restart first if the scene changed or the scan shape did.

        Returns True when the average was restarted.
        """
        first = scans[0]
        shape = (first.angle_min, first.angle_increment, first.range_min, first.range_max, len(first.ranges))
        ranges = np.array([np.asarray(s.ranges, dtype=float) for s in scans if len(s.ranges) == shape[4]])
        valid = valid_beams(ranges, first.range_min, first.range_max)
        restarted = False
        if self.geometry != shape:
            restarted = self.sum is not None
            self.sum, self.count, self.scans, self.geometry = np.zeros(shape[4]), np.zeros(shape[4]), 0, shape
        elif self.scans:
            batch = np.where(valid, ranges, 0.0).sum(axis=0) / np.maximum(valid.sum(axis=0), 1)
            before = self.mean_ranges()
            both = (valid.sum(axis=0) > 0) & np.isfinite(before)
            if both.any() and np.median(np.abs(batch[both] - before[both])) > scene_change:
                self.sum[:], self.count[:], self.scans, restarted = 0.0, 0.0, 0, True
        self.sum += np.where(valid, ranges, 0.0).sum(axis=0)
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


def nearest_distances(points, other):
    """Distance from each point to its nearest neighbour in `other` (brute force, small clouds)."""
    if len(other) == 0:
        return np.full(len(points), np.inf)
    best = np.full(len(points), np.inf)
    for start in range(0, len(other), 512):
        block = other[start:start + 512]
        d = np.hypot(points[:, None, 0] - block[None, :, 0], points[:, None, 1] - block[None, :, 1])
        best = np.minimum(best, d.min(axis=1))
    return best


@dataclass
class CycleResult:
    cycle: int
    right_to_left: np.ndarray
    fitness_score: float        # [m^2] PCL's mean squared distance of the fine alignment
    rms: float                  # [m] RMS distance of the overlapping points
    overlap_points: int
    free_space_violations: float  # share of points contradicting the other scanner
    scans: int                  # scans averaged per scanner
    change_xy: Optional[float]  # [m] from the previous cycle (None on the first)
    change_yaw: Optional[float]  # [rad]
    accepted: bool
    reason: str                 # why it was refused, or 'ok'
    reference: Optional[np.ndarray] = None  # (N,2) in base_footprint when accepted

    def describe(self):
        x, y, yaw = geometry.matrix_to_se2(self.right_to_left)
        change = ('first cycle' if self.change_xy is None else
                  'change %.2f mm %.3f deg' % (self.change_xy * 1e3, math.degrees(self.change_yaw)))
        return ('cycle %d (%d scans): right->left x %.4f m y %.4f m yaw %.3f deg, fitness %.3g m^2, '
                'RMS %.2f mm, %d overlapping points, %.1f %% free-space violations, %s: %s'
                % (self.cycle, self.scans, x, y, math.degrees(yaw) % 360.0, self.fitness_score,
                   self.rms * 1e3, self.overlap_points, 100.0 * self.free_space_violations, change,
                   'accepted' if self.accepted else 'refused, ' + self.reason))


class Calibrator:
    """Aligns cycle after cycle; each cycle's result seeds the next.

    `coarse` and `fine` are laser_node.icp.IcpAligner instances (point-to-line
    with coarse-to-fine stages, and point-to-line with short correspondences,
    used onto the line models: metric point_to_line, voxel_size 0).
    """

    def __init__(self, params, coarse, fine):
        self.params = params
        self.coarse, self.fine = coarse, fine
        self.left_to_base = geometry.se2_to_matrix(*params.left_to_base)
        self.left = BeamAverager()
        self.right = BeamAverager()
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
        """Feed one cycle's scans; True if the average restarted (the scene changed)."""
        a = self.left.add(left_scans, self.params.scene_change)
        b = self.right.add(right_scans, self.params.scene_change)
        if a or b:
            self.last = None  # the robot moved: the old result says nothing any more
        return a or b

    def violations(self, right_to_left, left_points, right_points):
        """Free-space violations both ways, the larger share."""
        p = self.params
        lg, rg = self.left.geometry, self.right.geometry
        right_in_left = geometry.transform_points(right_to_left, right_points)
        left_in_right = geometry.transform_points(geometry.invert(right_to_left), left_points)
        return max(free_space_violations(right_in_left, self.left.mean_ranges(), lg[0], lg[1], p.free_space_margin),
                   free_space_violations(left_in_right, self.right.mean_ranges(), rg[0], rg[1],
                                         p.free_space_margin))

    def hypotheses(self):
        return [self.initial_guess() @ geometry.se2_to_matrix(0.0, 0.0, d)
                for d in self.params.initial_yaw_hypotheses]

    def _best_alignment(self, left_sel, right_points, guesses, warm=False):
        """(score, result, right_sel, dist, overlap, violations) of the best guess, or None."""
        p = self.params
        best = None
        for guess in guesses:
            right_sel = self.alignment_points(right_points, guess)
            try:
                result = self.align(right_sel, left_sel, guess, warm)
            except ValueError:
                continue
            right_sel = self.alignment_points(right_points, result.transform)
            violations = self.violations(result.transform, left_sel, right_sel)
            dist = nearest_distances(geometry.transform_points(result.transform, right_sel), left_sel)
            overlap = dist < p.overlap_distance
            offset = self.translation_offset(result.transform)
            score = (offset <= p.max_translation_offset, -violations, int(overlap.sum()))
            if best is None or score > best[0]:
                best = (score, result, right_sel, dist, overlap, violations)
        return best

    def translation_offset(self, right_to_left):
        """[m] how far the right scanner sits from where the initial guess puts it.

        The scanners' positions are measured with a ruler; only the rotation is
        really unknown. The dock turned by 90 deg about its corner fits itself
        well and can respect free space, but it moves the right scanner by
        tens of centimetres.
        """
        return float(np.hypot(*(right_to_left[:2, 3] - self.initial_guess()[:2, 3])))

    def align(self, right_sel, left_sel, guess, warm=False):
        # From the last cycle's result the long-distance stages would only
        # risk a 90 deg alias of the dock: a warm start runs the final ones.
        coarse = self.coarse.align(right_sel, left_sel, guess, warm_start=warm)
        return self.refine(right_sel, left_sel, coarse.transform)

    def refine(self, right_sel, left_sel, right_to_left):
        """The fine stage: point-to-line onto each scanner's line model, both ways.

        Each scanner sees its own board whole and the other board only near
        the corner. Right points against the left scanner's line model, and
        left points against the right one's, each use the other scanner's
        long view as the line; the mean of the two ways weighs both boards
        alike (each way alone leans on the board whose target line is short).
        """
        p = self.params
        model = dict(max_gap=p.line_max_gap, tolerance=p.line_tolerance, min_points=p.line_min_points)
        onto_left = self.fine.align_with_normals(right_sel, *lines.line_model(left_sel, **model),
                                                 right_to_left, warm_start=True)
        onto_right = self.fine.align_with_normals(left_sel, *lines.line_model(right_sel, **model),
                                                  geometry.invert(onto_left.transform), warm_start=True)
        a = np.array(geometry.matrix_to_se2(onto_left.transform))
        b = np.array(geometry.matrix_to_se2(geometry.invert(onto_right.transform)))
        b[2] = a[2] + geometry.wrap_angle(b[2] - a[2])
        return onto_left._replace(transform=geometry.se2_to_matrix(*((a + b) / 2.0)),
                                  converged=onto_left.converged and onto_right.converged)

    def cycle(self):
        """One calibration cycle on the scans averaged so far."""
        p = self.params
        number = len(self.history) + 1
        left_points, right_points = self.left.points(), self.right.points()
        left_dock = int(self._near(left_points, self.left_to_base, p.reference_radius).sum())
        left_sel = self.alignment_points(left_points, np.eye(4))
        guesses = [self.last.right_to_left] if self.last is not None else self.hypotheses()

        def refuse(reason):
            result = CycleResult(number, np.eye(4), math.inf, math.inf, 0, math.nan, self.left.scans,
                                 None, None, False, reason)
            self.history.append(result)
            return result

        if left_dock < p.min_dock_points:
            return refuse('laser_left sees %d points within %.2f m of the robot (need %d): '
                          'is the robot standing in front of the dock?'
                          % (left_dock, p.reference_radius, p.min_dock_points))
        if len(right_points) < p.min_dock_points:
            return refuse('laser_right has %d valid points (need %d)' % (len(right_points), p.min_dock_points))

        best = self._best_alignment(left_sel, right_points, guesses, warm=True)
        if best is None:
            return refuse('alignment impossible: too few points near the robot')
        plausible = best[0][0]
        if not plausible or best[-1] > p.max_free_space_violations:
            # Neither the last result nor the initial guesses, refined with the
            # short stages only, respect free space and the mounting: the guess
            # is far off, so the long-distance stages must pull it in.
            best = max(filter(None, (best, self._best_alignment(left_sel, right_points, self.hypotheses()))),
                       key=lambda b: b[0])
        _, result, right_sel, dist, overlap, violations = best
        right_to_left = result.transform
        overlap_points = int(overlap.sum())
        rms = float(np.sqrt(np.mean(dist[overlap] ** 2))) if overlap_points else math.inf
        right_to_base = self.left_to_base @ right_to_left
        right_dock = int(self._near(right_points, right_to_base, p.reference_radius).sum())
        offset = self.translation_offset(right_to_left)

        change_xy = change_yaw = None
        if self.last is not None:
            dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(self.last.right_to_left) @ right_to_left)
            change_xy, change_yaw = math.hypot(dx, dy), abs(dyaw)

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
        elif change_xy is None:
            reason = 'first cycle: waiting for a second one that agrees'
        elif change_xy > p.max_cycle_change_xy or change_yaw > p.max_cycle_change_yaw:
            reason = ('not settled: moved %.2f mm / %.3f deg since the last cycle (limits %.1f mm / %.2f deg)'
                      % (change_xy * 1e3, math.degrees(change_yaw), p.max_cycle_change_xy * 1e3,
                         math.degrees(p.max_cycle_change_yaw)))
        accepted = reason == 'ok'
        cycle = CycleResult(number, right_to_left, float(result.fitness_score), rms, overlap_points, violations,
                            self.left.scans, change_xy, change_yaw, accepted, reason)
        if accepted:
            cycle.reference = self.reference(left_points, geometry.transform_points(right_to_left, right_points))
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

"""The calibration cycle: candidates from every start, the winner, its rival, and the checks' verdict.

Each cycle aligns the right scanner's averaged cloud onto the left one's:
a coarse point-to-line ICP (PCL) with long correspondences, which pulls in
a start tens of degrees off, from every initial guess (and from the last
cycle's result), never only from the last result; then the fine stage
(laser_node.calibration.fit) from each coarse result. Every candidate is
scored by the fit's one truncated cost over all points; the winner is
refined again from starts ~ambiguity_offset_xy / ~ambiguity_offset_yaw off,
and a different minimum that fits about as well is its rival (the cycle is
then ambiguous). The winner's evidence (laser_node.calibration.checks) is
measured once and judged by the named checks in order.

A result is judged by physics as well as by its fit: once aligned, no point
of one scanner may lie where the other scanner's beams passed through empty
space, and the right scanner must sit near where its measured mounting puts
it. The right-angle dock looks much like itself turned by 90 deg, and such a
wrong alignment can fit well; it cannot pass both. No ROS.
"""
import math
from typing import List, Optional

import numpy as np

from laser_node import geometry, lines
from laser_node.calibration.averaging import ScanPairAverage
from laser_node.calibration.checks import (RESULT_CHECKS, SCENE_CHECKS, ResultEvidence, SceneEvidence,
                                           first_refusal)
from laser_node.calibration.correspondence import free_space_violations, nearest_distances
from laser_node.calibration.fit import PoseClouds, fine_alignment
from laser_node.calibration.reference import near_robot, reference_cloud
from laser_node.calibration.result import CycleResult

# Refused before any check: no start could be refined.
NO_ALIGNMENT = 'alignment impossible: too few points near the robot'


class Calibrator:
    """Aligns cycle after cycle on the scans averaged so far.

    `params`: CalibrationParams; `coarse`: a laser_node.icp.IcpAligner
    (point-to-line with coarse-to-fine stages). The fine stage is
    fine_alignment (numpy): it fits both ways and every pose at once, which a
    pairwise ICP cannot.
    """

    def __init__(self, params, coarse):
        self.params = params
        self.coarse = coarse
        self.left_to_base = geometry.se2_to_matrix(*params.left_to_base)
        self.average = ScanPairAverage(params.scene_change, params.scene_change_share, params.poses,
                                       params.min_pose_scans)
        self.last: Optional[CycleResult] = None
        self.history: List[CycleResult] = []

    @property
    def left(self):
        """laser_left's BeamAverager at the current pose."""
        return self.average.left

    @property
    def right(self):
        """laser_right's BeamAverager at the current pose."""
        return self.average.right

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

    def alignment_points(self, points_sensor, sensor_to_left):
        """The points of one scanner (its frame) that take part in the alignment.

        The robot's own body and the room beyond the dock say nothing about the mounting.
        """
        return points_sensor[near_robot(points_sensor, self.left_to_base @ sensor_to_left,
                                        self.params.calibration_radius, self.params.self_filter_radius)]

    def add_scans(self, left_scans, right_scans):
        """Feed one cycle's scans; True if the average restarted (the scene changed).

        The two scanners restart together: a pose is one robot pose for both.
        With ~poses > 1 the finished pose is kept (when averaged long enough)
        and fitted together with the next ones.
        """
        moved = self.average.add(left_scans, right_scans)
        if moved and self.params.poses <= 1:
            self.last = None  # the robot moved: the old result says nothing any more
        return moved

    def all_poses(self):
        """(left, right) BeamAverager of every pose in use, the first (the goal) first."""
        return self.average.all_poses()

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

    def _line_model(self, points):
        p = self.params
        return lines.line_pieces(points, max_gap=p.line_max_gap, tolerance=p.line_tolerance,
                                 min_points=p.line_min_points)

    def pose_clouds(self, pose, right_to_left):
        """PoseClouds of one pose: the alignment points and their line models."""
        left = self.alignment_points(pose[0].points(), np.eye(4))
        right = self.alignment_points(pose[1].points(), right_to_left)
        return PoseClouds(left, right, self._line_model(left), self._line_model(right))

    def refine(self, right_sel, left_sel, right_to_left):
        """The fine stage on one pose's alignment points (for callers holding the points) -> FineResult."""
        p = self.params
        pose = PoseClouds(left_sel, right_sel, self._line_model(left_sel), self._line_model(right_sel))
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
            # coarse result can fall into an alias.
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

    def _winner(self, clouds, clouds_points, candidates):
        """(best FineResult, its free-space violations, its rival or None, perturbed starts refined).

        The best is the plausible candidate (near the mounting, respecting
        free space) of lowest cost. Refined again from starts off it, a better
        fit elsewhere takes its place (and it becomes the rival); a different
        minimum within ~ambiguity_cost_ratio of its cost is the rival.
        """
        p = self.params
        judged = []
        for fine in candidates:
            plausible, violations = self._plausible(fine, clouds_points)
            judged.append((fine, plausible, violations))

        def key(item):
            fine, plausible, violations = item
            return (not plausible, violations > p.max_free_space_violations, fine.cost)

        best, plausible, violations = min(judged, key=key)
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
        return best, violations, rival, perturbed

    def _evidence(self, best, violations, rival, right_points, left_overlap_points):
        """ResultEvidence of the winner: what the checks judge."""
        p = self.params
        right_to_left = best.right_to_left
        right_sel = self.alignment_points(right_points, right_to_left)
        dist = nearest_distances(geometry.transform_points(right_to_left, right_sel), left_overlap_points)
        overlap = dist < p.overlap_distance
        overlap_points = int(overlap.sum())
        rms = float(np.sqrt(np.mean(dist[overlap] ** 2))) if overlap_points else math.inf
        right_dock = int(near_robot(right_points, self.left_to_base @ right_to_left, p.reference_radius,
                                    p.self_filter_radius).sum())
        weak_sigma, weak_dir = best.weakest()
        weak_deg = math.degrees(math.atan2(weak_dir[1], weak_dir[0]) + p.left_to_base[2])
        weak_deg = (weak_deg + 90.0) % 180.0 - 90.0   # a direction, not a heading
        change_xy = change_yaw = None
        if self.last is not None:
            dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(self.last.right_to_left) @ right_to_left)
            change_xy, change_yaw = math.hypot(dx, dy), abs(dyaw)
        return ResultEvidence(p, best, rival, right_dock, self.translation_offset(right_to_left), violations,
                              overlap_points, rms, weak_sigma, weak_deg, change_xy, change_yaw)

    def cycle(self):
        """One calibration cycle on the scans averaged so far -> CycleResult (also appended to history)."""
        p = self.params
        number = len(self.history) + 1
        left_points, right_points = self.left.points(), self.right.points()
        poses = self.all_poses()
        pose_scans = tuple(int(l.scans) for l, _ in poses)

        def refuse(reason):
            result = CycleResult(number, np.eye(4), math.inf, math.inf, 0, math.nan, sum(pose_scans),
                                 None, None, False, reason, poses=len(poses), pose_scans=pose_scans)
            self.history.append(result)
            return result

        left_dock = int(near_robot(left_points, self.left_to_base, p.reference_radius, p.self_filter_radius).sum())
        failed, reason = first_refusal(SCENE_CHECKS, SceneEvidence(p, left_dock, len(right_points)))
        if failed:
            return refuse(reason)
        # One point set per pose for every candidate, so that their costs compare.
        clouds = [self.pose_clouds(pose, self.initial_guess()) for pose in poses]
        if any(len(c.left) < 3 or len(c.right) < 3 for c in clouds):
            return refuse(NO_ALIGNMENT)
        candidates = self._candidates(clouds, poses[-1])
        if not candidates:
            return refuse(NO_ALIGNMENT)
        best, violations, rival, perturbed = self._winner(clouds, [(c.left, c.right) for c in clouds], candidates)
        evidence = self._evidence(best, violations, rival, right_points, clouds[-1].left)
        failed, reason = first_refusal(RESULT_CHECKS, evidence)
        accepted = failed is None
        right_to_left = best.right_to_left
        cycle = CycleResult(number, right_to_left, best.residual_rms ** 2, evidence.rms, evidence.overlap_points,
                            violations, sum(pose_scans), evidence.change_xy, evidence.change_yaw, accepted, reason,
                            covariance=best.covariance, weak_direction=(evidence.weak_sigma, evidence.weak_deg),
                            poses=len(poses), pose_scans=pose_scans, residual_rms=best.residual_rms,
                            pairs=best.pairs, candidates=len(candidates) + len(perturbed),
                            inflation=best.inflation)
        if accepted:
            first_left, first_right = poses[0]
            cycle.reference = self.reference(first_left.points(),
                                             geometry.transform_points(right_to_left, first_right.points()))
        # A refused cycle still seeds the next one unless it is plainly wrong.
        if (violations <= p.max_free_space_violations and evidence.overlap_points >= p.min_overlap_points
                and evidence.offset <= p.max_translation_offset):
            self.last = cycle
        self.history.append(cycle)
        return cycle

    def reference(self, left_points, right_in_left):
        """Merged cloud in base_footprint within the reference radius, robot itself removed."""
        return reference_cloud(left_points, right_in_left, self.left_to_base, self.params.reference_radius,
                               self.params.self_filter_radius)

"""Beam averaging of still scanners: the calibration's and Teach's first stage.

The robot stands still, so each beam's range is averaged over every scan
since it last moved: the range noise falls with the square root of the number
of scans. A scene that changes (the operator nudged the robot, something in
view moved) restarts the average, for both scanners together, since one pose
is one robot pose for all of them (ScanPairAverage). With several poses
(~poses > 1) each finished pose is kept and fitted with the others.

The averages are kept per scanner, so more scanners are more BeamAveragers
of the same pose. No ROS: scans are LaserScan-like objects.
"""
import math

import numpy as np

from laser_node.scan import beam_angles, valid_beams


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

    def mean_variances(self):
        """Per-beam variance [m^2] of mean_ranges (the beam's scatter over its scans / their count), NaN where
        the mean is."""
        r = self.mean_ranges()
        ok = np.isfinite(r)
        n = self.count[ok]
        out = np.full(len(r), np.nan)
        scatter = np.maximum(self.sumsq[ok] / n - r[ok] ** 2, 0.0) * n / np.maximum(n - 1.0, 1.0)
        out[ok] = scatter / n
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



class ScanSetAverage:
    """Every scanner's beam averages at the robot's current pose, restarted together when it moves.

    `count`: scanners (2 for laser_left and laser_right, 4 for the industrial
    robot's corners), in the order their batches are passed to `add`.
    `scene_change` [m], `scene_change_share`: BeamAverager.changed's test of
    a moved robot. `poses`: static poses kept for one fit (1: a move drops
    the old average); with more, a finished pose averaged over at least
    `min_pose_scans` scans is kept, the first one (the goal, whose reference
    is saved) always among them.
    """

    def __init__(self, count, scene_change, scene_change_share, poses=1, min_pose_scans=1):
        self.scene_change, self.scene_change_share = scene_change, scene_change_share
        self.poses, self.min_pose_scans = poses, min_pose_scans
        self.current = tuple(BeamAverager() for _ in range(count))
        self.previous_poses = []  # tuples of each scanner's BeamAverager at the earlier static poses (poses > 1)

    @property
    def scans(self):
        """Scans averaged at the current pose by every scanner (the fewest of them)."""
        return min(a.scans for a in self.current)

    def add(self, *batches):
        """Feed one batch of each scanner's scans (in scanner order); True if the robot moved (a new average
        started)."""
        if len(batches) != len(self.current):
            raise ValueError('%d batches of scans for %d scanners: pass one batch per scanner, in order'
                             % (len(batches), len(self.current)))
        moved = any(a.changed(b, self.scene_change, self.scene_change_share) for a, b in zip(self.current, batches))
        if moved:
            if self.poses > 1 and self.scans >= self.min_pose_scans:
                # The first pose is the goal, whose reference is saved: never the one dropped.
                kept = self.previous_poses + [self.current]
                if len(kept) > self.poses - 1:
                    kept = kept[:1] + (kept[len(kept) - (self.poses - 2):] if self.poses > 2 else [])
                self.previous_poses = kept
            elif self.poses <= 1:
                self.previous_poses = []
            self.current = tuple(BeamAverager() for _ in self.current)
        for a, b in zip(self.current, batches):
            a.add(b)
        return moved

    def all_poses(self):
        """Tuples of each scanner's BeamAverager at every pose in use, the first (the goal) first."""
        return self.previous_poses + [self.current]


class ScanPairAverage(ScanSetAverage):
    """laser_left's and laser_right's beam averages (ScanSetAverage of two): `left`, `right`."""

    def __init__(self, scene_change, scene_change_share, poses=1, min_pose_scans=1):
        super().__init__(2, scene_change, scene_change_share, poses, min_pose_scans)

    @property
    def left(self):
        return self.current[0]

    @property
    def right(self):
        return self.current[1]

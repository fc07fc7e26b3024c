"""One calibration cycle's outcome: the transform, its uncertainty, and the verdict of the checks.

Read by the stopping rule (laser_node.calibration.stopping), the report
(laser_node.calibration.reporting) and the node's log. No ROS.
"""
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from laser_node import geometry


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


"""The combined cloud (thesis 4.2): both scanners in base_footprint, cropped."""
from dataclasses import dataclass

import numpy as np

from laser_node import geometry
from laser_node.params import param_field

# The TurtleBot's mountings as interface.md tells them ([x m, y m, yaw rad] in base_footprint): the
# defaults of ~left_to_base and of the simulator's scanners. A real robot measures its own.
LEFT_TO_BASE = (0.10, 0.10, 1.1781)
RIGHT_TO_BASE = (0.10, -0.10, -1.1781)

@dataclass
class CombinerParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    left_to_base: tuple = param_field(LEFT_TO_BASE, 'm, m, rad', 'pose of laser_left in base_footprint')
    crop_radius: float = param_field(2.0, 'm', 'points farther from the robot centre are dropped',
                                     low=0.0, low_open=True)
    self_filter_radius: float = param_field(0.2, 'm', "points closer are the robot's own body",
                                            low=0.0, below='crop_radius')


class ScanCombiner:
    """Merges the two scanners' points with the calibrated transform.

    right_to_left: the 4x4 of transform.txt; left_to_base: (x, y, yaw) of
    laser_left in base_footprint. Points closer than `self_filter_radius` to
    the robot centre are the robot's own body; farther than `crop_radius`
    they are room, not dock, and only slow the alignment down.
    """

    def __init__(self, right_to_left, left_to_base, crop_radius=2.0, self_filter_radius=0.2):
        self.left_to_base = geometry.se2_to_matrix(*left_to_base)
        self.right_to_base = self.left_to_base @ np.asarray(right_to_left, dtype=float)
        self.crop_radius = crop_radius
        self.self_filter_radius = self_filter_radius

    def combine_labelled(self, left_points=None, right_points=None):
        """((N,2) points in base_footprint, (N,) scanner of each: 0 left, 1 right)."""
        parts, labels = [], []
        for label, (transform, pts) in enumerate(((self.left_to_base, left_points),
                                                  (self.right_to_base, right_points))):
            if pts is not None and len(pts):
                parts.append(geometry.transform_points(transform, pts))
                labels.append(np.full(len(pts), label, dtype=np.uint8))
        if not parts:
            return np.zeros((0, 2)), np.zeros(0, dtype=np.uint8)
        points, labels = np.vstack(parts), np.concatenate(labels)
        r2 = points[:, 0] ** 2 + points[:, 1] ** 2
        keep = (r2 <= self.crop_radius ** 2) & (r2 >= self.self_filter_radius ** 2)
        return points[keep], labels[keep]

    def combine(self, left_points=None, right_points=None):
        """(N,2) points in base_footprint from either or both scanners' (M,2) points."""
        return self.combine_labelled(left_points, right_points)[0]

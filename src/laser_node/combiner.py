"""The combined cloud (thesis 4.2): every scanner's points in base_footprint, cropped.

The TurtleBot's two scanners are merged with the calibrated right -> left
transform and laser_left's mounting; a robot with N scanners gives each
one's mounting in base_footprint. Optionally time-correct
(`MotionCompensation`): each beam, taken at its scan's stamp plus its index
times time_increment, is moved with odometry to where the robot was at the
cloud's reference time, the newest scan's stamp, so that a robot driving
while its unsynchronised scanners sweep sees one rigid scene.
"""
from dataclasses import dataclass

import numpy as np

from laser_node import geometry
from laser_node.controller import OdomHistory
from laser_node.params import param_field
from laser_node.scan import laser_scan_to_points, valid_beams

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


# Odometry may lag the newest beam of a cloud by its own period and transport; beyond this the robot's
# motion is extrapolated no further [s] (a cloud then goes uncompensated).
MAX_EXTRAPOLATION = 0.15
# The velocity extrapolated over the newest odometry is measured over this much of it [s].
VELOCITY_WINDOW = 0.06


class MotionCompensation:
    """The robot's recent odometry (nav_msgs/Odometry poses in odom), to move each beam of a cloud into
    the pose of its reference time; a short history (laser_node.controller.OdomHistory)."""

    def __init__(self, horizon=1.0):
        self.history = OdomHistory(horizon)

    def add(self, stamp, pose):
        """An odometry pose (x m, y m, yaw rad) in odom at `stamp` [s]."""
        self.history.add(stamp, pose)

    def motion(self, times, reference_time):
        """(N,3) pose (x m, y m, yaw rad) of base_footprint at each of `times` [s] in base_footprint at
        `reference_time`, or None when the odometry does not cover them (none yet, too old, or more
        than MAX_EXTRAPOLATION behind)."""
        poses = self.history.poses
        if len(poses) < 2:
            return None
        stamps = np.array([t for t, _ in poses])
        xyt = np.array([p for _, p in poses], dtype=float)
        xyt[:, 2] = np.unwrap(xyt[:, 2])
        times = np.asarray(times, dtype=float)
        wanted = np.append(times, reference_time)
        if wanted.min() < stamps[0] or wanted.max() > stamps[-1] + MAX_EXTRAPOLATION:
            return None
        at = np.column_stack([np.interp(wanted, stamps, xyt[:, k]) for k in range(3)])
        ahead = wanted > stamps[-1]
        if ahead.any():
            k = max(int(np.searchsorted(stamps, stamps[-1] - VELOCITY_WINDOW, side='right')) - 1, 0)
            span = stamps[-1] - stamps[k]
            velocity = (xyt[-1] - xyt[k]) / span if span > 0.0 else np.zeros(3)
            at[ahead] = xyt[-1] + np.outer(wanted[ahead] - stamps[-1], velocity)
        reference, at = at[-1], at[:-1]
        c, s = np.cos(reference[2]), np.sin(reference[2])
        dx, dy = at[:, 0] - reference[0], at[:, 1] - reference[1]
        return np.column_stack((c * dx + s * dy, -s * dx + c * dy, at[:, 2] - reference[2]))


def beam_times(scan):
    """(N,) time [s] of each valid beam of a LaserScan, in laser_scan_to_points' order: beam i is taken at
    the header's stamp plus i * time_increment."""
    index = np.flatnonzero(valid_beams(scan.ranges, scan.range_min, scan.range_max))
    return scan.header.stamp.to_sec() + index * float(scan.time_increment)


def reference_time(scans):
    """The time a cloud of `scans` (LaserScans, None for the absent) describes [s]: the newest stamp."""
    return max(s.header.stamp.to_sec() for s in scans if s is not None)


class ScanCombiner:
    """Merges the scanners' points in base_footprint.

    right_to_left: the 4x4 of transform.txt; left_to_base: (x, y, yaw) of
    laser_left in base_footprint (the TurtleBot's two scanners; `of_scanners`
    takes N scanners' mountings). Points closer than `self_filter_radius` to
    the robot centre are the robot's own body; farther than `crop_radius`
    they are room, not dock, and only slow the alignment down.
    """

    def __init__(self, right_to_left, left_to_base, crop_radius=2.0, self_filter_radius=0.2):
        self.left_to_base = geometry.se2_to_matrix(*left_to_base)
        self.right_to_base = self.left_to_base @ np.asarray(right_to_left, dtype=float)
        self.scanner_to_base = [self.left_to_base, self.right_to_base]
        self.crop_radius = crop_radius
        self.self_filter_radius = self_filter_radius

    @classmethod
    def of_scanners(cls, scanner_to_base, crop_radius=2.0, self_filter_radius=0.2):
        """A combiner of N scanners: `scanner_to_base`, one 4x4 per scanner, its mounting in base_footprint."""
        combiner = cls(np.eye(4), (0.0, 0.0, 0.0), crop_radius, self_filter_radius)
        combiner.scanner_to_base = [np.asarray(m, dtype=float) for m in scanner_to_base]
        combiner.left_to_base, combiner.right_to_base = combiner.scanner_to_base[:2]
        return combiner

    def combine_points(self, points):
        """((N,2) points in base_footprint, (N,) scanner index of each) of one (M,2) array of points (or
        None) per scanner, in its own frame."""
        parts, labels = [], []
        for label, (transform, pts) in enumerate(zip(self.scanner_to_base, points)):
            if pts is not None and len(pts):
                parts.append(geometry.transform_points(transform, pts))
                labels.append(np.full(len(pts), label, dtype=np.uint8))
        return self._cropped(parts, labels)

    def combine_scans(self, scans, compensation=None):
        """((N,2) points in base_footprint, (N,) scanner index, compensated) of one LaserScan (or None)
        per scanner. With `compensation` (a MotionCompensation) every beam is moved to the robot's pose
        at reference_time(scans); compensated is False when its odometry does not cover them (the
        points are then merged as they are)."""
        points = [None if s is None else laser_scan_to_points(s) for s in scans]
        if compensation is None:
            return self.combine_points(points) + (False,)
        times = [beam_times(s) for s in scans if s is not None]
        motion = compensation.motion(np.concatenate(times), reference_time(scans)) if times else None
        if motion is None:
            return self.combine_points(points) + (False,)
        parts, labels, start = [], [], 0
        for label, (transform, pts) in enumerate(zip(self.scanner_to_base, points)):
            if pts is None or not len(pts):
                continue
            pts = geometry.transform_points(transform, pts)
            dx, dy, dyaw = motion[start:start + len(pts)].T
            start += len(pts)
            c, s = np.cos(dyaw), np.sin(dyaw)
            parts.append(np.column_stack((c * pts[:, 0] - s * pts[:, 1] + dx, s * pts[:, 0] + c * pts[:, 1] + dy)))
            labels.append(np.full(len(pts), label, dtype=np.uint8))
        return self._cropped(parts, labels) + (True,)

    def _cropped(self, parts, labels):
        if not parts:
            return np.zeros((0, 2)), np.zeros(0, dtype=np.uint8)
        points, labels = np.vstack(parts), np.concatenate(labels)
        r2 = points[:, 0] ** 2 + points[:, 1] ** 2
        keep = (r2 <= self.crop_radius ** 2) & (r2 >= self.self_filter_radius ** 2)
        return points[keep], labels[keep]

    def combine_labelled(self, left_points=None, right_points=None):
        """((N,2) points in base_footprint, (N,) scanner of each: 0 left, 1 right) of the two scanners."""
        return self.combine_points([left_points, right_points])

    def combine(self, left_points=None, right_points=None):
        """(N,2) points in base_footprint from either or both scanners' (M,2) points."""
        return self.combine_labelled(left_points, right_points)[0]

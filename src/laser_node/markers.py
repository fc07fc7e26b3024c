"""What rviz shows of a docking: the goal, the staging pose, the dock's outline, the state. No ROS.

The poses are planar (x, y, yaw) in one frame, the caller's (odom: the
controller's goal lives there, and it stays put while the robot drives).
laser_node_ros.markers turns them into visualization_msgs/Marker.

Colours are RGBA in [0, 1]. They are pure secondaries, unlike anything else
launch/docking.rviz draws, so that a person (and the rviz test, counting
pixels of a screenshot) tells them apart: rviz's lighting saturates a
surface facing the top-down camera, and a colour with each channel 0 or 1
stays itself.
"""
import math

import numpy as np

from laser_node.geometry import relative_se2, se2_to_matrix, transform_points
from laser_node.motion import staging_pose  # noqa: F401 (rviz shows the staging pose the retries drive to)

GOAL_COLOUR = (1.0, 0.0, 1.0, 1.0)       # magenta
STAGING_COLOUR = (0.0, 1.0, 1.0, 1.0)    # cyan
OUTLINE_COLOUR = (1.0, 1.0, 0.0, 1.0)    # yellow
TEXT_COLOUR = (1.0, 1.0, 1.0, 1.0)

# The outline keeps a point of the reference every OUTLINE_SPACING along it (the reference holds hundreds,
# a few millimetres apart: rviz needs no more to draw the boards' shape) and joins neighbours up to
# OUTLINE_MAX_GAP apart: farther, they are separate surfaces (a board's end, a shadow) and are not joined.
OUTLINE_SPACING = 0.01   # [m]
OUTLINE_MAX_GAP = 0.05   # [m]


def dock_outline(reference, goal=(0.0, 0.0, 0.0), spacing=OUTLINE_SPACING, max_gap=OUTLINE_MAX_GAP):
    """The dock's outline as (M, 2, 2) segments [m] in the frame of `goal`, from the reference's points.

    The reference is the dock as the scanners saw it from the goal (points in
    base_footprint there), so ordered by their bearing from the goal they run
    along the dock's surfaces as a scan does. Thinned to one point every
    `spacing`, neighbours up to `max_gap` apart are joined.
    """
    points = np.asarray(reference, dtype=float)
    if points.ndim != 2 or points.shape[1] < 2:
        raise ValueError('reference points: expected (N, 2) or (N, 3), got shape %s' % (points.shape,))
    points = points[:, :2]
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) < 2:
        return np.zeros((0, 2, 2))
    ordered = points[np.argsort(np.arctan2(points[:, 1], points[:, 0]))]
    kept = [ordered[0]]
    for p in ordered[1:]:
        if np.hypot(*(p - kept[-1])) >= spacing:
            kept.append(p)
    kept = np.array(kept)
    in_frame = transform_points(se2_to_matrix(*goal), kept)
    starts, ends = in_frame[:-1], in_frame[1:]
    joined = np.hypot(*(kept[1:] - kept[:-1]).T) <= max_gap
    return np.stack([starts[joined], ends[joined]], axis=1)


def state_text(state, robot=None, goal=None):
    """The state as rviz shows it above the robot, with the distance to the goal when both poses are known."""
    if robot is None or goal is None:
        return state
    dx, dy, _ = relative_se2(robot, goal)
    return '%s\n%.3f m to the goal' % (state, math.hypot(dx, dy))

"""The points near the robot and the reference cloud, as the calibration and Teach cut them.

The robot's own body (within the self-filter radius) and the room beyond
the dock say nothing about the mounting nor about the dock: only points in
the ring between the self-filter radius and a reach take part (the
alignment's calibration_radius, the reference's and the dock-in-view
check's reference_radius). No ROS.
"""
import numpy as np

from laser_node import geometry


def near_robot(points_sensor, sensor_to_base, radius, self_filter_radius):
    """Mask of the points (a scanner's frame, (N, 2)) closer than `radius` [m] to the robot centre and
    farther than `self_filter_radius` [m]; `sensor_to_base`: the scanner's 4x4 pose in base_footprint."""
    base = geometry.transform_points(sensor_to_base, points_sensor)
    r = np.hypot(base[:, 0], base[:, 1])
    return (r < radius) & (r > self_filter_radius)


def reference_cloud(left_points, right_in_left, left_to_base, reference_radius, self_filter_radius):
    """Both scanners' points (laser_left's frame) merged, in base_footprint, within `reference_radius` [m]
    and beyond `self_filter_radius` [m] (the robot itself removed): the dock as seen from the goal."""
    merged = np.vstack((left_points, right_in_left))
    base = geometry.transform_points(left_to_base, merged)
    r = np.hypot(base[:, 0], base[:, 1])
    return base[(r < reference_radius) & (r > self_filter_radius)]

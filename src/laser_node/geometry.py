"""SE(2) poses and 4x4 homogeneous matrices (REP 103: metres, radians).

A pose is (x, y, yaw). Its matrix maps points of the child frame into the
parent frame: p_parent = T @ p_child.
"""
import math

import numpy as np


def wrap_angle(angle):
    """Angle (rad) wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def quaternion_yaw(q):
    """Yaw [rad] of a quaternion (anything with x, y, z, w), e.g. a geometry_msgs/Quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def se2_to_matrix(x, y, yaw):
    """4x4 matrix of a planar pose: rotation yaw [rad] about z, then (x, y) [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0, x],
                     [s, c, 0.0, y],
                     [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def matrix_to_se2(matrix):
    """(x, y, yaw) of a 4x4 (or 3x3 planar) homogeneous matrix."""
    m = np.asarray(matrix, dtype=float)
    if m.shape == (3, 3):
        return float(m[0, 2]), float(m[1, 2]), math.atan2(m[1, 0], m[0, 0])
    if m.shape != (4, 4):
        raise ValueError('expected a 4x4 or 3x3 homogeneous matrix, got shape %s' % (m.shape,))
    return float(m[0, 3]), float(m[1, 3]), math.atan2(m[1, 0], m[0, 0])


def invert(matrix):
    """Inverse of a rigid 4x4 transform (R^T, -R^T t), exact for rotations."""
    m = np.asarray(matrix, dtype=float)
    inv = np.eye(4)
    inv[:3, :3] = m[:3, :3].T
    inv[:3, 3] = -m[:3, :3].T @ m[:3, 3]
    return inv


def transform_points(matrix, points):
    """Apply a 4x4 transform to (N,2) or (N,3) points; returns the same shape."""
    m = np.asarray(matrix, dtype=float)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError('expected (N,2) or (N,3) points, got shape %s' % (pts.shape,))
    if pts.shape[1] == 2:
        return pts @ m[:2, :2].T + m[:2, 3]
    return pts @ m[:3, :3].T + m[:3, 3]


def compose_se2(a, b):
    """Pose a (x, y, yaw) followed by pose b expressed in a's frame."""
    ax, ay, ath = a
    bx, by, bth = b
    c, s = math.cos(ath), math.sin(ath)
    return (ax + c * bx - s * by, ay + s * bx + c * by, wrap_angle(ath + bth))


def invert_se2(pose):
    """Inverse of a planar pose (x, y, yaw): the origin seen from the pose."""
    return relative_se2(pose, (0.0, 0.0, 0.0))


def relative_se2(a, b):
    """Pose b expressed in the frame of pose a (both in one common frame)."""
    ax, ay, ath = a
    bx, by, bth = b
    c, s = math.cos(ath), math.sin(ath)
    dx, dy = bx - ax, by - ay
    return (c * dx + s * dy, -s * dx + c * dy, wrap_angle(bth - ath))

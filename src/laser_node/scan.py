"""LaserScan ranges to points, with the validity rules of hokuyo_node/urg_node.

Invalid beams, all dropped:
  * +inf / NaN (hokuyo_node >= 1.7.8 maps error codes to them),
  * values below range_min: the raw SCIP error codes (0.0, 0.006, 0.007,
    0.015 m ...) that older hokuyo_node versions and urg_node publish,
  * values above range_max.
"""
import numpy as np


def beam_angles(angle_min, angle_increment, count):
    """Angle [rad] of each of `count` beams, as LaserScan defines them."""
    return angle_min + angle_increment * np.arange(count, dtype=float)


def valid_beams(ranges, range_min, range_max):
    """Boolean mask of the beams that carry a real return."""
    r = np.asarray(ranges, dtype=float)
    with np.errstate(invalid='ignore'):
        return np.isfinite(r) & (r >= range_min) & (r <= range_max)


def scan_to_points(ranges, angle_min, angle_increment, range_min, range_max):
    """(N,2) float64 points [m] in the scanner frame, one per valid beam."""
    r = np.asarray(ranges, dtype=float)
    if r.ndim != 1:
        raise ValueError('ranges must be one-dimensional, got shape %s' % (r.shape,))
    mask = valid_beams(r, range_min, range_max)
    theta = beam_angles(angle_min, angle_increment, r.size)[mask]
    rv = r[mask]
    return np.column_stack((rv * np.cos(theta), rv * np.sin(theta)))


def laser_scan_to_points(scan):
    """Points of a sensor_msgs/LaserScan (or anything with its fields)."""
    return scan_to_points(scan.ranges, scan.angle_min, scan.angle_increment,
                          scan.range_min, scan.range_max)


def check_scan(scan):
    """Reason (str) why a LaserScan cannot be used, or None.

    Checked before any use, so that one scan from a faulty driver is dropped
    instead of raising in a callback: angles and range limits must be
    numbers (NaN or inf angle_min / angle_max / angle_increment, seen from
    broken drivers, would make every beam angle wrong), the increment must
    step from angle_min towards angle_max, and the number of ranges must
    match the angle span (else the beam angles are wrong).
    """
    n = len(scan.ranges)
    if n == 0:
        return 'scan has no ranges'
    for name in ('angle_min', 'angle_max', 'angle_increment', 'range_min'):
        value = getattr(scan, name)
        if not np.isfinite(value):
            return 'scan %s is %r' % (name, value)
    if scan.angle_increment == 0.0:
        return 'scan angle_increment is 0'
    if np.isnan(scan.range_max) or not scan.range_min < scan.range_max:
        return 'scan range_min %r is not below range_max %r' % (scan.range_min, scan.range_max)
    span = (scan.angle_max - scan.angle_min) / scan.angle_increment
    if not np.isfinite(span) or span < -1.0:
        return ('scan angle_increment %r does not step from angle_min %r to angle_max %r'
                % (scan.angle_increment, scan.angle_min, scan.angle_max))
    expected = int(round(span)) + 1
    if abs(expected - n) > 1:
        return ('scan has %d ranges but angle_min..angle_max / angle_increment gives %d beams'
                % (n, expected))
    return None


check_scan_shape = check_scan  # the name the simulator's tests use

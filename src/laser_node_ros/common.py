"""Pieces every laser_node node shares: reading its parameter table, throttled logs, a clean start, TF."""
import os
import threading
import time

import rospy

from laser_node import mounting
from laser_node.params import ParameterError, check_values, unknown_names  # noqa: F401
from laser_node.pipeline import flatten


def read_params(rows):
    """{name: value} of the node's private parameters, each row's value checked (laser_node.params).

    A value outside its row's range raises ParameterError (run_node: one fatal
    line, exit 1). A private parameter that no row declares is a misspelling
    or a leftover, which the node would otherwise ignore silently: one warning
    names them all, each with the nearest known name.
    """
    given = private_params()
    warn_unknown(given, [row.name for row in rows])
    return check_values(rows, given)


def private_params():
    """{name: value} of every private parameter set for this node, nested names joined with '/'."""
    return flatten(rospy.get_param('~', {}) or {})


def warn_unknown(given, known):
    """One warning naming the private parameters in `given` that are not in `known`, with guesses."""
    unknown = unknown_names(sorted(given), known)
    if unknown:
        rospy.logwarn('%s: ignoring unknown private parameters: %s', rospy.get_name(), ', '.join(
            '~%s%s' % (name, ' (did you mean ~%s?)' % guess if guess else '') for name, guess in unknown))


def left_mounting(values):
    """4x4 of laser_left in base_footprint; with ~use_tf read once from TF and put in values['left_to_base'].

    Without ~use_tf it is ~left_to_base on the floor (height 0: laser_node is
    planar). With it the transform must be on TF within ~tf_timeout [s] (wall
    clock, so a simulated clock that has not started cannot hang the start):
    otherwise ParameterError naming the frames and what to do (run_node: one
    fatal line, exit 1). A scanner leaning from the floor plane is refused
    (laser_node.mounting.planar_mounting).
    """
    if not values['use_tf']:
        return mounting.left_matrix(values['left_to_base'])
    parent, child = mounting.BASE_FRAME, mounting.LEFT_FRAME
    import tf2_ros
    buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buffer)
    deadline = time.monotonic() + values['tf_timeout']
    try:
        while True:
            found, why = buffer.can_transform_core(parent, child, rospy.Time(0))[:2]
            if found or time.monotonic() >= deadline or rospy.is_shutdown():
                break
            time.sleep(0.05)
        if not found:
            raise ParameterError(
                'no transform %s -> %s on TF within %.1f s (~use_tf is true; tf2: %s). Publish the scanners\' '
                'mountings (the robot\'s URDF through robot_state_publisher, or `rosrun tf2_ros '
                'static_transform_publisher x y z yaw pitch roll %s %s`), raise ~tf_timeout if they come late, or '
                'set ~use_tf false and ~left_to_base to the measured mounting'
                % (parent, child, values['tf_timeout'], why.strip() or 'not found', parent, child))
        t = buffer.lookup_transform(parent, child, rospy.Time(0)).transform
    finally:
        listener.unregister()  # read once: the mounting is fixed while the node runs
    matrix = mounting.pose_matrix((t.translation.x, t.translation.y, t.translation.z),
                                  (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))
    given, values['left_to_base'] = values['left_to_base'], mounting.planar_mounting(matrix, parent, child)
    rospy.loginfo('%s: laser_left mounting from TF (%s -> %s): x %.4f m, y %.4f m, yaw %.4f rad '
                  '(~left_to_base %s not used)', rospy.get_name(), parent, child, *values['left_to_base'],
                  list(given))
    return matrix


def path_value(values, name):
    """A file path parameter with ~ expanded, absolute."""
    return os.path.abspath(os.path.expanduser(values[name]))


class ThrottledLog:
    """One log line per key per `period` [s]: a fault in every message is said once, not at 10 Hz.

    The next line for a key says how many were held back since the last one.
    """

    def __init__(self, period=10.0):
        self.period = period
        self.lock = threading.Lock()
        self.last = {}
        self.held = {}

    def __call__(self, log, key, message):
        now = time.monotonic()
        with self.lock:
            if key in self.last and now - self.last[key] < self.period:
                self.held[key] = self.held.get(key, 0) + 1
                return False
            held = self.held.pop(key, 0)
            self.last[key] = now
        log(message + (' (%d more since the last report)' % held if held else ''))
        return True


def run_node(name, node_class):
    """Start a node and turn foreseeable faults into one clear message and exit status 1."""
    from laser_node.files import TransformFileError
    rospy.init_node(name)
    try:
        node = node_class()
    except (ParameterError, TransformFileError, ValueError, OSError) as exc:
        rospy.logfatal('%s: %s', rospy.get_name(), exc)
        raise SystemExit(1)
    return node

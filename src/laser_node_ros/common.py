"""Pieces every laser_node node shares: reading its parameter table, throttled logs, a clean start."""
import os
import threading
import time

import rospy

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

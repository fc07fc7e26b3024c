"""Pieces every laser_node node shares: parameters, file paths, ICP set-up."""
import math
import os

import rospy

DEFAULT_DIR = os.path.join('~', '.ros', 'laser_node')
DEFAULT_TRANSFORM_FILE = os.path.join(DEFAULT_DIR, 'transform.txt')
DEFAULT_REFERENCE_FILE = os.path.join(DEFAULT_DIR, 'reference.pcd')


class ParameterError(ValueError):
    """A ~parameter has a value the node cannot use."""


def param(name, default):
    """Private parameter `~name`, checked to have the default's type.

    A wrong type is a configuration fault the user can fix, so it gets a
    message naming the parameter instead of a traceback later on.
    """
    value = rospy.get_param('~' + name, default)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParameterError('~%s must be true or false, got %r' % (name, value))
    elif isinstance(default, (int, float)) and not isinstance(default, bool):
        finite = math.isfinite(default)  # an infinite default (no limit) may stay infinite
        if (isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value)
                or (finite and not math.isfinite(value))):
            raise ParameterError('~%s must be a %snumber, got %r' % (name, 'finite ' if finite else '', value))
        value = type(default)(value) if isinstance(default, float) else value
    elif isinstance(default, (list, tuple)):
        # A non-empty tuple default fixes the length (a pose); a list or () takes any length.
        fixed = isinstance(default, tuple) and len(default) > 0
        if (not isinstance(value, (list, tuple)) or (fixed and len(value) != len(default))
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise ParameterError('~%s must be a list of %s numbers like %r, got %r'
                                 % (name, len(default) if fixed else 'any', list(default), value))
        value = tuple(float(v) for v in value)
    elif isinstance(default, str) and not isinstance(value, str):
        raise ParameterError('~%s must be a string, got %r' % (name, value))
    return value


def path_param(name, default):
    """A file path parameter with ~ expanded."""
    return os.path.abspath(os.path.expanduser(param(name, default)))


ICP_DEFAULTS = {
    # ICP settings shared by calibration and aligner; see config/*.yaml.
    'metric': 'point_to_line',
    'max_iterations': 50,
    'transformation_epsilon': 1e-8,
    'euclidean_fitness_epsilon': 1e-10,
    'max_correspondence_distance': 0.1,
    'voxel_size': 0.01,
    'normal_radius': 0.04,
    'coarse_distances': [1.0, 0.5],
    'coarse_max_iterations': 10,
    'fitness_max_range': float('inf'),
}


def icp_params(prefix='icp/', defaults=None):
    """ICP settings from `~icp/...` parameters."""
    values = dict(ICP_DEFAULTS)
    values.update(defaults or {})
    return {k: param(prefix + k, v) for k, v in values.items()}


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

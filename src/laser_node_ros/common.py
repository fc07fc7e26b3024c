"""Pieces every laser_node node shares: parameters, file paths, ICP set-up."""
import os

import rospy

from laser_node.params import ParameterError, coerce  # noqa: F401 (ParameterError: the nodes raise it)

DEFAULT_DIR = os.path.join('~', '.ros', 'laser_node')
DEFAULT_TRANSFORM_FILE = os.path.join(DEFAULT_DIR, 'transform.txt')
DEFAULT_REFERENCE_FILE = os.path.join(DEFAULT_DIR, 'reference.pcd')


def param(name, default):
    """Private parameter `~name`, checked to have the default's type (laser_node.params)."""
    return coerce(name, rospy.get_param('~' + name, default), default)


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

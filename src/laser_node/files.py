"""transform.txt, mountings.yaml and atomic file writes.

transform.txt (the contract): a 4x4 homogeneous matrix, 4 lines of 4
whitespace-separated numbers that numpy.loadtxt reads; it maps points of
laser_right into laser_left.

mountings.yaml (the contract's industrial robot): the joint calibration of N
scanners, each scanner's [x m, y m, yaw rad] in base_footprint and its 3x3
covariance of (x, y, yaw), in the scanner list's order (write_mountings).
"""
import math
import os
import tempfile

import numpy as np
import yaml

# The contract's default paths (interface.md, Files); ~ is expanded where a path is used.
DEFAULT_DIR = os.path.join('~', '.ros', 'laser_node')
DEFAULT_TRANSFORM_FILE = os.path.join(DEFAULT_DIR, 'transform.txt')
DEFAULT_REFERENCE_FILE = os.path.join(DEFAULT_DIR, 'reference.pcd')
DEFAULT_DOCKS_DIR = os.path.join(DEFAULT_DIR, 'docks')
DEFAULT_MOUNTINGS_FILE = os.path.join(DEFAULT_DIR, 'mountings.yaml')

class TransformFileError(ValueError):
    """transform.txt is missing or not a rigid planar 4x4 matrix."""


def atomic_write(path, write):
    """Write a file so that a reader never sees half of it.

    `write(tmp_path)` writes the whole content to a temporary file in the same
    directory; only when it returns is the file renamed over `path`. If it
    raises, the old file (if any) is left as it was.
    """
    path = os.path.abspath(os.path.expanduser(path))
    directory = os.path.dirname(path)
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', suffix='.tmp', dir=directory)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, 'rb+') as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def check_writable(path):
    """Reason (str) why `path` cannot be written, or None; creates no file.

    Checked before a calibration starts so that an operator does not align for
    minutes and then lose the result to a permission error.
    """
    path = os.path.abspath(os.path.expanduser(path))
    directory = os.path.dirname(path)
    probe = directory
    while not os.path.isdir(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if os.path.exists(directory) and not os.path.isdir(directory):
        return '%s is not a directory' % directory
    if not os.access(probe, os.W_OK | os.X_OK):
        return 'directory %s is not writable' % probe
    if os.path.isdir(path):
        return '%s is a directory' % path
    if os.path.exists(path) and not os.access(path, os.W_OK):
        return '%s exists and is not writable' % path
    return None


def write_transform(path, matrix):
    """Save a 4x4 transform to `path` atomically (numpy.savetxt format)."""
    m = np.asarray(matrix, dtype=float)
    problem = transform_problem(m) if m.shape == (4, 4) else 'is not 4x4'
    if problem:
        raise ValueError('the transform %s, refused: %r' % (problem, m))
    return atomic_write(path, lambda tmp: np.savetxt(tmp, m, fmt='%.12g'))


# Two scanners on one robot: the right one cannot be farther than this from the
# left one. A larger offset (1e300 from a corrupt file) is no mounting at all.
MAX_SCANNER_DISTANCE = 10.0  # [m]


def transform_problem(m):
    """Why a 4x4 matrix is not a usable right -> left transform (str), or None.

    It must be finite and rigid: an orthonormal rotation of determinant +1 (a
    mirrored matrix, determinant -1, is orthonormal too, but no mounting turns
    a scanner inside out; it would flip the right scan), last row 0 0 0 1, and
    a translation a robot can carry (MAX_SCANNER_DISTANCE).
    """
    if not np.all(np.isfinite(m)):
        return 'contains NaN or inf'
    rotation = m[:3, :3]
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or not np.allclose(m[3], [0, 0, 0, 1],
                                                                                         atol=1e-9):
        return 'is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)'
    determinant = float(np.linalg.det(rotation))
    if determinant < 0.0:
        return 'is a mirror image, not a rotation (determinant %.3f)' % determinant
    distance = float(np.linalg.norm(m[:3, 3]))
    if distance > MAX_SCANNER_DISTANCE:
        return ('puts laser_right %.3g m from laser_left (more than %.0f m: not a mounting on one robot)'
                % (distance, MAX_SCANNER_DISTANCE))
    return None


def read_transform(path):
    """Load and check a 4x4 rigid transform; TransformFileError says what is wrong."""
    path = os.path.expanduser(path)
    how_to_fix = ('run the calibration at the goal to make it '
                  '(roslaunch laser_node calibration.launch transform_file:=%s)' % path)
    if not os.path.exists(path):
        raise TransformFileError('transform file %s does not exist: %s' % (path, how_to_fix))
    try:
        m = np.loadtxt(path, dtype=float, ndmin=2)
    except (ValueError, OSError) as exc:
        raise TransformFileError('transform file %s is not readable as numbers (%s): %s'
                                 % (path, exc, how_to_fix))
    if m.shape != (4, 4):
        raise TransformFileError('transform file %s holds a %dx%d matrix, expected 4 lines of 4 numbers: %s'
                                 % (path, m.shape[0], m.shape[1], how_to_fix))
    problem = transform_problem(m)
    if problem:
        raise TransformFileError('transform file %s %s: %s' % (path, problem, how_to_fix))
    return m


class MountingsFileError(ValueError):
    """mountings.yaml is missing or does not hold a mounting and a covariance per scanner."""


def _mounting_problem(name, mounting, covariance):
    """Why one scanner's entry cannot be saved or used (str), or None."""
    m = np.asarray(mounting, dtype=float)
    c = np.asarray(covariance, dtype=float)
    if m.shape != (3,) or not np.all(np.isfinite(m)):
        return '%s: the mounting must be 3 finite numbers [x m, y m, yaw rad], got %r' % (name, mounting)
    if math.hypot(m[0], m[1]) > MAX_SCANNER_DISTANCE:
        return ('%s: %.3g m from base_footprint (more than %.0f m: not a mounting on one robot)'
                % (name, math.hypot(m[0], m[1]), MAX_SCANNER_DISTANCE))
    if c.shape != (3, 3) or not np.all(np.isfinite(c)):
        return '%s: the covariance must be a finite 3x3 matrix of (x, y, yaw), got %r' % (name, covariance)
    if not np.allclose(c, c.T, atol=1e-15) or np.linalg.eigvalsh(c).min() < -1e-15:
        return '%s: the covariance is not symmetric positive semi-definite: %r' % (name, c.tolist())
    return None


def write_mountings(path, mountings, covariances, gauge, loop_closure=None):
    """Save every scanner's mounting in base_footprint and its covariance to `path` atomically.

    `mountings`: {name: (x m, y m, yaw rad)} in the scanner list's order;
    `covariances`: {name: 3x3}; `gauge`: the scanner held at its measured
    mounting; `loop_closure`: ((x m, y m, yaw rad), (xy m, yaw rad) 1-sigma)
    of the ring, or None. Raises ValueError (nothing written) for an entry
    that is no mounting.
    """
    entries = []
    for name, mounting in mountings.items():
        problem = _mounting_problem(name, mounting, covariances.get(name))
        if problem:
            raise ValueError('mountings refused, nothing written: ' + problem)
        entries.append({'name': name, 'xyz_yaw': [float(v) for v in mounting],
                        'covariance': [[float(v) for v in row] for row in np.asarray(covariances[name])]})
    data = {'frame': 'base_footprint', 'gauge': gauge, 'scanners': entries}
    if loop_closure is not None:
        (x, y, yaw), (sigma_xy, sigma_yaw) = loop_closure
        data['loop_closure'] = {'xyz_yaw': [float(x), float(y), float(yaw)],
                                'sigma_xy_yaw': [float(sigma_xy), float(sigma_yaw)]}

    def write(tmp):
        with open(tmp, 'w') as f:
            f.write('# laser_node joint calibration: each scanner in base_footprint, xyz_yaw [m, m, rad] (the\n'
                    '# mounting, z left out: the calibration is planar) and its 3x3 covariance of (x m, y m,\n'
                    '# yaw rad); the gauge is held at its measured mounting (covariance zero). loop_closure: the\n'
                    '# neighbouring pairs fitted alone, composed around the robot [m, m, rad], and its 1-sigma\n'
                    '# [m, rad].\n')
            yaml.safe_dump(data, f, default_flow_style=None, sort_keys=False, width=120)
    return atomic_write(path, write)


def read_mountings(path):
    """({name: (x, y, yaw)} in the file's order, {name: 3x3 covariance}) of a mountings.yaml;
    MountingsFileError says what is wrong."""
    path = os.path.expanduser(path)
    how_to_fix = 'run the joint calibration at the goal to make it (laser_node.calibration.JointCalibrator)'
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except OSError as exc:
        raise MountingsFileError('mountings file %s cannot be read (%s): %s' % (path, exc, how_to_fix))
    except yaml.YAMLError as exc:
        raise MountingsFileError('mountings file %s is not YAML (%s): %s' % (path, exc, how_to_fix))
    entries = data.get('scanners') if isinstance(data, dict) else None
    if not isinstance(entries, list) or not entries:
        raise MountingsFileError('mountings file %s has no list of scanners: %s' % (path, how_to_fix))
    mountings, covariances = {}, {}
    for entry in entries:
        if not isinstance(entry, dict) or not {'name', 'xyz_yaw', 'covariance'} <= set(entry):
            raise MountingsFileError('mountings file %s: each scanner needs name, xyz_yaw and covariance, got %r'
                                     % (path, entry))
        try:
            problem = _mounting_problem(entry['name'], entry['xyz_yaw'], entry['covariance'])
        except (TypeError, ValueError):
            problem = '%s: xyz_yaw and covariance must be numbers' % entry['name']
        if problem:
            raise MountingsFileError('mountings file %s: %s' % (path, problem))
        mountings[entry['name']] = tuple(float(v) for v in entry['xyz_yaw'])
        covariances[entry['name']] = np.asarray(entry['covariance'], dtype=float)
    return mountings, covariances

"""transform.txt and atomic file writes.

transform.txt (the contract): a 4x4 homogeneous matrix, 4 lines of 4
whitespace-separated numbers that numpy.loadtxt reads; it maps points of
laser_right into laser_left.
"""
import os
import tempfile

import numpy as np

# The contract's default paths (interface.md, Files); ~ is expanded where a path is used.
DEFAULT_DIR = os.path.join('~', '.ros', 'laser_node')
DEFAULT_TRANSFORM_FILE = os.path.join(DEFAULT_DIR, 'transform.txt')
DEFAULT_REFERENCE_FILE = os.path.join(DEFAULT_DIR, 'reference.pcd')
DEFAULT_DOCKS_DIR = os.path.join(DEFAULT_DIR, 'docks')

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

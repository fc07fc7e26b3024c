"""Planar ICP of 2D laser scans, over PCL's ``pcl::IterativeClosestPoint``.

The work is done in C++ (``laser_node._icp``: PCL 1.13, a nanoflann k-d tree
behind PCL's search interface); this module is its documented face.

Conventions
-----------
* Points are numpy arrays of shape (N, 2) or (N, 3), float32 or float64, in
  metres, converted without a Python loop. The alignment is planar: a z
  column is ignored (treated as 0).
* Every transform is a 4x4 homogeneous float64 matrix that is a rotation about
  z plus an x/y translation (no z, roll or pitch), in every mode: the
  estimators only produce such transforms, results are projected onto SE(2)
  anyway, and so is a non-planar ``initial_guess``. An ``initial_guess`` may
  also be given as ``(x, y, yaw)``.
* ``align(source, target, guess)`` returns the transform mapping *source*
  points onto *target*; ``guess`` is the same kind of transform.
* Bad input (empty or too small clouds, NaN/inf, wrong shapes or dtypes, a
  bad guess, bad parameters) raises ``ValueError`` naming the array and the
  fault (the binding checks every array once); nothing crashes. Calls release the
  GIL while they work.

Settings are the keywords of ``IcpAligner``: the fields of ``IcpParams``,
which holds their one set of defaults, units and ranges. Why the metrics,
stages and radii are what they are, with the measurements: bench/README.md.

Metrics (``metric=``)
---------------------
``'point_to_point'``
    Plain PCL ICP: nearest-neighbour pairs and a closed-form rigid fit (PCL's
    ``TransformationEstimation2D``: the default SVD's least squares, in the
    plane; on a flat cloud the 3D SVD can turn a reflection into a 180 deg
    roll). The thesis' ICP. It converges slowly (linearly) near the optimum.
``'point_to_line'``
    The same PCL ICP with a 2D line normal on every target point: total least
    squares (2D PCA) of the target's neighbours within ``normal_radius``, in
    the XY plane, z = 0, facing the origin. The error is the point-to-plane
    one minimised in x, y and yaw only: a linearised least-squares step like
    PCL's ``TransformationEstimationPointToPlaneLLS`` restricted to 3 unknowns
    (the 6-DoF one is singular on flat clouds). Each target point is also
    moved onto its fitted line: with a dense noisy target the nearest
    neighbour of a noisy source point tends to lie on the same side of the
    line, hiding part of the offset, and ICP creeps. A target point with no
    neighbour within ``normal_radius`` keeps a zero normal and constrains
    nothing. Too large a radius blurs small features (the dock's battens and
    corner), too small a one is noisy on sparse clouds.

Stages (``coarse_distances=``, ``warm_start=``)
-----------------------------------------------
Before the final stage (``max_correspondence_distance``, the chosen metric,
up to ``max_iterations``), point-to-point stages run with each distance in
``coarse_distances``, up to ``coarse_max_iterations`` each, each starting
where the previous ended. Long pairs pull in a far start; point-to-point
because its basin on the right-angle dock is wider (point-to-line pairs slide
along boards and walls into 45 / 90 deg aliases). The final short pairs keep
clutter out of the estimate. A frame whose guess is already close (the
previous frame's converged result) passes ``warm_start=True`` and runs only
the final stage. ``coarse_distances=()`` gives plain single-stage PCL ICP.

Result (``IcpResult``)
----------------------
``transform`` as above; ``fitness_score`` is PCL's ``getFitnessScore()``: the
mean squared distance [m^2] from every (filtered) source point, moved by the
result, to its nearest target point, no distance cut-off; ``rms`` is its
square root [m]. ``converged`` is True when a convergence criterion
(transformation_epsilon or euclidean_fitness_epsilon, PCL's meaning) was met
in the final stage before its iteration cap: PCL's own ``hasConverged()``
also says True after running out of iterations; this does not. It is False
too when a stage found fewer than 3 pairs within its distance.
``iterations`` counts all stages.

The docking pattern: the reference
----------------------------------
The thesis aligns the dock reference (the ICP *source*) onto each live cloud
(the *target*): the result maps goal-frame points into the robot frame, the
goal's pose. The binding computes that transform the other way round, because
the reference never changes: ``set_reference`` filters it and builds its k-d
tree, line normals and line-smoothed points once, and a grid of its nearest
points at ``max_correspondence_distance`` (each small cell lists the
reference points that can be nearest to a query in it: the final stage's
pairs read a few candidates instead of searching the tree), so that each
frame only aligns the live cloud onto it (no tree or normals of a noisy live
cloud to build per frame) and inverts the result. The pairs are exactly the
nearest points a k-d tree gives. ``align_reference_onto(live, guess)``
does both::

    icp = IcpAligner(voxel_size=0.01)
    icp.set_reference(reference_points)              # once
    pose, tracking = np.eye(4), False                # reference -> live
    for live in frames:
        r = icp.align_reference_onto(live, pose, warm_start=tracking)
        tracking = r.converged and r.fitness_score < threshold
        if tracking:
            pose = r.transform                       # next frame's guess

There, ``guess`` and ``transform`` both map reference points into the live
frame (as if the reference had been aligned onto the live cloud), and the
fitness is measured from the reference's side (reference points against the
live cloud, same definition as PCL's; in point_to_line the reference points
are the filtered ones moved onto their lines), so walls and clutter in the
live cloud away from the dock do not count against it. That fitness is what the
controller's ``fitness_threshold`` compares with.

PCD files
---------
``read_pcd`` / ``write_pcd`` go through ``pcl::io`` (PCD v0.7, fields x y z,
float32). ``write_pcd`` is atomic; errors raise ``PcdError`` (a ValueError)
naming the path.
"""
import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from laser_node import _icp
from laser_node.files import atomic_write
from laser_node.params import param_field

__all__ = ['IcpAligner', 'IcpParams', 'IcpResult', 'PcdError', 'METRICS', 'read_pcd', 'write_pcd',
           'planar_transform', 'planar_pose']

METRICS = ('point_to_point', 'point_to_line')


@dataclass
class IcpParams:
    """The IcpAligner settings the nodes read as ~icp/... (each node with its own defaults, config/*.yaml)."""
    metric: str = param_field('point_to_line', '', 'final stage metric', choices=METRICS)
    max_iterations: int = param_field(50, '', 'iterations of the final stage', low=1)
    transformation_epsilon: float = param_field(1e-8, 'm^2', 'converged when the squared step is below', low=0.0)
    euclidean_fitness_epsilon: float = param_field(1e-10, '', 'converged when the relative MSE change is below',
                                                   low=0.0)
    max_correspondence_distance: float = param_field(0.1, 'm', 'pairs farther apart are ignored (final stage)',
                                                     low=0.0, low_open=True)
    voxel_size: float = param_field(0.01, 'm', 'VoxelGrid leaf on the live cloud (0: none)', low=0.0)
    normal_radius: float = param_field(0.04, 'm', 'neighbourhood of the 2D line fits', low=0.0, low_open=True)
    coarse_distances: list = param_field([1.0, 0.5], 'm', 'point-to-point stages before the final one',
                                         low=0.0, low_open=True)
    coarse_max_iterations: int = param_field(10, '', 'iterations of each coarse stage', low=1)
    fitness_max_range: float = param_field(float('inf'), 'm', "PCL getFitnessScore's max_range",
                                           low=0.0, low_open=True)


class IcpResult(NamedTuple):
    """Outcome of one alignment."""
    transform: np.ndarray   #: 4x4 float64, planar; maps source onto target
    fitness_score: float    #: PCL's getFitnessScore(): mean squared NN distance [m^2]
    rms: float              #: sqrt(fitness_score) [m]
    converged: bool         #: a convergence criterion was met before max_iterations
    iterations: int         #: ICP iterations, all stages together
    inlier_fraction: float  #: align_reference_onto: share of the reference within fitness_max_range; else NaN


class PcdError(ValueError):
    """A PCD file is missing, unreadable, or not a PCL x y z cloud."""


def _guess(initial_guess):
    # (x, y, yaw) is this API's shorthand. Everything else goes to the binding
    # as given: it checks every array once (dtype, shape, NaN, point count)
    # and names what is wrong.
    try:
        g = np.asarray(initial_guess, dtype=float)
    except (TypeError, ValueError):
        return initial_guess
    return planar_transform(*g) if g.shape == (3,) else initial_guess


def _result(t):
    return IcpResult(np.asarray(t[0]), float(t[1]), float(t[2]), bool(t[3]), int(t[4]), float(t[5]))


class IcpAligner:
    """Planar PCL ICP, configured once and run many times.

    Parameters (keyword only, the fields of IcpParams: their defaults, units
    and ranges are there; see also the module docstring):
      max_iterations: iteration cap of the final stage.
      transformation_epsilon: PCL's: stop when an iteration moves less than
          sqrt(this) metres and rotates less than acos(1 - this).
      euclidean_fitness_epsilon: PCL's: stop when the pairs' mean squared
          distance changes by less than this fraction between iterations.
      max_correspondence_distance: [m] pairs farther apart are ignored in the
          final stage.
      metric: 'point_to_line' or 'point_to_point'.
      normal_radius: [m] neighbourhood of the target's line fit.
      voxel_size: [m] PCL VoxelGrid leaf for source and target; 0 = no filter.
      coarse_distances: [m] point-to-point stages before the final one.
      coarse_max_iterations: iteration cap of each coarse stage.
      fitness_max_range: [m] PCL's getFitnessScore(max_range): only points
          with a partner this close count in fitness_score (inf: all, PCL's
          default); align_reference_onto also gives the share that has one.

    Invalid parameters raise ValueError. Methods may be called from several
    threads at once; set_reference swaps the reference atomically.
    """

    def __init__(self, **settings):
        # IcpParams holds the one set of defaults (the binding has none); an
        # unknown keyword is a TypeError, as for any function.
        self.params = p = IcpParams(**settings)
        self._impl = _icp.Aligner(
            max_iterations=int(p.max_iterations),
            transformation_epsilon=float(p.transformation_epsilon),
            euclidean_fitness_epsilon=float(p.euclidean_fitness_epsilon),
            max_correspondence_distance=float(p.max_correspondence_distance),
            metric=p.metric, normal_radius=float(p.normal_radius), voxel_size=float(p.voxel_size),
            coarse_distances=[float(d) for d in p.coarse_distances],
            coarse_max_iterations=int(p.coarse_max_iterations),
            fitness_max_range=float(p.fitness_max_range))

    def align(self, source, target, initial_guess=None, warm_start=False):
        """Align `source` onto `target` (both prepared for this call) -> IcpResult.

        warm_start=True skips the coarse stages: for a guess already within a
        few cm / deg, such as the previous frame's result.
        """
        return _result(self._impl.align(source, target,
                                         _guess(initial_guess), bool(warm_start)))

    def align_with_normals(self, source, target, target_normals, initial_guess=None, warm_start=False):
        """Point-to-line onto a target whose line model the caller made -> IcpResult.

        `target_normals` (N, 2) holds each target point's unit line normal (a
        zero row: the point constrains nothing), used instead of the fits
        within normal_radius, and the target points are used as given: for
        lines fitted over whole straight segments (laser_node.lines), which
        average the target's noise far better than a local fit. Needs
        metric='point_to_line' and voxel_size=0.
        """
        return _result(self._impl.align_with_normals(
            source, target,
            target_normals, _guess(initial_guess), bool(warm_start)))

    def set_reference(self, points):
        """Keep `points` as the reference: filtered, its search tree and normals built once.

        It is the fixed cloud later ones are aligned with (the ICP target of
        align_to_reference and align_reference_onto).
        """
        self._impl.set_reference(points)

    @property
    def has_reference(self):
        return self._impl.has_reference

    def reference_points(self):
        """The stored reference after the voxel filter, (M, 3) float64, z = 0 (point_to_line: moved onto its lines)."""
        return self._impl.reference_points()

    def reference_normals(self):
        """Its 2D line normals, (M, 3) float64 (zeros in point_to_point mode)."""
        return self._impl.reference_normals()

    def align_to_reference(self, source, initial_guess=None, warm_start=False):
        """Align `source` onto the stored reference -> IcpResult (source -> reference)."""
        return _result(self._impl.align_to_reference(source, _guess(initial_guess), bool(warm_start)))

    def align_reference_onto(self, live, initial_guess=None, warm_start=False):
        """Pose of the stored reference in the live cloud's frame.

        Aligns `live` onto the reference (its tree is already built) and
        inverts the result (the module docstring says why). `initial_guess` and the returned transform both map
        reference points into the live frame; the fitness is the reference's
        (reference points against the live cloud). See the module docstring.
        """
        return _result(self._impl.align_reference_onto(live,
                                                       _guess(initial_guess), bool(warm_start)))


def planar_transform(x, y, yaw):
    """4x4 homogeneous matrix of a rotation `yaw` [rad] about z then (x, y) [m]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def planar_pose(transform):
    """(x, y, yaw) of a 4x4 transform, projected onto the plane."""
    t = np.asarray(transform, dtype=float)
    return (float(t[0, 3]), float(t[1, 3]),
            float(np.arctan2(t[1, 0] - t[0, 1], t[0, 0] + t[1, 1])))


def read_pcd(path):
    """Points of a PCD file (any PCL PCD with fields x y z) as (N, 3) float64.

    Raises PcdError naming the path when it is missing, unreadable or corrupt.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise PcdError('%s: no such file' % path)
    if os.path.isdir(path):
        raise PcdError('%s: is a directory, not a PCD file' % path)
    if not os.access(path, os.R_OK):
        raise PcdError('%s: not readable (permission denied)' % path)
    try:
        return _icp.read_pcd(path)
    except _icp.PcdIoError as e:
        raise PcdError('%s: %s' % (path, e)) from None


def write_pcd(path, points, binary=True):
    """Write (N, 2) or (N, 3) points as a PCL PCD v0.7 file, fields x y z (float32).

    Atomic: the file is written to a temporary file in the same directory and
    renamed over `path`, so a reader never sees half a file and a failed write
    leaves the old file as it was. (N, 2) points get z = 0. `binary=False`
    writes PCD's ASCII form (9 significant digits: float32 exact).
    Bad points raise ValueError; a failed write raises PcdError.
    """
    path = os.path.abspath(os.fspath(path))

    def write(tmp):
        try:
            _icp.write_pcd(tmp, points, bool(binary))
        except _icp.PcdIoError as e:
            raise PcdError('%s: %s' % (path, e)) from None
    try:
        return atomic_write(path, write)
    except IsADirectoryError:
        raise PcdError('%s is a directory' % path) from None

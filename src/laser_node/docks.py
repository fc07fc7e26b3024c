"""Named docks: a folder per taught dock, and teaching one. No ROS.

Layout (`~docks_dir`, default ~/.ros/laser_node/docks/): `<id>/reference.pcd`
(as the calibration's, base_footprint, within the reference radius) and
`<id>/dock.yaml`: when it was taught, the right -> left transform it was
taught with, the scan pairs averaged, its point count and, when known, the
goal's pose in `odom` and in the map frame (`goal_in_map`, `map_frame`: what
a Dock goal navigates by) at teaching time; on a robot of N scanners
`mountings` (each one's pose in base_footprint) in place of the transform.
A dock taught with another transform than the current transform.txt (other
mountings than the scan_combiner's) is stale: its reference would put the dock
where the combined cloud no longer does, so it is refused until taught again.
The default dock (id '') is the calibration's reference.pcd, which the
calibration writes together with the transform.

A dock is written whole or not at all: into a new folder beside it, then
renamed over the old one, so a failed teach never leaves a reference and a
dock.yaml that disagree, nor loses the dock it was to replace.
"""
import datetime
import os
import re
import shutil
import tempfile

import numpy as np
import yaml

from laser_node import files, geometry, icp
from laser_node.calibration.averaging import ScanPairAverage, ScanSetAverage
from laser_node.calibration.reference import near_robot, reference_cloud

ID_PATTERN = re.compile(r'^[A-Za-z0-9_-]{1,64}$')
# A transform.txt read back is the same one to print precision (files.write_transform: %.9g).
SAME_TRANSFORM = 1e-6

# Teach's and the database's answers (action/Teach.action holds the same numbers).
(TEACH_NONE, TEACH_EXISTS, TEACH_NOT_STATIC, TEACH_DOCK_NOT_SEEN, TEACH_NOT_CALIBRATED, TEACH_BAD_ID,
 TEACH_CANCELLED, TEACH_BUSY, TEACH_TIMEOUT) = range(9)


class DockError(ValueError):
    """A dock that cannot be used; `code` says which (laser_node.docking's result codes)."""

    def __init__(self, code, message):
        super().__init__(message)
        self.code = code


def mounting_rows(mountings):
    """{name: [x m, y m, yaw rad]} as dock.yaml keeps them, of {name: pose} (any sequences of numbers)."""
    return {str(name): [float(v) for v in pose] for name, pose in mountings.items()}


class DockDatabase:
    """The taught docks in `folder`. `mountings`, for a robot of N scanners (the scan_combiner's ~scanners):
    {name: (x m, y m, yaw rad)} of each in base_footprint, the calibration a dock is taught with and checked
    against in place of transform.txt; None for laser_left and laser_right."""

    def __init__(self, folder, default_reference, transform_file, mountings=None):
        self.folder = os.path.abspath(os.path.expanduser(folder))
        self.default_reference = os.path.abspath(os.path.expanduser(default_reference))
        self.transform_file = os.path.abspath(os.path.expanduser(transform_file))
        self.mountings = None if mountings is None else mounting_rows(mountings)

    def ids(self):
        if not os.path.isdir(self.folder):
            return []
        return sorted(d for d in os.listdir(self.folder)
                      if ID_PATTERN.match(d) and os.path.isfile(os.path.join(self.folder, d, 'dock.yaml')))

    def info(self, dock_id):
        with open(os.path.join(self.folder, dock_id, 'dock.yaml')) as f:
            return yaml.safe_load(f) or {}

    def current_transform(self):
        """transform.txt (the mountings with N scanners), or DockError NOT_CALIBRATED naming what to do."""
        from laser_node.docking import NOT_CALIBRATED
        if self.mountings is not None:
            return self.mountings
        try:
            return files.read_transform(self.transform_file)
        except files.TransformFileError as exc:
            raise DockError(NOT_CALIBRATED, '%s: run the calibration at the goal first '
                                            '(roslaunch laser_node calibration.launch)' % exc)

    def stale(self, dock_id, transform=None):
        """True when dock `dock_id` was taught with another calibration than `transform` (current_transform's)."""
        info = self.info(dock_id)
        current = self.current_transform() if transform is None else transform
        if isinstance(current, dict):
            taught = info.get('mountings') or {}
            return sorted(taught) != sorted(current) or not all(
                np.allclose(taught[name], current[name], atol=SAME_TRANSFORM) for name in current)
        if 'right_to_left' not in info and 'mountings' in info:
            return True   # taught on the robot's N scanners
        taught = np.asarray(info.get('right_to_left', np.eye(4)), dtype=float)
        return not np.allclose(taught, current, atol=SAME_TRANSFORM)

    def reference_file(self, dock_id):
        """The reference to dock onto, or DockError with the code and what to do."""
        from laser_node.docking import NOT_CALIBRATED, STALE_REFERENCE, UNKNOWN_DOCK
        transform = self.current_transform()
        if not dock_id:
            if not os.path.isfile(self.default_reference):
                raise DockError(NOT_CALIBRATED, 'no reference %s: run the calibration at the goal first'
                                % self.default_reference)
            return self.default_reference
        if dock_id not in self.ids():
            raise DockError(UNKNOWN_DOCK, "no dock '%s' in %s (taught: %s): teach it first with the Teach action"
                            % (dock_id, self.folder, ', '.join(self.ids()) or 'none'))
        if self.stale(dock_id, transform):
            raise DockError(STALE_REFERENCE, "dock '%s' was taught with another transform than %s (the scanners "
                            'were calibrated again since): teach it again' % (
                                dock_id, 'the mountings of ~scanners' if self.mountings is not None
                                else self.transform_file))
        return os.path.join(self.folder, dock_id, 'reference.pcd')

    def map_pose(self, dock_id):
        """(goal pose in the map frame (x [m], y [m], yaw [rad]), map frame) of a taught dock, or (None, '')."""
        info = self.info(dock_id)
        pose = info.get('goal_in_map')
        if pose is None:
            return None, ''
        return tuple(float(v) for v in pose), str(info.get('map_frame', ''))

    def save(self, dock_id, reference, right_to_left, scans, goal_odom=None, overwrite=False, goal_map=None,
             map_frame=''):
        """Write dock `dock_id` whole; DockError TEACH_EXISTS / TEACH_BAD_ID when it may not.

        right_to_left: current_transform()'s (with N scanners their mountings, kept as `mountings`).
        goal_map: the goal's pose in `map_frame` (x [m], y [m], yaw [rad]) when TF had it, else None.
        """
        if not ID_PATTERN.match(dock_id or ''):
            raise DockError(TEACH_BAD_ID, "dock id %r: use 1-64 letters, digits, '_' or '-'" % dock_id)
        final = os.path.join(self.folder, dock_id)
        if os.path.exists(final) and not overwrite:
            raise DockError(TEACH_EXISTS, "dock '%s' exists: set overwrite to replace it, or choose another id"
                            % dock_id)
        os.makedirs(self.folder, exist_ok=True)
        fresh = tempfile.mkdtemp(prefix='.%s.' % dock_id, dir=self.folder)
        try:
            icp.write_pcd(os.path.join(fresh, 'reference.pcd'), reference)
            meta = {'dock_id': dock_id,
                    'taught': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
                    **({'mountings': mounting_rows(right_to_left)}
                       if isinstance(right_to_left, dict) else
                       {'right_to_left': np.asarray(right_to_left, dtype=float).tolist()}),
                    'transform_file': self.transform_file, 'scans': int(scans), 'points': int(len(reference)),
                    'goal_in_odom': [float(v) for v in goal_odom] if goal_odom is not None else None,
                    'goal_in_map': [float(v) for v in goal_map] if goal_map is not None else None,
                    'map_frame': map_frame if goal_map is not None else ''}
            with open(os.path.join(fresh, 'dock.yaml'), 'w') as f:
                yaml.safe_dump(meta, f, default_flow_style=None, sort_keys=False)
            old = None
            if os.path.exists(final):
                old = final + '.old'
                shutil.rmtree(old, ignore_errors=True)
                os.rename(final, old)
            os.rename(fresh, final)
            if old:
                shutil.rmtree(old, ignore_errors=True)
        except BaseException:
            shutil.rmtree(fresh, ignore_errors=True)
            raise
        return os.path.join(final, 'reference.pcd')

    def remove(self, dock_id):
        """(removed, message)."""
        if dock_id not in self.ids():
            return False, "no dock '%s' in %s" % (dock_id, self.folder)
        shutil.rmtree(os.path.join(self.folder, dock_id))
        return True, "dock '%s' removed" % dock_id


class Teacher:
    """Averages still scans at the goal into a reference, with the calibration's transform kept.

    `params`: a laser_node.calibration.CalibrationParams; Teach reads its
    left_to_base, the averaging's scene-change test (scene_change,
    scene_change_share) and the reference's cut (reference_radius,
    self_filter_radius, min_dock_points), so a taught reference is cut as
    the calibration's is. `right_to_left`: the current transform.

    `of_scanners` teaches a robot of N scanners (the scan_combiner's
    ~scanners): every scanner's batch averaged (ScanSetAverage), each moved
    into base_footprint by its mounting, the reference all of them within
    reference_radius: the surroundings all round. There the dock may lie on
    one side only (behind the rear scanners), so the whole reference, not
    each scanner, must hold min_dock_points.
    """

    def __init__(self, params, right_to_left):
        self.params = params
        self.left_to_base = geometry.se2_to_matrix(*params.left_to_base)
        self.right_to_left = np.asarray(right_to_left, dtype=float)
        self.average = ScanPairAverage(params.scene_change, params.scene_change_share)
        self.names = None            # with of_scanners: the scanners' names, in the order of add's batches
        self.scanner_to_base = None  # with of_scanners: each one's 4x4 mounting in base_footprint
        self.moved = False
        self.scans = 0

    @classmethod
    def of_scanners(cls, params, names, scanner_to_base):
        """A Teacher of the scanners `names`, mounted at `scanner_to_base` (4x4 each) in base_footprint."""
        if len(names) != len(scanner_to_base) or len(names) < 2:
            raise ValueError('%d scanner names for %d mountings: give one mounting per scanner, two or more'
                             % (len(names), len(scanner_to_base)))
        teacher = cls(params, np.eye(4))
        teacher.names = tuple(names)
        teacher.scanner_to_base = [np.asarray(m, dtype=float) for m in scanner_to_base]
        teacher.average = ScanSetAverage(len(names), params.scene_change, params.scene_change_share)
        return teacher

    def add(self, *batches):
        """One batch of scans per scanner (laser_left's and laser_right's, or in of_scanners' order)."""
        if self.average.add(*batches):
            self.moved = True
        self.scans = self.average.scans

    def reference(self):
        """(reference points, None) or (None, (code, message)) once the scans are in."""
        p = self.params
        if self.moved:
            return None, (TEACH_NOT_STATIC, 'the scene changed while averaging (the robot or something in view '
                                            'moved): keep both still and teach again')
        if self.names is not None:
            return self._reference_of_scanners()
        left, right = self.average.left.points(), self.average.right.points()
        right_in_left = geometry.transform_points(self.right_to_left, right)
        seen = [int(np.count_nonzero(near_robot(pts, self.left_to_base @ to_left, p.reference_radius,
                                                p.self_filter_radius)))
                for pts, to_left in ((left, np.eye(4)), (right, self.right_to_left))]
        for name, count in zip(('laser_left', 'laser_right'), seen):
            if count < p.min_dock_points:
                return None, (TEACH_DOCK_NOT_SEEN, '%s sees %d points within %.2f m (need %d): stand the robot '
                              'at the goal with the dock in front of both scanners' % (
                                  name, count, p.reference_radius, p.min_dock_points))
        return reference_cloud(left, right_in_left, self.left_to_base, p.reference_radius,
                               p.self_filter_radius), None

    def _reference_of_scanners(self):
        p = self.params
        parts = []
        for averager, to_base in zip(self.average.current, self.scanner_to_base):
            points = averager.points()
            parts.append(geometry.transform_points(to_base, points[near_robot(
                points, to_base, p.reference_radius, p.self_filter_radius)]))
        reference = np.vstack(parts)
        if len(reference) < p.min_dock_points:
            seen = ', '.join('%s %d' % (n, len(part)) for n, part in zip(self.names, parts))
            return None, (TEACH_DOCK_NOT_SEEN, 'the scanners see %d points within %.2f m (%s; need %d): stand the '
                          'robot at the goal with the dock within ~teach/reference_radius' % (
                              len(reference), p.reference_radius, seen, p.min_dock_points))
        return reference, None

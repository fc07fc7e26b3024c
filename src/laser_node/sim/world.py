"""The simulated world: 2D line segments read from a YAML file.

A world file holds `goal` and `initial_pose` ([x, y, yaw] in the `world`
frame, metres and radians) and a tree of groups. Each group has an optional
`pose` [x, y, yaw] (relative to its parent group, so a dock can be moved or
turned as a whole) and any of:

  segments:  [[x1, y1, x2, y2], ...]                    single walls
  polylines: [{points: [[x, y], ...], closed: bool}]   walls drawn as a path
  boxes:     [{center: [x, y], size: [sx, sy], yaw: a}] solid blocks: 4 segments
  groups:    [...]                                      nested groups
  contacts:  {name, pose: [x, y, yaw], press_along, window}  a dock's charging contacts

Every element may carry a `name`; unknown keys are an error, so that a typo
does not silently drop a wall.

Contacts (DockContacts) are not walls: they are sprung and do not stop the
body; they mate while the robot's base_footprint lies in a window of poses.
`pose` is, in the group's frame, where base_footprint is when the contacts
just touch, its yaw the robot's heading then; pressing moves the robot on
along that heading (`press_along: forward`, the default) or back against it
(`backward`, a robot that backs onto its station). `window` (optional,
metres and radians) narrows or widens the simulator's ~contacts_* rows for
this dock: {across: half-width, yaw: half-width, press: [min, max]}. The
contacts are named by `name`, else by their top-level group's name.
"""
import math
import os

import numpy as np
import yaml

from laser_node.geometry import compose_se2, relative_se2

_GROUP_KEYS = {'name', 'pose', 'segments', 'polylines', 'boxes', 'groups', 'description', 'contacts'}
_TOP_KEYS = _GROUP_KEYS | {'goal', 'initial_pose'}
_CONTACT_KEYS = {'name', 'pose', 'press_along', 'window'}
_WINDOW_KEYS = {'across', 'yaw', 'press'}


class WorldFileError(ValueError):
    """A world file is missing, unreadable or malformed."""


class World(object):
    """Walls as an (S, 4) array of segments [x1, y1, x2, y2] in `world`.

    `labels[i]` is the name of the top-level group that segment i belongs to
    (rviz shows each group in its own colour). `one_sided[i]` marks a side of
    a box: it can only be seen from its right (a box's sides run
    anticlockwise), so a scanner need not test it from the other side.
    """

    def __init__(self, segments, labels, goal, initial_pose, name='', path=None, one_sided=None, contacts=()):
        self.segments = np.asarray(segments, dtype=float).reshape(-1, 4)
        self.labels = list(labels)
        if len(self.labels) != self.segments.shape[0]:
            raise ValueError('one label per segment expected')
        self.one_sided = (np.zeros(len(self.labels), dtype=bool) if one_sided is None
                          else np.asarray(one_sided, dtype=bool).reshape(-1))
        if self.one_sided.shape[0] != self.segments.shape[0]:
            raise ValueError('one one_sided flag per segment expected')
        self.goal = tuple(float(v) for v in goal)
        self.initial_pose = tuple(float(v) for v in initial_pose)
        self.name = name
        self.path = path
        self.contacts = list(contacts)   # DockContacts in world

    def __repr__(self):
        return 'World(%r, %d segments)' % (self.name, self.segments.shape[0])


class DockContacts(object):
    """A dock's charging contacts in `world`: where base_footprint is when they just touch, and the window.

    `window` holds the values the world file gives ('across' [m], 'yaw'
    [rad], 'press' [min m, max m]); the others come from the simulator's
    ~contacts_* rows (mating_window).
    """
    __slots__ = ('name', 'pose', 'press_sign', 'window')

    def __init__(self, name, pose, press_sign=1.0, window=None):
        self.name, self.pose, self.press_sign = str(name), tuple(float(v) for v in pose), float(press_sign)
        self.window = dict(window or {})

    def offsets(self, robot_pose):
        """(press [m], across [m], yaw [rad]) of base_footprint at `robot_pose` from the touching pose."""
        d_along, d_across, d_yaw = relative_se2(self.pose, robot_pose)
        return self.press_sign * d_along, d_across, d_yaw

    def mating_window(self, across, yaw, press):
        """(across, yaw, (press_min, press_max)) of this dock: its own values, else the ones given."""
        return (self.window.get('across', across), self.window.get('yaw', yaw),
                tuple(self.window.get('press', press)))

    def mated(self, robot_pose, across, yaw, press):
        """True while base_footprint at `robot_pose` lies in the window: the dock's own values, else these."""
        across, yaw, (press_min, press_max) = self.mating_window(across, yaw, press)
        d_press, d_across, d_yaw = self.offsets(robot_pose)
        return abs(d_across) <= across and abs(d_yaw) <= yaw and press_min <= d_press <= press_max

    def mated_pose(self, press):
        """Pose of base_footprint in world at the middle of the press window (across and yaw centred)."""
        _, _, (press_min, press_max) = self.mating_window(0.0, 0.0, press)
        return compose_se2(self.pose, (self.press_sign * 0.5 * (press_min + press_max), 0.0, 0.0))

    def __repr__(self):
        return 'DockContacts(%r, [%.4f, %.4f, %.4f])' % ((self.name,) + self.pose)


def box_segments(center, size, yaw=0.0):
    """The 4 sides [x1, y1, x2, y2] of a rectangle of `size` [sx, sy] centred at `center`.

    Anticlockwise: the outside is on the right of each side.
    """
    cx, cy = center
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(cx + c * x - s * y, cy + s * x + c * y)
               for x, y in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
    return [corners[i] + corners[(i + 1) % 4] for i in range(4)]


def box_distance(point, center, size, yaw=0.0):
    """Distance [m] from `point` to a solid rectangle (see box_segments); 0 inside it."""
    dx, dy = point[0] - center[0], point[1] - center[1]
    c, s = math.cos(yaw), math.sin(yaw)
    # The point in the box's own frame, folded into its first quadrant.
    bx, by = abs(c * dx + s * dy), abs(-s * dx + c * dy)
    return math.hypot(max(bx - 0.5 * size[0], 0.0), max(by - 0.5 * size[1], 0.0))


def _pose3(value, what):
    try:
        pose = [float(v) for v in value]
    except (TypeError, ValueError):
        raise WorldFileError('%s must be [x, y, yaw], got %r' % (what, value))
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise WorldFileError('%s must be 3 finite numbers [x, y, yaw], got %r' % (what, value))
    return tuple(pose)


def _point(value, what):
    try:
        p = [float(v) for v in value]
    except (TypeError, ValueError):
        raise WorldFileError('%s must be [x, y], got %r' % (what, value))
    if len(p) != 2:
        raise WorldFileError('%s must be [x, y], got %r' % (what, value))
    return p


def _check_keys(node, allowed, where):
    if not isinstance(node, dict):
        raise WorldFileError('%s must be a mapping, got %r' % (where, node))
    unknown = set(node) - allowed
    if unknown:
        raise WorldFileError('%s has unknown keys %s (allowed: %s)'
                             % (where, sorted(unknown), sorted(allowed)))


def _contacts(value, where, default_name):
    """DockContacts of a group's `contacts` mapping, its pose still in the group's frame."""
    _check_keys(value, _CONTACT_KEYS, where)
    if 'pose' not in value:
        raise WorldFileError('%s has no pose: [x, y, yaw] of base_footprint when the contacts just touch' % where)
    pose = _pose3(value['pose'], where + '.pose')
    along = value.get('press_along', 'forward')
    if along not in ('forward', 'backward'):
        raise WorldFileError('%s.press_along must be forward or backward, got %r' % (where, along))
    window = value.get('window') or {}
    _check_keys(window, _WINDOW_KEYS, where + '.window')
    checked = {}
    for key in ('across', 'yaw'):
        if key in window:
            checked[key] = _positive(window[key], '%s.window.%s' % (where, key))
    if 'press' in window:
        press = _point(window['press'], where + '.window.press')
        if not 0.0 <= press[0] < press[1]:
            raise WorldFileError('%s.window.press must be [min, max] m with 0 <= min < max, got %r'
                                 % (where, window['press']))
        checked['press'] = tuple(press)
    return DockContacts(value.get('name', default_name), pose, 1.0 if along == 'forward' else -1.0, checked)


def _positive(value, what):
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not number > 0.0 or not math.isfinite(number):
        raise WorldFileError('%s must be a positive number, got %r' % (what, value))
    return number


def _place(pose, segs):
    """(segment, one_sided) given in a group's frame, expressed in its parent's frame."""
    out = []
    for (x1, y1, x2, y2), one_sided in segs:
        a = compose_se2(pose, (x1, y1, 0.0))
        b = compose_se2(pose, (x2, y2, 0.0))
        out.append(((a[0], a[1], b[0], b[1]), one_sided))
    return out


def _group_segments(group, where, contacts=None, top_name=''):
    """All segments of a group (and its subgroups) in the group's parent frame.

    contacts: a list that receives the DockContacts of the group and its subgroups, in the same frame.
    """
    segs = []
    found = []
    if 'contacts' in group:
        found.append(_contacts(group['contacts'], where + '.contacts', top_name or where))
    for i, seg in enumerate(group.get('segments') or []):
        try:
            s = [float(v) for v in seg]
        except (TypeError, ValueError):
            s = []
        if len(s) != 4:
            raise WorldFileError('%s.segments[%d] must be [x1, y1, x2, y2], got %r' % (where, i, seg))
        segs.append((tuple(s), False))
    for i, line in enumerate(group.get('polylines') or []):
        here = '%s.polylines[%d]' % (where, i)
        _check_keys(line, {'name', 'points', 'closed'}, here)
        pts = [_point(p, here + '.points') for p in line.get('points') or []]
        if len(pts) < 2:
            raise WorldFileError('%s needs at least 2 points' % here)
        if line.get('closed', False):
            pts.append(pts[0])
        segs.extend((tuple(pts[k]) + tuple(pts[k + 1]), False) for k in range(len(pts) - 1))
    for i, box in enumerate(group.get('boxes') or []):
        here = '%s.boxes[%d]' % (where, i)
        _check_keys(box, {'name', 'center', 'size', 'yaw'}, here)
        size = _point(box.get('size'), here + '.size')
        if min(size) <= 0.0:
            raise WorldFileError('%s.size must be positive, got %r' % (here, size))
        segs.extend((side, True) for side in box_segments(_point(box.get('center'), here + '.center'), size,
                                                          float(box.get('yaw', 0.0))))
    for i, sub in enumerate(group.get('groups') or []):
        here = '%s.groups[%d]' % (where, i)
        _check_keys(sub, _GROUP_KEYS, here)
        segs.extend(_group_segments(sub, here, found, top_name))
    pose = _pose3(group.get('pose', (0.0, 0.0, 0.0)), where + '.pose')
    if contacts is not None:
        contacts.extend(DockContacts(c.name, compose_se2(pose, c.pose), c.press_sign, c.window) for c in found)
    return _place(pose, segs)


def parse_world(data, name='', path=None):
    """World from the mapping a world YAML file holds."""
    _check_keys(data, _TOP_KEYS, 'world')
    for key in ('goal', 'initial_pose'):
        if key not in data:
            raise WorldFileError('world has no %r: [x, y, yaw]' % key)
    goal = _pose3(data['goal'], 'goal')
    initial = _pose3(data['initial_pose'], 'initial_pose')
    placed, labels, contacts = [], [], []
    top = {k: v for k, v in data.items() if k in ('segments', 'polylines', 'boxes', 'contacts')}
    if top:
        own = _group_segments(top, 'world', contacts, 'world')
        placed.extend(own)
        labels.extend(['world'] * len(own))
    for i, group in enumerate(data.get('groups') or []):
        here = 'groups[%d]' % i
        _check_keys(group, _GROUP_KEYS, here)
        segs = _group_segments(group, here, contacts, str(group.get('name', here)))
        placed.extend(segs)
        labels.extend([str(group.get('name', here))] * len(segs))
    if not placed:
        raise WorldFileError('world has no walls')
    arr = np.array([seg for seg, _ in placed], dtype=float)
    if not np.all(np.isfinite(arr)):
        raise WorldFileError('world has non-finite coordinates')
    lengths = np.hypot(arr[:, 2] - arr[:, 0], arr[:, 3] - arr[:, 1])
    if np.any(lengths <= 0.0):
        raise WorldFileError('world has zero-length segments')
    names = [c.name for c in contacts]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise WorldFileError('contacts %s are declared more than once: give each dock its own contacts name'
                             % ', '.join(twice))
    return World(arr, labels, goal, initial, name=str(data.get('name', name)), path=path,
                 one_sided=[flag for _, flag in placed], contacts=contacts)


def resolve_world_file(world_file, worlds_dir):
    """Absolute path of `world_file`: as given if absolute, else under `worlds_dir`."""
    path = os.path.expanduser(world_file)
    if not os.path.isabs(path):
        path = os.path.join(worlds_dir, path)
    return path


def load_world(path):
    """World from a YAML file; WorldFileError says what is wrong."""
    if not os.path.exists(path):
        raise WorldFileError('world file %s does not exist' % path)
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise WorldFileError('world file %s is not valid YAML: %s' % (path, exc))
    try:
        return parse_world(data, name=os.path.splitext(os.path.basename(path))[0], path=path)
    except WorldFileError as exc:
        raise WorldFileError('world file %s: %s' % (path, exc))

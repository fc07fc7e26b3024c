"""Docking experiments without ROS: start poses, final errors, tables and the report.

A trial starts the robot at a pose drawn from a family (thesis chapter 5),
docks, and measures the final deviation from the goal on the ground truth
(the Vicon stand-in), in the goal's frame: position error [mm] and heading
error [deg].
"""
import csv
import io
import math
import os
import random
import statistics
from dataclasses import asdict, dataclass, fields

from laser_node.files import atomic_write
from laser_node.geometry import compose_se2, relative_se2

FAMILY_ORDER = ('near', 'far', 'left', 'right')


@dataclass
class Trial:
    profile: str
    family: str
    index: int
    start_x: float       # [m] world
    start_y: float
    start_yaw: float     # [rad]
    final_x: float = math.nan
    final_y: float = math.nan
    final_yaw: float = math.nan
    error_x_mm: float = math.nan      # goal frame: along the goal heading
    error_y_mm: float = math.nan
    position_error_mm: float = math.nan
    heading_error_deg: float = math.nan
    time_s: float = math.nan          # [s] ROS time from the controller's first state (searching) to docked
    phases: str = ''                  # controller states with their durations
    result: str = ''                  # docked, failed, timeout

    @property
    def key(self):
        return (self.profile, self.family, self.index)


def start_poses(families, goal, trials, seed):
    """{family: [world (x, y, yaw)] * trials}, drawn in the goal frame with `seed`."""
    rng = random.Random(seed)
    poses = {}
    for name in sorted(families, key=lambda n: (FAMILY_ORDER + (n,)).index(n)):
        spec = families[name]
        poses[name] = [compose_se2(goal, (rng.uniform(*spec['x']), rng.uniform(*spec['y']),
                                          rng.uniform(*spec['yaw'])))
                       for _ in range(trials)]
    return poses


def final_error(goal, final):
    """(x mm, y mm, position mm, heading deg) of `final` in the goal's frame."""
    dx, dy, dyaw = relative_se2(goal, final)
    return dx * 1e3, dy * 1e3, math.hypot(dx, dy) * 1e3, math.degrees(dyaw)


def write_csv(path, trials):
    names = [f.name for f in fields(Trial)]

    def write(tmp):
        with open(tmp, 'w', newline='') as f:
            w = csv.DictWriter(f, fieldnames=names)
            w.writeheader()
            for t in trials:
                w.writerow(asdict(t))
    atomic_write(path, write)


def read_csv(path):
    if not os.path.exists(path):
        return []
    out = []
    with open(path, newline='') as f:
        for row in csv.DictReader(f):
            values = {}
            for fld in fields(Trial):
                raw = row[fld.name]
                values[fld.name] = (int(raw) if fld.type in (int, 'int') else
                                    float(raw) if fld.type in (float, 'float') else raw)
            out.append(Trial(**values))
    return out


def summary(trials):
    """Per profile and family (and 'all'): n, docked, mean/max position mm, max heading deg, median time."""
    table = {}
    for t in trials:
        for fam in (t.family, 'all'):
            table.setdefault((t.profile, fam), []).append(t)
    out = {}
    for key, group in table.items():
        docked = [t for t in group if t.result == 'docked']
        errs = [t.position_error_mm for t in docked]
        heads = [abs(t.heading_error_deg) for t in docked]
        times = [t.time_s for t in docked]
        out[key] = {
            'n': len(group), 'docked': len(docked),
            'mean_mm': sum(errs) / len(errs) if errs else math.nan,
            'max_mm': max(errs) if errs else math.nan,
            'max_heading_deg': max(heads) if heads else math.nan,
            # an even count's median is the mean of the middle two, not the upper one
            'median_time_s': statistics.median(times) if times else math.nan,
        }
    return out


def markdown_report(trials, goal, figures, title='laser_node docking experiments', robot=None):
    """The report: tables 6.1-6.5 analogues and the figures, as markdown text.

    `robot`, optional: how the simulated robot differs from the told one
    ({name: values}, the simulator's ~true/... parameters).
    """
    s = summary(trials)
    profiles = sorted({t.profile for t in trials})
    out = io.StringIO()
    w = out.write
    w('# %s\n\n' % title)
    w('Goal (pose at calibration, world frame): x %.4f m, y %.4f m, yaw %.3f deg. '
      'Errors are the ground-truth final pose in the goal frame.\n\n' % (goal[0], goal[1], math.degrees(goal[2])))
    if robot:
        w('Simulated robot, as built (the package is told the contract\'s mountings): %s.\n\n'
          % '; '.join('%s %s' % (k, '[%s]' % ', '.join('%.5g' % v for v in robot[k])) for k in sorted(robot)))
    w('## Summary\n\n| profile | family | trials | docked | mean [mm] | max [mm] | max heading [deg] '
      '| median time [s] |\n|---|---|---|---|---|---|---|---|\n')
    for prof in profiles:
        for fam in [f for f in FAMILY_ORDER + ('all',) if (prof, f) in s] + \
                sorted(f for (p, f) in s if p == prof and f not in FAMILY_ORDER + ('all',)):
            r = s[(prof, fam)]
            w('| %s | %s | %d | %d | %.2f | %.2f | %.3f | %.1f |\n' % (
                prof, fam, r['n'], r['docked'], r['mean_mm'], r['max_mm'], r['max_heading_deg'],
                r['median_time_s']))
    w('\nThe thesis, on the real robot: mean 6.4 mm, max 13.8 mm over 40 dockings.\n')
    for number, fam in enumerate([f for f in FAMILY_ORDER if any(t.family == f for t in trials)], start=1):
        w('\n## Table 6.%d analogue: family %s\n\n| profile | trial | start x, y [m], yaw [deg] | '
          'dx [mm] | dy [mm] | position [mm] | heading [deg] | time [s] | result |\n'
          '|---|---|---|---|---|---|---|---|---|\n' % (number, fam))
        for t in sorted((t for t in trials if t.family == fam), key=lambda t: (t.profile, t.index)):
            w('| %s | %d | %.3f, %.3f, %.1f | %.2f | %.2f | %.2f | %.3f | %.1f | %s |\n' % (
                t.profile, t.index, t.start_x, t.start_y, math.degrees(t.start_yaw), t.error_x_mm,
                t.error_y_mm, t.position_error_mm, t.heading_error_deg, t.time_s, t.result))
    if figures:
        w('\n## Figures\n\n')
        for caption, name in figures:
            w('### %s\n\n![%s](%s)\n\n' % (caption, caption, name))
    return out.getvalue()

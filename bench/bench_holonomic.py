#!/usr/bin/python3
"""Holonomic against differential docking: the time from 1 m, the same starts, in process.

  ./run.sh shell /usr/bin/python3 bench/bench_holonomic.py [--seeds 5] [--first 1]
  nice ./run.sh shell /usr/bin/python3 bench/bench_holonomic.py --robot industrial [--trials 40] [--first 1]

Each seed is a robot not as told (config/simulator.yaml's drawn errors),
built twice: the simulator's mecanum base (`base_type: omni`) docking with
the holonomic profile, and the Kobuki (`diff`) with the precise profile.
Both calibrate in process at the thesis' goal and dock once from each start
drawn with the seed: the thesis' three families about 1 m out (far, left,
right; config/experiments.yaml) and one beside the dock axis (0.6 m aside,
turned 60 deg towards it), by the core objects the nodes use
(laser_node.sim.loop) on the simulator's clock. Reported per base: docked,
final error on the ground truth [mm], heading [deg], time [s]; and the
median over the starts of holonomic / differential time (the issue's goal:
at most 0.5). Writes bench/results_holonomic.md.

`--robot industrial`: the four-scanner mecanum robot (config/simulator_industrial.yaml, robots not as
told: wheels and turning centre drawn with the seed, the scanners at a calibration's mountings,
laser_node.sim.scenarios.calibrated_scanners) in industrial_hall.yaml, a dock taught at its station
with the four-scanner Teach path, then `--trials` holonomic dockings over the six families of
scenarios.ALL_SIDES (six per robot, seeds from --first). A differential base cannot back onto the station
(the precise profile's approach drives forward), so with --differential N the time ratio is measured front
first: N robots (seeds from --first) dock onto a dock taught at the station turned half round (`~dock_side
front`), from the same world starts of the thesis' four families, by the holonomic profile and by the precise
one (`~base differential`: linear.y 0). Reported: docked, error, heading, time, the retries as a histogram.
Writes bench/results_holonomic_industrial.md.
"""
import argparse
import collections
import math
import platform
import re
import time
from pathlib import Path

import numpy as np

from laser_node import geometry
from laser_node.pipeline import read_config as config
from laser_node.sim.scenarios import (ALL_SIDES, THESIS_FAMILIES, calibrated_scanners, calibrated_sim, dock_from,
                                      industrial_sim, industrial_start, reference_of, taught_industrial_dock)

HERE = Path(__file__).resolve().parent

FAMILIES = ('far', 'left', 'right')
BESIDE = {'x': (-0.65, -0.55), 'y': (0.55, 0.65), 'yaw': (-1.10, -1.00)}   # mirrored on odd seeds
# base_type -> (profile, ~base)
BASES = {'omni': ('holonomic', 'holonomic'), 'diff': ('precise', 'differential')}


def starts_of(seed):
    """{name: start in the goal frame} drawn with `seed` (the same for both bases)."""
    families = config('experiments.yaml')['families']
    rng = np.random.default_rng(seed)
    starts = {f: tuple(rng.uniform(*families[f][k]) for k in ('x', 'y', 'yaw')) for f in FAMILIES}
    x, y, yaw = (rng.uniform(*BESIDE[k]) for k in ('x', 'y', 'yaw'))
    starts['beside'] = (x, -y, -yaw) if seed % 2 else (x, y, yaw)
    return starts


def run_seed(seed, base_type):
    profile, base = BASES[base_type]
    sim, calibrator, goal = calibrated_sim(seed=seed, sim_overrides={'base_type': base_type}, for_docking=True)
    reference, right_to_left = reference_of(calibrator)
    rows = []
    for name, start in starts_of(seed).items():
        run = dock_from(sim, goal, start, reference, right_to_left, profile=profile, base=base)
        dx, dy, dyaw = geometry.relative_se2(goal, run.final)
        rows.append({'seed': seed, 'start': name, 'base': base_type, 'result': run.result,
                     'error_mm': math.hypot(dx, dy) * 1e3, 'heading_deg': abs(math.degrees(dyaw)),
                     'time_s': run.time, 'detail': run.states[-1][2]})
    return rows


INDUSTRIAL_ALIGNER = None  # config/aligner_industrial.yaml's own rows (a cloud of two scanners is trusted)
INDUSTRIAL_TIMEOUT = 90.0   # [s] a docking not ended by then counts as a timeout
RETRY = re.compile(r'retry (\d+) of')


def retries(run):
    """How many retries `run` made (its states' 'retry N of M')."""
    return max([int(m.group(1)) for _, _, detail in run.states for m in [RETRY.search(detail or '')] if m],
               default=0)


def industrial_row(sim, goal, reference, scanners, seed, name, start, base_type, docking=None):
    """One docking of the industrial robot from `start` (goal frame) by `base_type`'s profile (BASES); its row."""
    profile, base = BASES[base_type]
    run = dock_from(sim, goal, start, reference, None, profile=profile, aligner=INDUSTRIAL_ALIGNER,
                    scan_combiner=scanners, timeout=INDUSTRIAL_TIMEOUT, base=base, docking=docking)
    dx, dy, dyaw = geometry.relative_se2(goal, run.final)
    row = {'seed': seed, 'start': name, 'base': base_type, 'result': run.result,
           'error_mm': math.hypot(dx, dy) * 1e3, 'heading_deg': abs(math.degrees(dyaw)),
           'time_s': run.time, 'retries': retries(run), 'detail': run.states[-1][2],
           'distance_m': math.hypot(start[0], start[1])}
    print('%s seed %2d %-6s %-7s %6.2f mm %6.3f deg %5.1f s  %d retries  %s' % (
        base_type, seed, name, row['result'], row['error_mm'], row['heading_deg'], row['time_s'],
        row['retries'], row['detail']), flush=True)
    return row


def industrial_robot(seed):
    """(sim, scanners, station): the seeded industrial robot, its calibrated ~scanners, standing at the station's
    goal (world), where it backs on."""
    sim = industrial_sim(seed=seed)
    return sim, calibrated_scanners(sim), sim.true_pose()


def industrial_rows(trials, first):
    """Rows of `trials` holonomic dockings of the industrial robot onto its station (six starts per seeded
    robot, seeds from `first`)."""
    rows = []
    seed = first
    while len(rows) < trials:
        sim, scanners, _ = industrial_robot(seed)
        reference, goal = taught_industrial_dock(sim, scanners)
        rng = np.random.default_rng(seed)
        starts = [(family, industrial_start(family, rng, mirrored=bool(seed % 2))) for family in ALL_SIDES]
        rows += [industrial_row(sim, goal, reference, scanners, seed, name, start, 'omni')
                 for name, start in starts[:trials - len(rows)]]
        seed += 1
    return rows


def front_first_rows(robots, first):
    """Rows of the industrial robot docking front first, by the holonomic profile and by the precise one
    (linear.y 0), `robots` seeded robots from `first`: a dock taught at the station with the robot turned half
    round (its front scanners facing the station, ~dock_side front), the same world starts as the station's
    thesis families (near, far, left, right: out in the hall, facing the station), so no turn round on the way.
    A differential base cannot back onto the station: the precise profile's approach drives forward."""
    rows = []
    for seed in range(first, first + robots):
        sim, scanners, station = industrial_robot(seed)
        sim.set_pose(sim.time, *geometry.compose_se2(station, (0.0, 0.0, math.pi)))
        sim.advance_to(sim.time + 0.5)
        reference, goal = taught_industrial_dock(sim, scanners)
        rng = np.random.default_rng(seed)
        starts = [(family, geometry.relative_se2(goal, geometry.compose_se2(
            station, industrial_start(family, rng, mirrored=bool(seed % 2))))) for family in THESIS_FAMILIES]
        for base_type in BASES:
            rows += [industrial_row(sim, goal, reference, scanners, seed, name, start, base_type,
                                    docking={'dock_side': 'front'}) for name, start in starts]
    return rows


def figure_from_behind(path, seed=3):
    """doc/docking_from_behind.png: the industrial robot docking from behind (the station behind it, out of
    view of its front scanners), its path on the ground truth and the final pose around the goal."""
    from laser_node import figures
    sim, scanners, _ = industrial_robot(seed)
    reference, goal = taught_industrial_dock(sim, scanners)
    start = industrial_start('behind', np.random.default_rng(seed))
    run = dock_from(sim, goal, start, reference, None, profile='holonomic', aligner=INDUSTRIAL_ALIGNER,
                    scan_combiner=scanners, timeout=INDUSTRIAL_TIMEOUT)
    dx, dy, _ = geometry.relative_se2(goal, run.final)
    figures.trajectory(path, sim.world.segments, sim.world.labels, goal, run.trajectory, run.final,
                       'Industrial robot docking from behind (%s in %.1f s, %.2f mm)' % (
                           run.result, run.time, math.hypot(dx, dy) * 1e3),
                       footprint=tuple(config('simulator_industrial.yaml')['footprint']), view_radius=2.5)
    print('wrote', path)


def industrial_report(omni, front, args, wall):
    lines = ['# Holonomic docking of the industrial robot from any side', '',
             'Command: `nice ./run.sh shell /usr/bin/python3 bench/bench_holonomic.py --robot industrial --trials %d '
             '--first %d --differential %d`' % (args.trials, args.first, args.differential),
             'on %s, %s, %.0f s wall. Robots not as told (wheels, turning centre drawn with the seed), scanners at a '
             % (platform.node(), platform.processor() or platform.machine(), wall),
             'calibration\'s mountings, a dock taught at industrial_hall\'s station; starts: the thesis\' near, far, '
             'left and right families as seen from the station (facing it), beside it (turned a quarter round) and '
             'behind (the station out of view of the front scanners). Timeout %.0f s.' % INDUSTRIAL_TIMEOUT, '',
             '| base (profile) | docked | mean mm | max mm | max heading deg | median time s |',
             '|---|---|---|---|---|---|']
    s = summary(omni)
    lines.append('| omni (holonomic) | %s | %.2f | %.2f | %.3f | %.1f |' % (
        s['docked'], s['mean_mm'], s['max_mm'], s['max_heading_deg'], s['median_time_s']))
    lines += ['', '## Per family (holonomic)', '', '| family | docked | mean mm | max mm | median time s |',
              '|---|---|---|---|---|']
    for family in ALL_SIDES:
        part = [r for r in omni if r['start'] == family]
        if part:
            s = summary(part)
            lines.append('| %s | %s | %.2f | %.2f | %.1f |' % (family, s['docked'], s['mean_mm'], s['max_mm'],
                                                               s['median_time_s']))
    histogram = collections.Counter(r['retries'] for r in omni)
    lines += ['', '## Retries (holonomic)', '', '| retries | dockings |', '|---|---|']
    lines += ['| %d | %d |' % (k, histogram[k]) for k in sorted(histogram)]
    if front:
        holonomic = [r for r in front if r['base'] == 'omni']
        precise = [r for r in front if r['base'] == 'diff']
        pairs = [(h, d) for h, d in zip(holonomic, precise) if h['result'] == d['result'] == 'docked']
        ratios = [h['time_s'] / d['time_s'] for h, d in pairs]
        lines += ['', '## Front first: holonomic against differential', '',
                  'A differential base cannot back onto the station (the precise profile\'s approach drives forward '
                  'onto its goal), so the time ratio is measured on a dock taught at the station with the robot '
                  'turned half round (`~dock_side front`), from the same world starts as the near, far, left and '
                  'right families above (seeded robots: %d, from seed %d): no turn round on the way for either profile.'
                  % (args.differential, args.first), '',
                  '| base (profile) | docked | mean mm | max mm | max heading deg | median time s |',
                  '|---|---|---|---|---|---|']
        for name, part in (('omni (holonomic)', holonomic), ('mecanum, linear.y 0 (precise)', precise)):
            s = summary(part)
            lines.append('| %s | %s | %.2f | %.2f | %.3f | %.1f |' % (
                name, s['docked'], s['mean_mm'], s['max_mm'], s['max_heading_deg'], s['median_time_s']))
        lines += ['', 'Holonomic / precise time, per start docked by both (%d of %d): median %s, range %s '
                  '(goal: median <= 0.5).' % (len(pairs), len(precise),
                                              '%.2f' % float(np.median(ratios)) if ratios else 'n/a',
                                              '%.2f - %.2f' % (min(ratios), max(ratios)) if ratios else 'n/a')]
    lines += ['', '## Every run', '', '| dock | base | seed | start | result | error mm | heading deg | time s | '
              'retries | last state |', '|---|---|---|---|---|---|---|---|---|---|']
    for dock, part in (('station', omni), ('front first', front)):
        for r in part:
            lines.append('| %s | %s | %d | %s | %s | %.2f | %.3f | %.1f | %d | %s |' % (
                dock, r['base'], r['seed'], r['start'], r['result'], r['error_mm'], r['heading_deg'], r['time_s'],
                r['retries'], r['detail']))
    return lines


def summary(rows):
    docked = [r for r in rows if r['result'] == 'docked']
    err = [r['error_mm'] for r in docked] or [math.nan]
    return {'docked': '%d/%d' % (len(docked), len(rows)), 'mean_mm': float(np.mean(err)),
            'max_mm': float(np.max(err)), 'max_heading_deg': max(r['heading_deg'] for r in rows),
            'median_time_s': float(np.median([r['time_s'] for r in docked] or [math.nan]))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seeds', type=int, default=5)
    ap.add_argument('--first', type=int, default=1)
    ap.add_argument('--robot', choices=('turtlebot', 'industrial'), default='turtlebot')
    ap.add_argument('--trials', type=int, default=40, help='industrial: holonomic dockings (six families)')
    ap.add_argument('--differential', type=int, default=3,
                    help='industrial: this many robots also dock front first by both profiles (the time ratio)')
    ap.add_argument('--out', default=None)
    ap.add_argument('--figure', default=None, help='industrial: only draw the docking from behind to this PNG')
    args = ap.parse_args()
    t0 = time.time()
    if args.figure:
        figure_from_behind(args.figure)
        return
    if args.robot == 'industrial':
        rows = industrial_rows(args.trials, args.first)
        front = front_first_rows(args.differential, args.first)
        lines = industrial_report(rows, front, args, time.time() - t0)
        out = args.out or str(HERE / 'results_holonomic_industrial.md')
        Path(out).write_text('\n'.join(lines) + '\n')
        print('\n'.join(lines[:20]))
        print('wrote', out)
        return
    args.out = args.out or str(HERE / 'results_holonomic.md')
    rows = {base_type: [] for base_type in BASES}
    for seed in range(args.first, args.first + args.seeds):
        for base_type in BASES:
            for r in run_seed(seed, base_type):
                rows[base_type].append(r)
                print('%s seed %2d %-6s %-7s %5.2f mm %5.3f deg %5.1f s  %s' % (
                    r['base'], r['seed'], r['start'], r['result'], r['error_mm'], r['heading_deg'], r['time_s'],
                    r['detail']), flush=True)
    wall = time.time() - t0
    pairs = [(h, d) for h, d in zip(rows['omni'], rows['diff'])
             if h['result'] == 'docked' and d['result'] == 'docked']
    ratios = [h['time_s'] / d['time_s'] for h, d in pairs]
    lines = ['# Holonomic against differential docking', '',
             'Command: `./run.sh shell /usr/bin/python3 bench/bench_holonomic.py --seeds %d --first %d`'
             % (args.seeds, args.first),
             'on %s, %s, %.0f s wall. Each seed: a robot not as told, as a mecanum base (holonomic profile) and'
             % (platform.node(), platform.processor() or platform.machine(), wall),
             'as the Kobuki (precise profile), each calibrated in process, docked from the same starts: the',
             "thesis' far, left and right families (~1 m) and one 0.6 m beside the axis, turned 60 deg.", '',
             '| base (profile) | docked | mean mm | max mm | max heading deg | median time s |',
             '|---|---|---|---|---|---|']
    for base_type, (profile, _) in BASES.items():
        s = summary(rows[base_type])
        lines.append('| %s (%s) | %s | %.2f | %.2f | %.3f | %.1f |' % (
            base_type, profile, s['docked'], s['mean_mm'], s['max_mm'], s['max_heading_deg'], s['median_time_s']))
    lines += ['', 'Holonomic / differential time, per start docked by both (%d): median %.2f, range %.2f - %.2f '
              '(goal: median <= 0.5).' % (len(ratios), float(np.median(ratios)) if ratios else math.nan,
                                          min(ratios, default=math.nan), max(ratios, default=math.nan)),
              '', '## Every run', '', '| base | seed | start | result | error mm | heading deg | time s | last state |',
              '|---|---|---|---|---|---|---|---|']
    for base_type in BASES:
        for r in rows[base_type]:
            lines.append('| %s | %d | %s | %s | %.2f | %.3f | %.1f | %s |' % (
                r['base'], r['seed'], r['start'], r['result'], r['error_mm'], r['heading_deg'], r['time_s'],
                r['detail']))
    Path(args.out).write_text('\n'.join(lines) + '\n')
    print('\n'.join(lines[:12]))
    print('wrote', args.out)


if __name__ == '__main__':
    main()

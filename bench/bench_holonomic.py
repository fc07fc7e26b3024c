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
scenarios.ALL_SIDES (six per robot, seeds from --first); with --differential N the first robot's first N
starts docked again by the precise profile (`~base differential`: linear.y 0) for the time ratio. Reported: docked, error,
heading, time, the retries as a histogram. Writes bench/results_holonomic_industrial.md.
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
from laser_node.sim.scenarios import (ALL_SIDES, calibrated_scanners, calibrated_sim, dock_from, industrial_sim,
                                      industrial_start, reference_of, taught_industrial_dock)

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


def industrial_rows(trials, first, differential_starts):
    """Rows of `trials` holonomic dockings of the industrial robot (six starts per seeded robot) and of
    `differential_starts` of the first robot's starts docked by the precise profile."""
    rows = []
    seed = first
    while len(rows) < trials:
        sim = industrial_sim(seed=seed)
        scanners = calibrated_scanners(sim)
        reference, goal = taught_industrial_dock(sim, scanners)
        rng = np.random.default_rng(seed)
        starts = [(family, industrial_start(family, rng, mirrored=bool(seed % 2))) for family in ALL_SIDES]
        bases = [('omni', 'holonomic', 'holonomic')]
        if seed == first and differential_starts:
            bases.append(('diff', 'precise', 'differential'))
        for base_type, profile, base in bases:
            for name, start in starts[:trials - len([r for r in rows if r['base'] == 'omni'])
                                      if base_type == 'omni' else differential_starts]:
                run = dock_from(sim, goal, start, reference, None, profile=profile, aligner=INDUSTRIAL_ALIGNER,
                                scan_combiner=scanners, timeout=INDUSTRIAL_TIMEOUT, base=base)
                dx, dy, dyaw = geometry.relative_se2(goal, run.final)
                row = {'seed': seed, 'start': name, 'base': base_type, 'result': run.result,
                       'error_mm': math.hypot(dx, dy) * 1e3, 'heading_deg': abs(math.degrees(dyaw)),
                       'time_s': run.time, 'retries': retries(run), 'detail': run.states[-1][2],
                       'distance_m': math.hypot(start[0], start[1])}
                rows.append(row)
                print('%s seed %2d %-6s %-7s %6.2f mm %6.3f deg %5.1f s  %d retries  %s' % (
                    base_type, seed, name, row['result'], row['error_mm'], row['heading_deg'], row['time_s'],
                    row['retries'], row['detail']), flush=True)
        seed += 1
        if len([r for r in rows if r['base'] == 'omni']) >= trials:
            break
    return rows


def figure_from_behind(path, seed=3):
    """doc/docking_from_behind.png: the industrial robot docking from behind (the station behind it, out of
    view of its front scanners), its path on the ground truth and the final pose around the goal."""
    from laser_node import figures
    sim = industrial_sim(seed=seed)
    scanners = calibrated_scanners(sim)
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


def industrial_report(rows, args, wall):
    omni = [r for r in rows if r['base'] == 'omni']
    diff = [r for r in rows if r['base'] == 'diff']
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
    for base_type, part in (('omni (holonomic)', omni), ('mecanum, linear.y 0 (precise)', diff)):
        if part:
            s = summary(part)
            lines.append('| %s | %s | %.2f | %.2f | %.3f | %.1f |' % (
                base_type, s['docked'], s['mean_mm'], s['max_mm'], s['max_heading_deg'], s['median_time_s']))
    pairs = [(h, d) for h, d in zip(omni, diff) if h['result'] == d['result'] == 'docked']
    ratios = [h['time_s'] / d['time_s'] for h, d in pairs]
    lines += ['', 'Holonomic / precise time on the same starts, docked by both (%d of %d): median %s '
              '(goal: median <= 0.5).' % (len(pairs), len(diff),
                                          '%.2f' % float(np.median(ratios)) if ratios else 'n/a'), '',
              '## Per family (holonomic)', '', '| family | docked | mean mm | max mm | median time s |',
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
    lines += ['', '## Every run', '', '| base | seed | start | result | error mm | heading deg | time s | retries | '
              'last state |', '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append('| %s | %d | %s | %s | %.2f | %.3f | %.1f | %d | %s |' % (
            r['base'], r['seed'], r['start'], r['result'], r['error_mm'], r['heading_deg'], r['time_s'],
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
    ap.add_argument('--differential', type=int, default=0,
                    help="industrial: this many of the first robot's starts also docked by the precise profile "
                         "(slow: it does not dock this robot, see the README)")
    ap.add_argument('--out', default=None)
    ap.add_argument('--figure', default=None, help='industrial: only draw the docking from behind to this PNG')
    args = ap.parse_args()
    t0 = time.time()
    if args.figure:
        figure_from_behind(args.figure)
        return
    if args.robot == 'industrial':
        rows = industrial_rows(args.trials, args.first, args.differential)
        lines = industrial_report(rows, args, time.time() - t0)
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

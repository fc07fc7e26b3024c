#!/usr/bin/python3
"""Holonomic against differential docking: the time from 1 m, the same starts, in process.

  ./run.sh shell /usr/bin/python3 bench/bench_holonomic.py [--seeds 5] [--first 1]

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
"""
import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np

from laser_node import geometry
from laser_node.pipeline import read_config as config
from laser_node.sim.scenarios import calibrated_sim, dock_from, reference_of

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
    ap.add_argument('--out', default=str(HERE / 'results_holonomic.md'))
    args = ap.parse_args()
    t0 = time.time()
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

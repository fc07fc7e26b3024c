#!/usr/bin/python3
"""Docking on robots that are not as told, over many seeds of their errors.

  ./run.sh shell /usr/bin/python3 bench/bench_robot_errors.py [--seeds 20] [--first 1]

Each seed is a robot of its own (config/simulator.yaml: scanners mounted up to
5 mm / 1 deg from `~left_to_base`, a turning centre up to 5 mm from
base_footprint, wheels up to 1 % off, slip): calibrated in-process at the
goal (the Calibrator as the node feeds it, 6 cycles of 30 scan pairs as the
experiments do), then docked once from each of the thesis' four start
families (config/experiments.yaml, starts drawn with the seed) with the
precise profile, by the same core objects the nodes use
(laser_node.sim.loop), on the simulator's clock. The same seeds with
`exact: true` (the ideal robot) run as the peer. Reported: docked /
failed, final error on the ground truth [mm], heading [deg], time [s], and
whether any run ended turned away (> 10 deg from the goal heading).
Writes bench/results_robot_errors.md.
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

FAMILIES = ('near', 'far', 'left', 'right')
GOALS = {'mean_mm': 1.0, 'max_mm': 2.0, 'max_heading_deg': 0.3, 'median_time_1m_s': 25.0}


def run_seed(seed, exact):
    families = config('experiments.yaml')['families']
    # As the experiments calibrate (6 cycles of 30 pairs, the docking's looser uncertainty gate): the
    # reference and the live cloud share the transform, docking does not need a long calibration.
    experiments = config('experiments.yaml')
    sim, calibrator, goal = calibrated_sim(seed=seed, sim_overrides={'exact': exact}, for_docking=True,
                                           calibration={'scans_per_cycle': experiments['calibration_scans_per_cycle']})
    reference, right_to_left = reference_of(calibrator)
    rng = np.random.default_rng(seed)
    rows = []
    for family in FAMILIES:
        f = families[family]
        start = tuple(rng.uniform(*f[k]) for k in ('x', 'y', 'yaw'))
        run = dock_from(sim, goal, start, reference, right_to_left)
        dx, dy, dyaw = geometry.relative_se2(goal, run.final)
        rows.append({'seed': seed, 'family': family, 'result': run.result, 'error_mm': math.hypot(dx, dy) * 1e3,
                     'heading_deg': abs(math.degrees(dyaw)), 'time_s': run.time, 'detail': run.states[-1][2],
                     'robot': sim.robot_errors.describe()})
    return rows


def summary(rows):
    docked = [r for r in rows if r['result'] == 'docked']
    err = [r['error_mm'] for r in docked] or [math.nan]
    far = [r['time_s'] for r in docked if r['family'] != 'near'] or [math.nan]
    return {'docked': '%d/%d' % (len(docked), len(rows)), 'mean_mm': float(np.mean(err)),
            'max_mm': float(np.max(err)), 'max_heading_deg': max(r['heading_deg'] for r in rows),
            'median_time_1m_s': float(np.median(far)),
            'turned_away': sum(r['heading_deg'] > 10.0 for r in rows)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seeds', type=int, default=20)
    ap.add_argument('--first', type=int, default=1)
    ap.add_argument('--peer-seeds', type=int, default=None,
                    help='seeds of the exact robot (the peer), from --first; default: as many as --seeds')
    ap.add_argument('--out', default=str(HERE / 'results_robot_errors.md'))
    args = ap.parse_args()
    t0 = time.time()
    results = {}
    peer_seeds = args.seeds if args.peer_seeds is None else args.peer_seeds
    for exact in (False, True):
        rows = []
        for seed in range(args.first, args.first + (peer_seeds if exact else args.seeds)):
            for r in run_seed(seed, exact):
                rows.append(r)
                print('%s seed %2d %-5s %-7s %5.2f mm %5.3f deg %5.1f s  %s' % (
                    'exact  ' if exact else 'inexact', r['seed'], r['family'], r['result'], r['error_mm'],
                    r['heading_deg'], r['time_s'], r['detail']), flush=True)
        if rows:
            results[exact] = rows
    wall = time.time() - t0
    lines = ['# Docking on robots that are not as told', '',
             'Command: `./run.sh shell /usr/bin/python3 bench/bench_robot_errors.py --seeds %d --first %d'
             ' --peer-seeds %d`' % (args.seeds, args.first, peer_seeds),
             'on %s, %s, %.0f s wall. Each seed: its own robot errors (config/simulator.yaml), an in-process'
             % (platform.node(), platform.processor() or platform.machine(), wall),
             'calibration at the goal, one docking per start family (precise profile). Final error on the',
             'ground truth against the pose at calibration.', '',
             '| robot | docked | mean mm | max mm | max heading deg | median time from 1 m s | ended turned away |',
             '|---|---|---|---|---|---|---|']
    for exact, rows in results.items():
        s = summary(rows)
        lines.append('| %s | %s | %.2f | %.2f | %.3f | %.1f | %d |' % (
            'exact (peer)' if exact else 'inexact', s['docked'], s['mean_mm'], s['max_mm'], s['max_heading_deg'],
            s['median_time_1m_s'], s['turned_away']))
    if False in results and True in results:
        a, b = summary(results[False]), summary(results[True])
        lines += ['', 'Ratios inexact / exact: mean %.2f, max %.2f, median time %.2f.' % (
            a['mean_mm'] / b['mean_mm'], a['max_mm'] / b['max_mm'], a['median_time_1m_s'] / b['median_time_1m_s'])]
    lines += ['', 'Goals (inexact robot): %s.' % ', '.join('%s <= %g' % kv for kv in GOALS.items()),
              'none fails, none ends turned away.', '', '## Every run', '',
              '| robot | seed | family | result | error mm | heading deg | time s | last state | robot errors |',
              '|---|---|---|---|---|---|---|---|---|']
    for exact, rows in results.items():
        for r in rows:
            lines.append('| %s | %d | %s | %s | %.2f | %.3f | %.1f | %s | %s |' % (
                'exact' if exact else 'inexact', r['seed'], r['family'], r['result'], r['error_mm'],
                r['heading_deg'], r['time_s'], r['detail'], r['robot']))
    Path(args.out).write_text('\n'.join(lines) + '\n')
    print('\n'.join(lines[:14]))
    print('wrote', args.out)


if __name__ == '__main__':
    main()

#!/usr/bin/python3
"""Calibration over a matrix of docks, mountings, clutter and noise: right, or refused?

  ./run.sh shell /usr/bin/python3 bench/bench_calibration_matrix.py [--seeds 2] [--jobs 2] [--cycles N]

Each case is one seeded calibration in the simulator core, fed cycle by cycle
as the node feeds it (config/calibration.yaml: cycles of 100 scan pairs). By
default at the default length, as the node runs with ~cycles 0
(laser_node.calibration.DefaultLength, stopping_decision): averaging
until an accepted cycle's 1-sigma is at the target, saved then, or refused
(after ~max_cycles, when the 1/sqrt(time) outlook cannot reach the target,
or after ~target_patience cycles at the target refused). The cycles the
outlook puts above the target are not run through Calibrator.cycle (~2 s
each; they would be refused as uncertain and the run goes on either way).
With --cycles N: a fixed count, the last --judged cycles judged, the last
accepted one saved. Errors are against the simulator's actual scanner poses
(Simulation.scanner(...).mount), never against the nominal numbers.

Matrix:
* docks (config/worlds/): dock_80deg, thesis_dock (90 deg in a room),
  dock_90deg_clutter, dock_100deg (the world of
  ../shared/data/calibration_cases/asymmetric_100deg_dock.bag), dock_120deg,
  flat_notch (a flat face with one notch);
* mountings: mirror (the contract's, told exactly), asymmetric (the bag's:
  70 / -64 deg, told as the operator measured it), wrong guess (asymmetric,
  left_to_base told 2 cm and 5 deg off);
* noise: datasheet (10 mm / 1 %), and pessimistic (30 mm / 3 %, raw error
  codes, the right scanner's sweeps 49 ms after the left's);
* mode: single pose (the thesis), and turns (~poses 5: the operator turns
  the robot in place by a few degrees every 4 cycles, 0, 3, -3, 6 deg,
  and puts it back at the goal, where it stays: the goal's pose has the
  largest overlap, and the longest average).

Reported per case: accepted or refused (and why), error of the saved
transform, its reported 1-sigma, and whether 2-sigma covers the error (per
component). Writes bench/results_calibration_matrix.md, and each finished
calibration as a line of bench/results_calibration_matrix.jsonl as it ends:
with --resume, a run cut short goes on where it stopped (the cases already
in that file are not run again; the same options must be given).
"""
import argparse
import json
import math
import multiprocessing
import os
import platform
import time
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PACKAGE = HERE.parent
from laser_node import geometry, pipeline
from laser_node.pipeline import read_config as config
from laser_node.sim.scenarios import true_right_to_left
from laser_node.calibration import MODES as PRECISION_MODES, CalibrationParams, DefaultLength, target_sigma
from laser_node.sim import loop
from laser_node.sim.simulation import Simulation
from laser_node.sim.world import load_world

DOCKS = ['dock_80deg', 'thesis_dock', 'dock_90deg_clutter', 'dock_100deg', 'dock_120deg', 'flat_notch']
ASYM_LEFT, ASYM_RIGHT = [0.12, 0.09, 1.22173], [0.11, -0.11, -1.117011]
MOUNTINGS = {
    # name: (true left, true right, told left_to_base)
    'mirror': ([0.10, 0.10, 1.1781], [0.10, -0.10, -1.1781], [0.10, 0.10, 1.1781]),
    'asymmetric': (ASYM_LEFT, ASYM_RIGHT, [0.118, 0.092, 1.214749]),
    'wrong guess': (ASYM_LEFT, ASYM_RIGHT, [0.14, 0.09, 1.22173 + math.radians(5.0)]),
}
NOISE = {
    'datasheet': {},
    'pessimistic': {'noise_sigma_near': 0.03, 'noise_fraction_far': 0.03, 'error_codes': True,
                    'laser_right_phase': 0.049},
}
MODES = {'single pose': 1, 'turns': 5}
# The calibration's precision mode (~mode) by default: survey, the long length whose refusals and accuracy the
# committed results measure (--precision docking: the node's default).
PRECISION_MODE = 'survey'
TURN_EVERY = 4                         # cycles between turns in the 'turns' mode (40 s a pose) ...
TURNS = (0.0, 3.0, -3.0, 6.0, 0.0)    # [deg] robot yaw at each pose, relative to the goal; back at the goal last


def calibrations(dock, noise, mode, seed, mountings, cycles=0, judged=2, precision=PRECISION_MODE):
    """Seeded calibrations of `mountings` (all with the same true mounting: one simulated run feeds them all,
    cycle by cycle), at the default length (cycles 0: the stopping rule) of the ~mode `precision` or a fixed
    count."""
    true_left, true_right, _ = MOUNTINGS[mountings[0]]
    assert all(MOUNTINGS[m][:2] == (true_left, true_right) for m in mountings)
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', dock + '.yaml'))
    cfg = {'initial_pose': list(world.goal), 'seed': seed, 'laser_left_pose': true_left,
           'laser_right_pose': true_right}
    cfg.update(NOISE[noise])
    sim = Simulation(world, cfg)
    truth = true_right_to_left(sim)
    cal = config('calibration.yaml')
    runs = []
    for mounting in mountings:
        calibrator = pipeline.make_calibrator(pipeline.node_values(
            'laser_calibration', {'left_to_base': MOUNTINGS[mounting][2], 'poses': MODES[mode],
                                  'mode': precision}))
        runs.append({'mounting': mounting, 'calibrator': calibrator, 'cpu': 0.0,
                     'length': DefaultLength(calibrator, cal['max_cycles'], cal['scans_per_cycle'],
                                             skip_forecast=True)})
    limit = cycles or cal['max_cycles']
    for number in range(1, limit + 1):
        cycle = number - 1
        if MODES[mode] > 1 and cycle and cycle % TURN_EVERY == 0 and cycle // TURN_EVERY < len(TURNS):
            turn = TURNS[cycle // TURN_EVERY]
            sim.set_pose(sim.time, *geometry.compose_se2(world.goal, (0.0, 0.0, math.radians(turn))))
            sim.advance_to(sim.time + 0.3)  # the sweep under way when it was put down
        left, right = loop.scans_of(sim.advance_to(sim.time + cal['scans_per_cycle'] * 0.1 + 0.05))
        going = [r for r in runs if cycles or r['length'].outcome is None]
        if not going:
            break
        for r in going:
            started = time.process_time()
            if cycles:
                r['calibrator'].add_scans(left, right)
                if number > cycles - judged:
                    r['calibrator'].cycle()
            else:
                r['length'].add(left, right)
            r['cpu'] += time.process_time() - started
    out = []
    for r in runs:
        calibrator = r['calibrator']
        if cycles:
            accepted = [c for c in calibrator.history if c.accepted]
            saved, run_cycles, reason = (accepted[-1] if accepted else None), cycles, calibrator.history[-1].reason
        else:
            _, reason, run_cycles, saved = r['length'].outcome
        last = calibrator.history[-1]
        one = {'dock': dock, 'mounting': r['mounting'], 'noise': noise, 'mode': mode, 'seed': seed,
               'cpu': r['cpu'], 'accepted': saved is not None, 'reason': reason, 'poses': last.poses,
               'cycles': run_cycles, 'judged': len(calibrator.history), 'inflation': last.inflation}
        if saved is not None:
            dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(truth) @ saved.right_to_left)
            # The error in laser_left's axes, as the covariance is.
            err = np.array([saved.right_to_left[0, 3] - truth[0, 3], saved.right_to_left[1, 3] - truth[1, 3], dyaw])
            one.update(err_xy=math.hypot(err[0], err[1]) * 1e3, err_yaw=math.degrees(err[2]),
                       sigma=saved.sigma, covered=np.abs(err) <= 2.0 * saved.sigma, err=err,
                       cycle=run_cycles if not cycles else saved.cycle + cycles - min(judged, cycles))
        out.append(one)
    return out


def priority(job):
    """Order of the default-length jobs: cheap and telling first, so that a run cut short by its time budget
    (the simulator is ~0.5 s CPU a cycle, and a calibration at the target takes ~100 cycles) has covered every
    dock, mounting and noise. Noisy scanners are refused within a few cycles (out of reach); the flat face is
    refused (ambiguous) or saved (turns) within ~20; the others run ~100."""
    dock, noise, mode, seed, group = job[:5]
    if noise == 'pessimistic':
        rank = 0 if dock != 'flat_notch' else 5
    elif dock == 'flat_notch':
        rank = 1
    elif MODES[mode] > 1:
        rank = 4
    else:
        rank = 2 if len(group) > 1 else 3
    return rank, DOCKS.index(dock) if dock in DOCKS else 0, seed


def run_case(job):
    return calibrations(*job)


def case_key(dock, mounting, noise, mode, seed):
    return dock, mounting, noise, mode, int(seed)


def run_key(run):
    return case_key(run['dock'], run['mounting'], run['noise'], run['mode'], run['seed'])


def to_json(run):
    return {k: (v.tolist() if isinstance(v, (np.ndarray, np.generic)) else v) for k, v in run.items()}


def from_json(line):
    run = json.loads(line)
    for k in ('sigma', 'covered', 'err'):
        if k in run:
            run[k] = np.array(run[k])
    return run


def summarise(runs, key):
    rows = []
    for value in sorted({r[key] for r in runs}, key=lambda v: [r[key] for r in runs].index(v)):
        sel = [r for r in runs if r[key] == value]
        acc = [r for r in sel if r['accepted']]
        row = {'value': value, 'n': len(sel), 'accepted': len(acc)}
        if acc:
            row['max_xy'] = max(r['err_xy'] for r in acc)
            row['max_yaw'] = max(abs(r['err_yaw']) for r in acc)
            row['within_2mm'] = sum(r['err_xy'] <= 2.0 and abs(r['err_yaw']) <= 0.05 for r in acc)
            row['outside_3mm'] = sum(r['err_xy'] > 3.0 or abs(r['err_yaw']) > 0.1 for r in acc)
            cov = np.array([r['covered'] for r in acc])
            row['coverage'] = cov.mean(axis=0)
        rows.append(row)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=2, help='calibrations per case (default 2)')
    parser.add_argument('--cycles', type=int, default=0, help='a fixed count of cycles of 100 scan pairs; '
                        '0 (default): the default length (stopping rule, config/calibration.yaml max_cycles)')
    parser.add_argument('--judged', type=int, default=2, help='with --cycles: last cycles run through '
                        'Calibrator.cycle (default 2)')
    parser.add_argument('--jobs', type=int, default=1, help='calibrations run at once (processes)')
    parser.add_argument('--precision', default=PRECISION_MODE, choices=tuple(PRECISION_MODES),
                        help="the calibration's ~mode (default %s)" % PRECISION_MODE)
    parser.add_argument('--docks', default=','.join(DOCKS))
    parser.add_argument('--mountings', default=','.join(MOUNTINGS))
    parser.add_argument('--noise', default=','.join(NOISE))
    parser.add_argument('--modes', default=','.join(MODES))
    parser.add_argument('--turn-docks', default='', help="docks the 'turns' mode runs on (default: every dock)")
    parser.add_argument('--results', default=str(HERE / 'results_calibration_matrix.md'))
    parser.add_argument('--resume', action='store_true', help='keep the calibrations already in the .jsonl '
                        'beside --results and run only the others')
    args = parser.parse_args()
    record = os.path.splitext(args.results)[0] + '.jsonl'
    # Datasheet noise first: a cut-short run still has the main cases. Mountings with the same true
    # mounting (asymmetric, wrong guess) share one simulated run: the same scans, told differently.
    mountings = args.mountings.split(',')
    groups = []
    for m in mountings:
        for g in groups:
            if MOUNTINGS[g[0]][:2] == MOUNTINGS[m][:2]:
                g.append(m)
                break
        else:
            groups.append([m])
    turn_docks = args.turn_docks.split(',') if args.turn_docks else args.docks.split(',')
    jobs = [(d, n, mode, 2000 + s, g, args.cycles, args.judged, args.precision)
            for n in args.noise.split(',') for g in groups for d in args.docks.split(',')
            for mode in args.modes.split(',') if MODES[mode] == 1 or d in turn_docks for s in range(args.seeds)]
    if not args.cycles:
        jobs.sort(key=priority)
    planned = sum(len(j[4]) for j in jobs)
    started = time.time()
    runs, resumed = [], 0
    if args.resume and os.path.exists(record):
        wanted = {case_key(j[0], m, j[1], j[2], j[3]) for j in jobs for m in j[4]}
        with open(record) as f:
            done = [from_json(line) for line in f if line.strip()]
        runs = [r for r in done if run_key(r) in wanted]
        have = {run_key(r) for r in runs}
        resumed = len(runs)
        jobs = [j for j in jobs if any(case_key(j[0], m, j[1], j[2], j[3]) not in have for m in j[4])]
        print('resuming: %d calibrations from %s, %d jobs to run' % (len(runs), record, len(jobs)), flush=True)
    elif os.path.exists(record):
        os.remove(record)  # a new run: its record starts empty
    with multiprocessing.Pool(args.jobs) as pool:
        for group in pool.imap_unordered(run_case, jobs):
            with open(record, 'a') as f:
                for run in group:
                    f.write(json.dumps(to_json(run)) + '\n')
            for run in group:
                runs.append(run)
                print('%-20s %-11s %-11s %-11s seed %d: %s' % (
                    (run['dock'], run['mounting'], run['noise'], run['mode'], run['seed']) + (
                        'saved %.2f mm %.3f deg (1-sigma %.2f / %.2f mm %.4f deg) cycle %d' % (
                            run['err_xy'], run['err_yaw'], run['sigma'][0] * 1e3, run['sigma'][1] * 1e3,
                            math.degrees(run['sigma'][2]), run['cycle']) if run['accepted'] else
                        'refused (cycle %d): %s' % (run['cycles'], run['reason'][:110]),)), flush=True)
            write_results(args, runs, started, planned, resumed)
    write_results(args, runs, started, planned, resumed, final=True)


def write_results(args, runs, started, planned, resumed, final=False):
    """The report; `resumed` of `runs` came from the record of an earlier invocation."""
    wall = time.time() - started
    runs = sorted(runs, key=lambda r: (list(NOISE).index(r['noise']), list(MOUNTINGS).index(r['mounting']),
                                       DOCKS.index(r['dock']) if r['dock'] in DOCKS else 0, r['mode'], r['seed']))
    if resumed:
        wall_said = '%.0f s wall in this invocation, %d of the calibrations from the record of an earlier one' % (
            wall, resumed)
    else:
        wall_said = '%.0f s wall' % wall
    acc = [r for r in runs if r['accepted']]
    command = './run.sh shell /usr/bin/python3 bench/bench_calibration_matrix.py --seeds %d' % args.seeds
    if args.cycles:
        command += ' --cycles %d --judged %d' % (args.cycles, args.judged)
    if args.jobs > 1:
        command += ' --jobs %d' % args.jobs
    if args.precision != PRECISION_MODE:
        command += ' --precision %s' % args.precision
    for flag, value, default in (('--docks', args.docks, DOCKS), ('--mountings', args.mountings, list(MOUNTINGS)),
                                 ('--noise', args.noise, list(NOISE)), ('--modes', args.modes, list(MODES)),
                                 ('--turn-docks', args.turn_docks or args.docks, args.docks.split(','))):
        if value.split(',') != list(default):
            command += " %s '%s'" % (flag, value)
    cal = config('calibration.yaml')
    target_xy, target_yaw = target_sigma(CalibrationParams(mode=args.precision))
    if args.cycles:
        length = '%d cycles of 100 scan pairs, the last %d judged' % (args.cycles, args.judged)
    else:
        used = [r['cycles'] for r in runs]
        length = ('the default length in %s mode: cycles of %d scan pairs until an accepted cycle\'s 1-sigma is '
                  'at the target (%.2f mm, %.4f deg), refused after %d or when out of reach; cycles run: median %.0f, '
                  'max %d; the cycles the outlook puts above the target are not judged (Calibrator.cycle: '
                  'they are refused as uncertain), %.0f judged on average' % (
                      args.precision, cal['scans_per_cycle'], target_xy * 1e3, math.degrees(target_yaw),
                      cal['max_cycles'], float(np.median(used)), max(used),
                      float(np.mean([r['judged'] for r in runs]))))
    lines = ['# Calibration over docks, mountings, clutter and noise', '',
             'Command: `%s`' % command, '',
             ('' if len(runs) == planned else '**Partial: %d of the %d planned calibrations so far.**' % (len(runs), planned)),
             'Machine: %s, %d cores; %d calibrations (seeds 2000-%d per case), %s, '
             'median %.1f s CPU per calibration (aligning; the simulator not counted: mountings with the same true mounting share its scans) (%s).' % (
                 platform.processor() or platform.machine(), os.cpu_count(), len(runs), 1999 + args.seeds, wall_said,
                 float(np.median([r['cpu'] for r in runs])), length), '',
             'Errors against the simulator\'s actual scanner poses. "saved" = the last accepted cycle (what '
             'the node would have written). Targets: saved within 2 mm / 0.05 deg, never outside 3 mm / 0.1 deg '
             '(a false accept), 2-sigma covers the error in >= 95 %%.%s' % (
                 '' if args.precision == 'survey' else
                 ' Those are survey\'s (a mounting kept for good); %s mode calibrates for docking, which stays '
                 'within its accuracy with the mounting told up to 10 mm or 2 deg wrong '
                 '(bench/results_calibration_need.md): a saved transform farther off than that would be its false '
                 'accept.' % args.precision), '',
             '## Totals', '',
             '- calibrations: %d, saved: %d, refused: %d' % (len(runs), len(acc), len(runs) - len(acc))]
    if acc:
        errs = np.array([[r['err_xy'], abs(r['err_yaw'])] for r in acc])
        cov = np.array([r['covered'] for r in acc])
        z = np.array([np.asarray(r['err']) / np.asarray(r['sigma']) for r in acc])
        lines += [
            '- saved within 2 mm and 0.05 deg: %d / %d; outside 3 mm or 0.1 deg (false accepts): %d' % (
                int(np.sum((errs[:, 0] <= 2.0) & (errs[:, 1] <= 0.05))), len(acc),
                int(np.sum((errs[:, 0] > 3.0) | (errs[:, 1] > 0.1)))),
            '- largest error of a saved transform: %.2f mm, %.3f deg' % (errs[:, 0].max(), errs[:, 1].max()),
            '- 2-sigma covers the error: x %.0f %%, y %.0f %%, yaw %.0f %%, all three %.0f %%' % (
                100 * cov[:, 0].mean(), 100 * cov[:, 1].mean(), 100 * cov[:, 2].mean(), 100 * cov.all(axis=1).mean()),
            # Coverage alone rewards a sigma too large; the normalised error says whether it is the error's spread.
            '- error / reported 1-sigma: RMS x %.2f, y %.2f, yaw %.2f; largest %.2f (1: the sigma is the error\'s '
            'spread; below 1: cautious; above: overconfident)' % (tuple(np.sqrt((z ** 2).mean(axis=0))) + (np.abs(z).max(),))]
    reasons = Counter(r['reason'].split(':')[0] for r in runs if not r['accepted'])
    lines += ['- refusal reasons: ' + (', '.join('%s (%d)' % kv for kv in reasons.most_common()) or 'none'), '']
    for key in ('dock', 'mounting', 'noise', 'mode'):
        lines += ['## By %s' % key, '', '| %s | runs | saved | within 2 mm / 0.05 deg | outside 3 mm / 0.1 deg | '
                  'max error mm / deg | 2-sigma covers x / y / yaw |' % key, '|---|---|---|---|---|---|---|']
        for row in summarise(runs, key):
            if row['accepted']:
                lines.append('| %s | %d | %d | %d | %d | %.2f / %.3f | %.0f / %.0f / %.0f %% |' % (
                    row['value'], row['n'], row['accepted'], row['within_2mm'], row['outside_3mm'], row['max_xy'],
                    row['max_yaw'], *(100 * row['coverage'])))
            else:
                lines.append('| %s | %d | 0 | | | | |' % (row['value'], row['n']))
        lines.append('')
    lines += ['## Every calibration', '', '| dock | mounting | noise | mode | seed | outcome | error mm / deg | '
              '1-sigma x / y mm, yaw deg |', '|---|---|---|---|---|---|---|---|']
    for r in runs:
        if r['accepted']:
            lines.append('| %s | %s | %s | %s | %d | saved (cycle %d) | %.2f / %+.3f | %.2f / %.2f, %.4f |' % (
                r['dock'], r['mounting'], r['noise'], r['mode'], r['seed'], r['cycle'], r['err_xy'], r['err_yaw'],
                r['sigma'][0] * 1e3, r['sigma'][1] * 1e3, math.degrees(r['sigma'][2])))
        else:
            lines.append('| %s | %s | %s | %s | %d | refused (cycle %d): %s | | |' % (
                r['dock'], r['mounting'], r['noise'], r['mode'], r['seed'], r['cycles'],
                r['reason'].replace('|', '/')))
    text = '\n'.join(lines) + '\n'
    if final:
        print(text)
    with open(args.results, 'w') as f:
        f.write(text)


if __name__ == '__main__':
    main()

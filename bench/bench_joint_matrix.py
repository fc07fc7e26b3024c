#!/usr/bin/python3
"""The four-scanner joint calibration over a matrix of told mountings, noise and poses: right, or refused?

  ./run.sh shell /usr/bin/python3 bench/bench_joint_matrix.py [--seeds 2] [--jobs 2] [--precision docking]

The industrial robot (config/simulator_industrial.yaml: four S300-class
scanners at the corners of a 2.0 x 1.0 m base) at its goal in
config/worlds/industrial_hall.yaml, not as told: each scanner's true
mounting drawn off its told one by the seed (mounting_error_max), except
laser_front_left's, the gauge (laser_node.calibration.joint: held at its
measured mounting, so it must be mounted as measured, as the two-scanner
calibration takes laser_left). Each case is one seeded calibration by
laser_node.calibration.JointCalibrator with the industrial profile's settings
(config/calibration_industrial.yaml, over config/calibration.yaml), fed
cycle by cycle as the node feeds it (cycles of 100 scans per scanner, 4 s)
at the default length (~cycles 0: laser_node.calibration.DefaultLength,
every cycle judged): saved when an accepted cycle's 1-sigma is at the
target of ~mode (default the profile's: docking), else refused with the
stopping rule's reason. Errors are against the simulator's true mountings.

Matrix:
* told mountings (~scanners' poses) of the three free scanners: exact (the
  truth), ruler (each 2 mm off in a seeded direction and 0.4 deg to a seeded
  side, as a tape and a protractor give them), wrong one (laser_rear_right
  told 2 cm off in a seeded direction and 5 deg);
* noise: datasheet (config/scanners/sick_s300.yaml: 1 cm range noise, 1 cm
  quantisation) and pessimistic (3x the range noise);
* poses: one (~poses 1, the robot at its goal) and three (~poses 3:
  turned in place 0, +20, -20 deg about the goal, one cycle at each, then
  staying at the last).

Reported per case: saved or refused (and why, and how far off the refused
cycle's solve was), each saved scanner's error against the truth (x, y mm,
yaw deg in base_footprint), error / reported 1-sigma per component, the
loop closure against its 1-sigma. Summary: every saved scanner within 2 mm
/ 0.05 deg, false accepts (a calibration saved with a scanner outside), the
share of errors the reported 2-sigma covers per component, the refusals by
case. Writes bench/results_joint_matrix.md and each finished calibration as
a line of bench/results_joint_matrix.jsonl as it ends. The told mountings
that share a true robot (a seed, a noise level, a pose mode) are fed the
same simulated scans.
"""
import argparse
import json
import math
import multiprocessing
import os
import platform
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

HERE = Path(__file__).resolve().parent
from bench_calibration_matrix import to_json
from laser_node import geometry, pipeline
from laser_node.calibration import MODES as PRECISION_MODES, CalibrationParams, DefaultLength, target_sigma
from laser_node.pipeline import read_config as config
from laser_node.sim import Simulation, load_world
from laser_node.sim.config import resolve_scanner_model
from laser_node.sim.loop import scan_batches

WORLD = 'industrial_hall.yaml'
PROFILE = 'industrial'
INDUSTRIAL = config('simulator_industrial.yaml')
MOUNTINGS = ('exact', 'ruler', 'wrong one')
RULER_XY, RULER_YAW = 0.002, math.radians(0.4)      # [m], [rad] a ruler's error per scanner
WRONG_SCANNER = 'laser_rear_right'                   # told WRONG_XY, WRONG_YAW off in 'wrong one'
WRONG_XY, WRONG_YAW = 0.02, math.radians(5.0)
RANGE_NOISE_FACTOR = {'datasheet': 1.0, 'pessimistic': 3.0}
POSES = {'one pose': (0.0,), 'three poses': (0.0, 20.0, -20.0)}  # [deg] robot yaw about the goal, a cycle each
# Targets (the acceptance): every saved mounting within these of the truth.
WITHIN_XY, WITHIN_YAW = 0.002, math.radians(0.05)


def scanner_model(noise, folder):
    """The S300-class model file for `noise`: the datasheet's, or a copy in `folder` with its range noise
    scaled."""
    model = INDUSTRIAL['scanners'][0]['model']
    factor = RANGE_NOISE_FACTOR[noise]
    if factor == 1.0:
        return model
    figures = yaml.safe_load(Path(resolve_scanner_model(model)).read_text())
    figures['noise_sigma_near'] *= factor
    figures['noise_fraction_far'] *= factor
    path = os.path.join(folder, '%s_x%g.yaml' % (Path(model).stem, factor))
    with open(path, 'w') as f:
        yaml.safe_dump(figures, f)
    return path


def hall_robot(noise, seed, folder):
    """The industrial robot at the hall's goal, not as told (drawn from `seed`), the gauge mounted exactly."""
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', WORLD))
    model = scanner_model(noise, folder)
    cfg = dict(INDUSTRIAL, seed=seed, initial_pose=list(world.goal))
    cfg['scanners'] = [dict(entry, model=model) for entry in INDUSTRIAL['scanners']]
    cfg['scanners'][0]['mounting_error'] = [0.0, 0.0, 0.0]
    return world, Simulation(world, cfg)


def told_mountings(truth, mounting, seed):
    """[(name, (x m, y m, yaw rad))] the calibration is told, from the true mountings: the gauge (first) always
    exact; the others as `mounting` says, their errors drawn from `seed`."""
    rng = np.random.default_rng(seed)
    told = []
    for k, (name, true) in enumerate(truth):
        direction, side = rng.uniform(-math.pi, math.pi), rng.choice((-1.0, 1.0))
        if k == 0 or mounting == 'exact' or (mounting == 'wrong one' and name != WRONG_SCANNER):
            off = (0.0, 0.0, 0.0)
        elif mounting == 'ruler':
            off = (RULER_XY * math.cos(direction), RULER_XY * math.sin(direction), side * RULER_YAW)
        else:
            off = (WRONG_XY * math.cos(direction), WRONG_XY * math.sin(direction), side * WRONG_YAW)
        told.append((name, (true[0] + off[0], true[1] + off[1], true[2] + off[2])))
    return told


def calibrations(noise, poses, seed, mountings, precision, max_cycles):
    """Seeded calibrations of the told `mountings`, all of one simulated robot fed the same scans, each at the
    default length of the ~mode `precision` (at most `max_cycles`)."""
    with tempfile.TemporaryDirectory() as folder:
        world, sim = hall_robot(noise, seed, folder)
    truth = [(s.name, tuple(float(v) for v in s.mount)) for s in sim.scanners]
    cal = config('calibration.yaml')
    scan_time = sim.scanners[0].scan_time
    turns = POSES[poses]
    runs = []
    for mounting in mountings:
        told = told_mountings(truth, mounting, seed)
        calibrator = pipeline.make_joint_calibrator(pipeline.node_values('laser_calibration', {
            'mode': precision, 'poses': len(turns), 'scanners': [{'name': n, 'pose': list(m)} for n, m in told]},
            profile=PROFILE))
        runs.append({'mounting': mounting, 'told': told, 'calibrator': calibrator, 'cpu': 0.0,
                     'length': DefaultLength(calibrator, max_cycles, cal['scans_per_cycle'])})
    for cycle in range(max_cycles):
        if cycle < len(turns) and turns[cycle] != turns[cycle - 1 if cycle else 0]:
            sim.set_pose(sim.time, *geometry.compose_se2(world.goal, (0.0, 0.0, math.radians(turns[cycle]))))
            sim.advance_to(sim.time + 0.1)  # the sweep under way when it was put down
        going = [r for r in runs if r['length'].outcome is None]
        if not going:
            break
        batches = scan_batches(sim, cal['scans_per_cycle'] * scan_time + 0.05)
        for r in going:
            started = time.process_time()
            r['length'].add(*batches)
            r['cpu'] += time.process_time() - started
    out = []
    for r in runs:
        calibrator = r['calibrator']
        outcome = r['length'].outcome or ('refuse', 'not decided within %d cycles' % max_cycles, max_cycles, None)
        _, reason, run_cycles, saved = outcome
        last = calibrator.history[-1]
        one = {'noise': noise, 'poses': poses, 'mounting': r['mounting'], 'seed': seed, 'cpu': r['cpu'],
               'accepted': saved is not None, 'reason': reason, 'cycles': run_cycles,
               'check': last.check, 'refused_scanner': last.scanner,
               'told_error': {n: geometry.relative_se2(true, told)
                              for (n, true), (_, told) in zip(truth, r['told'])},
               'scanners': {}}
        if saved is None and last.mountings:
            # Whether the refusal caught a wrong solve or held back a right one: the last cycle's solve.
            one['last_solve'] = solve_error(last.mountings, truth, calibrator.gauge)
        if saved is not None:
            for k, (name, true) in enumerate(truth):
                if k == calibrator.gauge:
                    continue
                got = saved.mountings[name]
                err = np.array([got[0] - true[0], got[1] - true[1], geometry.wrap_angle(got[2] - true[2])])
                sigma = np.sqrt(np.maximum(np.diag(saved.covariances[name]), 0.0))
                one['scanners'][name] = {'err': err, 'sigma': sigma, 'z': err / sigma,
                                         'covered': np.abs(err) <= 2.0 * sigma}
            one['loop_closure'] = saved.loop_closure
            one['loop_sigma'] = saved.loop_sigma
            one['loop_note'] = saved.loop_note
        out.append(one)
    return out


def solve_error(mountings, truth, gauge):
    """(mm, deg) the largest translation and yaw error of the free scanners' `mountings` against `truth`."""
    errors = [(math.hypot(mountings[n][0] - t[0], mountings[n][1] - t[1]) * 1e3,
               abs(math.degrees(geometry.wrap_angle(mountings[n][2] - t[2]))))
              for k, (n, t) in enumerate(truth) if k != gauge]
    return max(e[0] for e in errors), max(e[1] for e in errors)


def run_case(job):
    return calibrations(*job)


def as_json(run):
    """One run as a JSON line (arrays as lists, the scanners' too)."""
    run = dict(run, scanners={n: to_json(s) for n, s in run['scanners'].items()})
    return json.dumps(to_json(run))


def within(scanner):
    err = scanner['err']
    return math.hypot(err[0], err[1]) <= WITHIN_XY and abs(err[2]) <= WITHIN_YAW


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=2, help='calibrations per case (default 2)')
    parser.add_argument('--jobs', type=int, default=1, help='simulated robots run at once (processes)')
    parser.add_argument('--precision', default=None, choices=tuple(PRECISION_MODES),
                        help="the calibration's ~mode (default: the industrial profile's)")
    parser.add_argument('--max-cycles', type=int, default=0,
                        help='~max_cycles (default 0: the profile\'s, config/calibration.yaml)')
    parser.add_argument('--results', default=str(HERE / 'results_joint_matrix.md'))
    args = parser.parse_args()
    values = pipeline.node_values('laser_calibration', profile=PROFILE)
    precision = args.precision or values['mode']
    max_cycles = args.max_cycles or values['max_cycles']
    record = os.path.splitext(args.results)[0] + '.jsonl'
    if os.path.exists(record):
        os.remove(record)
    # Datasheet noise first: a run cut short still has the main cases.
    jobs = [(noise, poses, 3000 + s, list(MOUNTINGS), precision, max_cycles)
            for noise in RANGE_NOISE_FACTOR for poses in POSES for s in range(args.seeds)]
    started = time.time()
    runs = []
    with multiprocessing.Pool(args.jobs) as pool:
        for group in pool.imap_unordered(run_case, jobs):
            with open(record, 'a') as f:
                for run in group:
                    f.write(as_json(run) + '\n')
            for run in group:
                runs.append(run)
                print('%-11s %-11s %-9s seed %d: %s' % (run['noise'], run['poses'], run['mounting'], run['seed'], (
                    'saved (cycle %d), worst %.2f mm %.3f deg' % (run['cycles'], *worst(run)) if run['accepted']
                    else 'refused (cycle %d): %s' % (run['cycles'], run['reason'][:110]))), flush=True)
            write_results(args, precision, max_cycles, runs, started, len(jobs) * len(MOUNTINGS))
    print(write_results(args, precision, max_cycles, runs, started, len(jobs) * len(MOUNTINGS)))


def worst(run):
    """(mm, deg) the largest translation and yaw error of a saved run's scanners."""
    return (max(math.hypot(*s['err'][:2]) for s in run['scanners'].values()) * 1e3,
            max(abs(math.degrees(s['err'][2])) for s in run['scanners'].values()))


def write_results(args, precision, max_cycles, runs, started, planned):
    runs = sorted(runs, key=lambda r: (list(RANGE_NOISE_FACTOR).index(r['noise']), list(POSES).index(r['poses']),
                                       MOUNTINGS.index(r['mounting']), r['seed']))
    command = './run.sh shell /usr/bin/python3 bench/bench_joint_matrix.py --seeds %d' % args.seeds
    if args.jobs > 1:
        command += ' --jobs %d' % args.jobs
    if args.precision:
        command += ' --precision %s' % args.precision
    if args.max_cycles:
        command += ' --max-cycles %d' % args.max_cycles
    target_xy, target_yaw = target_sigma(CalibrationParams(mode=precision))
    saved = [r for r in runs if r['accepted']]
    scanners = [s for r in saved for s in r['scanners'].values()]
    lines = ['# Joint calibration of the four-scanner robot over told mountings, noise and poses', '',
             'Command: `%s`' % command, '',
             '' if len(runs) == planned else '**Partial: %d of the %d planned calibrations so far.**' % (
                 len(runs), planned),
             'Machine: %s, %d cores; %d calibrations (seeds 3000-%d per case), %.0f s wall, median %.1f s CPU per '
             'calibration (the joint solve and its checks; the simulator not counted). The industrial profile '
             '(config/calibration_industrial.yaml) in %s mode: cycles of 100 scans per scanner until an accepted '
             'cycle\'s 1-sigma is at the target (%.2f mm, %.4f deg), every cycle judged, refused after %d or when '
             'the outlook is out of reach or %d cycles at the target were refused.' % (
                 platform.processor() or platform.machine(), os.cpu_count(), len(runs), 2999 + args.seeds,
                 time.time() - started, float(np.median([r['cpu'] for r in runs])), precision, target_xy * 1e3,
                 math.degrees(target_yaw), max_cycles, CalibrationParams().target_patience), '',
             'Errors of the three free scanners against the simulator\'s true mountings, in base_footprint '
             '(laser_front_left, the gauge, is held as measured and mounted so). Targets: every saved scanner '
             'within 2 mm / 0.05 deg; no false accept (a calibration saved with a scanner outside); the reported '
             '2-sigma covers >= ~95 % of the errors per component (an honest Gaussian: 95.4 %).', '',
             '## Totals', '',
             '- calibrations: %d, saved: %d, refused: %d' % (len(runs), len(saved), len(runs) - len(saved))]
    if saved:
        errs = np.array([s['err'] for s in scanners])
        z = np.array([s['z'] for s in scanners])
        cov = np.array([s['covered'] for s in scanners])
        false = [r for r in saved if not all(within(s) for s in r['scanners'].values())]
        lines += [
            '- saved scanners within 2 mm and 0.05 deg: %d / %d; false accepts (a calibration saved with a '
            'scanner outside): %d' % (sum(within(s) for s in scanners), len(scanners), len(false)),
            '- largest error of a saved scanner: %.2f mm, %.4f deg' % (
                np.hypot(errs[:, 0], errs[:, 1]).max() * 1e3, np.degrees(np.abs(errs[:, 2])).max()),
            '- 2-sigma covers the error: x %.0f %%, y %.0f %%, yaw %.0f %%, all three %.0f %% (%d scanners)' % (
                100 * cov[:, 0].mean(), 100 * cov[:, 1].mean(), 100 * cov[:, 2].mean(),
                100 * cov.all(axis=1).mean(), len(scanners)),
            '- error / reported 1-sigma: RMS x %.2f, y %.2f, yaw %.2f; largest %.2f (1: the sigma is the error\'s '
            'spread; below 1: cautious; above: overconfident)' % (tuple(np.sqrt((z ** 2).mean(axis=0))) + (
                np.abs(z).max(),))]
        closed = [r for r in saved if r['loop_closure'] is not None]
        if closed:
            ratio = [(math.hypot(*r['loop_closure'][:2]) / r['loop_sigma'][0],
                      abs(r['loop_closure'][2]) / r['loop_sigma'][1]) for r in closed]
            lines.append('- loop closure of the saved calibrations (pairwise fits around the ring): largest '
                         '%.3f mm / %.4f deg, at most %.1f / %.1f of its 1-sigma (xy / yaw), that 1-sigma %.1f-%.1f '
                         'mm / %.4f-%.4f deg (a pair alone that its overlap leaves free along a direction holds the '
                         'ring\'s 1-sigma up); not measured in %d' % (
                             max(math.hypot(*r['loop_closure'][:2]) for r in closed) * 1e3,
                             max(abs(math.degrees(r['loop_closure'][2])) for r in closed),
                             max(a for a, _ in ratio), max(b for _, b in ratio),
                             min(r['loop_sigma'][0] for r in closed) * 1e3,
                             max(r['loop_sigma'][0] for r in closed) * 1e3,
                             math.degrees(min(r['loop_sigma'][1] for r in closed)),
                             math.degrees(max(r['loop_sigma'][1] for r in closed)), len(saved) - len(closed)))
    solved = [r for r in runs if not r['accepted'] and r.get('last_solve')]
    lines.append('- refused calibrations whose refused cycle had solved every scanner within 2 mm / 0.05 deg (a right '
                 'solve held back): %d of %d refused (%d without a solve)' % (
                     sum(r['last_solve'][0] <= WITHIN_XY * 1e3 and r['last_solve'][1] <= math.degrees(WITHIN_YAW)
                         for r in solved), len(runs) - len(saved), len(runs) - len(saved) - len(solved)))
    reasons = Counter(r['reason'].split(':')[0] for r in runs if not r['accepted'])
    lines += ['- refusal reasons: ' + (', '.join('%s (%d)' % kv for kv in reasons.most_common()) or 'none'), '',
              '## By case', '',
              '| noise | poses | told | runs | saved | saved scanners within 2 mm / 0.05 deg | max error mm / deg | '
              '2-sigma covers x / y / yaw | refused: check (scanner) |', '|---|---|---|---|---|---|---|---|---|']
    for noise in RANGE_NOISE_FACTOR:
        for poses in POSES:
            for mounting in MOUNTINGS:
                sel = [r for r in runs if (r['noise'], r['poses'], r['mounting']) == (noise, poses, mounting)]
                if not sel:
                    continue
                acc = [r for r in sel if r['accepted']]
                ss = [s for r in acc for s in r['scanners'].values()]
                refused = Counter('%s (%s)' % (r['check'] or r['reason'].split(':')[0], r['refused_scanner'] or
                                               'rig') for r in sel if not r['accepted'])
                if ss:
                    cov = 100 * np.array([s['covered'] for s in ss]).mean(axis=0)
                    cells = '%d / %d | %.2f / %.4f | %.0f / %.0f / %.0f %%' % (
                        sum(within(s) for s in ss), len(ss), max(worst(r)[0] for r in acc),
                        max(worst(r)[1] for r in acc), *cov)
                else:
                    cells = ' | | '
                lines.append('| %s | %s | %s | %d | %d | %s | %s |' % (
                    noise, poses, mounting, len(sel), len(acc), cells,
                    ', '.join('%s x%d' % kv for kv in refused.items())))
    lines += ['', '## Every calibration', '',
              'Per saved scanner: error x / y mm, yaw deg (error / 1-sigma x, y, yaw). Loop closure: xy mm / yaw deg '
              '(its 1-sigma).', '',
              '| noise | poses | told | seed | outcome | laser_front_right | laser_rear_right | laser_rear_left | '
              'loop closure |', '|---|---|---|---|---|---|---|---|---|']
    for r in runs:
        if r['accepted']:
            cells = ['%+.2f / %+.2f, %+.4f (%+.1f, %+.1f, %+.1f)' % (
                s['err'][0] * 1e3, s['err'][1] * 1e3, math.degrees(s['err'][2]), *s['z'])
                for s in r['scanners'].values()]
            if r['loop_closure'] is not None:
                loop = '%.3f / %.4f (%.3f / %.4f)' % (
                    math.hypot(*r['loop_closure'][:2]) * 1e3, abs(math.degrees(r['loop_closure'][2])),
                    r['loop_sigma'][0] * 1e3, math.degrees(r['loop_sigma'][1]))
            else:
                loop = r['loop_note']
            lines.append('| %s | %s | %s | %d | saved (cycle %d) | %s | %s |' % (
                r['noise'], r['poses'], r['mounting'], r['seed'], r['cycles'], ' | '.join(cells), loop))
        else:
            solve = (' (the last solve: %.2f mm / %.4f deg off)' % tuple(r['last_solve'])
                     if r.get('last_solve') else '')
            lines.append('| %s | %s | %s | %d | refused (cycle %d): %s%s | | | | |' % (
                r['noise'], r['poses'], r['mounting'], r['seed'], r['cycles'], r['reason'].replace('|', '/'), solve))
    text = '\n'.join(lines) + '\n'
    with open(args.results, 'w') as f:
        f.write(text)
    return text


if __name__ == '__main__':
    main()

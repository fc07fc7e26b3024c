#!/usr/bin/python3
"""Calibration precision against the length of the calibration, ours and two peers.

  ./run.sh shell /usr/bin/python3 bench/bench_calibration.py [--seeds 10] [--quick]

The simulator (datasheet noise) stands the robot at the thesis dock's goal;
each seed is one calibration: the Calibrator fed cycle by cycle as the node
feeds it (config/calibration.yaml, 100 scan pairs per cycle), judged
(Calibrator.cycle) after 1, 3, 10, 30 and 60 cycles, where the same averaged
clouds are also aligned by two peers, from the same coarse result:

* local line fits: PCL point-to-line onto normals fitted within 1.5 cm of
  each target point, right onto left (the usual point-to-line set-up);
* point-to-point: plain PCL ICP, the thesis' metric, right onto left.

Reported per length: mean error and scatter (1 sigma, and the spread of all
seeds) of x, y and yaw against the simulated mounting, the reported 1-sigma,
and the ratio of our yaw scatter to each peer's. Then the default length
(the node's ~cycles 0, laser_node.calibration.DefaultLength): each seed's
scans also fed to a second calibrator until its 1-sigma is at the target: saved or refused,
the cycles it took, and how the saved transforms agree (the goal: ten in a
row within 1 mm and 0.05 deg). Writes bench/results_calibration.md.
"""
import argparse
import math
import multiprocessing
import os
import platform
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PACKAGE = HERE.parent
from laser_node import geometry, icp, pipeline
from laser_node.pipeline import read_config as config
from laser_node.sim.scenarios import true_right_to_left
from laser_node.calibration import CalibrationParams, DefaultLength, target_sigma
from laser_node.sim import loop
from laser_node.sim.simulation import Simulation
from laser_node.sim.world import load_world

LENGTHS = (1, 3, 10, 30, 60)   # cycles of 100 scan pairs
# The precision of a mounting kept for good (ten in a row agree): ~mode survey, the long default length.
PRECISION_MODE = 'survey'
# The peers' PCL settings: the calibration's former fine stage (short pairs, no filter).
PEER_FINE = {'metric': 'point_to_line', 'max_iterations': 100, 'transformation_epsilon': 1e-12,
             'euclidean_fitness_epsilon': 1e-14, 'max_correspondence_distance': 0.01,
             'coarse_distances': (), 'voxel_size': 0.0, 'fitness_max_range': 0.01}


def peers(fine_cfg):
    base = dict(fine_cfg, coarse_distances=())
    return {
        'local line fits': icp.IcpAligner(**dict(base, metric='point_to_line', normal_radius=0.015)),
        'point-to-point': icp.IcpAligner(**dict(base, metric='point_to_point')),
    }


def error_of(transform, truth):
    """(x mm, y mm, yaw deg) of a right -> left transform against `truth` (the simulator's actual mounting:
    its robot errors differ from the contract's numbers)."""
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(truth) @ transform)
    return dx * 1e3, dy * 1e3, math.degrees(dyaw)


def one_calibration(seed, lengths, default=True):
    """({method: {cycles: (x mm, y mm, yaw deg)}, 'sigma': {cycles: 1-sigma}}, default length) of one seed.

    One simulated run feeds two calibrators cycle by cycle: one judged at `lengths` (with the peers), one
    at the default length (DefaultLength; None when `default` is false)."""
    cal = config('calibration.yaml')
    world = load_world(os.path.join(pipeline.config_dir(), 'worlds', 'thesis_dock.yaml'))
    sim = Simulation(world, {'initial_pose': list(world.goal), 'seed': seed})
    truth = true_right_to_left(sim)

    def calibrator():
        return pipeline.make_calibrator(pipeline.node_values('laser_calibration', {'mode': PRECISION_MODE}))
    judged = calibrator()
    length = DefaultLength(calibrator(), cal['max_cycles'], cal['scans_per_cycle'], skip_forecast=True) \
        if default else None
    others = peers(PEER_FINE)
    out = {name: {} for name in ['ours'] + list(others)}
    out['sigma'] = {}
    cycle = 0
    while cycle < max(lengths) or (length is not None and length.outcome is None):
        cycle += 1
        left, right = loop.scans_of(sim.advance_to(sim.time + cal['scans_per_cycle'] * 0.1 + 0.05))
        if length is not None:
            length.add(left, right)
        if cycle > max(lengths):
            continue
        judged.add_scans(left, right)
        if cycle not in lengths:
            continue
        result = judged.cycle()
        out['ours'][cycle] = error_of(result.right_to_left, truth)
        out['sigma'][cycle] = result.sigma * np.array([1e3, 1e3, math.degrees(1.0)])
        # The peers start where our coarse stage ends on the same averaged clouds.
        left_points, right_points = judged.left.points(), judged.right.points()
        left_sel = judged.alignment_points(left_points, np.eye(4))
        right_sel = judged.alignment_points(right_points, result.right_to_left)
        start = judged.coarse.align(right_sel, left_sel, result.right_to_left, warm_start=True).transform
        for name, aligner in others.items():
            out[name][cycle] = error_of(aligner.align(right_sel, left_sel, start, warm_start=True).transform, truth)
    if length is None:
        return out, None
    decision, reason, cycles, saved = length.outcome
    if saved is None:
        return out, (decision, reason, cycles, None, None)
    return out, (decision, reason, cycles, error_of(saved.right_to_left, truth),
                 saved.sigma * np.array([1e3, 1e3, math.degrees(1.0)]))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=10, help='calibrations per length (default 10)')
    parser.add_argument('--quick', action='store_true', help='3 seeds, up to 10 cycles')
    parser.add_argument('--jobs', type=int, default=1, help='seeds run at once (processes)')
    parser.add_argument('--results', default=str(HERE / 'results_calibration.md'))
    args = parser.parse_args()
    seeds = 3 if args.quick else args.seeds
    lengths = tuple(n for n in LENGTHS if not args.quick or n <= 10)

    started = time.time()
    both = []
    with multiprocessing.Pool(args.jobs) as pool:
        for one in pool.imap_unordered(run_seed, [(1000 + s, lengths, not args.quick) for s in range(seeds)]):
            both.append(one)
            write_results(args, seeds, lengths, both, started)


def run_seed(job):
    return one_calibration(*job)


def write_results(args, seeds, lengths, both, started):
    runs = [b[0] for b in both]
    defaults = [b[1] for b in both if b[1] is not None]
    wall = time.time() - started
    methods = [m for m in runs[0] if m != 'sigma']
    scans = config('calibration.yaml')['scans_per_cycle']

    lines = ['# Calibration precision against its length', '',
             'Command: `./run.sh shell /usr/bin/python3 bench/bench_calibration.py%s%s`' % (
                 ' --quick' if args.quick else ' --seeds %d' % seeds, ' --jobs %d' % args.jobs if args.jobs > 1 else ''),
             '' if len(both) == seeds else '**Partial: %d of the %d seeds so far.**' % (len(both), seeds),
             'Machine: %s, %d cores; %d calibrations per length (seeds 1000-%d), %.0f s wall.' % (
                 platform.processor() or platform.machine(), os.cpu_count(), len(both), 999 + seeds, wall), '',
             'Simulator with datasheet noise (10 mm), the thesis dock, the contract mounting; errors of the '
             'right -> left transform against the simulator\'s actual mounting (its robot errors). sigma: standard deviation over the '
             'calibrations; spread: largest minus smallest (the goal: ten agree within 1 mm and 0.05 deg).', '',
             '| cycles (scan pairs, time) | method | mean x / y mm | sigma x / y mm | mean yaw deg | '
             'sigma yaw deg | spread yaw deg | spread xy mm | ours / peer (sigma yaw) | reported 1-sigma x / y mm, '
             'yaw deg (mean) |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for n in lengths:
        ours = np.array([r['ours'][n] for r in runs])
        for name in methods:
            e = np.array([r[name][n] for r in runs])
            ratio = '' if name == 'ours' else '%.2f' % (ours[:, 2].std() / e[:, 2].std())
            reported = np.mean([r['sigma'][n] for r in runs], axis=0)
            lines.append('| %d (%d, %.0f s) | %s | %.2f / %.2f | %.2f / %.2f | %+.3f | %.3f | %.3f | %.2f | %s | %s |' % (
                n, n * scans, n * scans * 0.1, name, e[:, 0].mean(), e[:, 1].mean(), e[:, 0].std(), e[:, 1].std(),
                e[:, 2].mean(), e[:, 2].std(), np.ptp(e[:, 2]), np.ptp(e[:, :2], axis=0).max(), ratio,
                '%.2f / %.2f, %.4f' % tuple(reported) if name == 'ours' else ''))
    yaw_sigma = {n: np.array([r['ours'][n][2] for r in runs]).std() for n in lengths}
    lines += ['', 'Ours, sigma yaw x sqrt(scan pairs): ' + ', '.join(
        '%.2f deg (%d cycles)' % (yaw_sigma[n] * math.sqrt(n * scans), n) for n in lengths) +
        ': the yaw is set by the overlap of the two scanners near the dock\'s corner and the range noise, '
        'and falls as 1 / sqrt(time).']
    if defaults:
        cal = config('calibration.yaml')
        target_xy, target_yaw = target_sigma(CalibrationParams(mode=PRECISION_MODE))
        saved = [d for d in defaults if d[3] is not None]
        e = np.array([d[3] for d in saved]) if saved else np.zeros((0, 3))
        lines += ['', '## At the default length', '',
                  'The node\'s ~cycles 0 in %s mode: averaging until an accepted cycle\'s 1-sigma is at the target '
                  '(%.2f mm, %.4f deg; laser_node.calibration.MODES), at most %d cycles; same seeds, calibrated '
                  'again (laser_node.calibration.DefaultLength).' % (
                      PRECISION_MODE, target_xy * 1e3, math.degrees(target_yaw), cal['max_cycles']), '',
                  '- saved: %d of %d; cycles run: %s' % (len(saved), len(defaults),
                                                       ', '.join(str(d[2]) for d in defaults))]
        if saved:
            lines += [
                '- largest error: %.2f mm, %.4f deg (target: within 2 mm and 0.05 deg)' % (
                    np.hypot(e[:, 0], e[:, 1]).max(), np.abs(e[:, 2]).max()),
                '- %d in a row agree within: x %.2f mm, y %.2f mm, yaw %.4f deg (spread, largest minus smallest; '
                'target 1 mm and 0.05 deg)' % (len(saved), np.ptp(e[:, 0]), np.ptp(e[:, 1]), np.ptp(e[:, 2])),
                '- scatter (1 sigma) x %.3f / y %.3f mm, yaw %.4f deg; reported 1-sigma (mean) %s' % (
                    e[:, 0].std(), e[:, 1].std(), e[:, 2].std(),
                    '%.3f / %.3f mm, %.4f deg' % tuple(np.mean([d[4] for d in saved], axis=0)))]
        lines += ['- refused: ' + '; '.join(d[1] for d in defaults if d[3] is None) if len(saved) < len(defaults)
                  else '- refused: none']
    text = '\n'.join(lines) + '\n'
    print(text)
    with open(args.results, 'w') as f:
        f.write(text)


if __name__ == '__main__':
    main()

#!/usr/bin/python3
"""What docking needs of the calibration: the final docking error against a calibration off by known amounts.

  nice ./run.sh shell /usr/bin/python3 bench/bench_calibration_need.py [--seeds 3] [--first 1]

The reference and the live cloud are both built with the one right -> left
transform, so a mounting error moves the right scanner's points rigidly in
the robot frame in both: at the goal it cancels, and the Target's bias grows
only with the distance from the goal. Measured here: the simulated robot,
not as told (config/simulator.yaml's robot errors, each seed its own), at
the thesis dock's goal; its scans averaged as Teach averages them
(~teach_scans pairs); then for each calibration error the right scanner's
mounting in base_footprint is told wrong by exactly that much (a
translation in a direction drawn with the seed, a yaw turned by a sign drawn
with it), the reference taught with that same wrong transform, and the
robot docked once from each of the thesis' four start families
(config/experiments.yaml, the starts drawn with the seed, the same for every
error), precise profile, in-process (laser_node.sim.loop). The peer in the
same run: the exact calibration (the simulator's true mounting, error 0),
and the calibration at the node's default mode (DefaultLength, as the node
runs it) with its scanning time. Reported per error: the final error on the
ground truth (mean, max) and the heading, against the goals of
bench/bench_robot_errors.py. Writes bench/results_calibration_need.md.
"""
import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np

from bench_robot_errors import FAMILIES, GOALS
from laser_node import geometry, pipeline
from laser_node.calibration import DefaultLength
from laser_node.pipeline import read_config as config
from laser_node.sim import loop
from laser_node.sim.scenarios import dock_from, true_right_to_left
from laser_node.sim.simulation import Simulation
from laser_node.sim.world import load_world

HERE = Path(__file__).resolve().parent
SCAN_PERIOD = 0.1   # [s] the simulated scanners' 10 Hz
# (translation [mm], yaw [deg]) of the right scanner's mounting error: each alone (up to where docking
# suffers), then 5 mm and 1 deg together.
ERRORS = ([(mm, 0.0) for mm in (0.0, 0.5, 1.0, 2.0, 5.0, 10.0)]
          + [(0.0, deg) for deg in (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)] + [(5.0, 1.0)])


def told_wrong(true_right_to_left_matrix, left_to_base, shift_m, direction, turn_rad):
    """right -> left with laser_right's mounting in base_footprint shifted by `shift_m` [m] along `direction`
    [rad] (base_footprint) and turned by `turn_rad` [rad] about the scanner's own origin."""
    left = geometry.se2_to_matrix(*left_to_base)
    right_in_base = left @ true_right_to_left_matrix
    shift = geometry.se2_to_matrix(shift_m * math.cos(direction), shift_m * math.sin(direction), 0.0)
    wrong = shift @ right_in_base @ geometry.se2_to_matrix(0.0, 0.0, turn_rad)
    return geometry.invert(left) @ wrong


def calibration_error(right_to_left, truth, left_to_base):
    """(translation [mm], yaw [deg]) of laser_right's mounting in base_footprint as `right_to_left` tells it."""
    left = geometry.se2_to_matrix(*left_to_base)
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(left @ truth) @ (left @ right_to_left))
    return math.hypot(dx, dy) * 1e3, math.degrees(dyaw)


def calibrate_by_default(sim, values):
    """The node's default calibration at the robot's pose (DefaultLength as the node runs it):
    (decision, reason, cycles run, scanning time [s], saved CycleResult or None)."""
    calibrator = pipeline.make_calibrator(values)
    per_cycle = values['scans_per_cycle']
    length = DefaultLength(calibrator, values['max_cycles'], per_cycle)
    outcome = None
    while outcome is None:
        outcome = length.add(*loop.scans_of(sim.advance_to(sim.time + per_cycle * SCAN_PERIOD + 0.05)))
    decision, reason, run, saved = outcome
    return decision, reason, run, run * per_cycle * SCAN_PERIOD, saved


def run_seed(seed, with_default=True):
    """Rows of one seed: one per (calibration error, family), and the default calibration's."""
    values = pipeline.node_values('laser_calibration')
    left_to_base = tuple(values['left_to_base'])
    world = load_world(str(Path(pipeline.config_dir()) / 'worlds' / 'thesis_dock.yaml'))
    sim = Simulation(world, {'initial_pose': list(world.goal), 'seed': seed})
    goal = sim.true_pose()
    truth = true_right_to_left(sim)
    rng = np.random.default_rng(seed)
    families = config('experiments.yaml')['families']
    starts = {f: tuple(rng.uniform(*families[f][k]) for k in ('x', 'y', 'yaw')) for f in FAMILIES}
    direction, sign = rng.uniform(-math.pi, math.pi), rng.choice((-1.0, 1.0))
    # The scans Teach would average at the goal, once: every error's reference is cut from them.
    teach_scans = pipeline.node_values('controller')['teach_scans']
    averaged = pipeline.make_calibrator(values)
    averaged.add_scans(*loop.scans_of(sim.advance_to(sim.time + teach_scans * SCAN_PERIOD + 0.05)))
    left_points, right_points = averaged.left.points(), averaged.right.points()
    calibrations = [('told %.1f mm / %.2f deg' % (mm, deg),
                     told_wrong(truth, left_to_base, mm * 1e-3, direction, sign * math.radians(deg)), None)
                    for mm, deg in ERRORS]
    if with_default:
        t0 = time.time()
        decision, reason, cycles, scanning_s, saved = calibrate_by_default(sim, values)
        info = {'decision': decision, 'reason': reason, 'cycles': cycles, 'scanning_s': scanning_s,
                'wall_s': time.time() - t0, 'mode': values['mode']}
        if saved is not None:
            calibrations.append(('default (%s mode)' % values['mode'], saved.right_to_left, info))
        else:
            print('seed %d: the default calibration refused: %s' % (seed, reason), flush=True)
    rows = []
    for name, right_to_left, info in calibrations:
        shift_mm, turn_deg = calibration_error(right_to_left, truth, left_to_base)
        reference = averaged.reference(left_points, geometry.transform_points(right_to_left, right_points))
        for family in FAMILIES:
            sim.set_pose(sim.time, *goal)   # taught and calibrated at the goal: each docking starts from it
            run = dock_from(sim, goal, starts[family], reference, right_to_left)
            dx, dy, dyaw = geometry.relative_se2(goal, run.final)
            rows.append({'seed': seed, 'calibration': name, 'shift_mm': shift_mm, 'turn_deg': turn_deg,
                         'family': family, 'result': run.result, 'error_mm': math.hypot(dx, dy) * 1e3,
                         'heading_deg': abs(math.degrees(dyaw)), 'time_s': run.time, 'default': info})
            print('seed %2d %-26s %-5s %-7s %5.2f mm %5.3f deg %5.1f s' % (
                seed, name, family, run.result, rows[-1]['error_mm'], rows[-1]['heading_deg'], run.time), flush=True)
    return rows


def summary(rows):
    docked = [r for r in rows if r['result'] == 'docked']
    err = [r['error_mm'] for r in docked] or [math.nan]
    return {'docked': '%d/%d' % (len(docked), len(rows)), 'mean_mm': float(np.mean(err)),
            'max_mm': float(np.max(err)), 'max_heading_deg': max(r['heading_deg'] for r in rows),
            'meets': (len(docked) == len(rows) and np.mean(err) <= GOALS['mean_mm'] and np.max(err) <= GOALS['max_mm']
                      and max(r['heading_deg'] for r in rows) <= GOALS['max_heading_deg'])}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--first', type=int, default=1)
    ap.add_argument('--no-default', action='store_true', help='leave out the default calibration (its row)')
    ap.add_argument('--out', default=str(HERE / 'results_calibration_need.md'))
    args = ap.parse_args()
    t0 = time.time()
    rows = []
    for seed in range(args.first, args.first + args.seeds):
        rows += run_seed(seed, not args.no_default)
    wall = time.time() - t0
    names = list(dict.fromkeys(r['calibration'] for r in rows))
    lines = ['# What docking needs of the calibration', '',
             'Command: `nice ./run.sh shell /usr/bin/python3 bench/bench_calibration_need.py --seeds %d --first %d%s`'
             % (args.seeds, args.first, ' --no-default' if args.no_default else ''),
             'on %s, %s, %.0f s wall. The thesis dock, the robot not as told (each seed its own robot errors),'
             % (platform.node(), platform.processor() or platform.machine(), wall),
             "laser_right's mounting told wrong by the error (a shift in a direction and a turn of a sign drawn",
             'with the seed), the reference taught with that wrong transform, one docking per start family',
             '(near, far, left, right; precise profile, in-process). Final error on the ground truth against the',
             'pose at teaching. The exact calibration (0 / 0) is the peer; "default" is the node\'s default',
             'calibration (DefaultLength) of the same robot, its error measured against the true mounting.', '',
             '| calibration | its error mm / deg (mean over seeds) | docked | mean mm | max mm | max heading deg '
             '| meets the goals |',
             '|---|---|---|---|---|---|---|']
    for name in names:
        group = [r for r in rows if r['calibration'] == name]
        s = summary(group)
        lines.append('| %s | %.2f / %.3f | %s | %.2f | %.2f | %.3f | %s |' % (
            name, np.mean([abs(r['shift_mm']) for r in group]), np.mean([abs(r['turn_deg']) for r in group]),
            s['docked'], s['mean_mm'], s['max_mm'], s['max_heading_deg'], 'yes' if s['meets'] else 'NO'))
    defaults = {r['seed']: r['default'] for r in rows if r['default']}
    if defaults:
        lines += ['', "The default calibration per seed (mode, cycles, scanning time at 10 Hz, its error):", '']
        for seed, info in sorted(defaults.items()):
            r = next(r for r in rows if r['seed'] == seed and r['default'])
            lines.append('- seed %d: %s mode, %s after %d cycles, %.0f s of scanning (%.0f s wall), %.2f mm / %.4f deg'
                         % (seed, info['mode'], info['decision'], info['cycles'], info['scanning_s'], info['wall_s'],
                            abs(r['shift_mm']), r['turn_deg']))
    lines += ['', 'Goals (bench/bench_robot_errors.py): %s.' % ', '.join('%s <= %g' % kv for kv in GOALS.items()
                                                                       if kv[0] != 'median_time_1m_s'),
              '', '## Every run', '',
              '| seed | calibration | shift mm | turn deg | family | result | error mm | heading deg | time s |',
              '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append('| %d | %s | %.2f | %+.3f | %s | %s | %.2f | %.3f | %.1f |' % (
            r['seed'], r['calibration'], r['shift_mm'], r['turn_deg'], r['family'], r['result'], r['error_mm'],
            r['heading_deg'], r['time_s']))
    Path(args.out).write_text('\n'.join(lines) + '\n')
    print('\n'.join(lines[:len(names) + 14 + len(defaults) + 3]))
    print('wrote', args.out)


if __name__ == '__main__':
    main()

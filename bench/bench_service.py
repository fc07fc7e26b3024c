#!/usr/bin/python3
"""Undock -> Dock cycles in a row from random starts, as a robot in service docks.

  ./run.sh shell /usr/bin/python3 bench/bench_service.py [--cycles 100] [--seed 1]        # in-process, fast
  ./run.sh shell /usr/bin/python3 bench/bench_service.py --ros [--cycles 100] [--max-wall 40]

One robot (the simulator's errors drawn with --seed: scanners mounted off
`~left_to_base`, a turning centre off base_footprint, wheels off), calibrated
at the goal of thesis_dock.yaml as the experiments calibrate it (6 cycles of
30 scan pairs), then, cycle after cycle, with no reset in between: an Undock
goal to a random retreat distance (0.3-1.0 m, driven on odometry), a random
turn / offset there (the robot put down at that distance from the goal, up to
30 deg around the dock's axis, facing the goal up to +-10 deg off), and a Dock
goal. Recorded per cycle: success, error code, retries, the final error on the
ground truth [mm] and heading [deg] against the pose at calibration, and the
Dock goal's time [s] (its result's docking_time).

In-process (the default): laser_node.sim.loop.undock / dock_goal, the core
objects the nodes run on the simulator's clock. The peer, in the same run:
the same cycles (same robot, same starts) with the controller's tuning
before the service tuning (TODAY_TUNING: far drive 0.15 m/s and the other
values it lists), as a reference point.

--ros: the real nodes (simulator.launch at speed factor 1 = real time with
/clock, the calibration node, pipeline.launch without autostart) and
actionlib Dock / Undock goals to /controller/dock, /controller/undock, as an
integrator sends them. Its peers, run afterwards in the same invocation: the
same cycles in-process with this tuning and with TODAY_TUNING. --max-wall
stops starting cycles after so many minutes (the report says how many ran).

Writes bench/results_service.md (or --results) and a per-cycle CSV beside it.
"""
import argparse
import csv
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from laser_node import geometry
from laser_node.docking import ERROR_NAMES
from laser_node.files import atomic_write
from laser_node.pipeline import read_config

HERE = Path(__file__).resolve().parent
WORLD = 'thesis_dock.yaml'
RETREAT = (0.3, 1.0)                 # [m] Undock distance
AROUND_AXIS = math.radians(30.0)     # [rad] the start's bearing off the dock's axis, seen from the goal
HEADING_OFF = math.radians(10.0)     # [rad] the start's heading off facing the goal
GOALS = {'failures': 0, 'mean_mm': 1.0, 'max_mm': 2.0, 'median_time_s': 15.0}
# The controller's values before this benchmark's tuning (main at c384eb6): the peer.
TODAY_TUNING = {'far_drive_speed': 0.15, 'slow_distance': 0.3, 'settle_time': 0.3,
                'fine_speed': 0.02, 'backoff_speed': 0.04, 'backoff_distance': 0.08, 'approach_tolerance': 0.02,
                'odometry_turn_kp': 3.0, 'odometry_drive_kp': 2.0}
FIELDS = ('cycle', 'retreat_m', 'bearing_deg', 'heading_off_deg', 'undock_ok', 'success', 'error', 'retries',
          'error_mm', 'heading_deg', 'time_s', 'detail')


def plan_cycles(n, seed):
    """(retreat [m], bearing off the axis [rad], heading off facing the goal [rad]) per cycle."""
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(*RETREAT)), float(rng.uniform(-AROUND_AXIS, AROUND_AXIS)),
             float(rng.uniform(-HEADING_OFF, HEADING_OFF))) for _ in range(n)]


def start_in_goal(retreat, bearing, heading_off):
    """The start in the goal frame: `retreat` from the goal at `bearing` off its axis, facing it + heading_off."""
    return (-retreat * math.cos(bearing), -retreat * math.sin(bearing), bearing + heading_off)


def row_of(i, plan, undock_ok, success, code, retries, goal, final, time_s, detail):
    dx, dy, dyaw = geometry.relative_se2(goal, final)
    return {'cycle': i, 'retreat_m': plan[0], 'bearing_deg': math.degrees(plan[1]),
            'heading_off_deg': math.degrees(plan[2]), 'undock_ok': bool(undock_ok), 'success': bool(success),
            'error': ERROR_NAMES.get(code, str(code)), 'retries': int(retries), 'error_mm': math.hypot(dx, dy) * 1e3,
            'heading_deg': abs(math.degrees(dyaw)), 'time_s': float(time_s), 'detail': detail}


def print_row(label, r):
    print('%-22s %3d  %.2f m %+5.1f deg  %-7s %-14s retries %d  %5.2f mm %5.3f deg %5.1f s  %s' % (
        label, r['cycle'], r['retreat_m'], r['bearing_deg'], 'docked' if r['success'] else 'FAILED', r['error'],
        r['retries'], r['error_mm'], r['heading_deg'], r['time_s'], r['detail']), flush=True)


# ---------------------------------------------------------------- in-process
def run_in_process(plan, seed, tuning, label):
    from laser_node.sim import loop
    from laser_node.sim.scenarios import calibrated_sim, reference_of
    experiments = read_config('experiments.yaml')
    sim, calibrator, goal = calibrated_sim(WORLD, seed=seed, for_docking=True, calibration={
        'scans_per_cycle': experiments['calibration_scans_per_cycle']})
    reference, right_to_left = reference_of(calibrator)
    config = {'controller': dict(tuning)}
    rows = []
    for i, cycle in enumerate(plan, 1):
        _, undone = loop.undock(sim, reference, right_to_left, config, distance=cycle[0])
        sim.set_pose(sim.time, *geometry.compose_se2(goal, start_in_goal(*cycle)))
        sim.advance_to(sim.time + 0.5)
        run, result = loop.dock_goal(sim, reference, right_to_left, config)
        if result is None:
            row = row_of(i, cycle, undone.success, False, -1, 0, goal, run.final, run.time,
                         'no result in %s' % run.result)
        else:
            row = row_of(i, cycle, undone.success, result.success, result.error_code, result.num_retries, goal,
                         run.final, result.docking_time, result.error_msg)
        rows.append(row)
        print_row(label, row)
    return rows


# ---------------------------------------------------------------- ROS
def run_ros(plan, seed, port, out_dir, max_wall):
    """The cycles against the real nodes in real time; (rows, why it stopped early or '')."""
    os.environ['ROS_MASTER_URI'] = 'http://localhost:%d' % port
    import actionlib
    import rospy
    from laser_node.msg import DockAction, DockGoal, UndockAction, UndockGoal
    from laser_node_ros.harness import Harness, Processes, master_running, wait_for
    logs = os.path.join(out_dir, 'logs')
    os.makedirs(logs, exist_ok=True)
    processes = Processes(logs)
    experiments = read_config('experiments.yaml')
    from laser_node.sim.world import load_world
    from laser_node.pipeline import config_dir
    w = load_world(os.path.join(config_dir(), 'worlds', WORLD))
    rows, stopped = [], ''
    started = time.monotonic()
    try:
        if master_running(os.environ['ROS_MASTER_URI']):
            raise RuntimeError('a ROS master already runs on port %d: choose another --port' % port)
        processes.start('roscore', ['roscore', '-p', str(port)])
        wait_for(lambda: master_running(os.environ['ROS_MASTER_URI']), 30.0, 'roscore on port %d' % port, period=0.2)
        subprocess.check_call(['rosparam', 'set', '/use_sim_time', 'true'])
        processes.start('simulator', [
            'roslaunch', 'laser_node', 'simulator.launch', 'world:=' + WORLD, 'publish_clock:=true',
            'speed_factor:=1', 'seed:=%d' % seed, 'initial_pose:=[%r, %r, %r]' % tuple(w.goal), 'output:=log'])
        rospy.init_node('bench_service', disable_signals=True)
        h = Harness(out_dir, processes, init_node=False)
        h.wait_ground_truth(60.0)
        h.place(w.goal)
        transform = os.path.join(out_dir, 'transform.txt')
        reference = os.path.join(out_dir, 'reference.pcd')
        print('bench_service: calibrating at the goal...', flush=True)
        goal = h.calibrate(transform, reference, experiments['calibration_cycles'],
                           ['_scans_per_cycle:=%d' % experiments['calibration_scans_per_cycle']])
        h.start_pipeline(transform, reference, autostart=False,
                         extra=['docks_dir:=' + os.path.join(out_dir, 'docks'), 'output:=log'])
        clients = {}
        for name, action in (('dock', DockAction), ('undock', UndockAction)):
            clients[name] = actionlib.SimpleActionClient('controller/' + name, action)
            if not clients[name].wait_for_server(rospy.Duration(120.0)):
                raise RuntimeError('no controller/%s action server: see %s'
                                   % (name, os.path.join(logs, 'pipeline.log')))

        def send(name, goal_msg, timeout):
            client = clients[name]
            client.send_goal(goal_msg)
            if not client.wait_for_result(rospy.Duration(timeout)):
                client.cancel_goal()
                client.wait_for_result(rospy.Duration(10.0))
            return client.get_result()

        for i, cycle in enumerate(plan, 1):
            if max_wall and time.monotonic() - started > max_wall * 60.0:
                stopped = 'stopped after %d of %d cycles: --max-wall %g min reached' % (i - 1, len(plan), max_wall)
                break
            undone = send('undock', UndockGoal(distance=cycle[0]), 120.0)
            h.wait_at_rest()
            h.place(geometry.compose_se2(goal, start_in_goal(*cycle)))
            result = send('dock', DockGoal(), 300.0)
            h.wait_at_rest()
            final = h.mean_pose(0.5)
            if result is None:
                row = row_of(i, cycle, undone is not None and undone.success, False, -1, 0, goal, final, math.nan,
                             'no result from the server')
            else:
                row = row_of(i, cycle, undone is not None and undone.success, result.success, result.error_code,
                             result.num_retries, goal, final, result.docking_time, result.error_msg)
            rows.append(row)
            print_row('ros', row)
            write_csv(os.path.join(out_dir, 'cycles_ros.csv'), rows)
    finally:
        processes.stop_all()
    return rows, stopped


# ---------------------------------------------------------------- report
def summary(rows):
    ok = [r for r in rows if r['success']]
    err = [r['error_mm'] for r in ok] or [math.nan]
    times = [r['time_s'] for r in ok] or [math.nan]
    far = [r['time_s'] for r in ok if r['retreat_m'] >= 0.8] or [math.nan]
    return {'cycles': len(rows), 'failures': len(rows) - len(ok), 'mean_mm': float(np.mean(err)),
            'max_mm': float(np.max(err)), 'max_heading_deg': max([r['heading_deg'] for r in ok] or [math.nan]),
            'median_time_s': float(np.median(times)), 'median_time_far_s': float(np.median(far)),
            'p90_time_s': float(np.percentile(times, 90)), 'max_time_s': float(np.max(times)),
            'retries': Counter(r['retries'] for r in rows)}


def write_csv(path, rows):
    def write(tmp):
        with open(tmp, 'w', newline='') as f:
            w = csv.DictWriter(f, fieldnames=FIELDS)
            w.writeheader()
            w.writerows(rows)
    atomic_write(path, write)


def report(command, runs, ours, peer, wall, stopped, results):
    lines = ['# Undock -> Dock cycles from random starts', '', 'Command: `%s`' % command,
             'on %s, %s (2 cores shared with other work), %.0f s wall.' % (
                 platform.node(), platform.processor() or platform.machine(), wall),
             'One robot (its errors drawn with the seed), calibrated at the goal of %s (6 cycles of 30 scan pairs);'
             % WORLD,
             'per cycle: Undock %.1f-%.1f m, put down at that distance up to %.0f deg around the dock axis, facing'
             % (RETREAT[0], RETREAT[1], math.degrees(AROUND_AXIS)),
             'the goal +-%.0f deg, Dock. Final error on the ground truth against the pose at calibration; time = '
             'the Dock result\'s docking_time.' % math.degrees(HEADING_OFF), '']
    if stopped:
        lines += ['**%s.**' % stopped, '']
    lines += ['| run | cycles | failures | mean mm | max mm | max heading deg | median time s | median from >= 0.8 m s '
              '| p90 time s | max time s |', '|---|---|---|---|---|---|---|---|---|---|']
    summaries = {label: summary(rows) for label, rows in runs}
    for label, rows in runs:
        s = summaries[label]
        lines.append('| %s | %d | %d | %.2f | %.2f | %.3f | %.1f | %.1f | %.1f | %.1f |' % (
            label, s['cycles'], s['failures'], s['mean_mm'], s['max_mm'], s['max_heading_deg'], s['median_time_s'],
            s['median_time_far_s'], s['p90_time_s'], s['max_time_s']))
    if ours in summaries and peer in summaries:
        a, b = summaries[ours], summaries[peer]
        lines += ['', 'Ratios %s / %s (the peer ran the first %d cycles of the same plan): mean error %.2f, '
                  'max error %.2f, median time %.2f, median time '
                  'from >= 0.8 m %.2f.' % (ours, peer, b['cycles'], a['mean_mm'] / b['mean_mm'],
                                          a['max_mm'] / b['max_mm'], a['median_time_s'] / b['median_time_s'],
                                          a['median_time_far_s'] / b['median_time_far_s'])]
    s = summaries[ours]
    met = {'failures': s['failures'] <= GOALS['failures'], 'mean_mm': s['mean_mm'] <= GOALS['mean_mm'],
           'max_mm': s['max_mm'] <= GOALS['max_mm'], 'median_time_s': s['median_time_far_s'] <= GOALS['median_time_s']}
    lines += ['', 'Goals (%s): %d failures, mean <= %g mm, max <= %g mm, median time from ~1 m (>= 0.8 m) '
              '<= %g s: %s.' % (ours, GOALS['failures'], GOALS['mean_mm'], GOALS['max_mm'], GOALS['median_time_s'],
                                ', '.join('%s %s' % (k, 'met' if v else 'NOT met') for k, v in met.items())),
              '', '## Retries per cycle', '', '| run | ' + ' | '.join('%d retries' % k for k in range(4)) + ' |',
              '|---|---|---|---|---|']
    for label, _ in runs:
        c = summaries[label]['retries']
        lines.append('| %s | %s |' % (label, ' | '.join(str(c.get(k, 0)) for k in range(4))))
    lines += ['', '## Dock time distribution [s]', '', '| run | ' + ' | '.join(
        '%d-%d' % (a, a + 5) for a in range(0, 40, 5)) + ' | >= 40 |', '|---' * 10 + '|']
    for label, rows in runs:
        t = [r['time_s'] for r in rows if r['success']]
        bins = [sum(a <= v < a + 5 for v in t) for a in range(0, 40, 5)] + [sum(v >= 40 for v in t)]
        lines.append('| %s | %s |' % (label, ' | '.join(str(b) for b in bins)))
    lines += ['', '## Every cycle', '', '| run | cycle | retreat m | bearing deg | result | error | retries | error mm '
              '| heading deg | time s | detail |', '|---|---|---|---|---|---|---|---|---|---|---|']
    for label, rows in runs:
        for r in rows:
            lines.append('| %s | %d | %.2f | %+.1f | %s | %s | %d | %.2f | %.3f | %.1f | %s |' % (
                label, r['cycle'], r['retreat_m'], r['bearing_deg'], 'docked' if r['success'] else 'failed',
                r['error'], r['retries'], r['error_mm'], r['heading_deg'], r['time_s'], r['detail']))
    text = '\n'.join(lines) + '\n'
    atomic_write(results, lambda tmp: open(tmp, 'w').write(text))
    print('\n'.join(lines[:30]))
    print('wrote', results)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--cycles', type=int, default=100)
    ap.add_argument('--seed', type=int, default=1, help="the robot's errors and the cycles' starts")
    ap.add_argument('--ros', action='store_true', help='the real nodes in real time (default: in-process)')
    ap.add_argument('--peer-cycles', type=int, default=None, help='cycles of the peers (default: as many as ran)')
    ap.add_argument('--no-peer', action='store_true')
    ap.add_argument('--max-wall', type=float, default=0.0, help='--ros: start no cycle after so many minutes (0: no '
                    'limit)')
    ap.add_argument('--port', type=int, default=11470, help='--ros: port of the ROS master started for the run')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help="a controller parameter for 'this tuning' over config/controller.yaml (tuning; repeatable)")
    ap.add_argument('--results', default=None, help='markdown written (default bench/results_service.md, '
                    'bench/results_service_inprocess.md without --ros)')
    args = ap.parse_args()
    if args.cycles < 1:
        sys.exit('bench_service: --cycles must be at least 1')
    results = args.results or str(HERE / ('results_service.md' if args.ros else 'results_service_inprocess.md'))
    import yaml
    try:
        tuning = {k: yaml.safe_load(v) for k, v in (item.split('=', 1) for item in args.set)}
    except ValueError:
        sys.exit('bench_service: --set takes NAME=VALUE, e.g. --set far_drive_speed=0.25')
    if tuning and args.ros:
        sys.exit('bench_service: --set is for the in-process mode; the nodes read config/controller.yaml')
    command = './run.sh shell /usr/bin/python3 bench/bench_service.py ' + ' '.join(sys.argv[1:])
    plan = plan_cycles(args.cycles, args.seed)
    t0 = time.time()
    runs, stopped = [], ''
    if args.ros:
        out_dir = tempfile.mkdtemp(prefix='laser_node_bench_service_')
        print('bench_service: logs and per-cycle CSV in', out_dir, flush=True)
        rows, stopped = run_ros(plan, args.seed, args.port, out_dir, args.max_wall)
        if not rows:
            sys.exit('bench_service: no cycle ran (%s): see the logs in %s' % (stopped or 'see above', out_dir))
        runs.append(('ROS nodes, real time', rows))
        ours = 'ROS nodes, real time'
        peer_plan = plan[:args.peer_cycles or len(rows)]
        if not args.no_peer:
            runs.append(('in-process, this tuning', run_in_process(peer_plan, args.seed, {}, 'in-process')))
    else:
        ours = 'this tuning'
        runs.append((ours, run_in_process(plan, args.seed, tuning, ours)))
        peer_plan = plan[:args.peer_cycles or len(plan)]
    peer = "today's tuning (peer)"
    if not args.no_peer:
        runs.append((peer, run_in_process(peer_plan, args.seed, TODAY_TUNING, 'today')))
    write_csv(str(Path(results).with_suffix('.csv')), [dict(r, cycle='%s %d' % (label, r['cycle'])) for label, rows
                                                        in runs for r in rows])
    report(command, runs, ours, peer, time.time() - t0, stopped, results)
    return 0 if summary(runs[0][1])['failures'] == 0 else 1


if __name__ == '__main__':
    sys.exit(main())

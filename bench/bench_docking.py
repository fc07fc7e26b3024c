#!/usr/bin/python3
"""Docking benchmark: the thesis' four start families, both profiles, one run.

    ./run.sh shell /usr/bin/python3 bench/bench_docking.py              # 10 trials x 4 families x 2 profiles
    ./run.sh shell /usr/bin/python3 bench/bench_docking.py --trials 2   # a quick look
    ./run.sh shell /usr/bin/python3 bench/bench_docking.py --from DIR   # summarise an earlier run

Runs `rosrun laser_node experiments --compare` (simulator with datasheet noise
at --speed-factor, by default the recommended 3; final error on
/ground_truth/pose against the pose at calibration) on a private ROS master,
and meanwhile measures the aligner's latency from each /combined_cloud to its
/target (wall clock, both received here). Writes bench/results_docking.md.
"""
import argparse
import math
import os
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'src'))

from laser_node import evaluation  # noqa: E402
from laser_node.sim.clock import RECOMMENDED_SPEED_FACTOR  # noqa: E402
from laser_node_ros.harness import master_running, wait_for  # noqa: E402

GOALS = {'mean_mm': 1.0, 'max_mm': 2.0, 'max_heading_deg': 0.3, 'median_time_s': 25.0}  # the precise profile's targets
THESIS_REAL = {'mean_mm': 6.4, 'max_mm': 13.8}


class LatencyMonitor:
    """Wall time from a combined cloud's arrival to the Target with the same stamp."""

    def __init__(self):
        import rospy
        from sensor_msgs.msg import PointCloud2
        from laser_node.msg import Target
        rospy.init_node('bench_docking_latency', anonymous=True, disable_signals=True)
        self.clouds, self.latencies, self.lock = {}, [], threading.Lock()
        rospy.Subscriber('combined_cloud', PointCloud2, self.on_cloud, queue_size=20, buff_size=2 ** 22)
        rospy.Subscriber('target', Target, self.on_target, queue_size=20)

    def on_cloud(self, msg):
        with self.lock:
            self.clouds[msg.header.stamp.to_nsec()] = time.monotonic()
            if len(self.clouds) > 200:
                self.clouds.pop(next(iter(self.clouds)))

    def on_target(self, msg):
        now = time.monotonic()
        with self.lock:
            t = self.clouds.pop(msg.header.stamp.to_nsec(), None)
        if t is not None:
            self.latencies.append(now - t)


def percentile(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(round(q / 100.0 * (len(v) - 1))))] if v else math.nan


def report(trials, latencies, out_dir, seconds, results_file):
    s = evaluation.summary(trials)
    lines = ['# Docking benchmark (bench/bench_docking.py)', '',
             'Simulator with datasheet noise and a robot not as told (`config/simulator.yaml`: each run its own mounting errors, turning centre and wheel scale errors), world `thesis_dock.yaml`, start families of '
             '`config/experiments.yaml`; final error on `/ground_truth/pose` against the pose at calibration. '
             'Run folder: `%s` (trials.csv, report.md, figures). Wall time %.0f s.' % (out_dir, seconds), '',
             '| profile | family | docked | mean [mm] | max [mm] | max heading [deg] | median time [s] |',
             '|---|---|---|---|---|---|---|']
    for (profile, family), r in sorted(s.items(), key=lambda kv: (kv[0][0], (evaluation.FAMILY_ORDER + ('all',)).index(kv[0][1]))):
        lines.append('| %s | %s | %d/%d | %.2f | %.2f | %.3f | %.1f |' % (
            profile, family, r['docked'], r['n'], r['mean_mm'], r['max_mm'], r['max_heading_deg'], r['median_time_s']))
    lines.append('')
    for profile in sorted({t.profile for t in trials}):
        far = sorted(t.time_s for t in trials if t.profile == profile and t.family != 'near' and t.result == 'docked')
        a = s[(profile, 'all')]
        median_far = far[len(far) // 2] if far else math.nan
        checks = ['mean %.2f mm (goal <= %.0f)' % (a['mean_mm'], GOALS['mean_mm']),
                  'max %.2f mm (goal <= %.0f)' % (a['max_mm'], GOALS['max_mm']),
                  'heading %.3f deg (goal <= %.1f)' % (a['max_heading_deg'], GOALS['max_heading_deg']),
                  '%d/%d docked' % (a['docked'], a['n']),
                  'median time from the 1 m families %.1f s (goal <= %.0f)' % (median_far, GOALS['median_time_s'])]
        met = (a['mean_mm'] <= GOALS['mean_mm'] and a['max_mm'] <= GOALS['max_mm']
               and a['max_heading_deg'] <= GOALS['max_heading_deg'] and a['docked'] == a['n']
               and median_far <= GOALS['median_time_s'])
        lines.append('- **%s**: %s: %s.' % (profile, 'goals met' if met else 'goals NOT met', '; '.join(checks)))
        lines.append('  Ratio to the thesis on the real robot (6.4 mm mean, 13.8 mm max): mean %.2f, max %.2f.'
                     % (a['mean_mm'] / THESIS_REAL['mean_mm'], a['max_mm'] / THESIS_REAL['max_mm']))
    if ('precise', 'all') in s and ('thesis', 'all') in s:
        p, t = s[('precise', 'all')], s[('thesis', 'all')]
        lines.append('- precise / thesis profile, same run: mean %.2f, max %.2f.'
                     % (p['mean_mm'] / t['mean_mm'], p['max_mm'] / t['max_mm']))
    if latencies:
        lines += ['', 'Aligner latency, /combined_cloud in to /target out (wall, %d frames, both received by the '
                  'bench node, so ROS transport is included): median %.2f ms, p99 %.2f ms, max %.1f ms '
                  '(goal p99 <= 10 ms; the max includes acquisition frames, which search the hypothesis grid).'
                  % (len(latencies), 1e3 * percentile(latencies, 50), 1e3 * percentile(latencies, 99),
                     1e3 * max(latencies))]
    text = '\n'.join(lines) + '\n'
    evaluation.atomic_write(results_file, lambda tmp: open(tmp, 'w').write(text))
    print(text)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=10)
    parser.add_argument('--out', default=os.path.join(HERE, 'out_docking'))
    parser.add_argument('--from', dest='from_dir')
    parser.add_argument('--speed-factor', type=float, default=RECOMMENDED_SPEED_FACTOR,
                        help='simulated seconds per wall second (default %(default)g, the recommended one)')
    parser.add_argument('--port', type=int, default=11460)
    parser.add_argument('--results', default=os.path.join(HERE, 'results_docking.md'), help='markdown file written')
    args = parser.parse_args()
    if args.from_dir:
        report(evaluation.read_csv(os.path.join(args.from_dir, 'trials.csv')), [], args.from_dir, math.nan, args.results)
        return 0
    env = dict(os.environ, ROS_MASTER_URI='http://localhost:%d' % args.port)
    os.environ.update(env)
    os.makedirs(args.out, exist_ok=True)
    core = subprocess.Popen(['roscore', '-p', str(args.port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    started = time.time()
    try:
        wait_for(lambda: master_running(env['ROS_MASTER_URI']), 30.0, 'roscore on port %d' % args.port, period=0.2)
        monitor = LatencyMonitor()
        status = subprocess.call(['rosrun', 'laser_node', 'experiments', '--compare', '--trials', str(args.trials),
                                  '--out', args.out, '--speed-factor', str(args.speed_factor)]
                                 + (['--resume'] if os.path.exists(os.path.join(args.out, 'trials.csv')) else []),
                                 env=env)
        print()
        report(evaluation.read_csv(os.path.join(args.out, 'trials.csv')), monitor.latencies, args.out,
               time.time() - started, args.results)
        return status
    finally:
        import signal
        os.killpg(core.pid, signal.SIGINT)
        core.wait(30)


if __name__ == '__main__':
    sys.exit(main())

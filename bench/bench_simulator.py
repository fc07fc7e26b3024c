#!/usr/bin/python3
"""CPU cost of the simulator: the core loop, and the running node.

  ./run.sh shell /usr/bin/python3 bench/bench_simulator.py [--quick]

Budget: both scanners plus the base at full rate use at most 10 % of one
core. Reported as CPU seconds per simulated second (x 100 = % of one core at
real time). The node is measured from /proc/PID/stat with a subscriber on
every topic (rospy does not serialise for a topic nobody listens to). With
/clock at increasing speed factors it also shows the fastest factor the
machine keeps up with. Writes bench/results_simulator.md.
"""
import argparse
import os
import platform
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PACKAGE = HERE.parent
sys.path.insert(0, str(PACKAGE / 'src'))

from laser_node.sim import Simulation, load_world  # noqa: E402
from laser_node.sim.clock import RECOMMENDED_SPEED_FACTOR  # noqa: E402

WORLD = PACKAGE / 'config' / 'worlds' / 'thesis_dock.yaml'
BUDGET = 0.10  # CPU s per simulated s


def core_loop(sim_seconds, cfg=None, silence=False):
    """CPU s per simulated s of the core alone, called as the node calls it."""
    sim = Simulation(load_world(str(WORLD)), dict(cfg or {}, seed=1))
    if silence:
        for s in sim.scanners:
            sim.set_scanner_enabled(0.0, s.name, False)
    t, next_cmd = 0.0, 0.0
    start = time.process_time()
    while t < sim_seconds:
        if t >= next_cmd:
            # a controller at 20 Hz: creep and turn, as while docking
            sim.command(t, 0.05, 0.0, 0.2 * np.sin(t))
            next_cmd += 0.05
        sim.advance_to(t)
        t = min(sim.next_output_time(), next_cmd)
    return (time.process_time() - start) / sim_seconds


def sweep_cost(n=500):
    """CPU s of one 682-beam sweep (ray casting + noise)."""
    sim = Simulation(load_world(str(WORLD)), {'seed': 1})
    sc = sim.scanners[0]
    poses = np.tile(np.array(sim.true_pose()), (sc.n_beams, 1))
    start = time.process_time()
    for _ in range(n):
        sc.measure(0.0, poses, sim.world.segments, sim.world.one_sided)
    return (time.process_time() - start) / n


# ---------------------------------------------------------------- the node
def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def cpu_seconds(pid):
    with open('/proc/%d/stat' % pid) as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


# A subscriber on every topic the simulator publishes, in its own process (as
# the pipeline's nodes are), printing what it saw four times a second.
_LISTENER = r"""
import json, sys, time, rospy
from rosgraph_msgs.msg import Clock
rospy.init_node('bench_listener', disable_signals=True)
counts, clock = {}, [None]
def on_any(_msg, topic):
    counts[topic] = counts.get(topic, 0) + 1
def on_clock(msg):
    clock[0] = msg.clock.to_sec()
subs = [rospy.Subscriber(t, rospy.AnyMsg, on_any, callback_args=t, queue_size=50)
        for t in ('/laser_left/scan', '/laser_right/scan', '/odom', '/ground_truth/pose', '/tf')]
subs.append(rospy.Subscriber('/clock', Clock, on_clock, queue_size=50))
while True:
    print(json.dumps({'wall': time.time(), 'clock': clock[0], 'counts': counts}), flush=True)
    time.sleep(0.25)
"""


class Reader(object):
    """The latest line a listener printed."""

    def __init__(self, proc):
        import json
        import threading
        self.latest = None
        self._json = json

        def pump():
            for line in proc.stdout:
                try:
                    self.latest = self._json.loads(line)
                except ValueError:
                    pass
        threading.Thread(target=pump, daemon=True).start()


def stop(proc, what):
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        print('%s did not stop within 10 s of SIGTERM; killed' % what, file=sys.stderr)
        proc.kill()
        proc.wait()


def run_node(window, publish_clock, factor):
    """(CPU s per wall s, CPU s per sim s, achieved factor, scans per wall s) of one node run.

    A master of its own per run: nothing left over from the previous one.
    """
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI='http://127.0.0.1:%d' % port)
    procs = []
    try:
        procs.append(('rosmaster', subprocess.Popen(['rosmaster', '--core', '-p', str(port)], env=env,
                                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)))
        setup = ['rosparam set /use_sim_time %s' % ('true' if publish_clock else 'false'),
                 'rosparam load %s /simulator' % (PACKAGE / 'config' / 'simulator.yaml'),
                 'rosparam set /simulator/publish_clock %s' % ('true' if publish_clock else 'false'),
                 'rosparam set /simulator/speed_factor %s' % float(factor)]
        deadline = time.time() + 15
        while subprocess.call(['rosparam', 'list'], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) != 0:
            if time.time() > deadline:
                raise RuntimeError('rosmaster did not start')
            time.sleep(0.2)
        for cmd in setup:
            subprocess.check_call(cmd.split(), env=env)
        listener = subprocess.Popen(['/usr/bin/python3', '-c', _LISTENER], env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.DEVNULL, universal_newlines=True)
        procs.append(('listener', listener))
        reader = Reader(listener)
        node = subprocess.Popen(['rosrun', 'laser_node', 'simulator'], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(('simulator', node))
        time.sleep(4.0)  # start-up and connections are not the steady state
        # rosrun is a shell script that execs python: the pid is the node's
        c0, first = cpu_seconds(node.pid), reader.latest
        time.sleep(window)
        c1, last = cpu_seconds(node.pid), reader.latest
        if first is None or last is None:
            raise RuntimeError('the listener saw nothing')
        wall = last['wall'] - first['wall']
        achieved = ((last['clock'] - first['clock']) / wall
                    if publish_clock and first['clock'] is not None else 1.0)
        scans = sum(last['counts'].get(t, 0) - first['counts'].get(t, 0)
                    for t in ('/laser_left/scan', '/laser_right/scan'))
        cpu = (c1 - c0) / window
        return cpu, cpu / achieved, achieved, scans / wall
    finally:
        for what, proc in reversed(procs):
            stop(proc, what)


def node_runs(window, factors):
    rows = [('ROS time (no /clock)', 1.0) + run_node(window, False, 1.0)]
    for f in factors:
        rows.append(('/clock, speed_factor %g' % f, f) + run_node(window, True, f))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='shorter runs (a smoke test)')
    parser.add_argument('--no-node', action='store_true', help='core only (no ROS master needed)')
    args = parser.parse_args()
    sim_seconds = 5.0 if args.quick else 30.0
    window = 4.0 if args.quick else 10.0
    factors = [1, 3, 6] if args.quick else [1, 2, 3, 5, 8, 12, 20]

    core_full = core_loop(sim_seconds)
    core_base = core_loop(sim_seconds, silence=True)
    core_noocc = core_loop(sim_seconds, {'self_occlusion': False})
    sweep = sweep_cost(100 if args.quick else 500)
    lines = ['# Simulator CPU cost', '',
             'Machine: %s, %d cores, Python %s. `./run.sh shell /usr/bin/python3 bench/bench_simulator.py`'
             % (platform.processor() or platform.machine(), os.cpu_count(), platform.python_version()), '',
             'Budget: both scanners plus base at full rate <= %.0f %% of one core (%.2f CPU s per simulated s).'
             % (100 * BUDGET, BUDGET), '',
             '## Core loop (laser_node.sim, no ROS)', '',
             '| what | CPU s per simulated s | % of one core at 1x |', '|---|---|---|',
             '| base 200 Hz + odom + truth 50 Hz + 2 scanners 10 Hz | %.4f | %.1f |' % (core_full, 100 * core_full),
             '| the same without self-occlusion | %.4f | %.1f |' % (core_noocc, 100 * core_noocc),
             '| base + odom + truth only (scanners silenced) | %.4f | %.1f |' % (core_base, 100 * core_base),
             '| one 682-beam sweep, thesis_dock (cast + body + noise) | %.5f s per sweep | |' % sweep, '']
    ok = core_full <= BUDGET
    if not args.no_node:
        rows = node_runs(window, factors)
        lines += ['## Running node (rospy, a subscriber on every topic)', '',
                  'CPU of the simulator process from /proc over %.0f s of wall time after a 4 s warm-up.' % window,
                  '', '| mode | asked factor | achieved factor | CPU % of one core | CPU s per simulated s | scans per wall s |',
                  '|---|---|---|---|---|---|']
        for name, asked, cpu, per_sim, achieved, scans in rows:
            lines.append('| %s | %g | %.2f | %.1f | %.4f | %.1f |'
                         % (name, asked, achieved, 100 * cpu, per_sim, scans))
        lines += ['', 'The ROS-time row is the budgeted case (what replaces the drivers at real time). '
                  'With /clock the node also publishes /clock at clock_rate per simulated second and wakes '
                  'for it; at high factors ticks coalesce, so the cost per simulated second falls. '
                  'Measured on a shared 2-vCPU VM: expect a few % points from run to run.', '']
        ok = ok and rows[0][3] <= BUDGET
        kept_up = [r[1] for r in rows[1:] if r[4] >= 0.95 * r[1]]
        lines += ['Fastest factor kept up with (simulator alone): %g.' % (max(kept_up) if kept_up else 0), '']
    lines += ['Recommended speed factor (laser_node.sim.clock.RECOMMENDED_SPEED_FACTOR): %g. '
              'The simulator alone keeps up far beyond it, but every sim-time node of the pipeline '
              'also runs that much faster: at %gx the simulator takes about %g times its real-time '
              'cost and leaves the rest of the 2 cores to a pipeline that may use up to about 60 %% '
              'of a core at real time. test_simulator_ros.py shows the physics gives the same '
              'results at %gx as at 1x.' % ((RECOMMENDED_SPEED_FACTOR,) * 3 + (RECOMMENDED_SPEED_FACTOR,)), '',
              'Within budget: %s.' % ('yes' if ok else 'NO'), '']
    text = '\n'.join(lines)
    print(text)
    if not args.quick:
        (HERE / 'results_simulator.md').write_text(text)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())

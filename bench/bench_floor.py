#!/usr/bin/python3
"""A day on the floor: Dock(bay) -> Undock -> the next bay, navigation in between, the contacts confirmed.

  ./run.sh shell nice /usr/bin/python3 bench/bench_floor.py [--goals 100] [--seed 1] [--peer-goals 100]
  ./run.sh shell nice /usr/bin/python3 bench/bench_floor.py --goals 6 --peer-goals 0 --results /tmp/floor.md

The floor world (config/worlds/floor.yaml), in process: the core objects the
nodes run (laser_node.sim.loop: a DockingSession per Dock goal, an
UndockSession per Undock goal, the navigation stand-in's planner and path
follower, laser_node.sim.navigation) on the simulator's clock, faster than
real time and deterministic. One robot not as told (the simulator's errors
drawn with --seed), calibrated at bay_1 as the experiments calibrate it
(6 cycles of 30 scan pairs; a flat bay's calibration is refused as
ambiguous), then bay_1, bay_2 and bay_3 taught at their goals (the middle of
each press window), each with its map pose (the world is the map: a perfect
localizer). bay_4, whose contacts are narrower than any docking tolerance,
is left out: its failure is test/test_docking_navigation_core.py's case.

The day: the robot starts at the world's initial pose (out of view of every
dock), then, goal after goal with no reset, a Dock goal to a bay drawn at
random among the others than the one it stands at (seeded), asking for
navigation to the staging pose (`staging_distance` 0.7 m: the flat bays dock
reliably from about 0.7 m straight in front, README "Docks on a map") with
the contacts as the charging signal; then an Undock goal that succeeds once
the contacts parted. Recorded per goal: success, error code, retries, whether
the contacts mated on the first try and at the end, the final error on the
ground truth [mm] and heading [deg] against the taught goal, the time from
the staging pose (the Dock result's docking_time less the view check and the
navigation) and the navigation's time.

The peer, in the same run: the first --peer-goals (default: all) of the same plan on the
exact robot (mountings as told, turning about base_footprint, wheels exact),
calibrated and taught the same way: what the robot's errors cost.

Writes bench/results_floor.md (or --results).
"""
import argparse
import math
import platform
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from laser_node import docking, geometry, pipeline
from laser_node.docking import ERROR_NAMES
from laser_node.files import atomic_write
from laser_node.pipeline import read_config

HERE = Path(__file__).resolve().parent
WORLD = 'floor.yaml'
BAYS = ('bay_1', 'bay_2', 'bay_3')   # the docks whose contacts should mate (bay_4's are too narrow)
CALIBRATED_AT = 'bay_1'              # a cornered dock: a flat bay's calibration is ambiguous
# The docking server's values for this floor (README "Docks on a map"): the staging pose 0.7 m in front.
CONTROLLER = {'staging_distance': 0.7}
GOALS = {'failures': 0, 'first_try_pct': 98.0, 'mated_pct': 100.0, 'mean_mm': 1.0, 'max_mm': 2.0,
         'median_time_s': 12.0}


def plan_goals(n, seed):
    """The bays of `n` Dock goals: the first at random, each next at random among the other bays."""
    rng = np.random.default_rng(seed)
    bays = [BAYS[int(rng.integers(len(BAYS)))]]
    while len(bays) < n:
        others = [b for b in BAYS if b != bays[-1]]
        bays.append(others[int(rng.integers(len(others)))])
    return bays[:n]


class Navigator(object):
    """The navigation stand-in in process (one planner on the world's walls), timing each drive."""

    def __init__(self, world):
        from laser_node.sim.navigation import Planner
        self.planner = Planner(world)
        self.ended_at = None      # [s] simulated time the last drive ended
        self.duration = math.nan  # [s] its length

    def __call__(self, sim, goal):
        from laser_node.sim.navigation import NavigationError, drive_to
        started = sim.time
        try:
            outcome = drive_to(sim, self.planner, goal)
        except NavigationError as exc:
            return False, str(exc)
        finally:
            self.ended_at, self.duration = sim.time, sim.time - started
        return outcome.status == 'arrived', outcome.status


def teach(sim, contacts, right_to_left):
    """(reference, goal on the map) of the dock with `contacts`, taught with the robot at the middle of the
    press window."""
    from laser_node.sim import loop
    sim.set_pose(sim.time, *contacts.mated_pose(sim.cfg['contacts_press']))
    sim.advance_to(sim.time + 0.5)
    reference, problem = loop.teach(sim, right_to_left)
    if problem is not None:
        raise SystemExit('bench_floor: teaching %s failed: %s' % (contacts.name, problem[1]))
    return reference, sim.true_pose()


def set_up_floor(seed, exact):
    """(sim, right_to_left, {bay: (reference, goal on the map)}): calibrated at bay_1, the bays taught, the
    robot at the world's initial pose."""
    from laser_node.sim.scenarios import calibrated_sim, reference_of
    experiments = read_config('experiments.yaml')
    sim, calibrator, _ = calibrated_sim(WORLD, seed=seed, for_docking=True, sim_overrides={'exact': exact},
                                        calibration={'scans_per_cycle': experiments['calibration_scans_per_cycle']})
    _, right_to_left = reference_of(calibrator)
    contacts = {c.name: c for c in sim.world.contacts}
    docks = {bay: teach(sim, contacts[bay], right_to_left) for bay in BAYS}
    sim.set_pose(sim.time, *sim.world.initial_pose)
    sim.advance_to(sim.time + 0.5)
    return sim, right_to_left, docks


def run_day(bays, seed, exact, label):
    """The goals to `bays` in a row on one robot; a row per goal."""
    from laser_node.sim import loop
    sim, right_to_left, docks = set_up_floor(seed, exact)
    navigator = Navigator(sim.world)
    values = pipeline.node_values('controller', CONTROLLER)
    rows = []
    for i, bay in enumerate(bays, 1):
        reference, goal = docks[bay]
        session = docking.DockingSession(pipeline.make_docking_params(values), pipeline.make_regulator_params(values),
                                         sim.time, 0.0, True, goal, True)
        navigator.ended_at, navigator.duration = None, 0.0
        run, outcome = loop.dock_goal(sim, reference, right_to_left, session=session, timeout=600.0,
                                      navigator=navigator)
        mated = sim.mated_contacts()
        dx, dy, dyaw = geometry.relative_se2(goal, run.final)
        if outcome is None:
            outcome = docking.Outcome(False, -1, 'no result in %s' % run.result)
        # Docking starts at the staging pose when the navigation ends, or after the view check saw the dock.
        docking_from = (navigator.ended_at if navigator.ended_at is not None
                        else session.started + session.p.view_check_time)
        _, undone = loop.undock(sim, reference, right_to_left, charging=True)
        row = {'goal': i, 'bay': bay, 'success': bool(outcome.success), 'error': ERROR_NAMES.get(
            outcome.error_code, str(outcome.error_code)), 'retries': int(outcome.num_retries),
            'first_try': bool(outcome.success and outcome.num_retries == 0 and mated == bay),
            'mated': mated == bay, 'charging': bool(outcome.charging), 'navigated': bool(outcome.navigated),
            'error_mm': math.hypot(dx, dy) * 1e3, 'heading_deg': abs(math.degrees(dyaw)),
            'time_s': session.started + outcome.docking_time - docking_from, 'navigation_s': navigator.duration,
            'undocked': bool(undone.success), 'detail': outcome.error_msg}
        rows.append(row)
        print('%-14s %3d %-6s %-7s %-16s retries %d  mated %-5s %5.2f mm %5.3f deg %5.1f s (navigation %5.1f s)'
              '  undock %s' % (label, i, bay, 'docked' if row['success'] else 'FAILED', row['error'], row['retries'],
                               row['mated'], row['error_mm'], row['heading_deg'], row['time_s'], row['navigation_s'],
                               'ok' if row['undocked'] else undone.error_msg), flush=True)
    return rows


# ---------------------------------------------------------------- report
def summary(rows):
    ok = [r for r in rows if r['success']]
    err = [r['error_mm'] for r in ok] or [math.nan]
    times = [r['time_s'] for r in ok] or [math.nan]
    n = max(len(rows), 1)
    return {'goals': len(rows), 'failures': len(rows) - len(ok),
            'first_try_pct': 100.0 * sum(r['first_try'] for r in rows) / n,
            'mated_pct': 100.0 * sum(r['mated'] for r in rows) / n,
            'mean_mm': float(np.mean(err)), 'max_mm': float(np.max(err)),
            'max_heading_deg': max([r['heading_deg'] for r in ok] or [math.nan]),
            'median_time_s': float(np.median(times)), 'p90_time_s': float(np.percentile(times, 90)),
            'max_time_s': float(np.max(times)),
            'median_navigation_s': float(np.median([r['navigation_s'] for r in rows] or [math.nan])),
            'undock_failures': sum(not r['undocked'] for r in rows),
            'retries': Counter(r['retries'] for r in rows)}


def met(s):
    """{goal: met} of a summary against GOALS."""
    return {'failures': s['failures'] <= GOALS['failures'], 'first_try_pct': s['first_try_pct'] >= GOALS['first_try_pct'],
            'mated_pct': s['mated_pct'] >= GOALS['mated_pct'], 'mean_mm': s['mean_mm'] <= GOALS['mean_mm'],
            'max_mm': s['max_mm'] <= GOALS['max_mm'], 'median_time_s': s['median_time_s'] <= GOALS['median_time_s']}


def report(command, runs, wall):
    lines = ['# A day on the floor: Dock -> Undock -> the next bay, navigation in between', '',
             'Command: `%s`' % command,
             'on %s, %s (2 cores shared with other work), %.0f s wall, in process (simulated time).' % (
                 platform.node(), platform.processor() or platform.machine(), wall),
             'The floor world (%s); one robot, calibrated at %s (6 cycles of 30 scan pairs), %s taught at their '
             'goals;' % (WORLD, CALIBRATED_AT, ', '.join(BAYS)),
             'from the initial pose (out of view), goal after goal: Dock(bay, navigate_to_staging_pose, the contacts '
             'as the charging signal),',
             'staging_distance %.1f m, then Undock (success once the contacts parted); the next bay at random among '
             'the others.' % CONTROLLER['staging_distance'],
             'Final error on the ground truth against the taught goal; time = from the staging pose (the Dock '
             "result's docking_time less the view check and the navigation).", '',
             '| run | goals | failures | mated first try % | mated in the end % | mean mm | max mm | max heading deg '
             '| median time from staging s | p90 s | max s | median navigation s | undock failures |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    summaries = [(label, summary(rows)) for label, rows in runs]
    for label, s in summaries:
        lines.append('| %s | %d | %d | %.0f | %.0f | %.2f | %.2f | %.3f | %.1f | %.1f | %.1f | %.1f | %d |' % (
            label, s['goals'], s['failures'], s['first_try_pct'], s['mated_pct'], s['mean_mm'], s['max_mm'],
            s['max_heading_deg'], s['median_time_s'], s['p90_time_s'], s['max_time_s'], s['median_navigation_s'],
            s['undock_failures']))
    label, s = summaries[0]
    lines += ['', 'Goals (%s): %d failures, mated on the first try >= %g %%, in the end %g %%, mean <= %g mm, '
              'max <= %g mm, median time from the staging pose <= %g s: %s.' % (
                  label, GOALS['failures'], GOALS['first_try_pct'], GOALS['mated_pct'], GOALS['mean_mm'],
                  GOALS['max_mm'], GOALS['median_time_s'],
                  ', '.join('%s %s' % (k, 'met' if v else 'NOT met') for k, v in met(s).items()))]
    lines += ['', '## Per bay', '', '| run | bay | goals | failures | mated first try | mean mm | max mm '
              '| median time s |', '|---|---|---|---|---|---|---|---|']
    for label, rows in runs:
        for bay in BAYS:
            b = summary([r for r in rows if r['bay'] == bay])
            lines.append('| %s | %s | %d | %d | %d | %.2f | %.2f | %.1f |' % (
                label, bay, b['goals'], b['failures'], sum(r['first_try'] for r in rows if r['bay'] == bay),
                b['mean_mm'], b['max_mm'], b['median_time_s']))
    most = max([max(s['retries'] or [0]) for _, s in summaries] + [docking.DockingParams().max_retries])
    lines += ['', '## Retries per goal', '', '| run | ' + ' | '.join('%d retries' % k for k in range(most + 1))
              + ' |', '|---' * (most + 2) + '|']
    for label, s in summaries:
        lines.append('| %s | %s |' % (label, ' | '.join(str(s['retries'].get(k, 0)) for k in range(most + 1))))
    lines += ['', '## Every goal', '', '| run | goal | bay | result | error | retries | mated | error mm '
              '| heading deg | time s | navigation s | undock | detail |', '|---' * 13 + '|']
    for label, rows in runs:
        for r in rows:
            lines.append('| %s | %d | %s | %s | %s | %d | %s | %.2f | %.3f | %.1f | %.1f | %s | %s |' % (
                label, r['goal'], r['bay'], 'docked' if r['success'] else 'FAILED', r['error'], r['retries'],
                'first try' if r['first_try'] else ('yes' if r['mated'] else 'no'), r['error_mm'],
                r['heading_deg'], r['time_s'], r['navigation_s'], 'ok' if r['undocked'] else 'FAILED',
                r['detail'].replace('|', '/')))
    return '\n'.join(lines) + '\n'


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--goals', type=int, default=100, help='Dock goals in the day (default 100)')
    ap.add_argument('--seed', type=int, default=1, help="the robot's errors and the bays' order")
    ap.add_argument('--peer-goals', type=int, default=-1,
                    help='the first goals of the same plan on the exact robot (the peer); 0: none; default: all')
    ap.add_argument('--results', default=str(HERE / 'results_floor.md'), help='the report to write')
    args = ap.parse_args(argv)
    if args.peer_goals < 0:
        args.peer_goals = args.goals
    if args.goals < 1:
        ap.error('--goals must be at least 1 (got %d)' % args.goals)
    started = time.monotonic()
    bays = plan_goals(max(args.goals, args.peer_goals), args.seed)
    runs = [('robot not as told', run_day(bays[:args.goals], args.seed, False, 'not as told'))]
    if args.peer_goals:
        runs.append(('exact robot (peer)', run_day(bays[:args.peer_goals], args.seed, True, 'exact')))
    command = './run.sh shell nice /usr/bin/python3 bench/bench_floor.py --goals %d --seed %d --peer-goals %d' % (
        args.goals, args.seed, args.peer_goals)
    text = report(command, runs, time.monotonic() - started)

    def write(tmp):
        with open(tmp, 'w') as f:
            f.write(text)
    atomic_write(args.results, write)
    print(text.split('\n## Per bay')[0])
    print('written: %s' % args.results)
    return 0 if all(met(summary(runs[0][1])).values()) else 1


if __name__ == '__main__':
    sys.exit(main())

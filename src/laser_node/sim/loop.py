"""The whole docking pipeline in one process, on the simulator's clock, without ROS.

The core objects the nodes run are built as the nodes build them
(laser_node.pipeline: the nodes' YAML, then a test's overrides) and wired as
the nodes wire them, with the same latencies: a scan becomes available when
its sweep ends, its cloud carries the sweep's start stamp, the scans are
paired by the scan_combiner's ScanPairing (a scan alone after its
single_timeout), the aligner sees which scanners a cloud holds, the
controller runs at its rate and the base obeys after its actuation latency.
It is for fast, deterministic tests and for tuning; the ROS closed loop
(rostest) remains the judge of the nodes. One difference: the aligner's
hypothesis search runs in line here, in a thread beside the stream in the node.
"""
import math
from dataclasses import dataclass, field
from typing import List

from laser_node import geometry, pipeline
from laser_node.controller import DOCKED, FAILED, Target
from laser_node.scan import laser_scan_to_points
from laser_node.sim.messages import laser_scan
from laser_node.sim.simulation import GroundTruthOutput, OdomOutput, ScanOutput


def _stamp(t):
    import genpy
    return genpy.Time.from_sec(max(t, 0.0) + 1.0)


def scans_of(outputs):
    """LaserScan messages of the scan outputs, split by scanner: (left, right)."""
    left, right = [], []
    for o in outputs:
        if isinstance(o, ScanOutput):
            (left if o.scanner.name == 'laser_left' else right).append(
                laser_scan(o.scanner, _stamp(o.stamp), o.ranges))
    return left, right


def calibrate(sim, overrides=None, cycles=6):
    """Calibration at the robot's current pose (laser_calibration's YAML, then `overrides`): the Calibrator."""
    values = pipeline.node_values('laser_calibration', overrides)
    calibrator = pipeline.make_calibrator(values)
    for _ in range(cycles):
        left, right = scans_of(sim.advance_to(sim.time + values['scans_per_cycle'] * 0.1 + 0.05))
        calibrator.add_scans(left, right)
        calibrator.cycle()
    return calibrator


@dataclass
class Run:
    result: str                 # docked, failed or timeout
    time: float                 # [s] from the start to the end state
    final: tuple                # ground-truth pose at the end (world)
    states: List[tuple] = field(default_factory=list)      # (t, state)
    trajectory: List[tuple] = field(default_factory=list)  # (t, x, y, yaw) ground truth
    frame_costs: List[float] = field(default_factory=list)  # [s] CPU per aligned frame
    seen: List[float] = field(default_factory=list)  # share of the reference seen, per good frame
    statuses: List[str] = field(default_factory=list)  # the aligner's status, per frame
    moved_before_fit: bool = False


def dock(sim, reference, right_to_left, config=None, profile=None, timeout=120.0, settle=1.0):
    """Dock from where the robot stands, as the thesis does (the controller alone); returns a Run.

    config: {node: {parameter: value}} over each node's YAML, for 'scan_combiner', 'aligner' and
    'controller'; profile: as pipeline.launch's (None: the default, precise).
    """
    controller = pipeline.make_controller(pipeline.node_values('controller', (config or {}).get('controller'),
                                                               profile))
    return run(sim, reference, right_to_left, controller, config, profile, timeout, settle)


def dock_goal(sim, reference, right_to_left, config=None, profile=None, max_time=0.0, timeout=300.0,
              events=None, session=None):
    """A Dock goal from where the robot stands (laser_node.docking); returns (Run, DockOutcome).

    config may hold 'docking': overrides of the docking server's parameters. events(t, sim), if
    given, runs every step (to hide the dock, put a box down, ...). session: a DockingSession to
    run instead of a new one (its parameters are then its own).
    """
    from laser_node import docking
    config = config or {}
    if session is None:
        controller_values = pipeline.node_values('controller', config.get('controller'), profile)
        session = docking.DockingSession(pipeline.make_docking_params(config.get('docking')),
                                         pipeline.make_controller(controller_values).p, sim.time, max_time)
    out = run(sim, reference, right_to_left, session, config, profile, timeout, 1.0, events)
    return out, session.result


def undock(sim, reference, right_to_left, config=None, distance=0.0, timeout=60.0):
    """An Undock goal; returns (Run, (success, code, message, distance driven))."""
    from laser_node import docking
    config = config or {}
    controller_values = pipeline.node_values('controller', config.get('controller'))
    session = docking.UndockSession(pipeline.make_docking_params(config.get('docking')), sim.time, distance,
                                    controller_values['fitness_threshold'])
    return run(sim, reference, right_to_left, session, config, None, timeout, 0.5), session.result


def run(sim, reference, right_to_left, driver, config=None, profile=None, timeout=120.0, settle=1.0, events=None):
    """The pipeline feeding `driver` (a DockingController or a docking session) until it ends; a Run."""
    import time as wall
    from laser_node import docking
    config = config or {}
    combiner_values = pipeline.node_values('scan_combiner', config.get('scan_combiner'))
    controller_values = pipeline.node_values('controller', config.get('controller'), profile)
    pairing = pipeline.make_pairing(combiner_values)
    combiner = pipeline.make_combiner(combiner_values, right_to_left)
    aligner = pipeline.make_aligner(pipeline.node_values('aligner', config.get('aligner'), profile), reference)
    is_controller = not hasattr(driver, 'done')
    watch = getattr(driver, 'p', None) if hasattr(driver, 'set_obstruction') else None
    start = sim.time
    run = Run('timeout', math.nan, sim.true_pose())
    state = None
    dt = 1.0 / controller_values['rate']
    t = start
    end_at = None
    while t - start < timeout:
        t += dt
        if events is not None:
            events(t, sim)
        released = []
        for o in sim.advance_to(t):
            if isinstance(o, OdomOutput):
                driver.add_odom(o.stamp, o.pose)
            elif isinstance(o, GroundTruthOutput):
                run.trajectory.append((o.stamp,) + tuple(o.pose))
            elif isinstance(o, ScanOutput):
                side = 'left' if o.scanner.name == 'laser_left' else 'right'
                released += pairing.add(side, laser_scan(o.scanner, _stamp(o.stamp), o.ranges), o.stamp, t)
        released += pairing.flush(t)
        pairing.take_notices()
        for r in released:
            points, scanners = combiner.combine_labelled(
                laser_scan_to_points(r.left) if r.left is not None else None,
                laser_scan_to_points(r.right) if r.right is not None else None)
            c0 = wall.process_time()
            a = aligner.update(points, r.stamp, set(scanners.tolist()))
            run.frame_costs.append(wall.process_time() - c0)
            run.statuses.append(a.status)
            if a.good:
                run.seen.append(a.inlier_fraction)
            x, y, angle = a.pose
            target = Target(x, y, angle, a.fitness_score if a.good else math.inf, r.stamp)
            driver.add_target(target)
            if watch is not None and a.good:
                seen = geometry.transform_points(a.goal_in_robot, aligner.reference)
                driver.set_obstruction(docking.path_obstruction(points, seen, (x, y), watch.path_half_width,
                                                                watch.obstacle_distance), t)
        v, w = driver.step(t)
        if (v or w) and is_controller and driver.state == 'searching':
            run.moved_before_fit = True
        sim.command(t, v, 0.0, w)
        label = driver.state
        detail = getattr(driver, 'detail', '')
        if label != state or (run.states and detail != run.states[-1][2]):
            state = label
            run.states.append((t - start, state, detail))
        finished = driver.state in (DOCKED, FAILED) if is_controller else driver.done
        if finished and end_at is None:
            end_at = t
            if is_controller:
                run.result = state
            else:
                ok = driver.result.success if hasattr(driver.result, 'success') else driver.result[0]
                run.result = DOCKED if ok else FAILED
            run.time = t - start
        if end_at is not None and t - end_at >= settle:
            break
    for o in sim.advance_to(t + 0.1):
        if isinstance(o, GroundTruthOutput):
            run.trajectory.append((o.stamp,) + tuple(o.pose))
    run.final = sim.true_pose()
    return run

"""The whole docking pipeline in one process, on the simulator's clock, without ROS.

The core objects the nodes run are built as the nodes build them
(laser_node.pipeline: the nodes' YAML, then a test's overrides) and wired as
the nodes wire them, with the same latencies: a scan becomes available when
its sweep ends, its cloud carries the sweep's start stamp, the scans are
paired by the scan_combiner's ScanPairing (a scan alone after its
single_timeout) and merged by its ScanCombiner (`CloudStream`; a robot of
more than two scanners by their list, config/scan_combiner_industrial.yaml,
with its motion compensation), the aligner sees which scanners a cloud holds, the
controller runs at its rate and the base obeys after its actuation latency.
It is for fast, deterministic tests and for tuning; the ROS closed loop
(rostest) remains the judge of the nodes. One difference: the aligner's
hypothesis search runs in line here, in a thread beside the stream in the node.
"""
import math
from dataclasses import dataclass, field
from typing import List

from laser_node import docking, geometry, pipeline
from laser_node.controller import DOCKED, FAILED, SEARCHING, Target
from laser_node.sim.messages import laser_scan
from laser_node.sim.simulation import GroundTruthOutput, OdomOutput, ScanOutput


def _stamp(t):
    import genpy
    return genpy.Time.from_sec(max(t, 0.0) + 1.0)


def scans_of(outputs):
    """LaserScan messages of the scan outputs of the TurtleBot's two scanners: (left, right)."""
    return tuple(scans_by_scanner(outputs, ('laser_left', 'laser_right')))


def scans_by_scanner(outputs, names, stamped=True):
    """LaserScan messages of the scan outputs, one list per scanner of `names` (a robot of N scanners);
    unstamped when not `stamped` (a static batch that is averaged, not paired by time)."""
    out = {name: [] for name in names}
    for o in outputs:
        if isinstance(o, ScanOutput):
            out[o.scanner.name].append(laser_scan(o.scanner, _stamp(o.stamp) if stamped else None, o.ranges))
    return [out[name] for name in names]


def scan_batches(sim, seconds):
    """Each scanner's LaserScans (unstamped) over the next `seconds` [s] of `sim`, in the simulator's scanner
    order: one batch per scanner, as a joint calibration (laser_node.calibration.joint) averages them."""
    return scans_by_scanner(sim.advance_to(sim.time + seconds), [s.name for s in sim.scanners], stamped=False)


def is_n_scanner(sim):
    """Whether `sim`'s robot is one of more than two scanners (the industrial robot: its ~scanners list, its
    YAMLs)."""
    return len(sim.scanners) > 2


def controller_values(sim, overrides=None, profile=None):
    """The controller's values for `sim`'s robot under `profile`: its YAML, then its robot's rows over it
    (pipeline.ROBOT_YAML; for more than two scanners the industrial robot's body: the path check, Teach), then
    `overrides`."""
    rows = pipeline.robot_rows('industrial' if is_n_scanner(sim) else 'turtlebot', 'controller')
    rows.update(pipeline.flatten(overrides or {}))
    return pipeline.node_values('controller', rows, profile)


def aligner_values(sim, overrides=None, profile=None):
    """The aligner's values for `sim`'s robot: under `profile`, for more than two scanners under the
    'industrial' one (config/aligner_industrial.yaml: every scanner, acquisition from any side), then
    `overrides`."""
    return pipeline.node_values('aligner', overrides, 'industrial' if is_n_scanner(sim) else profile)


class CloudStream:
    """The scan_combiner in process: the simulator's scans and odometry in, combined clouds out.

    values: the scan_combiner's (`combiner_values`); right_to_left: transform.txt's matrix (the two-scanner
    contract; unused with ~scanners). Scans are grouped by scanner name ('left' / 'right' for the TurtleBot's
    two); odometry and the scans' header stamps share the messages' clock (`_stamp`).
    """

    def __init__(self, values, right_to_left):
        self.values = values
        self.pairing = pipeline.make_pairing(values)
        self.combiner = pipeline.make_combiner(values, right_to_left)
        self.compensation = pipeline.make_motion_compensation(values)
        self.uncompensated = 0   # clouds merged as they are, their odometry missing (the node warns)

    def restart(self):
        """Scans waiting from before a pause (a navigation drive) are stale: group anew."""
        self.pairing = pipeline.make_pairing(self.values)

    def add(self, output, now):
        """An OdomOutput or a ScanOutput of the simulator, received at `now`: the Releases it completes."""
        if isinstance(output, OdomOutput):
            if self.compensation is not None:
                self.compensation.add(_stamp(output.stamp).to_sec(), output.pose)
            return []
        name = output.scanner.name
        if not self.values['scanners']:
            name = 'left' if name == 'laser_left' else 'right'
        return self.pairing.add(name, laser_scan(output.scanner, _stamp(output.stamp), output.ranges), output.stamp,
                                now)

    def flush(self, now):
        released = self.pairing.flush(now)
        self.pairing.take_notices()
        return released

    def combine(self, release):
        """((N,2) points in base_footprint, (N,) scanner index) of a Release."""
        points, scanners, compensated = self.combiner.combine_scans(release.scans, self.compensation)
        if self.compensation is not None and not compensated:
            self.uncompensated += 1
        return points, scanners


def combiner_values(sim, overrides=None):
    """The scan_combiner's values for `sim`'s robot: its YAML, for more than two scanners the industrial
    one's with the simulated scanners as told (their names, told mountings; no mountings file), then
    `overrides`."""
    if not is_n_scanner(sim):
        return pipeline.node_values('scan_combiner', overrides)
    told = {'scanners': [{'name': s.name, 'frame': s.frame_id, 'pose': list(s.told_mount)} for s in sim.scanners],
            'mountings_file': ''}
    told.update(overrides or {})
    return pipeline.node_values('scan_combiner', told, profile='industrial')


def calibrate(sim, overrides=None, cycles=6):
    """Calibration at the robot's current pose (laser_calibration's YAML, then `overrides`): the Calibrator."""
    values = pipeline.node_values('laser_calibration', overrides)
    calibrator = pipeline.make_calibrator(values)
    for _ in range(cycles):
        left, right = scans_of(sim.advance_to(sim.time + values['scans_per_cycle'] * 0.1 + 0.05))
        calibrator.add_scans(left, right)
        calibrator.cycle()
    return calibrator


def teach(sim, right_to_left, overrides=None, combiner=None):
    """A reference taught with the robot where it stands, as the Teach goal teaches it (the controller's
    ~teach_scans scan pairs, 10 at a time; its YAML, then `overrides`): (reference, None) or (None,
    (code, message)). A robot of more than two scanners is taught from all of them at the scan_combiner's
    mountings (`combiner`: its values, default `combiner_values(sim)`; `right_to_left` unused)."""
    values = controller_values(sim, overrides)
    if is_n_scanner(sim):
        teacher = pipeline.make_teacher(values, None, combiner or combiner_values(sim))
        names, batch = teacher.names, 0.4      # [s] of scans per batch: 10 of each 25 Hz scanner
    else:
        teacher = pipeline.make_teacher(values, right_to_left)
        names, batch = ('laser_left', 'laser_right'), 1.0   # 10 pairs at 10 Hz
    while teacher.scans < values['teach_scans']:
        teacher.add(*scans_by_scanner(sim.advance_to(sim.time + batch), names))
    return teacher.reference()


@dataclass
class Run:
    result: str                 # docked, failed or timeout (the session had not ended)
    time: float                 # [s] from the start to the end state
    final: tuple                # ground-truth pose at the end (world)
    states: List[tuple] = field(default_factory=list)      # (t, ~state, detail) at each change
    trajectory: List[tuple] = field(default_factory=list)  # (t, x, y, yaw) ground truth
    frame_costs: List[float] = field(default_factory=list)  # [s] CPU per aligned frame
    seen: List[float] = field(default_factory=list)  # share of the reference seen, per good frame
    statuses: List[str] = field(default_factory=list)  # the aligner's status, per frame
    moved_before_fit: bool = False


def dock(sim, reference, right_to_left, config=None, profile=None, timeout=120.0, settle=1.0, events=None):
    """Dock from where the robot stands as autostart does (a Dock goal onto the default dock); returns a Run.

    config: {node: {parameter: value}} over each node's YAML, for 'scan_combiner', 'aligner',
    'controller' and 'docking' (the controller's docking-server rows); profile: as pipeline.launch's
    (None: the default, precise). The goal's deadline is the controller's ~autostart_max_time.
    events(t, sim), if given, runs every step (as for dock_goal).
    """
    config = config or {}
    values = controller_values(sim, config.get('controller'), profile)
    session = autostart_session(values, config.get('docking'), sim.time)
    return run(sim, reference, right_to_left, session, config, profile, timeout, settle, events)


def autostart_session(values, docking_overrides, now):
    """The Dock goal autostart sends at `now`, from the controller's values (and overrides of its docking rows)."""
    docking_values = dict(values)
    docking_values.update(docking_overrides or {})
    return docking.DockingSession(pipeline.make_docking_params(docking_values), pipeline.make_regulator_params(values),
                                  now, values['autostart_max_time'])


def dock_goal(sim, reference, right_to_left, config=None, profile=None, max_time=0.0, timeout=300.0,
              events=None, session=None, navigator=None):
    """A Dock goal from where the robot stands (laser_node.docking); returns (Run, Outcome).

    config may hold 'docking': overrides of the docking server's parameters. events(t, sim), if
    given, runs every step (to hide the dock, put a box down, ...). session: a DockingSession to
    run instead of a new one (its parameters are then its own). navigator: as for `run`.
    """
    config = config or {}
    if session is None:
        values = controller_values(sim, config.get('controller'), profile)
        session = docking.DockingSession(pipeline.make_docking_params(config.get('docking')),
                                         pipeline.make_regulator_params(values), sim.time, max_time)
    out = run(sim, reference, right_to_left, session, config, profile, timeout, 1.0, events, navigator)
    return out, session.result


def undock(sim, reference, right_to_left, config=None, distance=0.0, timeout=60.0, charging=False):
    """An Undock goal (charging: with the contacts as its charging signal); returns (Run, Outcome)."""
    config = config or {}
    values = controller_values(sim, config.get('controller'))
    session = docking.UndockSession(pipeline.make_docking_params(config.get('docking')), sim.time, distance,
                                    values['fitness_threshold'], charging)
    return run(sim, reference, right_to_left, session, config, None, timeout, 0.5), session.result


def navigate_in_process(sim, goal):
    """The navigation stand-in in process (laser_node.sim.navigation.drive_to; the map is the world):
    (arrived, message)."""
    from laser_node.sim.navigation import NavigationError, Planner, drive_to
    try:
        outcome = drive_to(sim, Planner(sim.world), goal)
    except NavigationError as exc:
        return False, str(exc)
    return outcome.status == 'arrived', outcome.status


def run(sim, reference, right_to_left, session, config=None, profile=None, timeout=120.0, settle=1.0, events=None,
        navigator=navigate_in_process):
    """The pipeline feeding `session` (a laser_node.docking Session) until it ends; a Run.

    A session with a charging signal (`charging_required`) reads the simulator's contacts as it; one
    that checks whether the dock is in view is told the robot's true pose as its map pose; one
    that asks for navigation (`navigation_goal`, in the map frame, here the world) is driven there by
    navigator(sim, goal) -> (arrived, message), in one go, the pipeline paused meanwhile (the scan pairing
    and the aligner start afresh after it).
    """
    navigator = navigator or navigate_in_process
    import time as wall
    config = config or {}
    rate = controller_values(sim, config.get('controller'), profile)['rate']
    stream = CloudStream(combiner_values(sim, config.get('scan_combiner')), right_to_left)
    aligner_rows = aligner_values(sim, config.get('aligner'), profile)
    aligner = pipeline.make_aligner(aligner_rows, reference)
    start = sim.time
    run = Run('timeout', math.nan, sim.true_pose())
    state = None
    dt = 1.0 / rate
    t = start
    end_at = None
    while t - start < timeout:
        t += dt
        if events is not None:
            events(t, sim)
        released = []
        for o in sim.advance_to(t):
            if isinstance(o, OdomOutput):
                session.add_odom(o.stamp, o.pose)
                stream.add(o, t)
            elif isinstance(o, GroundTruthOutput):
                run.trajectory.append((o.stamp,) + tuple(o.pose))
            elif isinstance(o, ScanOutput):
                released += stream.add(o, t)
        released += stream.flush(t)
        if getattr(session, 'charging_required', False):
            session.add_charging(t, sim.mated_contacts() is not None)
        if getattr(session, 'view_check_until', None) is not None:
            session.add_map_pose(sim.true_pose())   # a perfect localizer: the map is the world
        for r in released:
            points, scanners = stream.combine(r)
            c0 = wall.process_time()
            a = aligner.update(points, r.stamp, set(scanners.tolist()))
            run.frame_costs.append(wall.process_time() - c0)
            run.statuses.append(a.status)
            if a.good:
                run.seen.append(a.inlier_fraction)
            x, y, angle = a.pose
            session.add_target(Target(x, y, angle, a.fitness_score if a.good else math.inf, r.stamp))
            if a.good:   # the aligner publishes the aligned reference of a good fit; the node pairs it by stamp
                seen = geometry.transform_points(a.goal_in_robot, aligner.reference)
                session.check_path(points, seen, r.stamp, t)
        twist = session.step(t)
        label = session.label
        if (twist.vx or twist.vy or twist.wz) and label == SEARCHING:
            run.moved_before_fit = True
        sim.command(t, twist.vx, twist.vy, twist.wz)
        detail = session.message
        if label != state or (run.states and detail != run.states[-1][2]):
            state = label
            run.states.append((t - start, state, detail))
        if getattr(session, 'navigation_goal', None) is not None:
            arrived, message = navigator(sim, session.navigation_goal)
            t = sim.time
            session.navigation_ended(t, arrived, message)
            stream.restart()   # scans from before the drive are stale
            # So is the aligner's track: the node's aligner sees every frame of the drive and loses a track
            # it cannot follow; here it saw none, and a track from before (a fit onto another dock's scene
            # during the view check) would warm-start the first frame at the staging pose.
            aligner = pipeline.make_aligner(aligner_rows, reference)
        if session.done and end_at is None:
            end_at = t
            run.result = DOCKED if session.result.success else FAILED
            run.time = t - start
        if end_at is not None and t - end_at >= settle:
            break
    for o in sim.advance_to(t + 0.1):
        if isinstance(o, GroundTruthOutput):
            run.trajectory.append((o.stamp,) + tuple(o.pose))
    run.final = sim.true_pose()
    return run

"""controller: drives the robot onto the goal; the docking server (Dock, Undock, Teach actions).

With ~autostart it docks onto the default dock as soon as the pipeline runs,
as in the thesis' experiment (the controller alone, no retries); then, as
without it, it waits for goals. Each goal is one laser_node.docking session
(retries from the staging pose, a timeout on every phase, waits for a lost
dock or something in the path); a named dock's reference is handed to the
aligner (its set_reference service) before the robot moves. Cancelling a
goal publishes a zero Twist at once. Between goals the node publishes
nothing, so that teleop can drive the robot.

Action servers (actionlib, in this node's namespace: /controller/dock, ...)
  ~dock (laser_node/Dock)          dock_id ('' = the calibration's reference), max_time [s]
  ~undock (laser_node/Undock)      straight back out along the dock's axis, on odometry
  ~teach (laser_node/Teach)        average still scans at the goal into a named dock's reference

Services
  ~list_docks (laser_node/ListDocks), ~remove_dock (laser_node/RemoveDock)

Subscribed topics
  target (laser_node/Target)       where the goal is, seen from the robot
  odom (nav_msgs/Odometry)         the base's odometry, to bridge the Targets' latency
  combined_cloud, aligned_reference (sensor_msgs/PointCloud2)  paired by stamp: what is in the path
  laser_left/scan, laser_right/scan (sensor_msgs/LaserScan)    only while teaching

Published topics
  cmd_vel (geometry_msgs/Twist)    remap to /mobile_base/commands/velocity for a TurtleBot 2;
                                   zero whenever in doubt (no fresh good Target), silent between goals
  ~state (std_msgs/String, latched) searching, turning, driving, fine, final_turn, docked, failed,
                                   waiting, backing_off, undocking, teaching, idle
  ~markers (visualization_msgs/MarkerArray)  for rviz at ~marker_rate: goal, staging pose, dock outline, state
                                   (laser_node_ros.markers)

Diagnostics (/diagnostics, laser_node_ros.health): the state and its detail, lost while a goal runs.
Live tuning (dynamic_reconfigure, cfg/Controller.cfg): the speeds, gains, tolerances and the fitness
gate (laser_node.tuning.TUNABLE), checked against their ranges below (a refused value keeps the old
one); the running controller's next step uses them, and every goal after.

Services used
  aligner/set_reference (laser_node/SetReference)  to dock onto a named dock

Parameters (laser_node.pipeline.controller_table; config/controller.yaml: the 'precise' profile,
config/controller_thesis.yaml: the thesis'). ~profile picks the YAML that gives the defaults of every
other parameter, so that `rosrun laser_node controller _profile:=thesis` runs the thesis' values (gate
0.01 m^2) as `pipeline.launch profile:=thesis` does; a parameter set explicitly still wins. The
precise profile's:
%s
A value outside its range refuses the node at start, an unknown private parameter is warned about.
A Target with a NaN or inf field counts as untrusted and odometry with one is dropped (one warning
per fault every 10 s).
"""
import math
import threading

import actionlib
import message_filters
import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import String

from laser_node import cloud, docking, docks, pipeline
from laser_node.controller import DOCKED, FAILED, DockingController, Target
from laser_node.geometry import quaternion_yaw
from laser_node.msg import (DockAction, DockFeedback, DockResult, TeachAction, TeachFeedback, TeachResult,
                            UndockAction, UndockFeedback, UndockResult)
from laser_node.msg import Target as TargetMsg
from laser_node.srv import ListDocks, ListDocksResponse, RemoveDock, RemoveDockResponse, SetReference
from laser_node_ros.common import ThrottledLog, path_value, read_params, run_node
from laser_node_ros.markers import DockingMarkers
from laser_node_ros.health import ControllerHealth, ControllerTuning, driver_detail

__doc__ %= pipeline.parameter_doc(pipeline.controller_table('precise'))

FEEDBACK_STATES = {docking.FB_SEARCHING: 'searching', docking.FB_APPROACHING: 'approaching',
                   docking.FB_FINE: 'fine', docking.FB_FINAL_TURN: 'final_turn',
                   docking.FB_BACKING_OFF: 'backing_off', docking.FB_RETRYING: 'retrying',
                   docking.FB_WAITING: 'waiting'}
GOAL_POLL = 0.02   # [s] how often a goal's thread looks for a cancel: a zero Twist within 0.2 s


class ControllerNode:
    def __init__(self):
        values = read_params(pipeline.controller_table(rospy.get_param('~profile', None)))
        self.values = values
        self.controller_params = pipeline.make_controller(values).p
        self.docking_params = pipeline.make_docking_params(values)
        self.docks = docks.DockDatabase(path_value(values, 'docks_dir'), path_value(values, 'reference_file'),
                                        path_value(values, 'transform_file'))
        self.lock = threading.RLock()
        self.driver = None             # a DockingController (autostart), a docking session, or None
        self.driver_ended = None       # [s] when the driver ended (zero for a second, then silence)
        self.teaching = None           # the Teacher while a Teach goal runs
        self.reference_in_use = None   # the aligner's reference file, when this node set it
        self.last_trusted = None       # the last trusted Target
        self.warn = ThrottledLog()
        self.pub_cmd = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.pub_state = rospy.Publisher('~state', String, queue_size=1, latch=True)
        self.last_state = None
        self.health = ControllerHealth(self)
        self.set_reference = rospy.ServiceProxy('aligner/set_reference', SetReference)
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=5)
        rospy.Subscriber('target', TargetMsg, self.on_target, queue_size=2)
        path = [message_filters.Subscriber(t, PointCloud2, buff_size=2 ** 22)
                for t in ('combined_cloud', 'aligned_reference')]
        message_filters.TimeSynchronizer(path, 4).registerCallback(self.on_path)
        rospy.on_shutdown(self.stop_on_shutdown)
        if values['autostart']:
            self.driver = pipeline.make_controller(values)
        self.say_state('searching' if self.driver else 'idle')
        self.servers = {
            'dock': actionlib.SimpleActionServer('~dock', DockAction, self.execute_dock, auto_start=False),
            'undock': actionlib.SimpleActionServer('~undock', UndockAction, self.execute_undock, auto_start=False),
            'teach': actionlib.SimpleActionServer('~teach', TeachAction, self.execute_teach, auto_start=False)}
        for server in self.servers.values():
            server.start()
        rospy.Service('~list_docks', ListDocks, self.on_list_docks)
        rospy.Service('~remove_dock', RemoveDock, self.on_remove_dock)
        self.timer = rospy.Timer(rospy.Duration(1.0 / values['rate']), self.on_timer)
        self.markers = DockingMarkers(self, values['marker_rate'])   # rviz's view of all this, on a timer of its own
        self.tuning = ControllerTuning(self)
        rospy.loginfo('controller: profile %s, fitness threshold %.3g m^2, %.0f Hz, %s', values['profile'],
                      values['fitness_threshold'], values['rate'],
                      'docking now (autostart)' if values['autostart'] else 'waiting for Dock goals')

    # ---------------------------------------------------------------- inputs
    def stop_on_shutdown(self):
        """A last zero Twist, so that a stopped controller stops the robot at once."""
        self.publish_cmd(0.0, 0.0)

    def on_odom(self, msg):
        pose = msg.pose.pose
        xyyaw = (pose.position.x, pose.position.y, quaternion_yaw(pose.orientation))
        if not all(math.isfinite(v) for v in xyyaw):
            self.warn(rospy.logwarn, 'odom', 'controller: dropping odometry with a NaN or inf pose %r' % (xyyaw,))
            return
        self.odom = (msg.header.stamp.to_sec(), xyyaw)
        with self.lock:
            if self.driver is not None:
                self.driver.add_odom(msg.header.stamp.to_sec(), xyyaw)

    def on_target(self, msg):
        fitness = msg.fitness_score
        if not all(math.isfinite(v) for v in (msg.x, msg.y, msg.angle)) or math.isnan(fitness):
            # Motion only on a Target that is a real measurement: this one is kept as untrusted.
            self.warn(rospy.logwarn, 'target', 'controller: a Target with a NaN or inf field (x %r, y %r, '
                      'angle %r, fitness %r) counts as untrusted' % (msg.x, msg.y, msg.angle, fitness))
            msg.x, msg.y, msg.angle, fitness = 0.0, 0.0, 0.0, float('inf')
        target = Target(msg.x, msg.y, msg.angle, fitness, msg.header.stamp.to_sec())
        trusted = fitness <= self.controller_params.fitness_threshold
        if trusted:
            self.last_trusted = target
        with self.lock:
            if self.driver is not None:
                self.driver.add_target(target)
        if not trusted:
            # Doubt stops the robot now, not at the next tick: a dead scanner must
            # have it at rest within 0.5 s, and braking alone takes 0.2 s.
            self.step_and_publish()

    def on_path(self, live_msg, reference_msg):
        """What stands in the path to the goal that the aligned reference does not explain."""
        target = self.last_trusted
        with self.lock:
            session = self.driver if isinstance(self.driver, docking.DockingSession) else None
        if session is None or target is None or abs(target.stamp - live_msg.header.stamp.to_sec()) > 1e-6:
            return
        try:
            live, seen = cloud.cloud_to_points(live_msg), cloud.cloud_to_points(reference_msg)
        except ValueError:
            return   # the aligner says so already
        p = self.docking_params
        found = docking.path_obstruction(live, seen, (target.x, target.y), p.path_half_width, p.obstacle_distance)
        with self.lock:
            session.set_obstruction(found, rospy.get_time())

    # ---------------------------------------------------------------- output
    def publish_cmd(self, v, w):
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = v, w
        try:
            self.pub_cmd.publish(cmd)
        except rospy.ROSException:
            # rospy raises this only for a closed topic: shutting down, the
            # topic closed under the timer (is_shutdown() may not say so yet).
            # Silence stops the base too: the Kobuki's 0.6 s command timeout.
            pass

    def say_state(self, state, detail=''):
        self.health.on_state(state, detail)
        if state != self.last_state:
            self.pub_state.publish(String(data=state))
            rospy.loginfo('controller: %s%s', state, ' (%s)' % detail if detail else '')
            self.last_state = state

    def on_timer(self, _event):
        self.step_and_publish()

    def step_and_publish(self):
        """The driver's command for now, published; its state said."""
        now = rospy.get_time()
        with self.lock:
            driver = self.driver
            if driver is None:
                if self.driver_ended is not None and now - self.driver_ended <= 1.0:
                    self.publish_cmd(0.0, 0.0)   # a second of zero so the base surely stops; then silence
                return
            v, w = driver.step(now)
            if isinstance(driver, DockingController):
                state, ended = driver.state, driver.state in (DOCKED, FAILED)
            elif isinstance(driver, docking.DockingSession):
                state, ended = FEEDBACK_STATES[driver.state], driver.done
                if ended:
                    state = DOCKED if driver.result.success else FAILED
                elif state == 'approaching':
                    state = driver.controller.state   # turning or driving, as in autostart
            else:
                state, ended = driver.state, driver.done
            self.say_state(state, driver_detail(driver))
            if ended:
                self.driver, self.driver_ended = None, now
                v, w = 0.0, 0.0
            # Under the lock: a step on a Target (on_target) and one on the timer publish in the order they stepped.
            self.publish_cmd(v, w)

    # ---------------------------------------------------------------- goals
    def busy(self, mine):
        with self.lock:
            return self.driver is not None or self.teaching is not None or any(
                s.is_active() for name, s in self.servers.items() if name != mine)

    def stop_now(self):
        with self.lock:
            self.driver, self.driver_ended = None, rospy.get_time()
        self.publish_cmd(0.0, 0.0)

    def wait_session(self, server, session, feedback):
        """Poll until `session` ends or the goal is cancelled; feedback on the way."""
        rate_dt = GOAL_POLL
        last_feedback = 0.0
        while not rospy.is_shutdown():
            if server.is_preempt_requested():
                with self.lock:
                    session.cancel(rospy.get_time())
                self.stop_now()
                return False
            with self.lock:
                if session.done:
                    return True
            now = rospy.get_time()
            if now - last_feedback >= 0.2:
                server.publish_feedback(feedback(session))
                last_feedback = now
            rospy.sleep(rate_dt)
        with self.lock:
            session.cancel(rospy.get_time())
        return False

    def execute_dock(self, goal):
        result = DockResult()
        if self.busy('dock'):
            result.error_code, result.error_msg = docking.BUSY, 'another goal is running: cancel it first'
            self.servers['dock'].set_aborted(result, result.error_msg)
            return
        try:
            reference = self.docks.reference_file(goal.dock_id)
            self.use_reference(reference)
        except docks.DockError as exc:
            result.error_code, result.error_msg = exc.code, str(exc)
            self.servers['dock'].set_aborted(result, result.error_msg)
            return
        except (rospy.ServiceException, rospy.ROSException) as exc:
            result.error_code = docking.NOT_CALIBRATED
            result.error_msg = 'the aligner did not take the reference %s: %s' % (reference, exc)
            self.servers['dock'].set_aborted(result, result.error_msg)
            return
        session = docking.DockingSession(self.docking_params, self.controller_params, rospy.get_time(),
                                         goal.max_time)
        self.start_session(session)

        def feedback(s):
            return DockFeedback(state=s.state, distance=s.distance, fitness_score=s.fitness,
                                num_retries=s.retries, elapsed=rospy.get_time() - s.started)

        finished = self.wait_session(self.servers['dock'], session, feedback)
        outcome = session.result
        result = DockResult(success=outcome.success, error_code=outcome.error_code, error_msg=outcome.error_msg,
                            num_retries=outcome.num_retries, final_x=outcome.final[0], final_y=outcome.final[1],
                            final_yaw=outcome.final[2], final_spread=outcome.final_spread,
                            docking_time=outcome.docking_time)
        self.end_goal(self.servers['dock'], finished, outcome.success, result, outcome.error_msg)

    @staticmethod
    def end_goal(server, finished, success, result, message):
        """A session's goal ended: preempted when cancelled, else succeeded or aborted."""
        if not finished:
            server.set_preempted(result, message)
        elif success:
            server.set_succeeded(result, message)
        else:
            server.set_aborted(result, message)

    def start_session(self, session):
        with self.lock:
            stamp_pose = getattr(self, 'odom', None)
            if stamp_pose is not None:
                session.add_odom(*stamp_pose)
            self.driver = session

    def use_reference(self, reference):
        if reference == self.reference_in_use:
            return
        self.set_reference.wait_for_service(5.0)
        answer = self.set_reference(reference_file=reference)
        if not answer.success:
            raise rospy.ServiceException(answer.message)
        self.reference_in_use = reference

    def execute_undock(self, goal):
        result = UndockResult()
        if self.busy('undock'):
            result.error_code, result.error_msg = docking.UNDOCK_BUSY, 'another goal is running: cancel it first'
            self.servers['undock'].set_aborted(result, result.error_msg)
            return
        session = docking.UndockSession(self.docking_params, rospy.get_time(), goal.distance,
                                        self.controller_params.fitness_threshold)
        self.start_session(session)
        finished = self.wait_session(self.servers['undock'], session,
                                     lambda s: UndockFeedback(distance=s.driven))
        ok, code, message, driven = session.result
        result = UndockResult(success=ok, error_code=code, error_msg=message, distance=driven)
        self.end_goal(self.servers['undock'], finished, ok, result, message)

    def execute_teach(self, goal):
        server, result = self.servers['teach'], TeachResult()

        def refuse(code, message):
            result.error_code, result.error_msg = code, message
            server.set_aborted(result, message)
            rospy.logwarn('controller: teach %r refused: %s', goal.dock_id, message)

        if self.busy('teach'):
            return refuse(docks.TEACH_BUSY, 'another goal is running: cancel it first')
        if not docks.ID_PATTERN.match(goal.dock_id or ''):
            return refuse(docks.TEACH_BAD_ID, "dock id %r: use 1-64 letters, digits, '_' or '-'" % goal.dock_id)
        if goal.dock_id in self.docks.ids() and not goal.overwrite:
            return refuse(docks.TEACH_EXISTS, "dock '%s' exists: set overwrite to replace it" % goal.dock_id)
        try:
            right_to_left = self.docks.current_transform()
        except docks.DockError as exc:
            return refuse(docks.TEACH_NOT_CALIBRATED, str(exc))
        teacher = pipeline.make_teacher(self.values, right_to_left)
        wanted = goal.scans or self.values['teach_scans']
        # Pairs only (averaging wants both scanners): a scan alone never goes.
        pairing = pipeline.make_pairing({'pair_slop': self.values['teach/pair_slop'], 'single_timeout': float('inf')})
        batch = []
        lock = threading.Lock()

        def on_scan(scan, side):
            with lock:
                for r in pairing.add(side, scan, scan.header.stamp.to_sec(), rospy.get_time()):
                    if r.left is not None and r.right is not None:
                        batch.append((r.left, r.right))
                pairing.take_notices()

        with self.lock:
            self.teaching = teacher
        self.say_state('teaching')
        subs = [rospy.Subscriber('laser_%s/scan' % side, LaserScan, on_scan, side, queue_size=10)
                for side in ('left', 'right')]
        deadline = rospy.get_time() + wanted / 10.0 * 2.0 + 5.0
        try:
            while teacher.scans < wanted and not rospy.is_shutdown():
                if server.is_preempt_requested():
                    result.error_code, result.error_msg = docks.TEACH_CANCELLED, 'cancelled'
                    server.set_preempted(result, 'cancelled')
                    return
                if rospy.get_time() > deadline:
                    return refuse(docks.TEACH_TIMEOUT, 'only %d of %d scan pairs came: are both scanners running?'
                                  % (teacher.scans, wanted))
                with lock:
                    ready, batch[:] = (list(batch), []) if len(batch) >= 10 else ([], batch)
                if ready:
                    teacher.add([l for l, _ in ready], [r for _, r in ready])
                    server.publish_feedback(TeachFeedback(scans=teacher.scans))
                rospy.sleep(GOAL_POLL)
            reference, problem = teacher.reference()
            if problem:
                return refuse(*problem)
            odom = getattr(self, 'odom', None)
            try:
                path = self.docks.save(goal.dock_id, reference, right_to_left, teacher.scans,
                                       odom[1] if odom else None, goal.overwrite)
            except docks.DockError as exc:
                return refuse(exc.code, str(exc))
            except (OSError, ValueError) as exc:
                return refuse(docks.TEACH_NOT_CALIBRATED, 'cannot write the dock: %s' % exc)
            result.success, result.reference_file, result.points = True, path, len(reference)
            result.error_msg = "dock '%s' taught: %d points from %d scan pairs" % (goal.dock_id, len(reference),
                                                                                teacher.scans)
            rospy.loginfo('controller: %s', result.error_msg)
            server.set_succeeded(result, result.error_msg)
        finally:
            for sub in subs:
                sub.unregister()
            with self.lock:
                self.teaching = None
            self.say_state('idle')

    def on_list_docks(self, _request):
        ids = self.docks.ids()
        try:
            transform = self.docks.current_transform()
        except docks.DockError:
            transform = None
        return ListDocksResponse(dock_ids=ids, taught=[str(self.docks.info(i).get('taught', '')) for i in ids],
                                 stale=[transform is None or self.docks.stale(i, transform) for i in ids])

    def on_remove_dock(self, request):
        ok, message = self.docks.remove(request.dock_id)
        return RemoveDockResponse(success=ok, message=message)


def main():
    run_node('controller', ControllerNode)
    rospy.spin()

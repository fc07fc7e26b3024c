"""The controller node's docking server: the Dock, Undock and Teach actions and the dock database services.

Part of the controller node (laser_node_ros.controller, which documents its
actions, services and parameters). A Dock goal hands a named dock's
reference to the aligner (its set_reference service), then runs a
laser_node.docking session through the regulation (laser_node_ros.regulation)
until it ends or is cancelled (a zero Twist at once); an Undock goal the
same. One goal at a time, the autostart goal included. Teach averages still
scan pairs at the goal into a named dock's reference, and stores the goal's
pose in ~map_frame when TF has ~map_frame -> ~base_frame.

A robot of N scanners: this node reads the scan_combiner's own ~scanners
and ~mountings_file from the parameter server (`scan_combiner/...` beside
this node, COMBINER_NODE), so that one list in one YAML
(config/scan_combiner_industrial.yaml) serves both and they cannot disagree.
Teach then groups every scanner's scans (ScanGrouping, all of them in each
group), averages each scanner's batch and cuts the reference from all of
them at their mountings; a dock records those mountings and is stale once
they change (laser_node.docks).

A Dock goal with navigate_to_staging_pose: while the session looks for the
dock in view, this server tells it the robot's pose in ~map_frame (TF); not
in view, the session asks for the staging pose (~staging_distance in front
of the dock's map pose) and this server sends it to ~move_base_action
(move_base_msgs/MoveBaseAction), passes a cancel on, and tells the session
how the navigation ended (laser_node.docking decides what follows).
"""
import math
import threading

import actionlib
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose2D
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from sensor_msgs.msg import LaserScan

from laser_node import docking, docks, pipeline
from laser_node.geometry import quaternion_yaw
from laser_node.params import ParameterError
from laser_node.msg import (DockAction, DockFeedback, DockResult, TeachAction, TeachFeedback, TeachResult,
                            UndockAction, UndockFeedback, UndockResult)
from laser_node.srv import ListDocks, ListDocksResponse, RemoveDock, RemoveDockResponse, SetReference
from laser_node_ros.common import path_value

GOAL_POLL = 0.02   # [s] how often a goal's thread looks for a cancel: a zero Twist within 0.2 s
MOVE_BASE_WAIT = 5.0   # [s] how long a navigating goal waits for the move_base server to be there
TF_WAIT = 0.5      # [s] how long Teach waits for map -> base_footprint
COMBINER_NODE = 'scan_combiner'   # the scan_combiner's name beside this node: its ~scanners are Teach's


def refuse(server, result, code, message):
    """End a goal before it moved the robot: `result` (the action's Result) with `code` and `message`, aborted."""
    result.error_code, result.error_msg = code, message
    server.set_aborted(result, message)


class StagingNavigation:
    """The move_base goal a DockingSession asks for: sent, watched, cancelled with the session."""

    def __init__(self, client, name, frame, robot_on_map):
        self.client = client
        self.name = name               # the action server's name, for messages
        self.frame = frame
        self.robot_on_map = robot_on_map   # () -> (the robot's pose in the map frame or None, why not)
        self.sent = False

    def poll(self, session, lock):
        """Once per poll of the goal's thread: send the staging pose, or tell the session how it ended."""
        with lock:
            wanted, checking = session.navigation_goal, session.view_check_until is not None
        if checking:
            pose, _ = self.robot_on_map()
            with lock:
                session.add_map_pose(pose)
        if wanted is not None and not self.sent:
            if not self.client.wait_for_server(rospy.Duration(MOVE_BASE_WAIT)):
                with lock:
                    session.navigation_ended(rospy.get_time(), False, 'no %s action server within %.0f s'
                                             % (self.name, MOVE_BASE_WAIT))
                return
            goal = MoveBaseGoal()
            goal.target_pose.header.frame_id = self.frame
            goal.target_pose.header.stamp = rospy.Time.now()
            goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = wanted[0], wanted[1]
            goal.target_pose.pose.orientation.z = math.sin(wanted[2] / 2.0)
            goal.target_pose.pose.orientation.w = math.cos(wanted[2] / 2.0)
            self.client.send_goal(goal)
            self.sent = True
            rospy.loginfo('controller: navigating to the staging pose (%.2f, %.2f, %.1f deg) in %s', wanted[0],
                          wanted[1], math.degrees(wanted[2]), self.frame)
        elif self.sent and wanted is None:
            self.cancel()   # the session ended the navigation itself (its timeout, the deadline)
        elif self.sent:
            state = self.client.get_state()
            if state in (GoalStatus.SUCCEEDED, GoalStatus.ABORTED, GoalStatus.REJECTED, GoalStatus.PREEMPTED,
                         GoalStatus.RECALLED, GoalStatus.LOST):
                self.sent = False
                text = self.client.get_goal_status_text()
                with lock:
                    session.navigation_ended(rospy.get_time(), state == GoalStatus.SUCCEEDED,
                                             'move_base: %s' % (text or 'status %d' % state))

    def cancel(self):
        if self.sent:
            self.client.cancel_goal()
            self.sent = False


class DockingServer:
    """The action servers and dock services over `regulation` (a laser_node_ros.regulation.Regulation)."""

    def __init__(self, regulation):
        self.regulation = regulation
        self.values = regulation.values
        self.lock = regulation.lock
        self.teaching = None           # the Teacher while a Teach goal runs
        self.reference_in_use = None   # the aligner's reference file, when this node set it
        self.set_reference = rospy.ServiceProxy('aligner/set_reference', SetReference)
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.move_base = actionlib.SimpleActionClient(self.values['move_base_action'], MoveBaseAction)
        self.servers = {
            'dock': actionlib.SimpleActionServer('~dock', DockAction, self.execute_dock, auto_start=False),
            'undock': actionlib.SimpleActionServer('~undock', UndockAction, self.execute_undock, auto_start=False),
            'teach': actionlib.SimpleActionServer('~teach', TeachAction, self.execute_teach, auto_start=False)}
        for server in self.servers.values():
            server.start()
        rospy.Service('~list_docks', ListDocks, self.on_list_docks)
        rospy.Service('~remove_dock', RemoveDock, self.on_remove_dock)

    def combiner_values(self):
        """The scan_combiner's values when its ~scanners lists N scanners, else None (laser_left and
        laser_right). ParameterError names a list or mountings file it cannot use."""
        scanners = rospy.get_param(COMBINER_NODE + '/scanners', [])
        if not scanners:
            return None
        overrides = {'scanners': scanners}
        if rospy.has_param(COMBINER_NODE + '/mountings_file'):
            overrides['mountings_file'] = rospy.get_param(COMBINER_NODE + '/mountings_file')
        return pipeline.node_values('scan_combiner', overrides)

    @property
    def docks(self):
        """The dock database; with N scanners checked against their current mountings (read per use: a
        joint calibration may have written new ones)."""
        combiner = self.combiner_values()
        mountings = None if combiner is None else dict(zip([s['name'] for s in combiner['scanners']],
                                                           pipeline.scanner_mountings(combiner)))
        return docks.DockDatabase(path_value(self.values, 'docks_dir'), path_value(self.values, 'reference_file'),
                                  path_value(self.values, 'transform_file'), mountings)

    @property
    def odom(self):
        """(stamp, pose) of the last odometry, or None."""
        return self.regulation.odom

    def say_state(self, state, detail=''):
        self.regulation.say_state(state, detail)

    def busy(self, mine):
        with self.lock:
            return self.regulation.busy or self.teaching is not None or any(
                s.is_active() for name, s in self.servers.items() if name != mine)

    def wait_session(self, server, session, feedback, navigation=None):
        """Poll until `session` ends or the goal is cancelled; feedback on the way; `navigation`: a
        StagingNavigation to run for the session (cancelled with it)."""
        last_feedback = 0.0
        while not rospy.is_shutdown():
            if server.is_preempt_requested():
                with self.lock:
                    session.cancel(rospy.get_time())
                self.regulation.stop_now()
                if navigation is not None:
                    navigation.cancel()
                return False
            with self.lock:
                done = session.done
            if navigation is not None:
                if done:
                    navigation.cancel()
                else:
                    navigation.poll(session, self.lock)
            if done:
                return True
            now = rospy.get_time()
            if now - last_feedback >= 0.2:
                server.publish_feedback(feedback(session))
                last_feedback = now
            rospy.sleep(GOAL_POLL)
        with self.lock:
            session.cancel(rospy.get_time())
        if navigation is not None:
            navigation.cancel()
        return False

    def dock_on_map(self, dock_id, database=None):
        """(the dock's goal pose in the map frame or None, the frame)."""
        pose, frame = (database or self.docks).map_pose(dock_id) if dock_id else (None, '')
        return pose, frame or self.values['map_frame']

    def execute_dock(self, goal):
        server, result = self.servers['dock'], DockResult()
        if self.busy('dock'):
            return refuse(server, result, docking.BUSY, 'another goal is running: cancel it first')
        try:
            database = self.docks
        except ParameterError as exc:
            return refuse(server, result, docking.NOT_CALIBRATED, '%s/%s' % (COMBINER_NODE, exc))
        try:
            reference = database.reference_file(goal.dock_id)
            self.use_reference(reference)
        except docks.DockError as exc:
            return refuse(server, result, exc.code, str(exc))
        except (rospy.ServiceException, rospy.ROSException) as exc:
            return refuse(server, result, docking.NOT_CALIBRATED,
                          'the aligner did not take the reference %s: %s' % (reference, exc))
        navigation = None
        dock_pose = None
        if goal.navigate_to_staging_pose:
            dock_pose, frame = self.dock_on_map(goal.dock_id, database)
            navigation = StagingNavigation(self.move_base, self.values['move_base_action'], frame,
                                           lambda: self.robot_on_map(frame, 0.0))
        session = self.regulation.dock_session(rospy.get_time(), goal.max_time, goal.navigate_to_staging_pose,
                                               dock_pose)
        if navigation is not None:   # before the first Target: each is judged against the map
            session.add_map_pose(navigation.robot_on_map()[0])
        self.regulation.start(session)

        def feedback(s):
            return DockFeedback(state=s.state, distance=s.distance, fitness_score=s.fitness,
                                num_retries=s.retries, elapsed=rospy.get_time() - s.started)

        finished = self.wait_session(self.servers['dock'], session, feedback, navigation)
        outcome = session.result
        result = DockResult(success=outcome.success, error_code=outcome.error_code, error_msg=outcome.error_msg,
                            num_retries=outcome.num_retries, final_x=outcome.final[0], final_y=outcome.final[1],
                            final_yaw=outcome.final[2], final_spread=outcome.final_spread,
                            docking_time=outcome.docking_time, charging=outcome.charging,
                            navigated=outcome.navigated)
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

    def use_reference(self, reference):
        if reference == self.reference_in_use:
            return
        self.set_reference.wait_for_service(5.0)
        answer = self.set_reference(reference_file=reference)
        if not answer.success:
            raise rospy.ServiceException(answer.message)
        self.reference_in_use = reference

    def execute_undock(self, goal):
        if self.busy('undock'):
            return refuse(self.servers['undock'], UndockResult(), docking.UNDOCK_BUSY,
                          'another goal is running: cancel it first')
        session = self.regulation.undock_session(rospy.get_time(), goal.distance)
        self.regulation.start(session)
        finished = self.wait_session(self.servers['undock'], session,
                                     lambda s: UndockFeedback(distance=s.driven))
        outcome = session.result
        result = UndockResult(success=outcome.success, error_code=outcome.error_code, error_msg=outcome.error_msg,
                              distance=outcome.distance)
        self.end_goal(self.servers['undock'], finished, outcome.success, result, outcome.error_msg)

    def execute_teach(self, goal):
        server, result = self.servers['teach'], TeachResult()

        def refuse_teach(code, message):
            refuse(server, result, code, message)
            rospy.logwarn('controller: teach %r refused: %s', goal.dock_id, message)

        if self.busy('teach'):
            return refuse_teach(docks.TEACH_BUSY, 'another goal is running: cancel it first')
        if not docks.ID_PATTERN.match(goal.dock_id or ''):
            return refuse_teach(docks.TEACH_BAD_ID,
                                "dock id %r: use 1-64 letters, digits, '_' or '-'" % goal.dock_id)
        try:
            combiner = self.combiner_values()
            database = self.docks
        except ParameterError as exc:
            return refuse_teach(docks.TEACH_NOT_CALIBRATED, '%s/%s' % (COMBINER_NODE, exc))
        if goal.dock_id in database.ids() and not goal.overwrite:
            return refuse_teach(docks.TEACH_EXISTS, "dock '%s' exists: set overwrite to replace it" % goal.dock_id)
        try:
            right_to_left = database.current_transform()
        except docks.DockError as exc:
            return refuse_teach(docks.TEACH_NOT_CALIBRATED, str(exc))
        teacher = pipeline.make_teacher(self.values, right_to_left, combiner)
        wanted = goal.scans or self.values['teach_scans']
        # Whole groups only (averaging wants every scanner): a scan alone never goes.
        grouping = {'pair_slop': self.values['teach/pair_slop'], 'single_timeout': float('inf')}
        if combiner is not None:
            grouping['scanners'] = combiner['scanners']
            topics = [(s['name'], s['topic']) for s in combiner['scanners']]
        else:
            topics = [(side, 'laser_%s/scan' % side) for side in ('left', 'right')]
        pairing = pipeline.make_pairing(grouping)
        batch = []
        lock = threading.Lock()

        def on_scan(scan, name):
            with lock:
                for r in pairing.add(name, scan, scan.header.stamp.to_sec(), rospy.get_time()):
                    if all(s is not None for s in r.scans):
                        batch.append(r.scans)
                pairing.take_notices()

        with self.lock:
            self.teaching = teacher
        self.say_state('teaching')
        subs = [rospy.Subscriber(topic, LaserScan, on_scan, name, queue_size=10) for name, topic in topics]
        deadline = rospy.get_time() + wanted / 10.0 * 2.0 + 5.0
        try:
            while teacher.scans < wanted and not rospy.is_shutdown():
                if server.is_preempt_requested():
                    result.error_code, result.error_msg = docks.TEACH_CANCELLED, 'cancelled'
                    server.set_preempted(result, 'cancelled')
                    return
                if rospy.get_time() > deadline:
                    return refuse_teach(docks.TEACH_TIMEOUT,
                                        'only %d of %d scan %s came: are %s running?'
                                        % (teacher.scans, wanted, 'groups' if combiner else 'pairs',
                                           ', '.join(t for _, t in topics)))
                with lock:
                    ready, batch[:] = (list(batch), []) if len(batch) >= 10 else ([], batch)
                if ready:
                    teacher.add(*[list(scans) for scans in zip(*ready)])
                    server.publish_feedback(TeachFeedback(scans=teacher.scans))
                rospy.sleep(GOAL_POLL)
            reference, problem = teacher.reference()
            if problem:
                return refuse_teach(*problem)
            odom = getattr(self, 'odom', None)
            goal_map, map_problem = self.robot_on_map(self.values['map_frame'], TF_WAIT)
            try:
                path = database.save(goal.dock_id, reference, right_to_left, teacher.scans,
                                       odom[1] if odom else None, goal.overwrite, goal_map, self.values['map_frame'])
            except docks.DockError as exc:
                return refuse_teach(exc.code, str(exc))
            except (OSError, ValueError) as exc:
                return refuse_teach(docks.TEACH_NOT_CALIBRATED, 'cannot write the dock: %s' % exc)
            result.success, result.reference_file, result.points = True, path, len(reference)
            result.error_msg = "dock '%s' taught: %d points from %d scan pairs" % (goal.dock_id, len(reference),
                                                                                teacher.scans)
            if goal_map is not None:
                result.on_map, result.map_pose = True, Pose2D(*goal_map)
                result.error_msg += ', at (%.3f m, %.3f m, %.1f deg) in %s' % (
                    goal_map[0], goal_map[1], math.degrees(goal_map[2]), self.values['map_frame'])
                rospy.loginfo('controller: %s', result.error_msg)
            else:
                result.error_msg += '; not on the map (%s): a Dock goal cannot navigate to it' % map_problem
                rospy.logwarn('controller: %s', result.error_msg)
            server.set_succeeded(result, result.error_msg)
        finally:
            for sub in subs:
                sub.unregister()
            with self.lock:
                self.teaching = None
            self.say_state('idle')

    def robot_on_map(self, frame, wait):
        """(the robot's pose in `frame` (x [m], y [m], yaw [rad]), None) from TF, waiting up to `wait` [s],
        or (None, why not)."""
        try:
            t = self.tf.lookup_transform(frame, self.values['base_frame'], rospy.Time(0),
                                         rospy.Duration(wait)).transform
        except tf2_ros.TransformException as exc:
            return None, 'no TF %s -> %s: %s' % (frame, self.values['base_frame'], exc)
        return (t.translation.x, t.translation.y, quaternion_yaw(t.rotation)), None

    def on_list_docks(self, _request):
        database = self.docks
        ids = database.ids()
        try:
            transform = database.current_transform()
        except docks.DockError:
            transform = None
        on_map = [database.map_pose(i) for i in ids]
        return ListDocksResponse(dock_ids=ids, taught=[str(database.info(i).get('taught', '')) for i in ids],
                                 stale=[transform is None or database.stale(i, transform) for i in ids],
                                 on_map=[pose is not None for pose, _ in on_map],
                                 map_pose=[Pose2D(*(pose or (0.0, 0.0, 0.0))) for pose, _ in on_map],
                                 map_frame=[frame for _, frame in on_map])

    def on_remove_dock(self, request):
        ok, message = self.docks.remove(request.dock_id)
        return RemoveDockResponse(success=ok, message=message)


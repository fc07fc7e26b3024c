"""aligner: ICP of the reference onto each combined cloud; publishes the Target.

Subscribed topics
  combined_cloud (sensor_msgs/PointCloud2, base_footprint)

Published topics
  target (laser_node/Target)       goal pose in the robot frame and the fit, stamped with the cloud's time;
                                   fitness_score is +inf when the frame is not trusted (lost, or an
                                   implausible jump)
  aligned_reference (sensor_msgs/PointCloud2, base_footprint)  the reference where it was aligned, for rviz
                                   and the docking server's obstacle check (same stamp as the cloud)

Services
  ~set_reference (laser_node/SetReference)  track another reference (a named dock's) from now on

Diagnostics (/diagnostics, laser_node_ros.health): the fit of the last frame, the latency cloud -> Target.
Live tuning (dynamic_reconfigure, cfg/Aligner.cfg): lost_fitness, min_inlier_fraction, checked against
their ranges below (a refused value keeps the old one).

Parameters (laser_node.pipeline.ALIGNER; config/aligner.yaml; ~icp_refine/... is the point-to-point
refinement run after ~icp)
%s
A value outside its range refuses the node at start; an unknown private parameter is warned about.
A cloud that cannot be read (unknown datatype, a field outside the point, a 'scanner' field that is
no integer) gets an untrusted Target and one error line per fault every 10 s.
"""
import concurrent.futures
import os
import threading

import rospy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, geometry, icp, pipeline
from laser_node.aligner import ACQUIRED
from laser_node.msg import Target
from laser_node.srv import SetReference, SetReferenceResponse
from laser_node_ros.common import ParameterError, ThrottledLog, path_value, read_params, run_node
from laser_node_ros.health import AlignerHealth, AlignerTuning

__doc__ %= pipeline.parameter_doc(pipeline.ALIGNER)

# A reference is the dock within 0.8 m seen by two scanners: hundreds of points. Fewer than this is a
# calibration taken without the dock in front, which no alignment can use.
MIN_REFERENCE_POINTS = 50
# The hypothesis search runs beside the 10 Hz tracking: at this niceness it yields the cores to it.
SEARCH_NICENESS = 15


class AlignerNode:
    def __init__(self):
        self.values = read_params(pipeline.ALIGNER)
        reference_file = path_value(self.values, 'reference_file')
        self.aligner = pipeline.make_aligner(self.values, self.read_reference(reference_file))
        self.pub_target = rospy.Publisher('target', Target, queue_size=2)
        self.pub_aligned = rospy.Publisher('aligned_reference', PointCloud2, queue_size=1)
        self.last_status = None
        self.error = ThrottledLog()
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        self.search = None
        self.health, self.tuning = AlignerHealth(self.values), AlignerTuning(self)
        rospy.Subscriber('combined_cloud', PointCloud2, self.on_cloud, queue_size=1, buff_size=2 ** 22)
        rospy.Service('~set_reference', SetReference, self.on_set_reference)
        rospy.loginfo('aligner: reference %s (%d points)', reference_file, len(self.aligner.reference))

    @staticmethod
    def read_reference(reference_file):
        """The reference's points, or ParameterError saying what to do."""
        if not os.path.exists(reference_file):
            raise ParameterError('reference file %s does not exist: take one with the calibration at the goal '
                                 '(roslaunch laser_node calibration.launch reference_file:=%s)'
                                 % (reference_file, reference_file))
        try:
            reference = icp.read_pcd(reference_file)
        except ValueError as exc:
            raise ParameterError('reference file %s is unusable (%s): take a new one with the calibration '
                                 'at the goal (roslaunch laser_node calibration.launch)' % (reference_file, exc))
        if len(reference) < MIN_REFERENCE_POINTS:
            raise ParameterError('reference file %s holds only %d points: take a new one with the robot at '
                                 'the goal in front of the dock' % (reference_file, len(reference)))
        return reference

    def on_set_reference(self, request):
        """Track another reference (a named dock's) from the next cloud on, searching for it afresh."""
        try:
            aligner = pipeline.make_aligner(self.values, self.read_reference(request.reference_file))
        except ParameterError as exc:
            return SetReferenceResponse(success=False, message=str(exc))
        self.aligner = aligner
        self.last_status = None
        rospy.loginfo('aligner: now tracking %s (%d points)', request.reference_file, len(aligner.reference))
        return SetReferenceResponse(success=True, message='tracking %s' % request.reference_file)

    def acquire(self, aligner, live, stamp):
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), SEARCH_NICENESS)  # Linux: per thread
        except (AttributeError, OSError):
            pass
        found = aligner.acquire_at(live, stamp)
        if found is not None and found.good:
            rospy.loginfo('aligner: acquired (fitness %.3g m^2, %.0f %% of the reference seen)',
                          found.fitness_score, 100.0 * found.inlier_fraction)

    def publish_untrusted(self, header):
        # An untrusted Target at once, not silence: the controller stops now, not after its timeout.
        self.pub_target.publish(Target(header=header, fitness_score=float('inf')))

    def on_cloud(self, msg):
        self.health.on_cloud()
        header = Header(stamp=msg.header.stamp, frame_id='base_footprint')
        try:
            live, scanners = cloud.cloud_to_points(msg), cloud.cloud_scanners(msg)
        except ValueError as exc:
            self.error(rospy.logerr, str(exc), 'aligner: unusable combined cloud, its Target untrusted: %s' % exc)
            self.publish_untrusted(header)
            return
        stamp = msg.header.stamp.to_sec()
        aligner = self.aligner   # one reference for the whole frame (set_reference may swap it)
        missing = aligner.missing_scanners(scanners)
        if missing:
            # Untrusted whatever the ICP says: said before it runs, so that the controller
            # stops a tracking ICP sooner (a dead scanner must stop the robot within 0.5 s).
            self.publish_untrusted(header)
        result = aligner.update(live, stamp, scanners, acquire=False)
        if aligner.searching and (self.search is None or self.search.done()):
            # The hypothesis search (27 starts) can take longer than a frame on a busy machine: in a thread, so that
            # every cloud still gets its (untrusted) Target within milliseconds.
            self.search = self.pool.submit(self.acquire, aligner, live, stamp)

        x, y, angle = result.pose
        if not missing:
            self.pub_target.publish(Target(header=header, x=x, y=y, angle=angle,
                                           fitness_score=result.fitness_score if result.good else float('inf')))
        self.health.on_target(stamp, result)
        if result.good:
            self.pub_aligned.publish(cloud.points_to_cloud(
                geometry.transform_points(result.goal_in_robot, aligner.reference), header))
        status = result.status
        if status != self.last_status:
            log = rospy.loginfo if result.good else rospy.logwarn
            log('aligner: %s (fitness %.3g m^2, %.0f %% of the reference seen)', status,
                result.fitness_score, 100.0 * result.inlier_fraction)
            self.last_status = status if status != ACQUIRED else 'tracking'


def main():
    run_node('aligner', AlignerNode)
    rospy.spin()

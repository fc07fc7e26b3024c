"""aligner: ICP of the reference onto each combined cloud; publishes the Target.

Subscribed topics
  combined_cloud (sensor_msgs/PointCloud2, base_footprint)

Published topics
  target (laser_node/Target)       goal pose in the robot frame and the fit, stamped with the cloud's time;
                                   fitness_score is +inf when the frame is not trusted (lost, or an
                                   implausible jump)
  aligned_reference (sensor_msgs/PointCloud2, base_footprint)  the reference where it was aligned, for rviz

Parameters
  ~reference_file (str, ~/.ros/laser_node/reference.pcd)
  ~lost_fitness (m^2, 0.0004)        a fit above this is lost (2 cm RMS): searched for again. Noise
                                     alone (1 cm at 1 m) brings a true fit near 0.0001, the controller's
                                     gate, which stops the robot for such frames without losing the track
  ~min_inlier_fraction (0.6)         share of the reference that must be seen (within ~icp/fitness_max_range)
  ~max_linear_speed (m/s, 0.3), ~max_angular_speed (rad/s, 1.5),
  ~jump_margin_linear (m, 0.03), ~jump_margin_angular (rad, 0.05)  beyond this a result is a jump
  ~require_both_scanners (bool, true)  a cloud whose 'scanner' field shows one scanner only gives an
                                     untrusted Target (the robot stops while a scanner is dead)
  ~reacquire_after (int, 5)          untrusted frames in a row before searching the hypotheses again
  ~hypothesis_x, ~hypothesis_y ([m]), ~hypothesis_yaw ([rad])  the acquisition grid (goal in robot frame)
  ~icp/... (see config/aligner.yaml)  metric, iterations, epsilons, correspondence distances [m],
                                     voxel_size [m], normal_radius [m], fitness_max_range (m, 0.03)
  ~icp_refine/enabled (bool, true), ~icp_refine/...  the point-to-point refinement run after ~icp
Ranges: laser_node.aligner.AlignerParams and laser_node.icp.IcpParams (shares in [0, 1], distances,
speeds and fitness > 0, counts >= 1); a value outside refuses the node at start, an unknown private
parameter is warned about. A cloud that cannot be read (unknown datatype, a field outside the point,
a 'scanner' field that is no integer) gets an untrusted Target and one error line per fault every 10 s.
"""
import concurrent.futures
import os
import threading

import rospy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from laser_node import cloud, geometry, icp
from laser_node.aligner import ACQUIRED, AlignerParams, DockAligner
from laser_node.msg import Target
from laser_node.params import Param, build, table
from laser_node_ros.common import (DEFAULT_REFERENCE_FILE, ParameterError, ThrottledLog, icp_rows, icp_settings,
                                   path_value, read_params, run_node)


# The point-to-point refinement after the point-to-line alignment (config/aligner.yaml icp_refine).
REFINE_DEFAULTS = {'metric': 'point_to_point', 'max_iterations': 30, 'transformation_epsilon': 1e-10,
                   'euclidean_fitness_epsilon': 1e-12, 'max_correspondence_distance': 0.03,
                   'coarse_distances': [], 'voxel_size': 0.01, 'fitness_max_range': 0.03}

PARAMS = ([Param('reference_file', DEFAULT_REFERENCE_FILE, '', 'the dock as seen from the goal (calibration)'),
           Param('icp_refine/enabled', True, '', 'run the point-to-point refinement after ~icp')]
          + table(AlignerParams) + icp_rows('icp/', {'fitness_max_range': 0.03})
          + icp_rows('icp_refine/', REFINE_DEFAULTS))


class AlignerNode:
    def __init__(self):
        values = read_params(PARAMS)
        reference_file = path_value(values, 'reference_file')
        if not os.path.exists(reference_file):
            raise ParameterError('reference file %s does not exist: take one with the calibration at the goal '
                                 '(roslaunch laser_node calibration.launch reference_file:=%s)'
                                 % (reference_file, reference_file))
        try:
            reference = icp.read_pcd(reference_file)
        except ValueError as exc:
            raise ParameterError('reference file %s is unusable (%s): take a new one with the calibration '
                                 'at the goal (roslaunch laser_node calibration.launch)' % (reference_file, exc))
        if len(reference) < 50:
            raise ParameterError('reference file %s holds only %d points: take a new one with the robot at '
                                 'the goal in front of the dock' % (reference_file, len(reference)))
        refine = None
        if values['icp_refine/enabled']:
            refine = icp.IcpAligner(**icp_settings(values, 'icp_refine/'))
        self.aligner = DockAligner(reference, icp.IcpAligner(**icp_settings(values, 'icp/')),
                                   build(AlignerParams, values), refine)
        self.pub_target = rospy.Publisher('target', Target, queue_size=2)
        self.pub_aligned = rospy.Publisher('aligned_reference', PointCloud2, queue_size=1)
        self.last_status = None
        self.error = ThrottledLog()
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        self.search = None
        rospy.Subscriber('combined_cloud', PointCloud2, self.on_cloud, queue_size=1, buff_size=2 ** 22)
        rospy.loginfo('aligner: reference %s (%d points)', reference_file, len(reference))

    def acquire(self, live, stamp):
        try:
            # The search must yield the cores to the 10 Hz loop (Linux: per-thread nice).
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 15)
        except (AttributeError, OSError):
            pass
        found = self.aligner.acquire_at(live, stamp)
        if found is not None and found.good:
            rospy.loginfo('aligner: acquired (fitness %.3g m^2, %.0f %% of the reference seen)',
                          found.fitness_score, 100.0 * found.inlier_fraction)

    def on_cloud(self, msg):
        header = Header(stamp=msg.header.stamp, frame_id='base_footprint')
        try:
            live, scanners = cloud.cloud_to_points(msg), cloud.cloud_scanners(msg)
        except ValueError as exc:
            self.error(rospy.logerr, str(exc), 'aligner: unusable combined cloud, its Target untrusted: %s' % exc)
            # An untrusted Target at once, not silence: the controller stops now, not after its timeout.
            self.pub_target.publish(Target(header=header, fitness_score=float('inf')))
            return
        stamp = msg.header.stamp.to_sec()
        result = self.aligner.update(live, stamp, scanners, acquire=False)
        if self.aligner.searching and (self.search is None or self.search.done()):
            # The hypothesis search (27 starts) takes about 60 ms, more on a busy machine: in a thread, so that every
            # cloud still gets its (untrusted) Target within milliseconds.
            self.search = self.pool.submit(self.acquire, live, stamp)

        x, y, angle = result.pose
        self.pub_target.publish(Target(header=header, x=x, y=y, angle=angle,
                                       fitness_score=result.fitness_score if result.good else float('inf')))
        if result.good:
            self.pub_aligned.publish(cloud.points_to_cloud(
                geometry.transform_points(result.goal_in_robot, self.aligner.reference), header))
        status = result.status
        if status != self.last_status:
            log = rospy.loginfo if result.good else rospy.logwarn
            log('aligner: %s (fitness %.3g m^2, %.0f %% of the reference seen)', status,
                result.fitness_score, 100.0 * result.inlier_fraction)
            self.last_status = status if status != ACQUIRED else 'tracking'


def main():
    run_node('aligner', AlignerNode)
    rospy.spin()

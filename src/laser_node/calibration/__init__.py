"""Extrinsic calibration of the two scanners and the reference scan (thesis 4.1), stage by stage.

The robot stands still at the goal in front of the dock. Each stage is a
module of its own:

  params          CalibrationParams: the laser_calibration node's table
  averaging       beam averaging of still scanners (BeamAverager, ScanPairAverage,
                  ScanSetAverage for N), restarted when the scene changes; Teach averages with it too
  reference       the points near the robot and the reference cloud (base_footprint)
  correspondence  nearest-neighbour search (brute force, by bearing) and free space
  fit             the fine point-to-line Gauss-Newton fit and its covariance
  joint           N scanners: every mounting in base_footprint at once (scipy least_squares,
                  robust loss), one scanner the gauge, the same named checks, the loop closure
  checks          the cycle's judgement: named checks in order, the first failing refuses
  calibrator      Calibrator: a cycle's candidates, winner, rival, evidence and verdict
  result          CycleResult: one judged cycle
  stopping        the default length: when to save, when to refuse; the progress after each cycle
  reporting       the calibration report (YAML dict, operator text), the joint one per scanner

Several poses (~poses > 1). The operator (or a command) turns the robot in
place a few degrees between static batches; each batch is averaged on its
own, and one right -> left transform is fitted to the pairs of every batch at
once. The dock then crosses the two fields of view at different places, so
more of it is seen by both scanners and the weak directions of one pose are
fixed by another. The reference is taken at the first pose (the goal).

Precision is set by the overlap and the range noise: the yaw of N averaged
scan pairs scatters as 1 / sqrt(N), the translation by well under 1 mm
(bench/bench_calibration.py, bench/results_calibration.md).

The names below are the package's interface (the node, pipeline.py, Teach,
the tests and benchmarks import them from here). No ROS.
"""
from laser_node.calibration.averaging import BeamAverager, ScanPairAverage, ScanSetAverage
from laser_node.calibration.calibrator import Calibrator
from laser_node.calibration.checks import RESULT_CHECKS, SCENE_CHECKS, Check
from laser_node.calibration.correspondence import BearingIndex, free_space_violations, nearest, nearest_distances
from laser_node.calibration.fit import FineResult, PoseClouds, fine_alignment
from laser_node.calibration.joint import JointCalibrator, JointCycle, JointFit, joint_alignment
from laser_node.calibration.params import MODES, CalibrationParams
from laser_node.calibration.reference import near_robot, reference_cloud
from laser_node.calibration.reporting import joint_report, report, report_text, write_report
from laser_node.calibration.result import CycleResult
from laser_node.calibration.stopping import (DefaultLength, Progress, at_target, calibrate_to_target, progress,
                                             scans_to_target, stopping_decision, target_sigma)

__all__ = ['BeamAverager', 'ScanPairAverage', 'ScanSetAverage', 'Calibrator', 'RESULT_CHECKS', 'SCENE_CHECKS',
           'Check',
           'BearingIndex', 'free_space_violations', 'nearest', 'nearest_distances', 'FineResult', 'PoseClouds',
           'fine_alignment', 'JointCalibrator', 'JointCycle', 'JointFit', 'joint_alignment', 'CalibrationParams',
           'near_robot', 'reference_cloud', 'report', 'report_text', 'joint_report', 'write_report',
           'CycleResult', 'DefaultLength', 'at_target', 'calibrate_to_target', 'scans_to_target',
           'stopping_decision', 'target_sigma', 'MODES', 'Progress', 'progress']

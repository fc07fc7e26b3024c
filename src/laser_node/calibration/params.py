"""The calibration's parameters: one row of the laser_calibration node's table per field.

Each field carries its default, unit, one-line doc and range (laser_node.params.param_field);
config/calibration.yaml comments every one. No ROS.
"""
import math
from dataclasses import dataclass

from laser_node.combiner import LEFT_TO_BASE
from laser_node.params import param_field


# The modes: the 1-sigma the default length (~cycles 0) averages down to (target_sigma_*) and the one above which
# any cycle is refused as uncertain (max_sigma_*); a parameter set to other than 0 takes the mode's place.
MODES = {
    # What docking needs (bench/results_calibration_need.md): the reference and the live cloud are built with the
    # one transform, so its error cancels at the goal; the robot not as told, the mounting told wrong by up to
    # 10 mm or 2 deg (5 mm and 1 deg together), still docks within the accuracy (mean <= 1 mm, max <= 2 mm,
    # heading <= 0.3 deg); at 5 deg the starts 1 m away fail. The target puts 5 mm / 1 deg at 10 sigma, and
    # 4 sigma at 2 mm / 0.4 deg: a wide margin. At the thesis'
    # dock the second cycle (200 scan pairs, 20 s at 10 Hz) is at it; a dock with weaker geometry averages longer.
    # The limits: 3 sigma at the error measured harmless (5 mm, 1 deg).
    'docking': {'target_sigma_xy': 0.0005, 'target_sigma_yaw': 0.00175,
                'max_sigma_xy': 0.0015, 'max_sigma_yaw': 0.0058},
    # A mounting kept for good (the URDF, other sensors): every saved transform within 2 mm / 0.05 deg and ten
    # calibrations in a row within 1 mm / 0.05 deg. Ten normal draws spread < 4.5 sigma 95 % of the time:
    # 0.0002 rad (0.0115 deg) puts 0.05 deg at 4.4 sigma, 0.2 mm the 1 mm spread at 5 sigma. ~60-100 cycles
    # (10-17 min) at the thesis' dock. The limits: 3 sigma at the never-exceed 3 mm / 0.1 deg (0.0333 deg).
    'survey': {'target_sigma_xy': 0.0002, 'target_sigma_yaw': 0.0002,
               'max_sigma_xy': 0.001, 'max_sigma_yaw': 0.000582},
}


@dataclass
class CalibrationParams:
    """The calibration's settings; the uncertainty targets and limits left at 0 are those of `mode` (MODES)."""
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    initial_yaw: float = param_field(3.92699, 'rad', 'ICP initial guess of the right -> left rotation')
    initial_translation: tuple = param_field((), 'm', '(x, y) of the guess in laser_left; () = mirror of '
                                             'left_to_base', lengths=(0, 2))
    left_to_base: tuple = param_field(LEFT_TO_BASE, 'm, m, rad', 'pose of laser_left in base_footprint')
    reference_radius: float = param_field(0.8, 'm', 'reference keeps points closer than this to the robot centre',
                                          low=0.0, low_open=True)
    self_filter_radius: float = param_field(0.2, 'm', 'points closer than this to the robot centre are the robot '
                                            'itself', low=0.0, below=('reference_radius', 'calibration_radius'))
    calibration_radius: float = param_field(1.5, 'm', 'only points this close to the robot take part in the '
                                            'alignment', low=0.0, low_open=True)
    max_rms: float = param_field(0.01, 'm', 'refuse a cycle whose overlap RMS is above this', low=0.0, low_open=True)
    min_overlap_points: int = param_field(60, '', 'refuse when fewer right points have a left partner', low=1)
    min_dock_points: int = param_field(100, '', 'refuse when a scanner has fewer points within reference_radius',
                                       low=1)
    overlap_distance: float = param_field(0.01, 'm', 'a right point overlaps when a left point is this close',
                                          low=0.0, low_open=True)
    free_space_margin: float = param_field(0.05, 'm', "a point this far in front of the other scanner's return "
                                           'violates free space', low=0.0)
    max_free_space_violations: float = param_field(0.02, 'share', 'share of points allowed to violate free space '
                                                   '(noise, edges)', low=0.0, high=1.0)
    max_cycle_change_xy: float = param_field(0.003, 'm', 'an accepted cycle agrees with the previous one this well',
                                             low=0.0, low_open=True)
    max_cycle_change_yaw: float = param_field(0.007, 'rad', 'an accepted cycle agrees with the previous one this '
                                              'well (0.4 deg)', low=0.0, low_open=True)
    initial_yaw_hypotheses: list = param_field([0.0, -0.35, 0.35, -0.7, 0.7], 'rad', 'tried around initial_yaw '
                                                'on cycle 1', low=-math.pi, high=math.pi)
    scene_change: float = param_field(0.003, 'm', 'a beam whose mean moved more than this (and 3 sigma) has moved',
                                      low=0.0, low_open=True)
    scene_change_share: float = param_field(0.1, 'share', 'share of moved beams that means the robot moved: a new '
                                            'average', low=0.0, low_open=True, high=1.0)
    max_translation_offset: float = param_field(0.1, 'm', 'the right scanner may sit this far from where the guess '
                                                'puts it', low=0.0, low_open=True)
    line_max_gap: float = param_field(0.03, 'm', 'the line model cuts an averaged scan where neighbours are '
                                      'farther apart', low=0.0, low_open=True)
    line_tolerance: float = param_field(0.006, 'm', '... and splits a piece where it bends more than this',
                                        low=0.0, low_open=True)
    line_min_points: int = param_field(8, '', 'pieces with fewer points fix no direction', low=2)
    fine_correspondence_distances: list = param_field([0.04, 0.02, 0.01], 'm', 'fine stage windows, widest first',
                                                       low=0.0, low_open=True)
    fine_max_iterations: int = param_field(30, '', 'Gauss-Newton steps per window at most', low=1)
    max_sigma_xy: float = param_field(0.0, 'm', 'refuse when the 1-sigma along the weakest direction is above '
                                      '(0: the mode\'s)', low=0.0, low_open=True, also=(0.0,))
    max_sigma_yaw: float = param_field(0.0, 'rad', "refuse when the yaw's 1-sigma is above (0: the mode's)",
                                       low=0.0, low_open=True, also=(0.0,))
    ambiguity_offset_xy: float = param_field(0.015, 'm', 'the winner is also refined from starts this far off ...',
                                             low=0.0)
    ambiguity_offset_yaw: float = param_field(0.01, 'rad', '... and this far turned', low=0.0)
    ambiguity_cost_ratio: float = param_field(1.25, '', 'a different minimum whose cost is within this factor: '
                                              'ambiguous', low=1.0)
    ambiguity_distance: float = param_field(0.001, 'm', 'minima closer than this (and 3 sigma) are the same one',
                                            low=0.0, low_open=True)
    target_sigma_xy: float = param_field(0.0, 'm', 'the default length averages until the 1-sigma along the '
                                         'weakest direction is below this ... (0: the mode\'s)', low=0.0, low_open=True,
                                         also=(0.0,))
    target_sigma_yaw: float = param_field(0.0, 'rad', "... and the yaw's below this (0: the mode's)", low=0.0,
                                          low_open=True, also=(0.0,))
    target_patience: int = param_field(3, '', 'cycles at the target 1-sigma still refused (ambiguous, free space, '
                                       '...) that end the default length: more scans do not change the scene',
                                       low=1)
    noise_correlation_lags: int = param_field(8, 'beams', 'neighbouring beams over which the residuals\' '
                                              'correlation is counted in the covariance (0: none)', low=0)
    mode: str = param_field('docking', '', 'the targets and limits of the 1-sigma (MODES): docking (what docking '
                            'needs, seconds) or survey (a mounting kept for good, minutes)', choices=tuple(MODES))
    poses: int = param_field(1, '', 'static poses fitted together (1: the thesis\' single pose)', low=1)
    min_pose_scans: int = param_field(50, '', 'a pose averaged over fewer scans is dropped when the robot moves',
                                      low=1)

    def __post_init__(self):
        for name, value in MODES[self.mode].items():
            if getattr(self, name) == 0.0:
                setattr(self, name, value)

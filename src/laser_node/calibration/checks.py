"""The judgement of a calibration cycle: named checks, evaluated in order, the first that fails refuses.

Each Check has a name, a test that is true when the cycle fails it, and the
refusal it gives then (what is wrong and what to do). SCENE_CHECKS judge the
averaged scans before any alignment (is the dock in view at all?);
RESULT_CHECKS judge the winning alignment: the dock in both views, the
physics (the right scanner near its measured mounting, free space), the
overlap, ambiguity (another minimum that fits about as well), the
uncertainty (1-sigma limits) and the agreement with the previous cycle. The
order is the order of what to fix first: a wrong alignment is refused as
wrong before it is called uncertain.

The evidence a check reads is measured once by the Calibrator
(SceneEvidence, ResultEvidence); a check only compares. With N scanners the
same checks run per scanner (dock in view, mounting) or per overlapping pair
(free space, overlap, agreement). No ROS.
"""
import math
from collections import namedtuple
from dataclasses import dataclass
from typing import Optional

from laser_node import geometry

# name: what is checked; fails(evidence) -> True when the cycle is refused; refusal(evidence) -> why.
Check = namedtuple('Check', 'name fails refusal')

# What an operator can do about a scene that constrains the mounting too little.
WEAK_SCENE_ADVICE = ('turn the robot in place a few degrees between batches (~poses > 1), add a feature '
                     'with an edge across that direction (a batten), or calibrate longer (~cycles)')


@dataclass
class SceneEvidence:
    """What the averaged scans show before any alignment."""
    params: object          # CalibrationParams
    left_dock: int          # laser_left's points within reference_radius of the robot (not the robot itself)
    right_points: int       # laser_right's valid averaged points
    left_name: str = 'laser_left'    # the scanner held at its measured mounting (the joint solve's gauge)
    right_name: str = 'laser_right'  # the scanner whose points are counted


@dataclass
class ResultEvidence:
    """What a cycle measured of its winning alignment."""
    params: object          # CalibrationParams
    best: object            # the winning FineResult
    rival: Optional[object]  # a different minimum fitting about as well (FineResult), or None
    right_dock: int         # laser_right's points within reference_radius of the robot, once aligned
    offset: float           # [m] laser_right from where the initial guess puts it
    violations: float       # share of points in the other scanner's free space (the worst pose, both ways)
    overlap_points: int     # right points with a left point within overlap_distance
    rms: float              # [m] RMS distance of those overlapping points
    weak_sigma: float       # [m] 1-sigma of the least constrained translation
    weak_deg: float         # [deg] its direction in base_footprint (0 = forward)
    change_xy: Optional[float]   # [m] from the previous cycle's result (None: no previous cycle)
    change_yaw: Optional[float]  # [rad]
    name: str = 'laser_right'    # the scanner whose mounting is judged
    told: Optional[str] = None   # where its measured mounting was given, when not ~initial_translation
    violation_pair: Optional[tuple] = None  # (whose points, whose free space) of the worst share, N scanners


def first_refusal(checks, evidence):
    """(name of the first check that fails, its refusal), or (None, 'ok') when every check passes."""
    for check in checks:
        if check.fails(evidence):
            return check.name, check.refusal(evidence)
    return None, 'ok'


def _left_sees_dock(e):
    p = e.params
    return ('%s sees %d points within %.2f m of the robot (need %d): is the robot standing in front of '
            'the dock?' % (e.left_name, e.left_dock, p.reference_radius, p.min_dock_points))


SCENE_CHECKS = (
    Check('left_sees_dock', lambda e: e.left_dock < e.params.min_dock_points, _left_sees_dock),
    Check('right_has_points', lambda e: e.right_points < e.params.min_dock_points,
          lambda e: '%s has %d valid points (need %d)' % (e.right_name, e.right_points, e.params.min_dock_points)),
)


def _right_sees_dock(e):
    p = e.params
    if e.told is not None:
        return ('%s sees %d points within %.2f m of the robot (need %d): too little of the surroundings is in its '
                'view (blocked?)' % (e.name, e.right_dock, p.reference_radius, p.min_dock_points))
    return ('%s sees %d points within %.2f m of the robot (need %d): the dock must be in view of both '
            'scanners' % (e.name, e.right_dock, p.reference_radius, p.min_dock_points))


def _mounting(e):
    p = e.params
    if e.told is not None:
        return ('the alignment puts %s %.0f mm from where its measured mounting puts it (limit %.0f mm): it is '
                'wrong, the scene leaves it free (turn the robot in place between batches, ~poses > 1), or %s '
                'is wrong'
                % (e.name, e.offset * 1e3, p.max_translation_offset * 1e3, e.told))
    return ('the alignment puts %s %.0f mm from where the mounting puts it (limit %.0f mm): it is wrong, '
            'or ~initial_translation / ~left_to_base are %s'
            % (e.name, e.offset * 1e3, p.max_translation_offset * 1e3,
               'wrong' if len(p.initial_translation) == 2 else 'not mirror images (set ~initial_translation)'))


def _free_space(e):
    if e.violation_pair is not None:
        return ('%.0f %% of the points of %s lie where %s sees empty space: the alignment of the two is wrong '
                '(started too far from the true mounting? check their mountings in ~scanners)'
                % ((100.0 * e.violations,) + tuple(e.violation_pair)))
    return ('%.0f %% of the points lie where the other scanner sees empty space: the alignment is wrong (started '
            'too far from the true mounting? check ~initial_yaw and ~left_to_base)' % (100.0 * e.violations))


def _overlap(e):
    p = e.params
    if e.told is not None:
        return ('only %d point-to-line pairs of %s with the other scanners lie within %.0f mm (need %d): it does not '
                'see enough of what its neighbours see (its view blocked?)'
                % (e.overlap_points, e.name, p.overlap_distance * 1e3, p.min_overlap_points))
    return ('only %d right points overlap the left cloud within %.0f mm (need %d): the scanners do not see the '
            'same part of the dock' % (e.overlap_points, p.overlap_distance * 1e3, p.min_overlap_points))


def _ambiguous(e):
    dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(e.best.right_to_left) @ e.rival.right_to_left)
    return ('ambiguous: another alignment %.1f mm / %.3f deg away fits almost as well (cost ratio %.2f, limit '
            '~ambiguity_cost_ratio %.2f): the scene does not pin the mounting down; '
            % (math.hypot(dx, dy) * 1e3, math.degrees(abs(dyaw)), e.rival.cost / e.best.cost,
               e.params.ambiguity_cost_ratio)) + WEAK_SCENE_ADVICE


def _uncertain_translation(e):
    return ('uncertain: the translation along %.0f deg in base_footprint (0 = forward) has a 1-sigma of %.2f mm '
            '(limit ~max_sigma_xy %.2f mm): the scene constrains that direction too little; '
            % (e.weak_deg, e.weak_sigma * 1e3, e.params.max_sigma_xy * 1e3)) + WEAK_SCENE_ADVICE


def _uncertain_yaw(e):
    return ('uncertain: the yaw has a 1-sigma of %.4f deg (limit ~max_sigma_yaw %.4f deg): the overlap of the '
            'two scanners is too small for this noise; '
            % (math.degrees(e.best.sigma[2]), math.degrees(e.params.max_sigma_yaw))) + WEAK_SCENE_ADVICE


def _not_settled(e):
    p = e.params
    return ('not settled: moved %.2f mm / %.3f deg since the last cycle (limits %.1f mm / %.2f deg)'
            % (e.change_xy * 1e3, math.degrees(e.change_yaw), p.max_cycle_change_xy * 1e3,
               math.degrees(p.max_cycle_change_yaw)))


RESULT_CHECKS = (
    Check('right_sees_dock', lambda e: e.right_dock < e.params.min_dock_points, _right_sees_dock),
    Check('near_mounting', lambda e: e.offset > e.params.max_translation_offset, _mounting),
    Check('free_space', lambda e: e.violations > e.params.max_free_space_violations, _free_space),
    Check('overlap', lambda e: e.overlap_points < e.params.min_overlap_points, _overlap),
    Check('overlap_rms', lambda e: e.rms > e.params.max_rms,
          lambda e: 'overlap RMS %.1f mm is above ~max_rms %.1f mm' % (e.rms * 1e3, e.params.max_rms * 1e3)),
    Check('unambiguous', lambda e: e.rival is not None, _ambiguous),
    Check('certain_translation', lambda e: e.weak_sigma > e.params.max_sigma_xy, _uncertain_translation),
    Check('certain_yaw', lambda e: e.best.sigma[2] > e.params.max_sigma_yaw, _uncertain_yaw),
    Check('second_cycle', lambda e: e.change_xy is None,
          lambda e: 'first cycle: waiting for a second one that agrees'),
    Check('settled', lambda e: (e.change_xy > e.params.max_cycle_change_xy
                                or e.change_yaw > e.params.max_cycle_change_yaw), _not_settled),
)

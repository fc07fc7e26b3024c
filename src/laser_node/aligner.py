"""The aligner (thesis 4.3): where is the goal, seen from the robot?

The reference is the dock as seen from the goal, in the goal's
base_footprint. ICP of the reference (source) onto the live cloud (target)
gives the 4x4 that maps goal-frame points into the robot frame now: the goal's
pose in the robot frame, which is the Target (laser_node.icp says how the
binding computes it the cheap way round).

Tracking is warm-started from the last frame. On the first frame, and when the
fit is lost, a set of hypotheses spread over the region the dock can be in is
tried and the best kept (acquisition). A result that moved more since the last
good one than the robot can move in that time is not trusted.
"""
import math
import threading
from dataclasses import dataclass

import numpy as np

from laser_node import geometry
from laser_node.params import param_field

TRACKING, ACQUIRED, JUMPED, LOST, ONE_SCANNER, SCANNER_MISSING, SEARCHING = (
    'tracking', 'acquired', 'jumped', 'lost', 'one scanner only', 'scanner missing', 'searching')


@dataclass
class AlignerParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    lost_fitness: float = param_field(0.0004, 'm^2', 'a fit above this is lost (2 cm RMS); the controller '
                                      'gates motion on its own, stricter fitness_threshold', low=0.0, low_open=True)
    min_inlier_fraction: float = param_field(0.6, 'share', 'share of reference points with a live point within '
                                             "the ICP's fitness_max_range", low=0.0, high=1.0)
    max_linear_speed: float = param_field(0.3, 'm/s', 'the most the robot moves; faster apparent motion is a jump',
                                          low=0.0, low_open=True)
    max_angular_speed: float = param_field(1.5, 'rad/s', 'the most the robot turns', low=0.0, low_open=True)
    jump_margin_linear: float = param_field(0.03, 'm', 'allowed on top of speed x time', low=0.0)
    jump_margin_angular: float = param_field(0.05, 'rad', 'allowed on top of speed x time', low=0.0)
    reacquire_after: int = param_field(5, '', 'untrusted frames in a row before searching again', low=1)
    require_both_scanners: bool = param_field(True, '', 'a cloud from fewer than ~min_scanners scanners (one only, '
                                              'by default) is tracked but not trusted')
    min_scanners: int = param_field(2, '', "with ~require_both_scanners: scanners a trusted cloud holds (its "
                                    "'scanner' field); the industrial robot's 4: every scanner of the list",
                                    low=1)
    hypothesis_x: list = param_field([0.0, 0.6, 1.2], 'm', 'goal positions tried, robot frame')
    hypothesis_y: list = param_field([-0.6, 0.0, 0.6], 'm', 'goal positions tried, robot frame')
    hypothesis_yaw: list = param_field([-0.5, 0.0, 0.5], 'rad', 'goal headings tried',
                                        low=-math.pi, high=math.pi)
    refine_best: int = param_field(5, '', 'best-fitting hypotheses refined to pick the winner', low=1)


@dataclass
class Alignment:
    goal_in_robot: np.ndarray   # 4x4: goal frame -> robot frame
    fitness_score: float        # [m^2]
    rms: float                  # [m]
    inlier_fraction: float
    good: bool
    status: str                 # tracking, acquired, jumped or lost
    iterations: int = 0
    reason: str = ''            # why it is not good, when it is not

    @property
    def pose(self):
        """(x [m], y [m], angle [rad]) of the goal in the robot frame: the Target."""
        return geometry.matrix_to_se2(self.goal_in_robot)


class DockAligner:
    """Tracks the reference in a stream of live clouds.

    `icp` is a laser_node.icp.IcpAligner (point-to-line: a wide basin);
    `refine_icp`, optional, the refinement (~icp_refine): a point-to-point
    one run from its result. Line normals are biased where the dock bends
    (its corner and battens), and the corner's bisector is the docking axis:
    point-to-line alone ends 1-2 mm short along it; point-to-point from a
    start that close is unbiased. Both hold the
    reference (set_reference: search tree and normals built once).
    """

    def __init__(self, reference, icp, params=None, refine_icp=None):
        self.params = params or AlignerParams()
        self.reference = np.asarray(reference, dtype=float)[:, :2]
        self.icp = icp
        self.icp.set_reference(self.reference)
        self.refine_icp = refine_icp
        if refine_icp is not None:
            refine_icp.set_reference(self.reference)
        self._lock = threading.Lock()  # update() and a search in another thread
        self.last = None            # last good Alignment
        self.last_time = None       # [s] stamp of its cloud
        self.untrusted = 0

    def _alignment(self, result, live, status):
        # The binding's fitness is PCL's getFitnessScore(max_range) from the
        # reference's side: hidden parts of the dock do not count as a bad
        # fit, and inlier_fraction says how much of it is seen.
        good = (result.fitness_score <= self.params.lost_fitness
                and result.inlier_fraction >= self.params.min_inlier_fraction)
        reason = '' if good else (
            'fitness %.2g m^2 above ~lost_fitness' % result.fitness_score
            if not result.fitness_score <= self.params.lost_fitness else
            'only %.0f %% of the reference seen' % (100.0 * result.inlier_fraction))
        return Alignment(result.transform, float(result.fitness_score), float(result.rms),
                         float(result.inlier_fraction), good, status if good else LOST, int(result.iterations),
                         reason)

    def acquire(self, live):
        """Best alignment over the hypothesis grid (no prior needed)."""
        p = self.params
        results = []
        for yaw in p.hypothesis_yaw:
            for x in p.hypothesis_x:
                for y in p.hypothesis_y:
                    try:
                        r = self.icp.align_reference_onto(live, geometry.se2_to_matrix(x, y, yaw))
                    except ValueError:
                        continue
                    if math.isfinite(r.fitness_score):
                        results.append(r)
        if not results:
            return None
        results.sort(key=lambda r: r.fitness_score)
        candidates = [self._acquired(r, live) for r in results[:p.refine_best]]
        return max(candidates, key=lambda a: (a.good, a.inlier_fraction, -a.fitness_score))

    @property
    def searching(self):
        """True while there is no track: the next good result must come from acquire()."""
        return self.last is None

    def acquire_at(self, live, stamp):
        """Search the hypotheses on a cloud taken at `stamp`; start tracking from the best if good.

        A caller that must not block (the node at 10 Hz) runs this in a thread
        while update(..., acquire=False) answers 'searching'; the ICP releases
        the GIL, so the search uses the other core.
        """
        found = self.acquire(np.asarray(live, dtype=float))
        with self._lock:
            if found is not None and found.good and self.last is None:
                self._accept(found, stamp)
        return found

    def update(self, live, stamp, scanners=None, acquire=True):
        """Alignment for a live cloud ((N,2) or (N,3), base_footprint) taken at `stamp` [s].

        `scanners`, optional: the set of scanners whose points the cloud holds.
        The reference was taken with all of them; fewer may still fit (from
        afar one sees most of the dock), but a dead scanner is a fault: a
        cloud of fewer than ~min_scanners is tracked, and the result is not
        trusted (missing_scanners). With `acquire` False a cloud
        that finds no track is answered at once as lost (status 'searching')
        and the search is left to acquire_at().
        """
        with self._lock:
            if self.last is None and not acquire:
                return self._lose('searching', SEARCHING)
            result = self._update(live, stamp)
        if self.missing_scanners(scanners) and result.good:
            result.good = False
            if len(scanners) < 2:
                result.status, result.reason = ONE_SCANNER, 'the cloud holds one scanner only'
            else:
                result.status, result.reason = SCANNER_MISSING, 'the cloud holds %d of the %d scanners' % (
                    len(scanners), self.params.min_scanners)
        return result

    def missing_scanners(self, scanners):
        """True when a cloud of `scanners` (a set, or None: not known) is not to be trusted whatever it fits.

        Every scanner of the list, not a share of the reference seen: the
        reference is the surroundings all of them saw at Teach, the obstacle
        check looks through each, and a safety scanner that went silent is a
        fault to stop on, whichever side the dock is on; ~min_inlier_fraction
        already judges how much of the reference a cloud covers.
        """
        p = self.params
        return p.require_both_scanners and scanners is not None and len(scanners) < p.min_scanners

    def _update(self, live, stamp):
        live = np.asarray(live, dtype=float)
        if len(live) < 10:
            return self._lose('live cloud has %d points' % len(live))
        if self.last is None:
            found = self.acquire(live)
            if found is None or not found.good:
                return found or self._lose('no hypothesis aligned')
            return self._accept(found, stamp)
        try:
            result = self._refine(self.icp.align_reference_onto(live, self.last.goal_in_robot, warm_start=True),
                                  live)
        except ValueError:
            return self._untrusted(None, live, stamp)
        tracked = self._alignment(result, live, TRACKING)
        if not tracked.good:
            return self._untrusted(tracked, live, stamp)
        if not self.plausible(tracked, stamp):
            tracked.good, tracked.status = False, JUMPED
            tracked.reason = 'moved farther than the robot can since the last good frame'
            return self._untrusted(tracked, live, stamp)
        return self._accept(tracked, stamp)

    def plausible(self, alignment, stamp):
        p = self.params
        dt = max(0.0, stamp - self.last_time)
        dx, dy, dyaw = geometry.matrix_to_se2(geometry.invert(self.last.goal_in_robot) @ alignment.goal_in_robot)
        return (math.hypot(dx, dy) <= p.jump_margin_linear + p.max_linear_speed * dt
                and abs(dyaw) <= p.jump_margin_angular + p.max_angular_speed * dt)

    def _accept(self, alignment, stamp):
        self.last, self.last_time, self.untrusted = alignment, stamp, 0
        return alignment

    def _untrusted(self, alignment, live, stamp):
        self.untrusted += 1
        if self.untrusted >= self.params.reacquire_after:
            # Lost for a while. Most often the dock is still near the last
            # pose (a few noisy frames): the wide-basin stages from there cost
            # one alignment; only if that fails is the whole grid searched.
            found = None
            if self.last is not None:
                try:
                    found = self._acquired(self.icp.align_reference_onto(live, self.last.goal_in_robot), live)
                except ValueError:
                    # The same cloud that the tracking ICP refused: nothing to re-find it from.
                    found = None
            if found is not None and found.good:
                return self._accept(found, stamp)
            self.last = None  # the next frames search the whole grid
        return alignment or self._lose('alignment failed')

    def _refine(self, result, live):
        # "refine" means this one thing here: the point-to-point refinement stage
        # (~icp_refine), from the point-to-line result. ~refine_best is how many
        # hypotheses get it.
        if self.refine_icp is None:
            return result
        return self.refine_icp.align_reference_onto(live, result.transform, warm_start=True)

    def _acquired(self, result, live):
        """A found (not tracked) result: refined, judged, status 'acquired'."""
        return self._alignment(self._refine(result, live), live, ACQUIRED)

    def _lose(self, reason, status=None):
        return Alignment(np.eye(4), math.inf, math.inf, 0.0, False, status or LOST, reason=reason)

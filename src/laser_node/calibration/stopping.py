"""The stopping rule (the default length, ~cycles 0): average until the result is precise enough.

A fixed count of cycles saves whatever its last accepted cycle says, and
after a short average the 1-sigma may be a large part of what the use
allows: it would then be luck. stopping_decision instead goes on averaging
until an accepted cycle's 1-sigma is at the target of ~mode
(laser_node.calibration.params.MODES: docking, what docking needs, seconds
at the thesis' dock; survey, a mounting kept for good, 0.2 mm / 0.0115 deg,
minutes) or ~target_sigma_xy / ~target_sigma_yaw, and refuses, saying why,
when the 1-sigma's 1/sqrt(time) outlook cannot get there within
~max_cycles, at ~max_cycles, or when cycles at the target stay refused (an
ambiguous scene does not average away). DefaultLength runs it offline, the
node from its callbacks. progress() says after every cycle where the
1-sigma stands against the target and the time the outlook leaves.

The rule reads only each cycle's verdict, 1-sigma and weakest direction, so
it serves any number of scanners unchanged. No ROS.
"""
import math
from dataclasses import dataclass


def target_sigma(params):
    """(xy [m], yaw [rad]) 1-sigma the default length averages down to (never above the refusal limits)."""
    return min(params.target_sigma_xy, params.max_sigma_xy), min(params.target_sigma_yaw, params.max_sigma_yaw)


def at_target(result, params):
    """True when a cycle's 1-sigma (weakest translation and yaw) is at the default length's target."""
    if result.covariance is None or result.weak_direction is None:
        return False
    xy, yaw = target_sigma(params)
    return result.weak_direction[0] <= xy and result.sigma[2] <= yaw


def scans_to_target(result, params):
    """[scan pairs] the average would need for its 1-sigma to reach the target, or inf.

    The scene is static and the noise averages away, so the 1-sigma falls as
    1 / sqrt(scans averaged): the ratio squared of each 1-sigma to its target,
    times the scans so far. Optimistic when something does not average away
    (the covariance's model-error term then holds it up): it is used only to
    give up early on a target plainly out of reach.
    """
    if result.covariance is None or result.weak_direction is None or not result.scans:
        return math.inf
    xy, yaw = target_sigma(params)
    ratio = max((result.weak_direction[0] / xy) ** 2, (result.sigma[2] / yaw) ** 2)
    return result.scans * ratio if math.isfinite(ratio) else math.inf


# The outlook needs a few cycles: the 1-sigma of the first ones scatters.
OUTLOOK_CYCLES = 3
# Give up early only when the outlook is this far beyond the limit (it is a forecast).
OUTLOOK_MARGIN = 1.5


def stopping_decision(history, cycles_run, max_cycles, scans_per_cycle, params):
    """The default length after a cycle: ('save' | 'refuse' | 'continue', reason).

    Calibrate until the uncertainty is good enough: save the first accepted
    cycle whose 1-sigma is at the target (target_sigma: ~mode's, or
    ~target_sigma_xy, ~target_sigma_yaw); refuse after `max_cycles`, or as soon as the 1-sigma's
    1/sqrt(time) outlook cannot reach the target within them, or when
    ~target_patience cycles at the target were all refused (ambiguous,
    free space, ...: more scans do not change the scene). `history`: the
    Calibrator's CycleResults, the last one just run; `cycles_run`: cycles of
    scans averaged so far (the node runs Calibrator.cycle on each).
    """
    p = params
    result = history[-1]
    run = cycles_run
    xy, yaw = target_sigma(p)
    if result.accepted and at_target(result, p):
        return 'save', 'ok'
    advice = ('turn the robot in place a few degrees between batches (~poses > 1), add a feature with an '
              'edge across the weak direction (a batten), or allow more time (~max_cycles)')

    def short_of_target(r):
        sx = r.weak_direction[0] if r.weak_direction else math.inf
        return ('1-sigma %.2f mm (weakest translation) / %.4f deg (yaw) against the target %.2f mm / %.4f deg'
                % (sx * 1e3, math.degrees(r.sigma[2]), xy * 1e3, math.degrees(yaw)))

    stuck = history[-p.target_patience:]
    if len(stuck) == p.target_patience and all(
            not c.accepted and at_target(c, p) and not c.reason.startswith(('not settled', 'first cycle'))
            for c in stuck):
        return 'refuse', ('%d cycles at the target 1-sigma were refused: %s' % (len(stuck), result.reason))
    if run >= max_cycles:
        if result.accepted or result.reason.startswith('uncertain'):
            why = 'the target precision was not reached: ' + short_of_target(result) + '; ' + advice
        else:
            why = result.reason
        return 'refuse', 'after %d cycles (%d scan pairs): %s' % (run, result.scans, why)
    needed = scans_to_target(result, p)
    if run >= OUTLOOK_CYCLES and math.isfinite(needed):
        cycles_needed = run + (needed - result.scans) / float(scans_per_cycle)
        if cycles_needed > OUTLOOK_MARGIN * max_cycles:
            return 'refuse', ('out of reach: the %s after %d scan pairs falls as 1/sqrt(time) and would reach the '
                              'target only after ~%.0f cycles, beyond ~max_cycles %d: the scanners are noisier '
                              'or overlap less than the target allows; %s'
                              % (short_of_target(result), result.scans, cycles_needed, max_cycles, advice))
    return 'continue', ''


@dataclass
class Progress:
    """Where a calibration stands after a cycle (the node's log line and ~progress topic)."""
    mode: str
    state: str              # 'averaging' (goes on), 'saved', 'refused'
    cycle: int              # cycles run
    scans: int              # scan pairs averaged at the current pose
    sigma_xy: float         # [m] the cycle's 1-sigma along the weakest translation (NaN: not measured)
    sigma_yaw: float        # [rad] (NaN: not measured)
    target_xy: float        # [m]
    target_yaw: float       # [rad]
    seconds_elapsed: float  # [s]
    seconds_left: float     # [s] forecast (NaN: unknown), 0 once done

    def describe(self):
        """One log line: cycle, 1-sigma against the target, the time left, mode."""
        def sigma(value, scale, digits):
            return ('%.*f' % (digits, value * scale)) if math.isfinite(value) else '?'
        left = ('done' if self.state != 'averaging' else
                ('~%.0f s left' % self.seconds_left) if math.isfinite(self.seconds_left) else 'time left unknown')
        return ('cycle %d (%d scan pairs): 1-sigma %s mm / %s deg against the target %.2f mm / %.4f deg; %s after '
                '%.0f s (%s mode, %s)' % (self.cycle, self.scans, sigma(self.sigma_xy, 1e3, 2),
                                          sigma(self.sigma_yaw, math.degrees(1.0), 4), self.target_xy * 1e3,
                                          math.degrees(self.target_yaw), left, self.seconds_elapsed, self.mode,
                                          self.state))


def progress(result, cycles_run, scans_per_cycle, seconds_elapsed, params, decision='continue', cycles=0):
    """Progress after the cycle `result` (the Calibrator's last CycleResult), `cycles_run` cycles in
    `seconds_elapsed` [s].

    `decision`: stopping_decision's ('save', 'refuse', 'continue'); `cycles`: a fixed count (~cycles), 0 for
    the default length. Time left: at the default length the cycles the 1-sigma's 1/sqrt(time) outlook still
    needs (scans_to_target; at least one, since the run goes on), at the cycles' pace so far; with a fixed
    count, the cycles left. Unknown (NaN) while the last cycle measured no 1-sigma.
    """
    xy, yaw = target_sigma(params)
    measured = result.covariance is not None and result.weak_direction is not None
    sigma_xy = float(result.weak_direction[0]) if measured else math.nan
    sigma_yaw = float(result.sigma[2]) if measured else math.nan
    state = {'save': 'saved', 'refuse': 'refused'}.get(decision, 'averaging')
    per_cycle = seconds_elapsed / cycles_run if cycles_run else math.nan
    if state != 'averaging':
        left = 0.0
    elif cycles:
        left = max(cycles - cycles_run, 0) * per_cycle
    else:
        needed = scans_to_target(result, params) if measured else math.inf
        more = (needed - result.scans) / float(scans_per_cycle) if math.isfinite(needed) else math.nan
        left = max(more, 1.0) * per_cycle if math.isfinite(more) else math.nan
    return Progress(params.mode, state, int(cycles_run), int(result.scans), sigma_xy, sigma_yaw, float(xy),
                    float(yaw), float(seconds_elapsed), float(left))


class DefaultLength:
    """The default length offline (the simulator, a recording), one cycle of scans at a time.

    The node does the same from its callbacks: Calibrator.cycle on every
    cycle, then stopping_decision. `skip_forecast` (benchmarks):
    Calibrator.cycle is not run on the cycles before the first outlook
    (OUTLOOK_CYCLES) nor on those the outlook puts above the target: they
    are refused as uncertain and the default length goes on either way. Only
    the last judged cycle is then the node's "previous cycle".
    """

    def __init__(self, calibrator, max_cycles, scans_per_cycle, skip_forecast=False):
        self.calibrator, self.max_cycles, self.scans_per_cycle = calibrator, max_cycles, scans_per_cycle
        self.skip_forecast = skip_forecast
        self.judge_at = OUTLOOK_CYCLES if skip_forecast else 1
        self.number = 0
        self.outcome = None   # (decision, reason, cycles run, saved CycleResult or None) once decided

    def add(self, *batches):
        """Feed one cycle's scans, a batch per scanner (left, right; a joint calibration's in its ~scanners
        order); returns self.outcome (None while the calibration goes on)."""
        if self.outcome is not None:
            return self.outcome
        self.number += 1
        calibrator, number = self.calibrator, self.number
        calibrator.add_scans(*batches)
        if number < self.judge_at and number < self.max_cycles:
            return None
        calibrator.cycle()
        decision, reason = stopping_decision(calibrator.history, number, self.max_cycles, self.scans_per_cycle,
                                             calibrator.params)
        if decision != 'continue':
            self.outcome = (decision, reason, number, calibrator.history[-1] if decision == 'save' else None)
            return self.outcome
        needed = scans_to_target(calibrator.history[-1], calibrator.params)
        self.judge_at = number + 1
        if self.skip_forecast and math.isfinite(needed):
            ahead = (needed - calibrator.history[-1].scans) / float(self.scans_per_cycle)
            self.judge_at = min(self.max_cycles, max(number + 1, number + int(math.ceil(ahead)) - 1))
        return None


def calibrate_to_target(calibrator, next_batch, max_cycles, scans_per_cycle, skip_forecast=False):
    """DefaultLength fed by `next_batch(cycle)` -> (left scans, right scans) of cycle 1, 2, ...

    Returns (decision, reason, cycles run, saved CycleResult or None).
    """
    run = DefaultLength(calibrator, max_cycles, scans_per_cycle, skip_forecast)
    for number in range(1, max_cycles + 1):
        outcome = run.add(*next_batch(number))
        if outcome is not None:
            return outcome
    return 'refuse', 'no cycle ran', max_cycles, None


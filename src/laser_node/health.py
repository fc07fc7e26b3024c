"""The pipeline's health in words a person acts on: OK / WARN / ERROR from numbers. No ROS.

The nodes publish these on /diagnostics (laser_node_ros.health, through
diagnostic_updater); here is only what the numbers mean:

scanner     each scanner's rate over the last `rate_window` against the
            expected one, and how long it has been silent: ERROR past
            `scan_timeout` (the robot stops then: the aligner trusts no cloud
            from one scanner), WARN when slow or stamped late.
pairing     how far apart in time the two scans of the last pair were,
            against the combiner's pair_slop: the combined cloud is skewed by
            the robot's motion in between.
fit         the aligner's last frame: OK when trusted and under the
            controller's gate (`fitness_warn`), WARN when tracked but above
            it, lost or untrusted (with the aligner's status word and why),
            ERROR when no cloud comes.
latency     from a cloud's stamp to its Target's publication, and the
            aligner's own processing time: ERROR past the controller's
            stale_timeout (`latency_error`), where every Target comes too old.
docking     the controller's state and detail: ERROR on failed, WARN while
            waiting, backing off, or lost (no trusted Target while a goal runs).

Each check returns a Status (level, message, values); levels are
diagnostic_msgs/DiagnosticStatus's bytes. Times are floats in seconds of one
clock (the node's ROS time); processing times are wall seconds.
"""
import math
from collections import deque
from dataclasses import dataclass, field

from laser_node.params import param_field

OK, WARN, ERROR = 0, 1, 2   # diagnostic_msgs/DiagnosticStatus.OK, WARN, ERROR


@dataclass
class Status:
    level: int
    message: str
    values: dict = field(default_factory=dict)   # name -> text, shown beside the message (rqt_robot_monitor)


# ---------------------------------------------------------------- parameters (rows of the nodes' tables)
_PERIOD_DOC = "how often /diagnostics is published (diagnostic_updater's own parameter)"
_WINDOW_DOC = 'rates and latencies are measured over this much of the recent past'


@dataclass
class ScanHealthParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    diagnostic_period: float = param_field(1.0, 's', _PERIOD_DOC, low=0.0, low_open=True)
    rate_window: float = param_field(2.0, 's', _WINDOW_DOC, low=0.0, low_open=True)
    expected_scan_rate: float = param_field(10.0, 'Hz', "each scanner's rate (the URG-04LX's)", low=0.0,
                                            low_open=True)
    slow_scan_rate: float = param_field(8.0, 'Hz', 'a scanner slower than this is WARN', low=0.0, low_open=True,
                                        below='expected_scan_rate')
    scan_timeout: float = param_field(1.0, 's', 'a scanner silent this long is ERROR', low=0.0, low_open=True)
    max_scan_delay: float = param_field(0.3, 's', 'a scan arriving later than this after its stamp is WARN '
                                        '(a clock or a driver lagging)', low=0.0, low_open=True)
    pair_offset_share: float = param_field(0.8, 'share', 'a pair whose stamps differ by more than this share of '
                                           '~pair_slop is WARN', low=0.0, low_open=True, high=1.0)


@dataclass
class AlignerHealthParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    diagnostic_period: float = param_field(1.0, 's', _PERIOD_DOC, low=0.0, low_open=True)
    rate_window: float = param_field(2.0, 's', _WINDOW_DOC, low=0.0, low_open=True)
    fitness_warn: float = param_field(0.0001, 'm^2', "a trusted fit above this is WARN: set it to the controller's "
                                      '~fitness_threshold, above which the robot does not move', low=0.0,
                                      low_open=True)
    latency_warn: float = param_field(0.2, 's', "cloud stamp to Target above this is WARN", low=0.0, low_open=True,
                                      below='latency_error')
    latency_error: float = param_field(0.35, 's', "above this ERROR: the controller's ~stale_timeout, every Target "
                                       'comes too old to move on', low=0.0, low_open=True)
    cloud_timeout: float = param_field(1.0, 's', 'no combined cloud this long is ERROR', low=0.0, low_open=True)


@dataclass
class ControllerHealthParams:
    # Each field: default, unit, doc and range (laser_node.params.param_field); a value outside is refused.
    diagnostic_period: float = param_field(1.0, 's', _PERIOD_DOC, low=0.0, low_open=True)


# ---------------------------------------------------------------- measurements
class RecentSamples:
    """(time, value) samples of the last `window` seconds: rate, mean, max."""

    def __init__(self, window):
        self.window = window
        self.samples = deque()
        self.last = None            # the newest (time, value), kept when it falls out of the window

    def add(self, now, value=None):
        self.samples.append((now, value))
        self.last = (now, value)
        self._forget(now)

    def _forget(self, now):
        while self.samples and self.samples[0][0] < now - self.window:
            self.samples.popleft()

    def rate(self, now):
        """Samples per second [Hz] over the window; 0 without any."""
        self._forget(now)
        n = len(self.samples)
        if n >= 2 and self.samples[-1][0] > self.samples[0][0]:
            return (n - 1) / (self.samples[-1][0] - self.samples[0][0])
        return n / self.window

    def values(self, now):
        self._forget(now)
        return [v for _, v in self.samples]

    def since_last(self, now):
        """[s] since the newest sample; None before the first."""
        return None if self.last is None else now - self.last[0]


def scanner_name(topic):
    """'laser_right' for '/laser_right/scan': what a person calls the scanner."""
    name = topic.strip('/')
    return name[:-len('/scan')] if name.endswith('/scan') and len(name) > 5 else name


def _s(seconds):
    return '%.1f s' % seconds if seconds >= 0.95 else '%.2f s' % seconds


# ---------------------------------------------------------------- checks
def scanner_status(name, arrivals, now, started, p):
    """One scanner: `arrivals` is a RecentSamples of (arrival time, stamp) of its scans; `started` the node's start."""
    silent = arrivals.since_last(now)
    if silent is None:
        waited = now - started
        if waited > p.scan_timeout:
            return Status(ERROR, '%s: no scan since the node started %s ago — is the scanner connected and its '
                          'driver running?' % (name, _s(waited)))
        return Status(WARN, '%s: waiting for the first scan (%s)' % (name, _s(waited)))
    rate = arrivals.rate(now)
    arrived, stamp = arrivals.last
    delay = arrived - stamp
    values = {'rate [Hz]': '%.1f' % rate, 'expected rate [Hz]': '%.1f' % p.expected_scan_rate,
              'since the last scan [s]': '%.2f' % silent, 'age of the last scan [s]': '%.2f' % (now - stamp),
              'stamp to arrival [s]': '%.3f' % delay}
    if silent > p.scan_timeout:
        return Status(ERROR, '%s: no scan for %s — is the scanner connected? (the robot stands still without it)'
                      % (name, _s(silent)), values)
    if rate < p.slow_scan_rate:
        return Status(WARN, '%s: %.1f Hz, expected %.0f Hz — a loose cable, a USB hub, or a busy machine?'
                      % (name, rate, p.expected_scan_rate), values)
    if abs(delay) > p.max_scan_delay:
        return Status(WARN, '%s: scans arrive %s %s their stamp — is the driver or this machine\'s clock (or '
                      'use_sim_time) right?' % (name, _s(abs(delay)), 'after' if delay > 0 else 'before'), values)
    return Status(OK, '%s: %.1f Hz, last scan %s ago' % (name, rate, _s(silent)), values)


def pairing_status(last_pair, now, pair_slop, p):
    """`last_pair`: (time made, |left - right| stamp offset [s]) of the last pair, or None."""
    if last_pair is None:
        return Status(WARN, 'no pair of scans yet: the cloud holds one scanner at most (see the scanners)')
    made, offset = last_pair
    values = {'offset of the last pair [s]': '%.3f' % offset, 'pair_slop [s]': '%.3f' % pair_slop,
              'since the last pair [s]': '%.2f' % (now - made)}
    if now - made > p.scan_timeout:
        return Status(WARN, 'no pair of scans for %s: publishing one scanner alone (see the scanners)'
                      % _s(now - made), values)
    if offset > p.pair_offset_share * pair_slop:
        return Status(WARN, 'the scanners are %.0f ms apart (%.0f ms allowed): the combined cloud is skewed by '
                      "the robot's motion — do the scanners run at the same rate?"
                      % (1e3 * offset, 1e3 * pair_slop), values)
    return Status(OK, 'pairs %.0f ms apart (%.0f ms allowed)' % (1e3 * offset, 1e3 * pair_slop), values)


@dataclass
class Frame:
    """What the fit check needs of the aligner's last frame."""
    status: str             # the aligner's word: tracking, acquired, jumped, lost, one scanner only, searching
    good: bool              # trusted (the Target carries its fitness)
    fitness: float          # [m^2]
    inlier_fraction: float  # share of the reference seen
    reason: str = ''        # why not trusted


def fit_status(frame, since_frame, now, started, p):
    """The aligner's last frame (a Frame, or None before the first), `since_frame` [s] since it was aligned.

    A cloud the aligner cannot read makes no frame: such clouds count as none (the aligner logs them).
    """
    if frame is None or since_frame is None:
        waited = now - started
        if waited > p.cloud_timeout:
            return Status(ERROR, 'no combined cloud since the node started %s ago — is scan_combiner running, '
                          'and are the scanners?' % _s(waited))
        return Status(WARN, 'waiting for the first combined cloud (%s)' % _s(waited))
    values = {'status': frame.status, 'fitness [m^2]': '%.3g' % frame.fitness,
              'fitness_warn [m^2]': '%.3g' % p.fitness_warn,
              'reference seen [%]': '%.0f' % (100.0 * frame.inlier_fraction)}
    if frame.reason:
        values['why untrusted'] = frame.reason
    if since_frame > p.cloud_timeout:
        return Status(ERROR, 'no combined cloud aligned for %s — is scan_combiner running, and are the scanners? '
                      '(the aligner logs a cloud it cannot read)' % _s(since_frame), values)
    seen = '%.0f %% of the reference seen' % (100.0 * frame.inlier_fraction)
    if not frame.good:
        hint = {'searching': 'is the dock in front of the robot, within about 1.2 m?',
                'one scanner only': "a scanner is missing: see scan_combiner's diagnostics",
                'scanner missing': "a scanner is missing: see scan_combiner's diagnostics",
                'jumped': 'the fit moved farther than the robot can: something moved in front of the dock?'}.get(
                    frame.status, 'is the dock in view of both scanners, and the reference this dock\'s?')
        because = frame.reason or 'not trusted'
        return Status(WARN, '%s: %s — %s' % (frame.status, because, hint), values)
    if not frame.fitness <= p.fitness_warn:
        return Status(WARN, '%s, but the fitness %.2g m^2 is above %.2g m^2: the controller will not move — a '
                      'dirty or moved dock, or a reference taken elsewhere?' % (frame.status, frame.fitness,
                                                                               p.fitness_warn), values)
    return Status(OK, '%s: fitness %.2g m^2 (%.2g allowed), %s' % (frame.status, frame.fitness, p.fitness_warn,
                                                                    seen), values)


def latency_status(latencies, processing, p):
    """Cloud stamp to Target publication [s] and processing times [s wall] of the recent frames (lists)."""
    if not latencies:
        return Status(WARN, 'no Target published recently (see the fit)')
    worst, mean = max(latencies), sum(latencies) / len(latencies)
    work = max(processing) if processing else math.nan
    values = {'latency mean [s]': '%.3f' % mean, 'latency max [s]': '%.3f' % worst,
              'processing max [s]': '%.3f' % work, 'frames': str(len(latencies))}
    text = 'cloud to Target %.0f ms (at most %.0f ms), processing at most %.0f ms' % (1e3 * mean, 1e3 * worst,
                                                                                      1e3 * work)
    if mean > p.latency_error:
        return Status(ERROR, '%s: Targets come older than %.2f s and the controller ignores them — is the machine '
                      'overloaded?' % (text, p.latency_error), values)
    if worst > p.latency_warn:
        return Status(WARN, '%s: above %.2f s — a busy machine?' % (text, p.latency_warn), values)
    return Status(OK, text, values)


def controller_status(state, detail, active, trusted_age, stale_timeout):
    """The controller's state and detail; `active`: a goal (or autostart) is running; `trusted_age` [s] since
    the last trusted Target (None: none yet)."""
    values = {'state': state, 'detail': detail or '-',
              'since a trusted Target [s]': '-' if trusted_age is None else '%.2f' % trusted_age}
    said = '%s: %s' % (state, detail) if detail else state
    if state == 'failed':
        return Status(ERROR, '%s — see the goal\'s result; send it again once the cause is fixed' % said, values)
    if state in ('waiting', 'backing_off', 'retrying'):
        return Status(WARN, said, values)
    # navigating: the navigation stack drives, the dock is not expected in view yet
    if active and state not in ('docked', 'idle', 'navigating') and (trusted_age is None
                                                                      or trusted_age > stale_timeout):
        lost = 'no trusted Target yet' if trusted_age is None else 'no trusted Target for %s' % _s(trusted_age)
        return Status(WARN, 'lost (%s): %s — the robot stands still; is the dock in view?' % (said, lost), values)
    return Status(OK, said, values)

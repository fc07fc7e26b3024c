"""Health and tuning of the nodes: diagnostic_updater on /diagnostics, dynamic_reconfigure.

Each node builds its *Health in __init__ and tells it, from its callbacks,
what came and went; a timer of its own runs diagnostic_updater, which
publishes every ~diagnostic_period. What the numbers mean (levels and
messages) is laser_node.health's; the thresholds are rows of the node's table.

Published on /diagnostics (diagnostic_msgs/DiagnosticArray), status names prefixed with the node's name:
  scan_combiner: <scanner> (one per scanner, named by its topic: laser_left, laser_right), pairing
  aligner: fit, latency
  controller: docking

Tuning: the controller and the aligner serve dynamic_reconfigure (cfg/Controller.cfg, cfg/Aligner.cfg,
generated from laser_node.tuning's rows): <node>/set_parameters, <node>/parameter_updates. A change is
checked against the table (laser_node.tuning.apply: a refused value keeps the old one, with a warning)
and replaces the node's params dataclass whole, under the node's lock.
"""
import threading
import time

import diagnostic_updater
import rospy
from dynamic_reconfigure.server import Server

from laser_node import health, pipeline, tuning
from laser_node.pairing import SIDES
from laser_node.params import build


class _NodeHealth:
    """A diagnostic_updater.Updater whose tasks are laser_node.health checks, run by a timer of its own."""

    def __init__(self, params):
        self.p = params
        self.lock = threading.Lock()
        self.started = rospy.get_time()
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID('laser_node')
        # update() publishes once per ~diagnostic_period (it reads the parameter itself); polled faster.
        self.timer = rospy.Timer(rospy.Duration(min(0.25, self.p.diagnostic_period / 2.0)), self._update)

    def add(self, name, check):
        """A status `name` on /diagnostics, filled from check() -> laser_node.health.Status."""
        def run(stat):
            with self.lock:
                status = check(rospy.get_time())
            stat.summary(status.level, status.message)
            for key, value in status.values.items():
                stat.add(key, value)
            return stat
        self.updater.add(name, run)

    def _update(self, _event):
        try:
            self.updater.update()
        except rospy.ROSException:
            pass   # only a closed topic: the timer outlived it at shutdown


class ScanCombinerHealth(_NodeHealth):
    """Each scanner's rate and silence, and the grouping offset; made before the node subscribes.

    topics: {scanner key as the grouping names it: its scan topic}, default laser_left/scan and laser_right/scan.
    """

    def __init__(self, values, topics=None):
        super().__init__(build(health.ScanHealthParams, values))
        topics = topics or {side: 'laser_%s/scan' % side for side in SIDES}
        self.pair_slop = values['pair_slop']
        self.arrivals = {key: health.RecentSamples(self.p.rate_window) for key in topics}
        self.last_pair = None
        for key, topic in topics.items():
            # Named as a person knows it: its topic, remapped as the node's subscription is.
            name = health.scanner_name(rospy.resolve_name(topic))
            self.add(name, lambda now, key=key, name=name: health.scanner_status(
                name, self.arrivals[key], now, self.started, self.p))
        self.add('pairing', lambda now: health.pairing_status(self.last_pair, now, self.pair_slop, self.p))

    def on_scan(self, key, scan):
        with self.lock:
            self.arrivals[key].add(rospy.get_time(), scan.header.stamp.to_sec())

    def on_release(self, release):
        """A pairing.Release published: the spread of its scans' stamps (a scan alone says nothing of it)."""
        stamps = [s.header.stamp.to_sec() for s in release.scans if s is not None]
        if len(stamps) > 1:
            with self.lock:
                self.last_pair = (rospy.get_time(), max(stamps) - min(stamps))


class AlignerHealth(_NodeHealth):
    """The fit of the last frame and the latency from cloud to Target."""

    def __init__(self, values):
        super().__init__(build(health.AlignerHealthParams, values))
        self.frame = None
        self.aligned = None            # ROS time the last frame was aligned and its Target published
        self.work_started = None       # wall time the last cloud's processing began
        self.latency = health.RecentSamples(self.p.rate_window)
        self.processing = health.RecentSamples(self.p.rate_window)
        self.add('fit', lambda now: health.fit_status(
            self.frame, None if self.aligned is None else now - self.aligned, now, self.started, self.p))
        self.add('latency', lambda now: health.latency_status(self.latency.values(now), self.processing.values(now),
                                                               self.p))

    def on_cloud(self):
        """A combined cloud came (called first thing in the node's callback)."""
        self.work_started = time.monotonic()

    def on_target(self, stamp, result):
        """Its Target was published: `stamp` [s] the cloud's, `result` the aligner's Alignment."""
        now, work = rospy.get_time(), time.monotonic() - self.work_started
        with self.lock:
            self.frame = health.Frame(result.status, result.good, result.fitness_score, result.inlier_fraction,
                                      result.reason)
            self.aligned = now
            self.latency.add(now, now - stamp)
            self.processing.add(now, work)


class ControllerHealth(_NodeHealth):
    """The controller's state and detail; lost when a goal runs without a trusted Target.

    `regulation`: the node's laser_node_ros.regulation.Regulation.
    """

    def __init__(self, regulation):
        super().__init__(build(health.ControllerHealthParams, regulation.values))
        self.regulation = regulation
        self.said = ('idle', '')
        self.add('docking', self.check)

    def check(self, now):
        regulation = self.regulation
        trusted = regulation.last_trusted
        state, detail = self.said
        return health.controller_status(state, detail, regulation.session is not None,
                                        None if trusted is None else now - trusted.stamp,
                                        regulation.regulator_params.stale_timeout)

    def on_state(self, state, detail):
        with self.lock:
            self.said = (state, detail)


class _Tuning:
    """A dynamic_reconfigure server over `node`'s tunable rows; `current()` and `install(values)` are the node's."""

    def __init__(self, node_name, config_type, rows, current):
        self.node_name, self.rows = node_name, rows
        # The server starts from the parameter server: give it the values the node checked and runs with
        # (rosrun without the YAML would otherwise start it from the cfg's defaults, the precise profile's).
        for name, value in current().items():
            rospy.set_param('~' + name, value)
        self.current = current
        self.server = Server(config_type, self.on_reconfigure)

    def on_reconfigure(self, config, _level):
        current = self.current()
        accepted, refusals = tuning.apply(self.rows, current, {r.name: config[r.name] for r in self.rows})
        for refusal in refusals:
            rospy.logwarn('%s: reconfigure refused: %s', self.node_name, refusal)
        changed = {k: v for k, v in accepted.items() if v != current[k]}
        if changed:
            self.install(accepted)
            rospy.loginfo('%s: reconfigured %s', self.node_name,
                          ', '.join('~%s %r -> %r' % (k, current[k], v) for k, v in sorted(changed.items())))
        for name, value in accepted.items():
            config[name] = value
        return config


class ControllerTuning(_Tuning):
    """Speeds, gains, tolerances and the fitness gate, live: the running session's next step uses them, and so
    does every goal started after (a session takes the node's params when it starts, and at each retry).
    The thesis regulator has the shared rows only; its reconfigure changes those. `regulation`: the node's."""

    def __init__(self, regulation):
        from laser_node.cfg import ControllerConfig
        self.regulation = regulation
        rows = pipeline.live_tunable('controller', regulation.values['profile'])
        super().__init__('controller', ControllerConfig, rows,
                         lambda: {r.name: getattr(regulation.regulator_params, r.name) for r in rows})

    def install(self, values):
        self.regulation.retune(values)


class AlignerTuning(_Tuning):
    """The aligner's gates, live from its next frame (and for any reference set after)."""

    def __init__(self, node):
        from laser_node.cfg import AlignerConfig
        self.node = node
        super().__init__('aligner', AlignerConfig, pipeline.live_tunable('aligner'),
                         lambda: {n: getattr(node.aligner.params, n) for n in tuning.TUNABLE['aligner']})

    def install(self, values):
        self.node.values.update(values)   # a set_reference builds its aligner from these
        aligner = self.node.aligner
        aligner.params = tuning.retuned(aligner.params, values)

"""Health and tuning without ROS: status levels and messages from numbers; checked live tuning."""
import dataclasses
import math

import pytest

from laser_node import health, pipeline, tuning
from laser_node.controller import PreciseRegulator, Target
from laser_node.health import ERROR, OK, WARN, Frame, RecentSamples

SCAN = pipeline.build(health.ScanHealthParams, pipeline.node_values('scan_combiner'))
ALIGN = pipeline.build(health.AlignerHealthParams, pipeline.node_values('aligner'))


def scans(rate, until, delay=0.05, start=0.0):
    """RecentSamples of a scanner at `rate` [Hz] from `start` to `until` [s], each arriving `delay` after its stamp."""
    samples = RecentSamples(SCAN.rate_window)
    t = start
    while t <= until + 1e-9:
        samples.add(t + delay, t)
        t += 1.0 / rate
    return samples


# ---------------------------------------------------------------- scanners and pairing
def test_a_scanner_at_its_rate_is_ok_and_its_rate_is_measured():
    status = health.scanner_status('laser_left', scans(10.0, 5.0), 5.1, 0.0, SCAN)
    assert status.level == OK, status.message
    assert float(status.values['rate [Hz]']) == pytest.approx(10.0, abs=0.1)


def test_a_silent_scanner_is_an_error_naming_it_and_how_long():
    arrivals = scans(10.0, 5.0)
    assert health.scanner_status('laser_right', arrivals, 5.9, 0.0, SCAN).level == OK
    status = health.scanner_status('laser_right', arrivals, 8.25, 0.0, SCAN)
    assert status.level == ERROR
    assert status.message.startswith('laser_right: no scan for 3.2 s')
    assert 'connected' in status.message


def test_a_scanner_that_never_spoke_is_awaited_then_an_error():
    assert health.scanner_status('laser_left', RecentSamples(2.0), 10.5, 10.0, SCAN).level == WARN
    status = health.scanner_status('laser_left', RecentSamples(2.0), 13.0, 10.0, SCAN)
    assert status.level == ERROR and 'since the node started 3.0 s ago' in status.message


def test_a_slow_scanner_and_late_stamps_are_warnings():
    slow = health.scanner_status('laser_left', scans(5.0, 5.0), 5.1, 0.0, SCAN)
    assert slow.level == WARN and '5.0 Hz, expected 10 Hz' in slow.message
    late = health.scanner_status('laser_left', scans(10.0, 5.0, delay=0.8), 5.85, 0.0, SCAN)
    assert late.level == WARN and 'after their stamp' in late.message and 'clock' in late.message


def test_the_scanner_is_named_by_its_topic():
    assert health.scanner_name('/laser_right/scan') == 'laser_right'
    assert health.scanner_name('/robot/front_laser/scan') == 'robot/front_laser'
    assert health.scanner_name('/scan') == 'scan'


def test_pairs_are_judged_against_the_pair_slop():
    slop = pipeline.node_values('scan_combiner')['pair_slop']
    assert health.pairing_status((10.0, 0.02), 10.1, slop, SCAN).level == OK
    wide = health.pairing_status((10.0, 0.055), 10.1, slop, SCAN)
    assert wide.level == WARN and '55 ms apart (60 ms allowed)' in wide.message
    old = health.pairing_status((10.0, 0.02), 12.0, slop, SCAN)
    assert old.level == WARN and 'no pair of scans for 2.0 s' in old.message
    assert health.pairing_status(None, 1.0, slop, SCAN).level == WARN


# ---------------------------------------------------------------- aligner
def test_a_trusted_fit_under_the_controllers_gate_is_ok_above_it_a_warning():
    assert ALIGN.fitness_warn == pipeline.node_values('controller')['fitness_threshold']
    good = health.fit_status(Frame('tracking', True, 2e-5, 0.97), 0.05, 10.0, 0.0, ALIGN)
    assert good.level == OK and '97 % of the reference seen' in good.message
    above = health.fit_status(Frame('tracking', True, 2e-4, 0.97), 0.05, 10.0, 0.0, ALIGN)
    assert above.level == WARN and 'will not move' in above.message


def test_a_lost_or_untrusted_frame_is_a_warning_with_the_aligners_word_and_why():
    lost = health.fit_status(Frame('lost', False, 0.003, 0.4, 'only 40 % of the reference seen'), 0.05, 10.0, 0.0,
                             ALIGN)
    assert lost.level == WARN and lost.message.startswith('lost: only 40 % of the reference seen')
    one = health.fit_status(Frame('one scanner only', False, 2e-5, 0.9, 'the cloud holds one scanner only'), 0.05,
                            10.0, 0.0, ALIGN)
    assert one.level == WARN and 'one scanner only' in one.message and 'scan_combiner' in one.message


def test_no_cloud_is_an_error():
    status = health.fit_status(Frame('tracking', True, 2e-5, 0.97), 2.5, 10.0, 0.0, ALIGN)
    assert status.level == ERROR and 'no combined cloud aligned for 2.5 s' in status.message
    assert health.fit_status(None, None, 0.5, 0.0, ALIGN).level == WARN
    assert health.fit_status(None, None, 5.0, 0.0, ALIGN).level == ERROR


def test_latency_beyond_the_controllers_stale_timeout_is_an_error():
    assert ALIGN.latency_error == pipeline.node_values('controller')['stale_timeout']
    assert health.latency_status([0.03, 0.05], [0.01, 0.02], ALIGN).level == OK
    assert health.latency_status([0.03, 0.25], [0.01, 0.2], ALIGN).level == WARN
    slow = health.latency_status([0.4, 0.5], [0.3, 0.4], ALIGN)
    assert slow.level == ERROR and 'controller ignores them' in slow.message
    assert health.latency_status([], [], ALIGN).level == WARN


def test_recent_samples_forget_what_is_older_than_the_window():
    samples = RecentSamples(2.0)
    for t in range(10):
        samples.add(float(t), float(t))
    assert samples.values(9.0) == [7.0, 8.0, 9.0]
    assert samples.rate(9.0) == pytest.approx(1.0)
    assert samples.rate(20.0) == 0.0 and samples.since_last(20.0) == 11.0


# ---------------------------------------------------------------- controller
def test_the_controllers_state_failed_is_an_error_waiting_and_lost_warnings():
    failed = health.controller_status('failed', 'the dock was lost for over 10 s', False, 12.0, 0.35)
    assert failed.level == ERROR and 'the dock was lost for over 10 s' in failed.message
    assert health.controller_status('waiting', 'something in the path for 2.0 s', True, 0.1, 0.35).level == WARN
    lost = health.controller_status('driving', 'stopped: Target stale or fit poor', True, 1.5, 0.35)
    assert lost.level == WARN and 'no trusted Target for 1.5 s' in lost.message
    assert health.controller_status('driving', '', True, 0.1, 0.35).level == OK
    assert health.controller_status('idle', '', False, None, 0.35).level == OK
    assert health.controller_status('docked', 'docked: 0.4 mm', False, 30.0, 0.35).level == OK


def test_every_threshold_is_a_row_of_its_nodes_table():
    for node, cls in (('scan_combiner', health.ScanHealthParams), ('aligner', health.AlignerHealthParams),
                      ('controller', health.ControllerHealthParams)):
        names = {r.name for r in pipeline.node_table(node)}
        assert {f.name for f in dataclasses.fields(cls)} <= names, node


# ---------------------------------------------------------------- tuning
@pytest.mark.parametrize('node', sorted(tuning.TUNABLE))
def test_the_cfg_entries_are_the_tables_rows(node):
    """One source of truth: what cfg/*.cfg generates is the pipeline table's default and bounds."""
    rows = {r.name: r for r in pipeline.live_tunable(node)}
    entries = tuning.cfg_entries(node)
    assert [e[0] for e in entries] == list(tuning.TUNABLE[node]) and set(rows) == set(tuning.TUNABLE[node])
    for name, kind, _level, text, default, low, high in entries:
        row = rows[name]
        assert kind == 'double' and default == row.default
        assert (low, high) == (row.low, row.high), name
        assert row.range_text() in text and "'" not in text


@pytest.mark.parametrize('node, config', [('controller', 'ControllerConfig'), ('aligner', 'AlignerConfig')])
def test_the_built_dynamic_reconfigure_config_matches_the_table(node, config):
    module = pytest.importorskip('laser_node.cfg.' + config, reason='dynamic_reconfigure config not built')
    for row in pipeline.live_tunable(node):
        assert module.defaults[row.name] == row.default, row.name
        assert module.min[row.name] == (-math.inf if row.low is None else row.low), row.name
        assert module.max[row.name] == (math.inf if row.high is None else row.high), row.name


def controller_rows():
    return pipeline.live_tunable('controller')


def current_controller():
    values = pipeline.node_values('controller')
    return {name: values[name] for name in tuning.TUNABLE['controller']}


def test_a_value_inside_the_range_is_taken():
    accepted, refusals = tuning.apply(controller_rows(), current_controller(), {'drive_speed': 0.05, 'turn_kp': 2})
    assert refusals == [] and accepted['drive_speed'] == 0.05 and accepted['turn_kp'] == 2.0


def test_a_value_the_clamp_lets_through_but_the_range_refuses_keeps_the_old_one():
    # dynamic_reconfigure clamps to min 0, which '> 0' excludes.
    current = current_controller()
    accepted, refusals = tuning.apply(controller_rows(), current, {'fine_speed': 0.0, 'turn_kp': 2.0})
    assert accepted['fine_speed'] == current['fine_speed'] and accepted['turn_kp'] == 2.0
    assert len(refusals) == 1 and '~fine_speed must be > 0.0' in refusals[0]
    assert 'keeping %r' % current['fine_speed'] in refusals[0]
    accepted, refusals = tuning.apply(controller_rows(), current, {'far_drive_speed': 0.5})
    assert accepted['far_drive_speed'] == current['far_drive_speed'] and '<= 0.3' in refusals[0]


def test_a_pair_breaking_its_order_keeps_both_old_values():
    current = current_controller()
    accepted, refusals = tuning.apply(controller_rows(), current, {'min_angular_speed': 0.3, 'max_angular_speed': 0.2})
    assert (accepted['min_angular_speed'], accepted['max_angular_speed']) == (0.06, 0.6)
    assert '~min_angular_speed (0.3) must be smaller than ~max_angular_speed (0.2)' in refusals[0]


def test_the_running_controller_takes_retuned_params_at_its_next_step():
    p = pipeline.make_regulator_params(pipeline.node_values('controller'))
    controller = PreciseRegulator(p)
    for t in (0.0, 0.05, 0.1):
        controller.add_odom(t, (0.0, 0.0, 0.0))
    controller.add_target(Target(1.0, 1.0, 0.0, 1e-5, 0.1))
    twist, _ = controller.step(0.1)
    assert twist.wz == pytest.approx(p.max_angular_speed)   # a 45 deg bearing: the fastest turn
    controller.p = tuning.retuned(p, {'max_angular_speed': 0.3, 'not_a_field': 1.0})
    controller.add_odom(0.15, (0.0, 0.0, 0.0))
    twist, _ = controller.step(0.15)
    assert twist.wz == pytest.approx(0.3)
    assert p.max_angular_speed == 0.6   # the old dataclass is untouched: a session holding it keeps its values

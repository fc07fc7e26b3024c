"""Live tuning: which parameters dynamic_reconfigure may change, and how a change is checked. No ROS.

The tunable parameters are rows of the nodes' tables (laser_node.pipeline);
cfg/Controller.cfg and cfg/Aligner.cfg generate their dynamic_reconfigure
entries from them at build time (`cfg_entries`), so a default or a range is
written once. This module imports nothing compiled: the .cfg scripts run
before the ICP binding is built.

A reconfigure request is checked like a start (`apply`): dynamic_reconfigure
clamps to the entry's min / max, which cannot say "> 0" or "< ~other";
Param.check and the tables' `below` rules then refuse what cannot work, and a
refused value keeps the old one (the refusal names it). What is accepted
replaces the node's params dataclass in one assignment (`retuned`), so the
next step of the running controller, and every goal started after, use it.
"""
import dataclasses

from laser_node.aligner import AlignerParams
from laser_node.controller import PreciseParams
from laser_node.params import ParameterError, table

# Per node, the rows dynamic_reconfigure may change while it runs: speeds, gains, tolerances, gates.
TUNABLE = {
    'controller': ('drive_speed', 'far_drive_speed', 'fine_speed', 'backoff_speed', 'max_angular_speed',
                   'min_angular_speed', 'turn_kp', 'turn_ki', 'odometry_turn_kp', 'odometry_drive_kp',
                   'drive_heading_kp', 'turn_tolerance', 'approach_tolerance', 'fine_tolerance', 'final_tolerance',
                   'fitness_threshold'),
    'aligner': ('lost_fitness', 'min_inlier_fraction'),
}
# The params dataclass whose rows they are (and whose instance a reconfigure replaces); the controller's is the
# precise regulator's, which has every tunable row (the thesis regulator has the shared ones only).
PARAMS = {'controller': PreciseParams, 'aligner': AlignerParams}


def tunable_rows(node):
    """The Param rows of `node`'s tunable parameters, in TUNABLE's order, with the dataclass defaults."""
    rows = {r.name: r for r in table(PARAMS[node])}
    return [rows[name] for name in TUNABLE[node]]


def cfg_entries(node):
    """(name, type, level, description, default, min, max) per tunable row, for ParameterGenerator.add.

    min / max are the table's bounds (None: unbounded); an open bound is given
    as the bound itself, dynamic_reconfigure's clamp cannot exclude it and
    `apply` refuses it. Level 0: every change is applied the same way.
    """
    out = []
    for row in tunable_rows(node):
        if not isinstance(row.default, float):
            raise TypeError('~%s: only float rows are tunable, not %r' % (row.name, row.default))
        unit = '[%s] ' % row.unit if row.unit else ''
        # ParameterGenerator refuses quotes in a description.
        text = ('%s%s (%s)' % (unit, row.doc, row.range_text())).replace("'", '').replace('"', '')
        out.append((row.name, 'double', 0, text, row.default,
                    None if row.low is None else float(row.low), None if row.high is None else float(row.high)))
    return out


def generate_cfg(node, name):
    """Run by cfg/<name>.cfg at build time: dynamic_reconfigure's generator over cfg_entries(node)."""
    from dynamic_reconfigure.parameter_generator_catkin import ParameterGenerator
    gen = ParameterGenerator()   # reads its output folders from the command line catkin gives the .cfg
    for entry in cfg_entries(node):
        gen.add(*entry)
    gen.generate('laser_node', node, name)


def apply(rows, current, requested):
    """(accepted, refusals): the values of `rows` after a request, and why any requested one was refused.

    `current`: {name: value} in force (checked); `requested`: {name: value},
    rows not in it keep theirs. A value Param.check refuses keeps the current
    one; a pair breaking a `below` rule keeps both current values.
    """
    accepted, refusals = {}, []
    for row in rows:
        value = requested.get(row.name, current[row.name])
        try:
            accepted[row.name] = row.check(value)
        except ParameterError as exc:
            accepted[row.name] = current[row.name]
            refusals.append('%s; keeping %r' % (exc, current[row.name]))
    for row in rows:
        for other in row.below:
            if other in accepted and not accepted[row.name] < accepted[other]:
                refusals.append('~%s (%r) must be smaller than ~%s (%r); keeping %r and %r'
                                % (row.name, accepted[row.name], other, accepted[other], current[row.name],
                                   current[other]))
                accepted[row.name], accepted[other] = current[row.name], current[other]
    return accepted, refusals


def retuned(params, values):
    """A copy of the params dataclass `params` with the fields of `values` that it has replaced."""
    names = {f.name for f in dataclasses.fields(params)}
    return dataclasses.replace(params, **{k: v for k, v in values.items() if k in names})

"""Configuration values checked against the type of their defaults (no ROS).

A wrong type is a fault the user can fix (`_range_noise:=0` would otherwise
be read as a number, `_cycles:=ten` would fail deep inside a callback), so it
is reported with the parameter's name and what it must be, never guessed at.
The nodes (laser_node_ros.common.read_params) and the simulator
(laser_node.sim.config) check their values here.

A value of the right type can still be one that cannot work (`~rate` 0 or
negative, `~crop_radius` -1, a share of 2): every parameter has a range, in
its node's table of Param rows (the core's params dataclasses declare theirs
with param_field), and a value outside it refuses the node at start, naming
the parameter, the range and the value. A private parameter that no row
declares is a misspelling the node would otherwise ignore silently
(unknown_names, with the nearest known name).
"""
import difflib
import math
from dataclasses import MISSING, field, fields


class ParameterError(ValueError):
    """A parameter value that cannot work; the message names the parameter."""


def coerce(name, value, default, error=ParameterError):
    """`value` as the type of `default`, or `error` naming `~name`.

    bool: true or false only. float: any number, NaN refused, and inf refused
    unless the default is infinite (no limit). int: a whole number. str: a
    string. list or tuple: finite numbers; a non-empty tuple default fixes the
    length (a pose), a list or () takes any length; the result has the
    default's type, of floats.
    """
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise error('~%s must be true or false, got %r' % (name, value))
        return value
    if isinstance(default, (int, float)):
        finite = math.isfinite(default)
        if (isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value)
                or (finite and not math.isfinite(value))):
            raise error('~%s must be a %snumber, got %r' % (name, 'finite ' if finite else '', value))
        if isinstance(default, float):
            return float(value)
        if not float(value).is_integer():
            raise error('~%s must be a whole number, got %r' % (name, value))
        return int(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise error('~%s must be a string, got %r' % (name, value))
        return value
    if isinstance(default, (list, tuple)):
        fixed = isinstance(default, tuple) and len(default) > 0
        if (not isinstance(value, (list, tuple)) or (fixed and len(value) != len(default))
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in value)):
            raise error('~%s must be a list of %s numbers like %r, each finite, got %r'
                        % (name, len(default) if fixed else 'any', list(default), value))
        return type(default)(float(v) for v in value)
    return value


class Param:
    """One row of a node's parameter table: name, default, unit, range, one-line doc.

    Range: `low` / `high` bounds (inclusive, or exclusive with `low_open` /
    `high_open`), or `choices`; `also` lists values allowed outside the range
    (~cycles 0: run until shutdown); `below` names a parameter of the same
    table this one must be smaller than (~self_filter_radius < ~crop_radius).
    For a list the range applies to every element, and `lengths` lists the
    lengths it may have (~initial_translation: [] or [x, y]).
    """

    def __init__(self, name, default, unit='', doc='', low=None, high=None, low_open=False, high_open=False,
                 choices=None, also=(), below=None, lengths=None):
        self.name, self.default, self.unit, self.doc = name, default, unit, doc
        self.low, self.high, self.low_open, self.high_open = low, high, low_open, high_open
        self.choices, self.also, self.lengths = choices, tuple(also), lengths
        self.below = (below,) if isinstance(below, str) else tuple(below or ())

    def __repr__(self):
        return 'Param(%r, %r, %r, %s)' % (self.name, self.default, self.unit, self.range_text())

    def renamed(self, name, default):
        """The same row under another name and default (one ICP table, several prefixes)."""
        return Param(name, default, self.unit, self.doc, self.low, self.high, self.low_open, self.high_open,
                     self.choices, self.also, self.below, self.lengths)

    def range_text(self):
        """The range in words, as the refusal and the docs give it."""
        if self.choices is not None:
            return 'one of %s' % ', '.join(repr(c) for c in self.choices)
        parts = []
        if self.low is not None:
            parts.append('%s %s' % ('>' if self.low_open else '>=', _number(self.low)))
        if self.high is not None:
            parts.append('%s %s' % ('<' if self.high_open else '<=', _number(self.high)))
        parts.extend('< ~%s' % other for other in self.below)
        text = ' and '.join(parts) or 'any'
        if self.also:
            text = '%s, or %s' % (' or '.join(_number(a) for a in self.also), text)
        if isinstance(self.default, (list, tuple)):
            count = 'numbers' if self.lengths is None else '%s numbers' % ' or '.join(map(str, self.lengths))
            text = '%s, each %s' % (count, text) if parts else count
        return text

    def in_range(self, value):
        if self.choices is not None:
            return value in self.choices
        if isinstance(value, (list, tuple)):
            return ((self.lengths is None or len(value) in self.lengths)
                    and all(self.in_range(v) for v in value))
        if not isinstance(value, (int, float)) or isinstance(value, bool) or value in self.also:
            return True
        return ((self.low is None or (value > self.low if self.low_open else value >= self.low))
                and (self.high is None or (value < self.high if self.high_open else value <= self.high)))

    def check(self, value, error=ParameterError):
        """`value` coerced to the default's type and inside the range, or `error` naming `~name`."""
        value = coerce(self.name, value, self.default, error)
        if not self.in_range(value):
            unit = ' [%s]' % self.unit if self.unit else ''
            raise error('~%s must be %s%s, got %r%s' % (self.name, self.range_text(), unit, value,
                                                        ': ' + self.doc if self.doc else ''))
        return value


class MappingListParam(Param):
    """A row whose value is a list of mappings (one per scanner), each checked key by key.

    `keys`: {key: (required, Param row that checks its value)}; `finish(where,
    entry, error)`: the checked entry with its optional keys filled in (and
    any rule across its keys); `unique`: the key no two entries may share,
    `unique_why` says why in the refusal.
    """

    def __init__(self, name, default, unit, doc, keys, finish=None, unique='name', unique_why=''):
        super().__init__(name, default, unit, doc)
        self.keys, self.finish, self.unique, self.unique_why = keys, finish, unique, unique_why

    def range_text(self):
        return 'a list of {%s}' % ', '.join(key if required else key + '?' for key, (required, _) in
                                           self.keys.items())

    def check(self, value, error=ParameterError):
        if not isinstance(value, (list, tuple)):
            raise error('~%s must be %s, got %r' % (self.name, self.range_text(), value))
        out = [self._entry(k, entry, error) for k, entry in enumerate(value)]
        names = [entry.get(self.unique) for entry in out]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise error('~%s names %s more than once: each entry needs its own %s%s'
                        % (self.name, ', '.join(twice), self.unique, self.unique_why))
        return out

    def _entry(self, k, entry, error):
        where = '~%s[%d]' % (self.name, k)
        if not isinstance(entry, dict):
            raise error('%s must be a mapping {%s}, got %r' % (where, ', '.join(self.keys), entry))
        unknown = unknown_names(sorted(entry), self.keys)
        if unknown:
            raise error('%s has unknown keys: %s' % (where, ', '.join(
                '%s%s' % (name, ' (did you mean %s?)' % guess if guess else '') for name, guess in unknown)))
        out = {}
        for key, (required, row) in self.keys.items():
            if key not in entry:
                if required:
                    raise error('%s has no %s: %s' % (where, key, row.doc))
                continue
            try:
                out[key] = row.check(entry[key], error)
            except ParameterError as exc:
                raise error('%s.%s' % (where, str(exc).lstrip('~')))
        return self.finish(where, out, error) if self.finish else out


def _number(x):
    if isinstance(x, float) and abs(abs(x) - math.pi) < 1e-12:
        return '-pi' if x < 0 else 'pi'
    return repr(x) if isinstance(x, (int, float)) else str(x)


def param_field(default, unit='', doc='', **limits):
    """A dataclass field carrying its parameter-table row (see Param) in its metadata.

    A list default is given through a factory (dataclasses refuse a shared
    mutable default); a list, unlike a tuple, takes any length.
    """
    meta = {'param': dict(unit=unit, doc=doc, **limits)}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def table(cls, prefix=''):
    """The Param rows of a params dataclass, named `prefix + field name`."""
    rows = []
    for f in fields(cls):
        meta = dict(f.metadata.get('param', {}))
        below = meta.pop('below', None)
        below = (below,) if isinstance(below, str) else tuple(below or ())
        default = f.default_factory() if f.default is MISSING else f.default
        rows.append(Param(prefix + f.name, default, below=[prefix + b for b in below], **meta))
    return rows


def node_rows(node, *groups):
    """One node's table: the rows of `groups` in order; a name declared twice is refused (ValueError).

    A private parameter is one value on the parameter server: two rows of one
    name would silently read the same value for two meanings.
    """
    rows, seen = [], {}
    for group in groups:
        for row in group:
            if row.name in seen:
                raise ValueError('%s declares ~%s twice (%r and %r): give one of them its own name'
                                 % (node, row.name, seen[row.name], row))
            seen[row.name] = row
            rows.append(row)
    return rows


def check_values(rows, values, error=ParameterError):
    """{name: value} for every row: `values[name]` (or the default) coerced and range-checked.

    Cross-row rules (`below`) are checked once every value is known, so the
    refusal names both parameters and both values.
    """
    out = {row.name: row.check(values.get(row.name, row.default), error) for row in rows}
    for row in rows:
        for other in row.below:
            if other in out and not out[row.name] < out[other]:
                raise error('~%s (%r%s) must be smaller than ~%s (%r)%s'
                            % (row.name, out[row.name], ' ' + row.unit if row.unit else '', other,
                               out[other], ': ' + row.doc if row.doc else ''))
    return out


def build(cls, values, prefix=''):
    """An instance of the params dataclass `cls` from checked values named `prefix + field`."""
    return cls(**{f.name: values[prefix + f.name] for f in fields(cls)})


def unknown_names(names, known):
    """[(name, suggestion or None)] for each of `names` not in `known` (names), best guess by spelling."""
    known = list(known)
    out = []
    for name in names:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
            out.append((name, close[0] if close else None))
    return out

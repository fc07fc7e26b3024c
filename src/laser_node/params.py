"""Configuration values checked against the type of their defaults (no ROS).

A wrong type is a fault the user can fix (`_range_noise:=0` would otherwise
be read as a number, `_cycles:=ten` would fail deep inside a callback), so it
is reported with the parameter's name and what it must be, never guessed at.
The nodes (laser_node_ros.common.param) and the simulator's configuration
(laser_node.sim.config) both check their values here.
"""
import math


class ParameterError(ValueError):
    """A parameter value that cannot work; the message names the parameter."""


def coerce(name, value, default, error=ParameterError):
    """`value` as the type of `default`, or `error` naming `~name`.

    bool: true or false only. float: any number, NaN refused, and inf refused
    unless the default is infinite (no limit). int: a whole number. str: a
    string. list or tuple: numbers; a non-empty tuple default fixes the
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
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise error('~%s must be a list of %s numbers like %r, got %r'
                        % (name, len(default) if fixed else 'any', list(default), value))
        return type(default)(float(v) for v in value)
    return value

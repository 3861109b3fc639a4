"""Node parameters declared once, with a description, a unit and an accepted range.

A value out of range, non-finite, of the wrong type or not among the choices is refused:
at start-up :func:`declare` raises :class:`ParameterError` (the node's ``main`` reports it and
exits with status 2); at run time the change is rejected with the same message. A run-time
change is taken only for a parameter declared ``live`` (the node reads it at every step);
the others are read once, at start, and a change to them is refused saying so, rather than
accepted and left without effect.
"""
import difflib
import math

import yaml
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult

from qt_common import camera
from qt_common.vehicle import load_vehicle


class ParameterError(ValueError):
    """A node parameter has a value outside what it accepts."""


class ParameterSpec:
    """What one parameter accepts."""

    def __init__(self, name, default, description, unit='', low=None, high=None, choices=None,
                 live=False, refuse=None):
        self.name, self.default, self.description = name, default, description
        self.unit, self.low, self.high, self.choices = unit, low, high, choices
        self.live = live  # read at every step: a run-time change takes effect
        self.refuse = refuse  # value -> why a run-time change to it is refused, or None

    def accepted(self):
        """The accepted values, as a person reads them."""
        unit = f' {self.unit}' if self.unit else ''
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.low is not None or self.high is not None:
            low = '-inf' if self.low is None else self.low
            high = 'inf' if self.high is None else self.high
            return f'a finite value in [{low}, {high}]{unit}'
        return f'a {type(self.default).__name__}{unit}'

    def problem(self, value):
        """Why ``value`` is refused, or None."""
        expected = type(self.default)
        numbers = (int, float)
        if expected is float and isinstance(value, numbers) and not isinstance(value, bool):
            value = float(value)
        elif expected is list:
            if not isinstance(value, (list, tuple)) and type(value).__name__ != 'array':
                return f'expected a list, got {value!r}'
        elif not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
            return f'expected {expected.__name__}, got {value!r}'
        values = list(value) if expected is list else [value]
        for item in values:
            if isinstance(item, float) and not math.isfinite(item):
                return f'{item!r} is not finite'
            if self.choices is not None and item not in self.choices:
                return f'{item!r} is not accepted'
            if isinstance(item, numbers) and not isinstance(item, bool):
                if (self.low is not None and item < self.low) or \
                        (self.high is not None and item > self.high):
                    return f'{item!r} is out of range'
        return None

    def message(self, node, value, problem):
        return (f'{node.get_name()}: parameter {self.name!r} = {value!r}: {problem}; '
                f'it accepts {self.accepted()} ({self.description})')


def declare(node, name, default, description, unit='', low=None, high=None, choices=None,
            live=False, refuse=None):
    """Declare a checked parameter on ``node`` and return its validated value; ``live``: the
    node reads it at every step, so a run-time change is taken (else refused); ``refuse``,
    for a live one: a function of a new value that says why the node cannot take that change
    now (a string), or None.

    The range is checked here rather than by rclpy's descriptor alone, so that NaN and values
    of the wrong type are refused too and the message names the accepted range.
    """
    spec = ParameterSpec(name, default, description, unit, low, high, choices, live, refuse)
    # The range is not put into the descriptor: rclpy would refuse an out-of-range override
    # with a message that does not say what is accepted. It is enforced here instead.
    unit = f' [{unit}]' if unit else ''
    # Dynamic typing lets an integer stand for a float (``duration:=5``); the type is
    # checked here instead.
    descriptor = ParameterDescriptor(description=description + unit, dynamic_typing=True)
    if default == []:
        descriptor.type = ParameterType.PARAMETER_STRING_ARRAY
    value = node.declare_parameter(name, default, descriptor).value
    _specs(node)[name] = spec  # from now on, run-time changes are checked too
    problem = spec.problem(value)
    if problem:
        raise ParameterError(spec.message(node, value, problem))
    if isinstance(default, float):
        return float(value)
    if isinstance(default, list) and default and isinstance(default[0], float):
        return [float(v) for v in value]
    return value


def declare_vector(node, name, default, description, unit='', low=-1e6, high=1e6):
    """:func:`declare` for a list of ``len(default)`` floats; returns a tuple."""
    value = declare(node, name, [float(v) for v in default], description, unit, low, high)
    if len(value) != len(default):
        raise ParameterError(f"{node.get_name()}: parameter '{name}' needs {len(default)} "
                             f'values, got {list(value)} ({description})')
    return tuple(value)


def declare_camera(node):
    """The downward camera (qt_common.camera.DownwardCamera) from the ``camera.*`` parameters;
    the defaults are the plant's camera."""
    focal = declare(node, 'camera.focal_length', camera.FOCAL_LENGTH,
                    'camera focal length fx = fy', 'px', 1e-3, 1e6)
    principal = declare_vector(node, 'camera.principal_point', camera.PRINCIPAL_POINT,
                               'camera principal point (c_x, c_y)', 'px')
    rotation = declare_vector(node, 'camera.rotation_body_camera',
                              [v for row in camera.ROTATION_BODY_OPTICAL for v in row],
                              'body <- optical rotation, 9 values row-major')
    offset = declare_vector(node, 'camera.offset', camera.LENS_OFFSET,
                            'lens position in base_link', 'm')
    height = declare(node, 'camera.target_height', camera.TARGET_HEIGHT,
                     'height of the tracked plane (the AGV top) above z = 0', 'm', -100.0, 100.0)
    try:
        return camera.DownwardCamera((focal, focal), principal,
                                     (rotation[0:3], rotation[3:6], rotation[6:9]), offset,
                                     height)
    except ValueError as error:
        raise ParameterError(f"{node.get_name()}: parameters 'camera.*' refused: {error}")


def declare_vehicle(node):
    """Declare ``vehicle`` (a name in qt_common/vehicles or a YAML path); return it loaded."""
    name = declare(node, 'vehicle', 'ardrone2', 'vehicle parameter set: a name or a YAML path')
    try:
        return load_vehicle(name)
    except (ValueError, OSError, TypeError, KeyError, yaml.YAMLError) as error:
        raise ParameterError(f"{node.get_name()}: parameter 'vehicle' = {name!r}: {error}")


def check_overrides(node):
    """Refuse parameters given to ``node`` (parameter files, ``-p``) that it does not declare:
    a typo must not fly with the default. Call once every parameter is declared."""
    declared = set(node._parameters)  # rclpy keeps no public list of either
    unknown = sorted(set(node._parameter_overrides) - declared)
    if not unknown:
        return
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, declared, n=1)
        hints.append(f'{name!r}' + (f' (did you mean {close[0]!r}?)' if close else ''))
    raise ParameterError(f'{node.get_name()}: unknown parameter{"s" if len(unknown) > 1 else ""} '
                         f'{", ".join(hints)}; it declares {", ".join(sorted(declared))}')


SCHEDULE_FIELDS = ('t', 'name', 'value')


def _scalar(value):
    return isinstance(value, (bool, int, str)) or (isinstance(value, float) and
                                                   math.isfinite(value))


def parse_parameter_schedule(entries):
    """[(t [s], name, value)] sorted by time (stable) from a list of {t, name, value}; a
    ValueError names the entry and field that are wrong."""
    if not isinstance(entries, list):
        raise ValueError(f'expected a list of {{t, name, value}}, got {entries!r}')
    schedule = []
    for n, entry in enumerate(entries):
        if not isinstance(entry, dict) or set(entry) != set(SCHEDULE_FIELDS):
            raise ValueError(f'change {n}: needs exactly the fields t, name, value, got {entry!r}')
        t, name, value = (entry[f] for f in SCHEDULE_FIELDS)
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) \
                or t < 0:
            raise ValueError(f'change {n}: t = {t!r} must be a time >= 0 [s]')
        if not isinstance(name, str) or not name:
            raise ValueError(f'change {n}: name = {name!r} must be a parameter name')
        if not (_scalar(value) or (isinstance(value, list) and value and all(
                _scalar(v) and type(v) is type(value[0]) for v in value))):
            raise ValueError(f'change {n}: value = {value!r} must be a finite number, a bool, '
                             f'a string or a non-empty list of one of them (1.0, not 1, '
                             f'among floats)')
        schedule.append((float(t), name, value))
    return sorted(schedule, key=lambda change: change[0])


def _specs(node):
    specs = getattr(node, '_checked_parameter_specs', None)
    if specs is None:
        specs = node._checked_parameter_specs = {}
        node.add_on_set_parameters_callback(lambda params: _check_change(node, params))
    return specs


def change_problem(node, name, value):
    """Why ``node`` refuses to change its parameter ``name`` to ``value`` at run time (the
    message a refused ``set_parameters`` gives), or None: only a declared live parameter
    changes, to a value it accepts."""
    specs = _specs(node)
    spec = specs.get(name)
    if spec is None:  # undeclared, or rclpy's own (use_sim_time: the node's clock)
        close = difflib.get_close_matches(name, sorted(specs), n=1)
        return (f'{node.get_name()}: no parameter {name!r} of its own'
                + (f' (did you mean {close[0]!r}?)' if close else ''))
    problem = spec.problem(value)
    if problem:
        return spec.message(node, value, problem)
    if not spec.live:
        live = sorted(s.name for s in specs.values() if s.live)
        return (f'{node.get_name()}: parameter {name!r} is read at start only: restart the '
                f'node with the new value (changed at run time: {", ".join(live) or "none"})')
    if spec.refuse is not None:
        reason = spec.refuse(value)
        if reason:
            return f'{node.get_name()}: parameter {name!r} = {value!r}: {reason}'
    return None


def _check_change(node, params):
    for param in params:
        if param.name not in node._checked_parameter_specs:
            continue  # being declared, or not one of ours
        reason = change_problem(node, param.name, param.value)
        if reason:
            node.get_logger().error(f'refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
    return SetParametersResult(successful=True)

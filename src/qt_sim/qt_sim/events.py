"""Faults and disturbances injected into the simulated world: validation and application.

An event is a :class:`qt_msgs.msg.SimEvent` (at run time, on ``sim/events``) or an entry of the
scenario's schedule (a dict with ``t`` [s] and the same fields). A rotor loss may ramp from its
current value to the new one over ``ramp_duration`` seconds; everything else is a step.
"""
import math

from qt_common.conventions import MOTOR_COUNT
from qt_msgs.msg import SimEvent

KINDS = {'rotor_loss': SimEvent.ROTOR_LOSS, 'wind': SimEvent.WIND,
         'mass_change': SimEvent.MASS_CHANGE, 'push': SimEvent.PUSH,
         'odom_dropout': SimEvent.ODOM_DROPOUT}
MAX_PAYLOAD = 5.0      # [kg]
MAX_OFFSET = 1.0       # [m] payload offset from the centre of mass
MAX_IMPULSE = 50.0     # [N s]
MAX_WIND = 60.0        # [m/s]


class EventError(ValueError):
    """An event that cannot be applied; the message says why."""


def _finite(*values):
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _norm(v):
    return math.sqrt(sum(c * c for c in v))


def check_event(kind, rotor, value, vector, ramp_duration):
    """Raise :class:`EventError` unless the event's fields are valid for its kind."""
    if not _finite(value, ramp_duration, *vector):
        raise EventError(f'non-finite field in event (value={value}, vector={vector}, '
                         f'ramp_duration={ramp_duration})')
    if ramp_duration < 0:
        raise EventError(f'ramp_duration {ramp_duration} s must be >= 0')
    if kind == SimEvent.ROTOR_LOSS:
        if not 1 <= rotor <= MOTOR_COUNT:
            raise EventError(f'rotor {rotor} does not exist (1..{MOTOR_COUNT})')
        if not 0.0 <= value <= 1.0:
            raise EventError(f'loss of effectiveness {value} is outside [0, 1]')
    elif kind == SimEvent.WIND:
        if _norm(vector) > MAX_WIND:
            raise EventError(f'wind speed {_norm(vector):.1f} m/s exceeds {MAX_WIND} m/s')
    elif kind == SimEvent.MASS_CHANGE:
        if not 0.0 <= value <= MAX_PAYLOAD:
            raise EventError(f'added mass {value} kg is outside [0, {MAX_PAYLOAD}]')
        if _norm(vector) > MAX_OFFSET:
            raise EventError(f'payload offset {vector} is more than {MAX_OFFSET} m away')
    elif kind == SimEvent.PUSH:
        if _norm(vector) > MAX_IMPULSE:
            raise EventError(f'impulse {_norm(vector):.1f} N s exceeds {MAX_IMPULSE} N s')
    elif kind == SimEvent.ODOM_DROPOUT:
        if value < 0:
            raise EventError(f'odom dropout of {value} s: the duration must be >= 0 (0: to the '
                             f'end)')
    else:
        raise EventError(f'unknown event kind {kind}')
    if ramp_duration > 0 and kind != SimEvent.ROTOR_LOSS:
        raise EventError('only rotor_loss events can ramp')


class EventApplier:
    """Applies events to a :class:`qt_sim.dynamics.Quadrotor` and advances rotor-loss ramps."""

    def __init__(self, model):
        self.model = model
        self.wind = (0.0, 0.0, 0.0)  # [m/s] the wind set by events, added to the wind models'
        self._ramps = {}  # rotor index -> (start time, start value, end value, duration)
        self._odom_dropout = None  # (start, end) [s] of a position-source dropout

    def apply(self, t, kind, rotor=0, value=0.0, vector=(0.0, 0.0, 0.0), ramp_duration=0.0):
        """Validate and apply an event at simulated time ``t`` [s]; return a description."""
        vector = tuple(vector)
        check_event(kind, rotor, value, vector, ramp_duration)
        model = self.model
        if kind == SimEvent.ROTOR_LOSS:
            i = rotor - 1
            if ramp_duration > 0:
                start = model.rotor_loss_of_effectiveness[i]
                self._ramps[i] = (t, start, value, ramp_duration)
                return f'rotor M{rotor} loss of effectiveness ramps to {value:.0%} in {ramp_duration:g} s'
            self._ramps.pop(i, None)
            model.rotor_loss_of_effectiveness[i] = value
            return f'rotor M{rotor} loss of effectiveness {value:.0%}'
        if kind == SimEvent.WIND:
            self.wind = vector
            return f'wind {vector} m/s'
        if kind == SimEvent.MASS_CHANGE:
            model.set_payload(value, vector)
            return f'payload {value} kg at {vector} m'
        if kind == SimEvent.ODOM_DROPOUT:
            self._odom_dropout = (t, t + value if value > 0 else math.inf)
            return f'odom stops for {value:g} s' if value > 0 else 'odom stops'
        model.apply_impulse(vector)
        return f'push {vector} N s'

    def apply_message(self, t, msg):
        return self.apply(t, msg.kind, msg.rotor, msg.value,
                          (msg.vector.x, msg.vector.y, msg.vector.z), msg.ramp_duration)

    def odom_lost(self, t):
        """True while a dropout keeps the position source silent at ``t`` [s]."""
        dropout = self._odom_dropout
        return dropout is not None and dropout[0] <= t + 1e-12 < dropout[1]

    def update(self, t):
        """Advance the rotor-loss ramps to simulated time ``t`` [s]."""
        for i, (start_t, start, end, duration) in list(self._ramps.items()):
            fraction = min(1.0, (t - start_t) / duration)
            self.model.rotor_loss_of_effectiveness[i] = start + (end - start) * fraction
            if fraction >= 1.0:
                del self._ramps[i]


def parse_schedule(entries):
    """Validate a scenario's event list; return it sorted by time as (t, kwargs) pairs."""
    schedule = []
    for n, entry in enumerate(entries):
        entry = dict(entry)
        try:
            t = float(entry.pop('t'))
            kind = KINDS[entry.pop('kind')]
        except KeyError as error:
            raise EventError(f'event {n}: missing or unknown {error}; kinds: {", ".join(KINDS)}')
        kwargs = {'kind': kind, 'rotor': int(entry.pop('rotor', 0)),
                  'value': float(entry.pop('value', 0.0)),
                  'vector': tuple(float(v) for v in entry.pop('vector', (0.0, 0.0, 0.0))),
                  'ramp_duration': float(entry.pop('ramp_duration', 0.0))}
        if entry:
            raise EventError(f'event {n}: unknown fields {sorted(entry)}')
        if not (math.isfinite(t) and t >= 0) or len(kwargs['vector']) != 3:
            raise EventError(f'event {n}: needs a time t >= 0 and a 3-vector')
        check_event(**kwargs)
        schedule.append((t, kwargs))
    return sorted(schedule, key=lambda item: item[0])

"""Success criteria of a scenario: the one schema, its validator, and their evaluation.

A scenario's ``success:`` maps criterion kinds to their fields (docs/SCENARIOS.md, "Success
criteria"). Every criterion also takes ``source`` (the thesis figure or table its threshold
comes from, or "ours") and ``expect`` (``pass``, the default, or ``fail``: a variant that the
thesis reports as a failure states the same criterion its success variant meets, and expects
it to fail). ``no_crash: true`` and ``motors_saturated: true|false`` are shorthands.

Times named ``after``/``by``/``within`` count from the run's start, except where a field says
"after the first event" (the first scheduled event of the scenario, or t = 0 without one) or
"after the fault" (the first ``rotor_loss`` event of that rotor, else the first event).
"Acquisition" is the first /target/track with the target detected.
"""
import math

import numpy as np

from qt_bringup.bag_reader import first_detection, horizontal_distance, odometry_positions
from qt_bringup.bag_reader import stamps, state_messages, tilts_deg
from qt_bringup.metrics import euler_from_quaternions, wrap_angle
from qt_common.conventions import rotation_matrix
from qt_common.geofence import Geofence

MODE_NAMES = ('SAFE', 'EMERGENCY', 'SAFE_ZONE', 'LANDING', 'LANDED')  # qt_msgs/SupervisorState


def mode_name(mode):
    """The name of a SupervisorState mode number (the number itself if unknown)."""
    return MODE_NAMES[mode] if 0 <= mode < len(MODE_NAMES) else str(mode)
GROUND = 0.05      # [m] altitude that counts as on the ground (the supervisor's landed_altitude)
FINAL_DESCENT = 0.3  # [m] touchdown tilt: the largest over the last descent below this height


class CriteriaError(ValueError):
    """A ``success:`` section that cannot be judged; the message names the field."""


def _number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _numbers(count):
    def check(value):
        return isinstance(value, list) and (count is None or len(value) == count) and all(
            _number(v) for v in value)
    return check


def _non_negative(value):
    return _number(value) and value >= 0


def _mode_list(value):
    return isinstance(value, list) and value and all(v in MODE_NAMES for v in value)


# kind -> {field: (check, accepted values, default; REQUIRED if it must be given)}
REQUIRED = object()
_TIME = (_number, 'a number [s]')
SCHEMA = {
    'no_crash': {},
    'max_position_error': {'below': (_non_negative, 'a number >= 0 [m]', REQUIRED),
                           'after': (*_TIME, 0.0), 'until': (*_TIME, math.inf)},
    'max_altitude_loss': {'below': (_non_negative, 'a number >= 0 [m]', REQUIRED)},
    'rmse': {'below': (_non_negative, 'a number >= 0 [m]', REQUIRED), 'after': (*_TIME, 0.0),
             'until': (*_TIME, math.inf)},
    'reach': {'position': (_numbers(3), '[x, y, z] [m]', REQUIRED),
              'by': (*_TIME, REQUIRED),
              'tolerance': (_non_negative, 'a number >= 0 [m]', REQUIRED)},
    'modes': {'sequence': (_mode_list, f'a list of {", ".join(MODE_NAMES)}', REQUIRED),
              'within': (_numbers(None), 'a list of numbers [s], one per mode', None)},
    'touchdown': {'max_speed': (_non_negative, 'a number >= 0 [m/s]', REQUIRED),
                  'max_tilt': (_non_negative, 'a number >= 0 [deg]', REQUIRED)},
    'fault_named': {'rotor': (lambda v: type(v) is int and 1 <= v <= 4, '1, 2, 3 or 4', REQUIRED),
                    'by': (_non_negative, 'a number [s] after the fault', REQUIRED),
                    'loe': (lambda v: _number(v) and 0 <= v <= 1, 'a number in [0, 1]', None),
                    'loe_tolerance': (_non_negative, 'a number >= 0', 0.1)},
    'motors_saturated': {'value': (lambda v: isinstance(v, bool), 'true or false', REQUIRED),
                         'after': (_number, 'a number [s] (default: the first event)', None)},
    'target_detected': {'at_least': (lambda v: _number(v) and 0 <= v <= 1,
                                     'a fraction in [0, 1] of the frames after acquisition',
                                     REQUIRED)},
    'target_distance': {'rms_below': (_non_negative, 'a number >= 0 [m] (after acquisition)',
                                      REQUIRED),
                        'fault_rms_below': (_non_negative, 'a number >= 0 [m] (after the '
                                            'first rotor_loss)', None),
                        'fault_window': (_non_negative, 'a number >= 0 [s]', 5.0)},
    'law_switches': {'count': (lambda v: type(v) is int and v >= 1, 'a whole number >= 1',
                               REQUIRED),
                     'window': (lambda v: _number(v) and v > 0, 'a number > 0 [s]', 2.0),
                     'margin': (_non_negative, 'a number >= 0 [m]', 0.05)},
    'waypoints': {'points': (lambda v: isinstance(v, list) and v and all(
                      _numbers(3)(p) for p in v), 'a list of [x, y, z] [m]', REQUIRED),
                  'tolerance': (_non_negative, 'a number >= 0 [m]', REQUIRED)},
    'heading': {'toward': (_numbers(2), '[x, y] [m]', REQUIRED),
                'within': (_non_negative, 'a number >= 0 [deg]', REQUIRED),
                'moving_above': (_non_negative, 'a number >= 0 [m/s]', 0.1)},
    'inside': {'box': (lambda v: _numbers(6)(v) and all(a < b for a, b in zip(v[:3], v[3:])),
                       '[x1, y1, z1, x2, y2, z2] [m], each lower bound below its upper',
                       REQUIRED)},
}
COMMON = {'source': (lambda v: isinstance(v, str), 'a string', 'ours'),
          'expect': (lambda v: v in ('pass', 'fail'), 'pass or fail', 'pass')}
# what each kind reads beyond the summary's own topics
EXTRA_TOPICS = {'fault_named': ('/observer/rotor_faults',),
                'target_detected': ('/target/track',),
                'target_distance': ('/target/track', '/target/odom'),
                'law_switches': ('/control/nominal',)}


def check_success(success):
    """{kind: {field: value}} with defaults filled in; CriteriaError names what is wrong."""
    if not isinstance(success, dict):
        raise CriteriaError(f'success must be a mapping of criteria, got {success!r}')
    checked = {}
    for kind, spec in success.items():
        if kind not in SCHEMA:
            raise CriteriaError(f'unknown success criterion {kind!r}; known: '
                                f'{", ".join(sorted(SCHEMA))}')
        if kind == 'no_crash' and spec is True:
            spec = {}
        elif kind == 'motors_saturated' and isinstance(spec, bool):
            spec = {'value': spec}
        if not isinstance(spec, dict):
            raise CriteriaError(f'success.{kind} must be a mapping of its fields '
                                f'({", ".join(SCHEMA[kind]) or "none"}), got {spec!r}')
        fields = {**SCHEMA[kind], **COMMON}
        unknown = sorted(map(str, set(spec) - set(fields)))
        if unknown:
            raise CriteriaError(f'success.{kind}: unknown field {unknown[0]!r}; it takes '
                                f'{", ".join(fields)}')
        values = {}
        for name, (check, accepted, default) in fields.items():
            if name not in spec:
                if default is REQUIRED:
                    raise CriteriaError(f'success.{kind}.{name} is missing: {accepted}')
                values[name] = default
            elif not check(spec[name]):
                raise CriteriaError(f'success.{kind}.{name} = {spec[name]!r}: must be {accepted}')
            else:
                values[name] = spec[name]
        if kind == 'modes' and values['within'] is not None and \
                len(values['within']) != len(values['sequence']):
            raise CriteriaError(f'success.modes.within needs one time per mode of the sequence '
                                f'({len(values["sequence"])}), got {len(values["within"])}')
        checked[kind] = values
    return checked


def topics(success):
    """The topics beyond the summary's own that these criteria read."""
    return tuple(sorted({t for kind in success for t in EXTRA_TOPICS.get(kind, ())}))


def _until(spec):
    return '' if math.isinf(spec['until']) else f' to {spec["until"]:g} s'


def describe(kind, spec):
    """One line: what the criterion states (for ``./qt scenarios`` and the report)."""
    text = {
        'no_crash': lambda s: 'no crash',
        'max_position_error': lambda s: f'position error below {s["below"]:g} m from '
                                        f'{s["after"]:g} s' + _until(s),
        'max_altitude_loss': lambda s: f'altitude loss below {s["below"]:g} m',
        'rmse': lambda s: f'position RMSE below {s["below"]:g} m from {s["after"]:g} s'
                          + _until(s),
        'reach': lambda s: f'within {s["tolerance"]:g} m of {s["position"]} from {s["by"]:g} s',
        'modes': lambda s: ' -> '.join(s['sequence']) + (
            '' if s['within'] is None else
            f' (within {", ".join(f"{w:g}" for w in s["within"])} s)'),
        'touchdown': lambda s: f'touchdown below {s["max_speed"]:g} m/s and '
                               f'{s["max_tilt"]:g} deg',
        'fault_named': lambda s: f'M{s["rotor"]} named within {s["by"]:g} s of its fault' + (
            '' if s['loe'] is None else f', LoE {s["loe"]:g} +- {s["loe_tolerance"]:g}'),
        'motors_saturated': lambda s: ('motors saturate' if s['value'] else 'no motor saturates')
                                      + (' after the first event' if s['after'] is None
                                         else f' after {s["after"]:g} s'),
        'target_detected': lambda s: f'target detected in {100 * s["at_least"]:g} % of the '
                                     'frames after acquisition',
        'target_distance': lambda s: f'horizontal distance to the target: RMS below '
                                     f'{s["rms_below"]:g} m after acquisition' + (
            '' if s['fault_rms_below'] is None else
            f', below {s["fault_rms_below"]:g} m in the {s["fault_window"]:g} s after the '
            'rotor fault'),
        'law_switches': lambda s: f'{s["count"]} changes of control law, the position error '
                                  f'in the {s["window"]:g} s after each within '
                                  f'{s["margin"]:g} m of the larger steady error of the two '
                                  'laws',
        'waypoints': lambda s: f'reaches {len(s["points"])} waypoints in order, each within '
                               f'{s["tolerance"]:g} m',
        'heading': lambda s: f'heading within {s["within"]:g} deg of the bearing to '
                             f'{s["toward"]} while moving faster than '
                             f'{s["moving_above"]:g} m/s',
        'inside': lambda s: f'stays inside the box {s["box"]}',
    }[kind](spec)
    expected = ' (expected to fail)' if spec['expect'] == 'fail' else ''
    return f'{text}{expected} [{spec["source"]}]'


# ----------------------------------------------------------------------------- evaluation
def evaluate(success, messages, figures, events=()):
    """[(kind, passed, detail)] of checked criteria against a run's decoded ``messages`` and
    its summary ``figures`` (summary.flight_figures); ``passed`` already accounts for
    ``expect``."""
    results = []
    for kind, spec in success.items():
        start = _start(kind, spec, events)
        try:
            held, detail = _JUDGES[kind](spec, messages, figures, start)
        except _Missing as missing:  # neither held nor failed: the run fails
            results.append((kind, False, f'cannot be judged: {missing}'))
            continue
        if spec['expect'] == 'fail':
            detail = f'{detail} (expected to fail: {"it did not" if held else "it did"})'
            held = not held
        results.append((kind, held, detail))
    return results


def _start(kind, spec, events):
    """The time [s] a criterion counts from: the first event, for fault_named the first loss of
    its rotor (else the first event), for target_distance the first rotor_loss (None without
    one); t = 0 without events."""
    losses = [e for e in events if e.get('kind') == 'rotor_loss' and (
        kind != 'fault_named' or e.get('rotor') == spec['rotor'])]
    if kind == 'target_distance':
        return min((float(e['t']) for e in losses), default=None)
    return min((float(e['t']) for e in losses or events), default=0.0)


class _Missing(Exception):
    """What a criterion needs is not in the bag."""


def _need(messages, topic):
    found = messages.get(topic)
    if not found:
        raise _Missing(f'no {topic} recorded')
    return found


def _errors(figures):
    """(t [s], position error norms [m]) that summary.flight_figures computed."""
    if '_errors' not in figures:
        raise _Missing('no odom or reference recorded')
    return figures['_errors']


def _no_crash(spec, messages, figures, start):
    crashed = figures.get('crashed')
    if crashed is None:
        raise _Missing('no /sim/status recorded')
    return not crashed, 'no crash' if not crashed else f'crashed: {figures["crash_reason"]}'


def _window(figures, spec):
    t, norm = _errors(figures)
    window = norm[(t >= spec['after']) & (t < spec['until'])]
    if not window.size:
        raise _Missing('no sample in the window')
    return window


def _max_position_error(spec, messages, figures, start):
    worst = float(_window(figures, spec).max())
    return worst < spec['below'], (f'largest position error from {spec["after"]:g} s'
                                   f'{_until(spec)}: {worst:.4f} m (limit {spec["below"]:g} m)')


def _max_altitude_loss(spec, messages, figures, start):
    response = figures.get('disturbance_response')
    if not response:
        raise _Missing('no scheduled event to measure the loss from')
    loss = response['max_altitude_loss']
    return loss < spec['below'], (f'largest altitude loss after {response["event_time"]:g} s: '
                                  f'{loss:.3f} m (limit {spec["below"]:g} m)')


def _rmse(spec, messages, figures, start):
    value = float(np.sqrt(np.mean(_window(figures, spec) ** 2)))
    return value < spec['below'], f'position RMSE {value:.4f} m (limit {spec["below"]:g} m)'


def _states(messages):
    states = state_messages(messages)
    if not states:
        raise _Missing('no /sim/ground_truth or /odom recorded')
    return states


def _reach(spec, messages, figures, start):
    t, position = odometry_positions(_states(messages))
    distance = np.linalg.norm(position[t >= spec['by']] - np.array(spec['position']), axis=1)
    if not distance.size:
        raise _Missing(f'the run ended before {spec["by"]:g} s')
    worst = float(distance.max())
    return worst <= spec['tolerance'], (f'largest distance from {spec["position"]} after '
                                        f'{spec["by"]:g} s: {worst:.3f} m (tolerance '
                                        f'{spec["tolerance"]:g} m)')


def mode_changes(states):
    """[(t [s], mode name)] of each mode the supervisor entered after its first state (decoded
    qt_msgs/SupervisorState messages)."""
    changes, last = [], states[0].mode if states else None
    for state, t in zip(states, stamps(states)):
        if state.mode != last:
            changes.append((float(t), mode_name(state.mode)))
            last = state.mode
    return changes


def _modes(spec, messages, figures, start):
    changes = mode_changes(_need(messages, '/supervisor/state'))
    seen = ', '.join(f'{mode} at {t:.2f} s' for t, mode in changes) or 'SAFE throughout'
    later = [(t, mode) for t, mode in changes if t >= start]
    since, index = start, 0
    for position, wanted in enumerate(spec['sequence']):
        while index < len(later) and later[index][1] != wanted:
            index += 1
        if index == len(later):
            return False, f'{wanted} never entered after {since:g} s ({seen})'
        t = later[index][0]
        if spec['within'] is not None and t - since > spec['within'][position]:
            return False, (f'{wanted} entered {t - since:.2f} s after the previous step, limit '
                           f'{spec["within"][position]:g} s ({seen})')
        since, index = t, index + 1
    return True, seen


def _touchdown(spec, messages, figures, start):
    t, position = odometry_positions(_states(messages))
    z = position[:, 2]
    if z[-1] > GROUND:
        return False, f'not on the ground at the end (altitude {z[-1]:.2f} m)'
    above = np.flatnonzero(z > FINAL_DESCENT)
    last_descent = slice(above[-1] + 1 if above.size else 0, None)
    tilt = float(max(tilts_deg(_states(messages)[last_descent]), default=0.0))
    speed = figures.get('max_impact_speed')
    if speed is None:
        raise _Missing('no /sim/status recorded')
    held = speed < spec['max_speed'] and tilt < spec['max_tilt']
    return held, (f'touchdown at {speed:.2f} m/s (limit {spec["max_speed"]:g}), largest tilt '
                  f'below {FINAL_DESCENT:g} m {tilt:.1f} deg (limit {spec["max_tilt"]:g})')


def _fault_named(spec, messages, figures, start):
    estimates = _need(messages, '/observer/rotor_faults')
    t = stamps(estimates)
    named = [ti for ti, e in zip(t, estimates) if ti >= start and e.faulty_rotor == spec['rotor']]
    if not named:
        return False, f'M{spec["rotor"]} never named after {start:g} s'
    delay = float(named[0]) - start
    held = delay <= spec['by']
    detail = f'M{spec["rotor"]} named {delay:.2f} s after {start:g} s (limit {spec["by"]:g} s)'
    if spec['loe'] is not None:
        final = float(estimates[-1].loss_of_effectiveness[spec['rotor'] - 1])
        held = held and abs(final - spec['loe']) <= spec['loe_tolerance']
        detail += f', final LoE estimate {final:.3f} (wanted {spec["loe"]:g} +- ' \
                  f'{spec["loe_tolerance"]:g})'
    return held, detail


def _motors_saturated(spec, messages, figures, start):
    commands = _need(messages, '/motors/command')
    after = start if spec['after'] is None else spec['after']
    count = sum(any(m.saturated) for m, t in zip(commands, stamps(commands)) if t >= after)
    held = (count > 0) == spec['value']
    return held, f'{count} steps with a saturated motor after {after:g} s'


def _acquisition(messages):
    """(detected flags, stamps [s] of the tracks, the stamp of the first detection)."""
    tracks = _need(messages, '/target/track')
    acquired = first_detection(tracks)
    if acquired is None:
        raise _Missing('the target was never detected')
    return np.array([m.detected for m in tracks], dtype=bool), stamps(tracks), acquired


def _target_detected(spec, messages, figures, start):
    detected, t, acquired = _acquisition(messages)
    share = float(detected[t >= acquired].mean())
    return share >= spec['at_least'], (f'detected in {100 * share:.1f} % of the frames after '
                                       f'acquisition at {acquired:.2f} s (at least '
                                       f'{100 * spec["at_least"]:g} %)')


def _target_distance(spec, messages, figures, start):
    _, _, acquired = _acquisition(messages)
    t, position = odometry_positions(_states(messages))
    gap = horizontal_distance(t, position, _need(messages, '/target/odom'))
    after = gap[t >= acquired]
    if not after.size:
        raise _Missing('no vehicle state after the acquisition')
    rms = float(np.sqrt(np.mean(after ** 2)))
    held = rms < spec['rms_below']
    detail = (f'horizontal distance RMS {rms:.3f} m after acquisition at {acquired:.2f} s '
              f'(limit {spec["rms_below"]:g} m)')
    if spec['fault_rms_below'] is not None:
        if start is None:
            raise _Missing('fault_rms_below needs a rotor_loss event')
        window = gap[(t >= max(start, acquired)) & (t < start + spec['fault_window'])]
        if not window.size:
            raise _Missing('no sample in the window after the fault')
        fault_rms = float(np.sqrt(np.mean(window ** 2)))
        held = held and fault_rms < spec['fault_rms_below']
        detail += (f', {fault_rms:.3f} m in {start:g}-{start + spec["fault_window"]:g} s '
                   f'(limit {spec["fault_rms_below"]:g} m)')
    return held, detail


def law_changes(efforts):
    """[(t [s], law before, law after)] of each change of the law named in decoded
    qt_msgs/ControlEffort messages."""
    changes = []
    for previous, effort, t in zip(efforts, efforts[1:], stamps(efforts)[1:]):
        if effort.law != previous.law:
            changes.append((float(t), previous.law, effort.law))
    return changes


def _law_switches(spec, messages, figures, start):
    """Each change's transient (the largest error in the ``window`` after it) against the
    steady errors of the laws before and after it (the largest in the last ``window`` of
    their stretch of the flight)."""
    changes = law_changes(_need(messages, '/control/nominal'))
    named = ', '.join(f'{a} -> {b} at {t:.3f} s' for t, a, b in changes) or 'none'
    if len(changes) != spec['count']:
        return False, f'{len(changes)} changes of law ({named}), wanted {spec["count"]}'
    t, norm = _errors(figures)
    window = spec['window']
    ends = [t[0]] + [c[0] for c in changes] + [t[-1]]

    def largest(a, b):
        inside = norm[(t >= a) & (t < b)]
        if not inside.size:
            raise _Missing(f'no position error recorded in {a:g}-{b:g} s')
        return float(inside.max())

    if any(b - a < 2 * window for a, b in zip(ends, ends[1:])):
        raise _Missing(f'a law flies less than twice the window ({window:g} s) between the '
                       f'changes ({named})')
    steady = [largest(b - window, b) for b in ends[1:]]
    held, lines = True, []
    for (at, before, after), steady_before, steady_after in zip(changes, steady, steady[1:]):
        transient = largest(at, at + window)
        limit = max(steady_before, steady_after) + spec['margin']
        held = held and transient <= limit
        lines.append(f'{before} -> {after} at {at:.3f} s: {transient:.3f} m (steady '
                     f'{steady_before:.3f} and {steady_after:.3f} m, limit {limit:.3f} m)')
    return held, '; '.join(lines)


def _waypoints(spec, messages, figures, start):
    t, position = odometry_positions(_states(messages))
    since, lines = 0, []
    for n, point in enumerate(spec['points']):
        distance = np.linalg.norm(position[since:] - np.array(point), axis=1)
        close = np.flatnonzero(distance <= spec['tolerance'])
        if not close.size:
            nearest = float(distance.min()) if distance.size else math.inf
            return False, '; '.join(lines + [f'waypoint {n} {point} never within '
                                              f'{spec["tolerance"]:g} m (nearest {nearest:.3f} '
                                              f'm)'])
        since += int(close[0])
        lines.append(f'waypoint {n} at {t[since]:.2f} s')
    return True, '; '.join(lines)


def _headings(states):
    """(yaw [rad], horizontal speed [m/s] in map) of decoded nav_msgs/Odometry messages (their
    twist is in the body frame)."""
    quaternions = [(m.pose.pose.orientation.w, m.pose.pose.orientation.x,
                    m.pose.pose.orientation.y, m.pose.pose.orientation.z) for m in states]
    yaw = euler_from_quaternions(quaternions)[:, 2]
    speed = [math.hypot(*(np.array(rotation_matrix(q)) @ (v.x, v.y, v.z))[:2])
             for q, v in zip(quaternions, (m.twist.twist.linear for m in states))]
    return yaw, np.array(speed)


def _heading(spec, messages, figures, start):
    states = _states(messages)
    t, position = odometry_positions(states)
    yaw, speed = _headings(states)
    bearing = np.arctan2(spec['toward'][1] - position[:, 1], spec['toward'][0] - position[:, 0])
    error = np.degrees(np.abs(wrap_angle(yaw - bearing)))[speed > spec['moving_above']]
    if not error.size:
        raise _Missing(f'the vehicle never moved faster than {spec["moving_above"]:g} m/s')
    worst = float(error.max())
    return worst <= spec['within'], (f'largest heading error while moving: {worst:.1f} deg '
                                     f'(limit {spec["within"]:g} deg, {error.size} samples)')


def _inside(spec, messages, figures, start):
    _, position = odometry_positions(_states(messages))
    box = Geofence.from_flat(spec['box'])
    worst = max((box.distance_outside(p) for p in position), default=0.0)
    return worst == 0.0, ('inside the box throughout' if worst == 0.0 else
                          f'{worst:.3f} m outside the box at most')


_JUDGES = {'no_crash': _no_crash, 'max_position_error': _max_position_error,
           'max_altitude_loss': _max_altitude_loss, 'rmse': _rmse, 'reach': _reach,
           'modes': _modes, 'touchdown': _touchdown, 'fault_named': _fault_named,
           'motors_saturated': _motors_saturated, 'target_detected': _target_detected,
           'target_distance': _target_distance, 'law_switches': _law_switches,
           'waypoints': _waypoints, 'heading': _heading, 'inside': _inside}

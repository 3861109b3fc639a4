"""Success criteria (qt_bringup.criteria): the schema refuses bad criteria naming the field, and
each kind judges recorded messages as it states, ``expect: fail`` included (no ROS needed)."""
import math
from types import SimpleNamespace as N

import numpy as np
import pytest

from qt_bringup.criteria import SCHEMA, CriteriaError, check_success, describe, evaluate
from qt_bringup.scenario import ScenarioError, load_scenario

DT = 0.01


def stamp(t):
    return N(header=N(stamp=N(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))


def pose(t, z, tilt_deg=0.0):
    half = math.radians(tilt_deg) / 2
    message = stamp(t)
    message.pose = N(pose=N(position=N(x=0.0, y=0.0, z=z),
                            orientation=N(x=math.sin(half), y=0.0, z=0.0, w=math.cos(half))))
    return message


def flight(mode_times=(), saturated_at=(), named_at=None, final_loe=0.0, land=True):
    """Decoded messages of a 10 s flight: hover at 1 m, then (``land``) down to the ground from
    8 s tilted 3 deg; supervisor modes entered at ``mode_times`` [(t, mode number)]."""
    t = np.arange(0.0, 10.0, DT)
    z = np.where(t < 8.0, 1.0, np.maximum(0.0, 1.0 - (t - 8.0))) if land else np.ones_like(t)
    modes = []
    for ti in t:
        entered = [m for when, m in mode_times if when <= ti]
        modes.append(N(mode=entered[-1] if entered else 0, **vars(stamp(ti))))
    faults = [N(faulty_rotor=1 if named_at is not None and ti >= named_at else 0,
                loss_of_effectiveness=(final_loe, 0.0, 0.0, 0.0), **vars(stamp(ti))) for ti in t]
    commands = [N(saturated=(any(abs(ti - s) < DT / 2 for s in saturated_at),) + (False,) * 3,
                  **vars(stamp(ti))) for ti in t]
    messages = {'/sim/ground_truth': [pose(ti, zi, 3.0 if ti >= 8.0 else 0.0)
                                      for ti, zi in zip(t, z)],
                '/supervisor/state': modes, '/observer/rotor_faults': faults,
                '/motors/command': commands}
    figures = {'crashed': False, 'crash_reason': '', 'max_impact_speed': 0.4,
               '_errors': (t, np.where(t < 2.0, 0.5, 0.05)),
               'disturbance_response': {'event_time': 4.0, 'max_altitude_loss': 0.12}}
    return messages, figures


def judge(success, *args, **kwargs):
    messages, figures = flight(*args, **kwargs)
    return {kind: (held, detail) for kind, held, detail in evaluate(
        check_success(success), messages, figures, events=[{'t': 4.0}])}


@pytest.mark.parametrize('success, named', [
    ({'no_such': {}}, 'unknown success criterion'),
    ({'rmse': {'after': 1.0}}, 'success.rmse.below is missing'),
    ({'rmse': {'below': 'small'}}, 'success.rmse.below'),
    ({'rmse': {'below': 0.1, 'befor': 2.0}}, "unknown field 'befor'"),
    ({'modes': {'sequence': ['EMERGENCY', 'LANDIN']}}, 'success.modes.sequence'),
    ({'modes': {'sequence': ['EMERGENCY'], 'within': [1.0, 2.0]}}, 'one time per mode'),
    ({'fault_named': {'rotor': 5, 'by': 1.0}}, 'success.fault_named.rotor'),
    ({'no_crash': {'expect': 'maybe'}}, 'success.no_crash.expect'),
    ({'touchdown': 1.0}, 'success.touchdown must be a mapping'),
    ({'reach': {'position': [1, 2], 'by': 3, 'tolerance': 0.1}}, 'success.reach.position'),
    ({'fault_named': {'rotor': True, 'by': 1.0}}, 'success.fault_named.rotor'),
    ({'fault_named': {'rotor': 1, 'by': 1.0, 'loe': 1.5}}, 'success.fault_named.loe'),
    ({'rmse': {'below': -0.1}}, 'success.rmse.below'),
    ({'rmse': {1: 2, 'below': 0.1}}, "unknown field '1'"),
    ({'inside': {'box': [0, 0, 0, 1, -1, 1]}}, 'each lower bound below its upper'),
])
def test_bad_criteria_are_refused_naming_the_field(success, named):
    with pytest.raises(CriteriaError, match=named.replace('.', r'\.').replace('(', r'\(')):
        check_success(success)


def test_a_scenario_file_with_a_bad_criterion_is_refused_at_load(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('setpoints: [[0, 0, 0, 1, 0]]\nsuccess: {touchdown: {max_speed: 1}}\n')
    with pytest.raises(ScenarioError, match='success.touchdown.max_tilt is missing'):
        load_scenario(str(path))


def test_shorthands_and_defaults_fill_every_field():
    checked = check_success({'no_crash': True, 'motors_saturated': False})
    assert checked['no_crash'] == {'source': 'ours', 'expect': 'pass'}
    assert checked['motors_saturated']['value'] is False
    assert checked['motors_saturated']['after'] is None
    for kind in SCHEMA:  # every kind describes itself in one line
        special = {'position': [0.0, 0.0, 0.0], 'sequence': ['LANDED'], 'rotor': 1,
                   'count': 1, 'value': True, 'points': [[0.0, 0.0, 0.0]],
                   'toward': [0.0, 0.0], 'box': [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]}
        required = {name: special.get(name, 1.0)
                    for name, (_, _, default) in SCHEMA[kind].items()
                    if default is not None and not isinstance(default, (float, str))}
        line = describe(kind, check_success({kind: required})[kind])
        assert line.endswith('[ours]') and '\n' not in line


def test_each_kind_holds_on_a_flight_that_meets_it():
    result = judge({
        'no_crash': True,
        'max_position_error': {'after': 2.0, 'below': 0.1},
        'max_altitude_loss': {'below': 0.2},
        'rmse': {'after': 2.0, 'below': 0.06},
        'reach': {'position': [0.0, 0.0, 0.0], 'by': 9.1, 'tolerance': 0.01},
        'modes': {'sequence': ['EMERGENCY', 'LANDING', 'LANDED'], 'within': [0.5, 1.0, 5.0]},
        'touchdown': {'max_speed': 1.0, 'max_tilt': 5.0},
        'fault_named': {'rotor': 1, 'by': 0.3, 'loe': 0.6, 'loe_tolerance': 0.05},
        'motors_saturated': True,
    }, mode_times=[(4.3, 1), (5.0, 3), (9.2, 4)], saturated_at=[5.0], named_at=4.2,
        final_loe=0.58)
    failed = {kind: detail for kind, (held, detail) in result.items() if not held}
    assert not failed


def test_each_kind_fails_a_flight_that_misses_it():
    result = judge({
        'max_position_error': {'after': 1.0, 'below': 0.1},
        'max_altitude_loss': {'below': 0.1},
        'rmse': {'after': 0.0, 'below': 0.06},
        'reach': {'position': [0.0, 0.0, 0.0], 'by': 8.5, 'tolerance': 0.01},
        'modes': {'sequence': ['EMERGENCY', 'LANDING'], 'within': [0.2, 1.0]},
        'touchdown': {'max_speed': 0.3, 'max_tilt': 5.0},
        'fault_named': {'rotor': 1, 'by': 0.3, 'loe': 0.4},
        'motors_saturated': False,
    }, mode_times=[(4.3, 1), (5.0, 3)], saturated_at=[5.0], named_at=4.2, final_loe=0.58)
    held = {kind: detail for kind, (ok, detail) in result.items() if ok}
    assert not held
    assert 'EMERGENCY entered 0.30 s after' in result['modes'][1]


def test_modes_in_the_wrong_order_and_a_vehicle_still_flying_fail():
    result = judge({'modes': {'sequence': ['LANDING', 'EMERGENCY']},
                    'touchdown': {'max_speed': 1.0, 'max_tilt': 45.0}},
                   mode_times=[(4.3, 1), (5.0, 3)], land=False)
    assert result['modes'] == (False, 'EMERGENCY never entered after 5 s (EMERGENCY at '
                                      '4.30 s, LANDING at 5.00 s)')
    assert not result['touchdown'][0] and 'not on the ground' in result['touchdown'][1]


def test_modes_count_from_the_first_event_and_each_entry_once():
    """An EMERGENCY before the first event (4 s) does not meet the sequence, and one LANDING
    entry does not meet [LANDING, LANDING]."""
    early = judge({'modes': {'sequence': ['EMERGENCY']}}, mode_times=[(3.0, 1), (5.0, 3)])
    assert early['modes'] == (False, 'EMERGENCY never entered after 4 s (EMERGENCY at 3.00 s, '
                                     'LANDING at 5.00 s)')
    twice = judge({'modes': {'sequence': ['LANDING', 'LANDING']}}, mode_times=[(5.0, 3)])
    assert not twice['modes'][0]


def test_expect_fail_passes_when_the_criterion_fails_and_fails_when_it_holds():
    """A failure variant (the plain law at 60 %) states the criterion its success variant
    meets and expects it to fail."""
    crashed = flight()
    crashed[1].update(crashed=True, crash_reason='tilt beyond 90 deg')
    success = check_success({'no_crash': {'expect': 'fail', 'source': 'Fig. 5.20'}})
    [(_, held, detail)] = evaluate(success, *crashed)
    assert held and 'expected to fail: it did' in detail
    [(_, held, _)] = evaluate(success, *flight())
    assert not held


def test_a_criterion_whose_topic_was_not_recorded_fails_saying_so():
    messages, figures = flight()
    del messages['/observer/rotor_faults']
    [(_, held, detail)] = evaluate(check_success({'fault_named': {'rotor': 1, 'by': 1.0}}),
                                   messages, figures)
    assert not held and detail == 'cannot be judged: no /observer/rotor_faults recorded'


def pursuit(lag, blind_share=0.0, fault_lag=None):
    """Decoded messages of a 10 s pursuit: the target on the x axis at 0.5 m/s, the vehicle
    ``lag`` [m] behind it (``fault_lag`` from 6 s), the target seen from 2 s except in
    ``blind_share`` of the frames after that (every n-th frame missed)."""
    t = np.arange(0.0, 10.0, DT)
    target = 0.5 * t
    behind = np.where((t >= 6.0) & (fault_lag is not None), fault_lag or 0.0, lag)
    frames = np.arange(0.0, 10.0, 1 / 30)
    missed = set()
    if blind_share:
        missed = set(np.flatnonzero(frames >= 2.0)[1::round(1 / blind_share)])
    tracks = [N(detected=bool(tf >= 2.0 and i not in missed), **vars(stamp(tf)))
              for i, tf in enumerate(frames)]

    def at(t_i, x):
        message = pose(t_i, 1.5)
        message.pose.pose.position.x = x
        return message
    messages = {'/sim/ground_truth': [at(ti, xi - b) for ti, xi, b in zip(t, target, behind)],
                '/target/odom': [at(ti, xi) for ti, xi in zip(t[::2], target[::2])],
                '/target/track': tracks}
    return messages, {'crashed': False}


def test_the_target_criteria_count_from_acquisition_and_the_fault():
    success = check_success({
        'target_detected': {'at_least': 0.95},
        'target_distance': {'rms_below': 0.15, 'fault_rms_below': 0.25, 'fault_window': 2.0}})
    events = [{'t': 1.0, 'kind': 'push'}, {'t': 6.0, 'kind': 'rotor_loss', 'rotor': 2}]

    def results(*args, **kwargs):
        messages, figures = pursuit(*args, **kwargs)
        return {kind: (held, detail)
                for kind, held, detail in evaluate(success, messages, figures, events)}
    good = results(0.05, blind_share=0.02, fault_lag=0.2)
    assert good['target_detected'][0] and good['target_distance'][0], good
    assert 'acquisition at 2.00 s' in good['target_detected'][1]
    assert '6-8 s' in good['target_distance'][1]
    assert not results(0.05, blind_share=0.1)['target_detected'][0]
    assert not results(0.2)['target_distance'][0]
    assert not results(0.05, fault_lag=0.3)['target_distance'][0]


def test_fault_named_counts_from_the_loss_of_its_rotor():
    """The first event is a push at 1 s; M1 is lost at 4 s and named at 4.2 s: 0.2 s."""
    messages, figures = flight(named_at=4.2)
    events = [{'t': 1.0, 'kind': 'push'}, {'t': 3.0, 'kind': 'rotor_loss', 'rotor': 2},
              {'t': 4.0, 'kind': 'rotor_loss', 'rotor': 1}]
    [(_, held, detail)] = evaluate(check_success({'fault_named': {'rotor': 1, 'by': 0.3}}),
                                   messages, figures, events)
    assert held and 'named 0.20 s after 4 s' in detail


def test_a_target_never_seen_cannot_be_judged():
    messages, figures = pursuit(0.05)
    for track in messages['/target/track']:
        track.detected = False
    [(_, held, detail)] = evaluate(check_success({'target_detected': {'at_least': 0.5}}),
                                   messages, figures, [])
    assert not held and 'never detected' in detail


def test_a_fault_window_without_a_rotor_loss_cannot_be_judged():
    messages, figures = pursuit(0.05)
    success = check_success({'target_distance': {'rms_below': 0.15, 'fault_rms_below': 0.25}})
    [(_, held, detail)] = evaluate(success, messages, figures, [{'t': 1.0, 'kind': 'push'}])
    assert not held and 'needs a rotor_loss event' in detail


def switching(bump=0.0, at=(4.0, 8.0)):
    """Decoded /control/nominal and figures of a 12 s flight whose law changes at ``at``: the
    error is 0.10 m under law a, 0.05 m under b, 0.08 m under c, plus ``bump`` [m] for 0.2 s
    after the first change."""
    t = np.arange(0.0, 12.0, DT)
    laws = np.where(t < at[0], 'a', np.where(t < at[1], 'b', 'c'))
    error = np.select([t < at[0], t < at[1]], [0.10, 0.05], 0.08)
    error = error + np.where((t >= at[0]) & (t < at[0] + 0.2), bump, 0.0)
    efforts = [N(law=str(law), **vars(stamp(ti))) for ti, law in zip(t, laws)]
    return {'/control/nominal': efforts}, {'_errors': (t, error)}


def test_law_switches_compare_each_transient_with_the_steady_errors_around_it():
    success = check_success({'law_switches': {'count': 2, 'window': 1.5, 'margin': 0.05}})

    def judged(*args, **kwargs):
        [(_, held, detail)] = evaluate(success, *switching(*args, **kwargs))
        return held, detail
    held, detail = judged()
    assert held and 'a -> b at 4.000 s: 0.050 m (steady 0.100 and 0.050 m, limit 0.150 m)' \
        in detail, detail
    assert judged(bump=0.099)[0]
    held, detail = judged(bump=0.101)  # 0.151 m after the first change: over its limit
    assert not held and 'a -> b at 4.000 s: 0.151 m' in detail
    held, detail = evaluate(check_success({'law_switches': {'count': 3}}), *switching())[0][1:]
    assert not held and detail == '2 changes of law (a -> b at 4.000 s, b -> c at 8.000 s), ' \
        'wanted 3'
    held, detail = judged(at=(4.0, 6.5))  # b flies 2.5 s: less than two windows
    assert not held and detail.startswith('cannot be judged: a law flies less than twice')


def along_x(yaw=0.0):
    """Decoded /sim/ground_truth of a vehicle flying (0, 0, 1) -> (2, 0, 1) at 0.5 m/s in 4 s,
    heading ``yaw`` [rad], then hovering 1 s."""
    messages = []
    for ti in np.arange(0.0, 5.0, DT):
        message = pose(ti, 1.0)
        message.pose.pose.position.x = min(2.0, 0.5 * ti)
        message.pose.pose.orientation = N(w=math.cos(yaw / 2), x=0.0, y=0.0,
                                          z=math.sin(yaw / 2))
        message.twist = N(twist=N(linear=N(x=0.5 if ti < 4.0 else 0.0, y=0.0, z=0.0)))
        messages.append(message)
    return {'/sim/ground_truth': messages}, {'crashed': False}


def test_waypoints_heading_and_inside_judge_the_path_flown():
    def judged(success, yaw=0.0):
        return {kind: (held, detail) for kind, held, detail in
                evaluate(check_success(success), *along_x(yaw))}
    good = judged({'waypoints': {'points': [[0, 0, 1], [1, 0, 1], [2, 0, 1]], 'tolerance': 0.05},
                   'heading': {'toward': [10.0, 0.0], 'within': 5.0},
                   'inside': {'box': [-1, -1, 0, 3, 1, 2]}})
    assert all(held for held, _ in good.values()), good
    assert 'waypoint 1 at 1.90 s' in good['waypoints'][1]  # 0.05 m before it
    bad = judged({'waypoints': {'points': [[2, 0, 1], [0, 0, 1]], 'tolerance': 0.05},
                  'heading': {'toward': [0.0, 10.0], 'within': 5.0},
                  'inside': {'box': [-1, -1, 0, 1.5, 1, 2]}})
    assert not any(held for held, _ in bad.values()), bad
    assert 'waypoint 1 [0, 0, 1] never within 0.05 m' in bad['waypoints'][1]
    assert '0.500 m outside the box' in bad['inside'][1]
    assert not judged({'heading': {'toward': [10.0, 0.0], 'within': 5.0}}, yaw=0.2)[
        'heading'][0]  # 11.5 deg off while moving
    still = judged({'heading': {'toward': [10.0, 0.0], 'within': 5.0, 'moving_above': 1.0}})
    assert not still['heading'][0] and 'never moved faster than 1 m/s' in still['heading'][1]

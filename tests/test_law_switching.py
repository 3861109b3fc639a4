"""Scheduled parameter changes and mid-air law switching (issue 20, items 2 and 3).

``law_switching`` is flown once as the library has it: a circle flown by linear feedback,
switched at 6 s to quaternion backstepping and at 12 s to nested saturation by set_parameter
events; the bag must show each switch at the step stamped t, no bump (its criterion), and the
change logged and announced. A 2 s wind hover switches the observer's compensation on by a
scheduled change at 1 s. Bad set_parameter events are refused by the checks `qt run` makes
before anything starts (in-process here; test_run_refusals has the command's exit 2).
"""
import json

import pytest
import yaml

from conftest import ROOT, qt_run
from qt_bringup.bag_reader import read_messages
from qt_bringup.run_parameters import check_parameters, run_parameters
from qt_bringup.scenario import ScenarioError, load_scenario
from qt_common.conventions import stamp_to_ns

SWITCHES = {6_000_000_000: 'quaternion_backstepping', 12_000_000_000: 'nested_saturation'}
ENABLED_AT = 1_000_000_000  # [ns] the observer's scheduled change


@pytest.fixture(scope='module')
def switching(tmp_path_factory):
    out = tmp_path_factory.mktemp('law_switching') / 'run'
    result = qt_run('law_switching', '--out', str(out))
    summary = json.loads((out / 'summary.json').read_text())
    messages = read_messages(out / 'bag', ['/control/nominal', '/rosout', '/parameter_events'])
    return result, summary, messages


def test_it_switches_without_a_bump(switching):
    result, summary, _ = switching
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    criteria = {c['name']: c for c in summary['criteria']}
    assert criteria['law_switches']['passed'], criteria['law_switches']
    assert summary['outcome'] == 'passed' and summary['problems'] == []


def test_each_law_takes_over_at_the_step_stamped_t(switching):
    efforts = switching[2]['/control/nominal']
    laws = [(stamp_to_ns(m.header.stamp), m.law) for m in efforts]
    changes = [(stamp, law) for (_, before), (stamp, law) in zip(laws, laws[1:])
               if law != before]
    assert changes == sorted(SWITCHES.items())
    assert laws[0][1] == 'linear_feedback'
    assert all(m.valid for m in efforts)


def test_each_change_is_logged_and_announced(switching):
    messages = switching[2]
    logged = [r.msg for r in messages['/rosout'] if r.name == 'controller']
    assert 'law linear_feedback -> quaternion_backstepping from the step at 6.000 s' in logged
    assert 'law quaternion_backstepping -> nested_saturation from the step at 12.000 s' in logged
    announced = [p.value.string_value for e in messages['/parameter_events']
                 if e.node == '/controller' for p in e.changed_parameters if p.name == 'law']
    assert announced == list(SWITCHES.values())


@pytest.fixture(scope='module')
def observer_switched_on(tmp_path_factory):
    """ch5_wind_hover's graph, airborne, 2 s, the compensation off until a change at 1 s."""
    root = tmp_path_factory.mktemp('observer_on')
    with open(f'{ROOT}/src/qt_bringup/scenarios/ch5_wind_hover.yaml', encoding='utf-8') as stream:
        scenario = yaml.safe_load(stream)
    scenario.update(duration=2.0, initial_state={'position': [0.0, 0.0, 1.0], 'yaw': 0.0},
                    events=[{'t': ENABLED_AT / 1e9, 'kind': 'set_parameter', 'node': 'observer',
                             'name': 'enabled', 'value': True}],
                    success={'no_crash': True})
    scenario['nodes']['observer']['enabled'] = False
    path = root / 'observer_on.yaml'
    path.write_text(yaml.safe_dump(scenario))
    out = root / 'run'
    result = qt_run(str(path), '--out', str(out))
    return result, read_messages(out / 'bag', ['/observer/disturbance', '/control/compensation'])


def test_a_scheduled_change_takes_effect_at_the_step_stamped_t(observer_switched_on):
    """The observer feeds its estimate back from the step stamped 1 s exactly, not before."""
    result, messages = observer_switched_on
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    enabled = [(stamp_to_ns(m.header.stamp), m.enabled)
               for m in messages['/observer/disturbance']]
    assert [stamp for stamp, on in enabled if on][0] == ENABLED_AT
    assert all(on == (stamp >= ENABLED_AT) for stamp, on in enabled)
    compensation = [(stamp_to_ns(m.header.stamp), (m.thrust, m.torque.x, m.torque.y))
                    for m in messages['/control/compensation']]
    assert all(values == (0.0, 0.0, 0.0) for stamp, values in compensation
               if stamp < ENABLED_AT)
    assert any(any(values) for stamp, values in compensation if stamp >= ENABLED_AT)


CHANGE = {'t': 5.0, 'kind': 'set_parameter', 'node': 'controller', 'name': 'law',
          'value': 'quaternion_backstepping'}


@pytest.mark.parametrize('change, named', [
    ({}, None),
    ({'node': 'plant'}, "node 'plant' is not one the run starts that takes scheduled changes "
                        "(allocator, controller, observer)"),
    ({'name': 'lwa'}, "controller: no parameter 'lwa' of its own (did you mean 'law'?)"),
    ({'node': 'allocator', 'name': 'mode', 'value': 'clip'}, "'mode' is read at start only"),
    ({'node': 'observer', 'name': 'enabled', 'value': 'yes'}, "expected bool, got 'yes'"),
    ({'value': 'ibvs'}, 'ibvs reads target/track'),
    ({'value': 'pid'}, "'pid' is not accepted; it accepts one of 'linear_feedback'"),
    ({'t': 99.0}, 't = 99 s is after the run ends'),
    ({'t': -1.0}, 't = -1.0 must be a time >= 0'),
    ({'vector': [1, 2, 3]}, 'needs exactly the fields kind, name, node, t, value'),
    ({'name': 'use_sim_time', 'value': False}, "no parameter 'use_sim_time' of its own"),
    ({'node': 'observer', 'name': 'enabled', 'value': [1, 2.5]}, 'a non-empty list of one'),
])
def test_a_bad_set_parameter_event_is_refused_before_start(tmp_path, change, named):
    with open(f'{ROOT}/src/qt_bringup/scenarios/ch5_loe40_hover.yaml', encoding='utf-8') as f:
        scenario = yaml.safe_load(f)
    scenario['events'].append(dict(CHANGE, **change))
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(scenario))
    if named is None:  # the event as it is: accepted
        check_parameters(run_parameters(load_scenario(str(path)), {}))
        return
    with pytest.raises(ScenarioError) as error:
        check_parameters(run_parameters(load_scenario(str(path)), {}))
    assert named in str(error.value)

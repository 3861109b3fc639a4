"""Random scenario files: refused with a ScenarioError naming what is wrong, or accepted;
never a traceback (hypothesis, bounded example counts)."""
import math

import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from qt_bringup.run_parameters import check_parameters, run_parameters
from qt_bringup.scenario import FIELDS, NODES, ScenarioError, load_scenario

SCALARS = (st.none() | st.booleans() | st.integers(-10 ** 12, 10 ** 12)
           | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12)
           | st.sampled_from(['rotor_loss', 'wind', 'push', 'mass_change', 'gust', 'blower',
                              'turbulence', 'circle', 'helix', 'agv', 'ardrone2', 'clip']))
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=4)
                      | st.dictionaries(st.text(max_size=8) | st.sampled_from(
                          ['t', 'kind', 'rotor', 'value', 'position', 'yaw', 'mocap', 'imu',
                           'velocity', 'start', 'duration', 'radius', 'below', 'after']),
                          inner, max_size=4), max_leaves=12)
EVENT = st.fixed_dictionaries({'t': st.floats(-1, 20) | SCALARS,
                               'kind': st.sampled_from(['rotor_loss', 'wind', 'push',
                                                        'mass_change', 'nope']),
                               'rotor': st.integers(-1, 6) | SCALARS,
                               'value': st.floats(-2, 2) | SCALARS})
SETPOINT = st.lists(st.floats(0, 5), min_size=5, max_size=5) | st.lists(
    st.floats(-5, 5) | SCALARS, min_size=0, max_size=6)
SCENARIO = st.fixed_dictionaries(
    {'setpoints': st.lists(SETPOINT, max_size=3)},
    optional={'duration': st.floats(0, 20) | SCALARS, 'seed': st.integers(-3, 10) | SCALARS,
              'vehicle': st.sampled_from(['ardrone2', 'hummingbird', 'x']) | SCALARS,
              'control_rate': st.floats(0, 3000) | SCALARS,
              'initial_state': VALUES, 'path': VALUES, 'events': st.lists(EVENT, max_size=3)
              | VALUES, 'target': VALUES, 'wind': VALUES, 'sensors': VALUES,
              'nodes': st.dictionaries(st.sampled_from(sorted(NODES) + ['nope']),
                                       st.dictionaries(st.text(max_size=10), SCALARS,
                                                       max_size=2) | SCALARS, max_size=3),
              'success': VALUES, 'unknown_field': SCALARS})


def dump(tmp_path_factory, data):
    path = tmp_path_factory.mktemp('fuzz') / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(SCENARIO)
def test_loading_refuses_or_accepts(tmp_path_factory, data):
    """Given any structure, loading it gives a scenario with every field or a ScenarioError."""
    try:
        scenario = load_scenario(dump(tmp_path_factory, data))
    except ScenarioError as error:
        assert str(error)
        return
    assert set(FIELDS) - {'description'} <= set(scenario) | {'description'}
    assert math.isfinite(scenario['duration'])


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(SCENARIO)
def test_the_nodes_refuse_or_accept(tmp_path_factory, data):
    """Given any structure that loads, the nodes' own checks (run_parameters.check_parameters)
    accept it or refuse it with a ScenarioError; no node raises anything else."""
    try:
        scenario = load_scenario(dump(tmp_path_factory, data))
        if 'plant' not in scenario['nodes']:
            scenario['nodes'] = dict(scenario['nodes'], plant={})
        check_parameters(run_parameters(scenario, {}))
    except ScenarioError as error:
        assert str(error) and 'failed to start' not in str(error), error

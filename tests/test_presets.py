"""Parameter presets (src/qt_bringup/presets/): the thesis's tables as printed, laid over the
nodes' defaults and under a scenario's own values and --set. No graph: the nodes are built
in-process by check_parameters, as `qt run` does before anything starts."""
import pytest

import qt_bringup.scenario as scenario_module
from qt_bringup.bringup import parse_overrides
from qt_bringup.run_parameters import built_node, check_parameters, run_parameters
from qt_bringup.scenario import ScenarioError, load_scenario, preset_names, preset_parameters
from qt_control.laws import LAWS
from qt_planner.mpc import FLIGHT, TABLE_4_1


def test_every_value_of_the_thesis_preset_is_accepted_by_its_node():
    """Given the thesis preset on a graph with the controller and the replanner, the nodes
    themselves accept every value: a misspelt or unknown gain would be refused here."""
    assert preset_names() == ['tuned', 'thesis']
    check_parameters(run_parameters(dict(load_scenario('ch4_mpc_helix'), preset='thesis'), {}))


def test_the_thesis_preset_holds_only_values_the_defaults_changed():
    """Every gain in the preset differs from the law's default (the preset lists what this
    stack changed, nothing else), and the replanner's preset is Table 4.1's."""
    preset = preset_parameters('thesis')
    assert set(preset) == {'controller', 'replanner'}
    for name, value in preset['controller'].items():
        law, _, field = name.partition('.')
        default = getattr(LAWS[law][1](), field)
        assert tuple(value) != default, name
    assert preset['replanner'] == {'preset': 'table_4_1'}


def test_a_scenario_and_set_win_over_the_preset():
    """Given the thesis preset, a scenario's own node value and a --set override each win over
    the preset's; without the preset none of its values is there."""
    scenario = dict(load_scenario('ch3_setpoints_lb'), preset='thesis')
    own = {'linear_backstepping.y': [1.0, 1.0, 1.0, 1.0]}
    scenario['nodes'] = dict(scenario['nodes'],
                             controller=dict(scenario['nodes']['controller'], **own))
    overrides = parse_overrides(['controller.finite_time.position_kp=[1.0, 1.0, 1.0]'])
    params = run_parameters(scenario, overrides)['controller']
    assert params['linear_backstepping.x'] == [1.0, 1.2, 0.8, 0.1]
    assert params['linear_backstepping.y'] == [1.0, 1.0, 1.0, 1.0]
    assert params['finite_time.position_kp'] == [1.0, 1.0, 1.0]
    plain = run_parameters(load_scenario('ch3_setpoints_lb'), {})['controller']
    assert 'linear_backstepping.x' not in plain


def test_the_preset_reaches_the_laws_the_nodes_build(tmp_path):
    """Given the thesis preset, the controller node builds LB with Table 3.1's k4 = 0.1 (the
    default: 1.0) and the replanner plans with Table 4.1's R."""
    scenario = dict(load_scenario('ch4_mpc_helix'), preset='thesis')
    parameters = run_parameters(scenario, {})
    parameters['controller']['law'] = 'linear_backstepping'
    with built_node('controller', parameters['controller'], tmp_path) as controller:
        assert controller.law.gains.x == (1.0, 1.2, 0.8, 0.1)
    with built_node('replanner', parameters['replanner'], tmp_path) as replanner:
        assert replanner.planner.params.r == TABLE_4_1.r != FLIGHT.r


def test_a_preset_file_with_a_section_for_no_node_is_refused(tmp_path, monkeypatch):
    (tmp_path / 'mine.yaml').write_text('/**/controler:\n  ros__parameters: {law: se3}\n')
    monkeypatch.setattr(scenario_module, 'presets_dir', lambda: str(tmp_path))
    with pytest.raises(ScenarioError, match="section '/\\*\\*/controler' must be /\\*\\*/NODE"):
        preset_parameters('mine')


def test_an_empty_preset_field_is_the_default(tmp_path):
    import yaml
    from conftest import ROOT
    with open(f'{ROOT}/src/qt_bringup/scenarios/hover.yaml', encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    (tmp_path / 'empty.yaml').write_text(yaml.safe_dump(dict(data, preset=None)))
    assert load_scenario(str(tmp_path / 'empty.yaml'))['preset'] == 'tuned'


def test_checking_parameters_in_process_leaves_the_log_level_as_it_was():
    """check_parameters starts the nodes with --log-level fatal; afterwards this process logs
    at its own level again (else a later test's log line never reached /rosout)."""
    import rclpy.logging
    before = rclpy.logging.get_logger_effective_level('qt_test_probe')
    check_parameters(run_parameters(load_scenario('hover'), {}))
    assert rclpy.logging.get_logger_effective_level('qt_test_probe_after') == before

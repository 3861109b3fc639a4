"""`qt run` refuses a bad scenario or --set before any process starts: exit 2, one line naming
the field and what it accepts, nothing written. The checks are the nodes' own, run in the CLI
(qt_bringup.run_parameters), so the nodes started by `ros2 run` refuse the same; the rules
between nodes (check_graph) only `qt run` can apply."""
import os

import pytest
import yaml

from conftest import ROOT, qt_run  # qt_run: a run refused too late is stopped, not orphaned

LIBRARY = os.path.join(ROOT, 'src', 'qt_bringup', 'scenarios')


def scenario_with(tmp_path, **changes):
    """ch5_loe40_hover with top-level fields replaced; returns the file's path."""
    with open(os.path.join(LIBRARY, 'ch5_loe40_hover.yaml'), encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data.update(changes)
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


LOE = {'t': 4.5, 'kind': 'rotor_loss', 'rotor': 1, 'value': 0.4}
CHANGE = {'t': 5.0, 'kind': 'set_parameter', 'node': 'controller', 'name': 'law',
          'value': 'quaternion_backstepping'}
NODES = {'plant': {}, 'reference': {}, 'controller': {'use_supervisor': True},
         'observer': {}, 'allocator': {'use_observer': True}}
CASES = {
    'set_typo': ([], ['--set', 'allocator.moed=clip'], "unknown parameter 'moed' (did you mean "
                                                       "'mode'?)"),
    'set_range': ([], ['--set', 'plant.duration=-1'], "'duration' = -1"),
    'set_choice': ([], ['--set', 'controller.law=pid'], "one of 'linear_feedback'"),
    'set_node': ([], ['--set', 'tracker.preset=thesis'], "does not run (it runs allocator"),
    'vehicle': ({'vehicle': 'ardrone3'}, [], 'known vehicles: ardrone2'),
    'event_kind': ({'events': [dict(LOE, kind='rotor_lose')]}, [], 'kinds: rotor_loss'),
    'event_rotor': ({'events': [dict(LOE, rotor=7)]}, [], 'rotor 7 does not exist (1..4)'),
    'event_value': ({'events': [dict(LOE, value=1.4)]}, [], '1.4 is outside [0, 1]'),
    'setpoints': ({'setpoints': [[0.0, 0.0, 1.5]]}, [], 'rows of (t, x, y, z, yaw)'),
    'sensors': ({'sensors': {'imu': {'nosie': 1}}}, [], 'unknown fields nosie; allowed: '),
    'wind': ({'wind': [{'kind': 'gust', 'speed': 3}]}, [], 'missing duration, start'),
    'node_parameter': ({'nodes': dict(NODES, observer={'enabeld': False})}, [],
                       "unknown parameter 'enabeld' (did you mean 'enabled'?)"),
    'node_section': ({'nodes': dict(NODES, allocator='clip')}, [],
                     "nodes.allocator must be a mapping of parameter names to values"),
    'target_source': ({'nodes': dict(NODES, replanner={'target_source': 'track'})}, [],
                      "'target_source' = 'track' needs 'follow_target' = true"),
    'weights': ([], ['--set', 'allocator.thesis_weights=[1.0, 2.0]'],
                'thesis_weights needs four finite values >= 0'),
    'graph': ([], ['--set', 'controller.use_supervisor=false'],
              'controller.use_supervisor is false while the observer supervises'),
    'priority_lockstep': ([], ['--priority', '20'], 'with --realtime or --strict-realtime only'),
    'priority_range': ([], ['--realtime', '--priority', '100'], '--priority 100: the SCHED_FIFO'),
    'preset_field': ({'preset': 'thesys'}, [], "preset 'thesys' is unknown; presets: tuned, "
                                               "thesis"),
    'preset_option': ([], ['--preset', 'printed'], "preset 'printed' is unknown; presets: "),
    'set_parameter': ({'events': [dict(CHANGE, name='lwa')]}, [],
                      "controller: no parameter 'lwa' of its own (did you mean 'law'?)"),
    'preset_refused_by_the_law': ([], ['--preset', 'thesis', '--set',
                                       'controller.law=nested_saturation'],
                                  'violate a >= 2b >= 4c >= 8d of (3.15)-(3.19)'),
}


@pytest.mark.parametrize('case', sorted(CASES))
def test_refused_before_anything_starts(tmp_path, case):
    """Given a bad field or --set, `qt run` exits 2 with one line that names it and what it
    accepts, creates neither its --out directory nor a run in bags/, and starts no node."""
    changes, arguments, expected = CASES[case]
    scenario = scenario_with(tmp_path, **changes) if changes else 'ch5_loe40_hover'
    out = tmp_path / 'run'
    bags = set(os.listdir(os.path.join(ROOT, 'bags')))
    result = qt_run(scenario, '--out', str(out), *arguments, timeout=120)
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert not out.exists()
    assert set(os.listdir(os.path.join(ROOT, 'bags'))) == bags


@pytest.mark.parametrize('scenario, change, reader', [
    ('pursuit_demo', 'plant.camera.rate=25.0', 'replanner.target_period_steps'),
    ('ch4_vision_circles', 'controller.track_period_steps=10', 'controller.track_period_steps'),
])
def test_a_track_reader_out_of_step_with_the_camera_is_refused(tmp_path, scenario, change,
                                                               reader):
    """Given a reader of target/track waiting at another period than the camera's frames (it
    would wait input_timeout for every frame that never comes), `qt run` exits 2 naming it."""
    result = qt_run(scenario, '--out', str(tmp_path / 'run'), '--set', change, timeout=120)
    assert result.returncode == 2, result.stderr[-2000:]
    assert reader in result.stderr and 'frame every' in result.stderr


def test_a_live_view_port_in_use_is_refused(tmp_path):
    """Given --live on a port another program serves, `qt run` exits 2 naming the port, before
    anything starts (the recorder would otherwise die at start and the bag with it)."""
    import socket
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = qt_run('hover', '--out', str(tmp_path / 'run'), '--live', str(port),
                        timeout=120)
    assert result.returncode == 2, result.stderr[-2000:]
    assert f'--live {port}: cannot serve on 127.0.0.1:{port}' in result.stderr
    assert not (tmp_path / 'run').exists()

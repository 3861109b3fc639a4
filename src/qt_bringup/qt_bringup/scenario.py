"""Scenario files: what a run flies, which nodes it starts, and how it is judged.

A scenario is a YAML file (the library is ``share/qt_bringup/scenarios``; ``hover.yaml`` shows
every field). :func:`load_scenario` checks it and turns it into per-node parameters.
"""
import math
import os

import yaml
from ament_index_python.packages import get_package_share_directory

from qt_bringup.criteria import CriteriaError, check_success
from qt_common.params import parse_parameter_schedule

# node name -> (package, executable), as `ros2 run` finds them
NODES = {
    'plant': ('qt_sim', 'plant'),
    'reference': ('qt_planner', 'reference'),
    'controller': ('qt_control', 'controller'),
    'allocator': ('qt_control', 'allocator'),
    'observer': ('qt_observer', 'observer'),
    'tracker': ('qt_vision', 'tracker'),
    'replanner': ('qt_planner', 'replanner'),
    'operator': ('qt_planner', 'operator'),
    'teleop': ('qt_planner', 'teleop'),
}
FIELDS = {'description', 'duration', 'seed', 'vehicle', 'preset', 'control_rate',
          'initial_state', 'setpoints', 'path', 'events', 'target', 'wind', 'sensors', 'geofence',
          'nodes', 'success'}
# the nodes that take a parameter_schedule (qt_common.lockstep.LockstepNode): the targets of
# set_parameter events
SCHEDULED_NODES = ('controller', 'allocator', 'observer', 'replanner')
SET_PARAMETER_FIELDS = {'t', 'kind', 'node', 'name', 'value'}
DEFAULT_PRESET = 'tuned'  # the nodes' own defaults; other presets are files in presets_dir()
GEOFENCE_FIELDS = {'box', 'margin'}


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message says what is wrong."""


def library_dir():
    return os.path.join(get_package_share_directory('qt_bringup'), 'scenarios')


def library():
    """{name: checked scenario} of the scenarios in the library."""
    names = sorted(f[:-5] for f in os.listdir(library_dir()) if f.endswith('.yaml'))
    return {name: load_scenario(name) for name in names}


def presets_dir():
    return os.path.join(get_package_share_directory('qt_bringup'), 'presets')


def preset_names():
    directory = presets_dir()
    files = os.listdir(directory) if os.path.isdir(directory) else []
    return [DEFAULT_PRESET] + sorted(f[:-5] for f in files if f.endswith('.yaml'))


def preset_parameters(name):
    """{node: {parameter: value}} of the preset called ``name`` (a ROS parameter file whose
    sections name nodes, ``/**/controller``; nested names joined with dots); {} for the
    default."""
    if name not in preset_names():
        raise ScenarioError(f'preset {name!r} is unknown; presets: {", ".join(preset_names())}')
    if name == DEFAULT_PRESET:
        return {}
    path = os.path.join(presets_dir(), f'{name}.yaml')
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream) or {}
    if not isinstance(data, dict):
        raise ScenarioError(f'{path}: a preset is a mapping of /**/NODE sections')
    parameters = {}
    for section, body in data.items():
        node = section.rpartition('/')[2]
        if node not in NODES or not isinstance(body, dict) or set(body) != {'ros__parameters'} \
                or not isinstance(body['ros__parameters'], dict):
            raise ScenarioError(f'{path}: section {section!r} must be /**/NODE with '
                                f'ros__parameters, NODE one of {sorted(NODES)}')
        parameters[node] = _dotted(body['ros__parameters'])
    return parameters


def _dotted(tree, prefix=''):
    """{'a.b': value} from {'a': {'b': value}}, as ROS reads a parameter file."""
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(_dotted(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def scenario_path(name_or_path):
    if os.path.isfile(name_or_path):
        return name_or_path
    path = os.path.join(library_dir(), f'{name_or_path}.yaml')
    if not os.path.isfile(path):
        raise ScenarioError(f'no scenario {name_or_path!r}: not a file, and not in the library '
                            f'({", ".join(sorted(library()))})')
    return path


def _number(data, key, default, low, high):
    value = data.get(key, default)
    if not isinstance(value, (int, float)) or isinstance(value, bool) or \
            not math.isfinite(value) or not low <= value <= high:
        raise ScenarioError(f'{key} = {value!r} must be a number in [{low}, {high}]')
    return value


def load_scenario(name_or_path):
    """Read and check a scenario; returns a dict with every field filled in."""
    path = scenario_path(name_or_path)
    with open(path, encoding='utf-8') as stream:
        try:
            data = yaml.safe_load(stream) or {}
        except yaml.YAMLError as error:
            raise ScenarioError(f'{path}: not valid YAML: {error}')
    if not isinstance(data, dict):
        raise ScenarioError(f'{path}: a scenario is a mapping of fields')
    unknown = set(data) - FIELDS
    if unknown:
        raise ScenarioError(f'{path}: unknown fields {sorted(unknown)}; known: {sorted(FIELDS)}')
    try:
        scenario = {
            'name': os.path.splitext(os.path.basename(path))[0],
            'description': str(data.get('description', '')),
            'duration': float(_number(data, 'duration', 10.0, 0.01, 1e5)),
            'seed': int(_number(data, 'seed', 0, 0, 2 ** 31 - 1)),
            'vehicle': str(data.get('vehicle', 'ardrone2')),
            'preset': str(data.get('preset') or DEFAULT_PRESET),
            'control_rate': float(_number(data, 'control_rate', 500.0, 10.0, 2000.0)),
            'initial_state': dict(data.get('initial_state') or {}),
            'setpoints': [list(map(float, row)) for row in data.get('setpoints') or []],
            'path': data.get('path'),
            'events': list(data.get('events') or []),
            'target': data.get('target'),
            'wind': list(data.get('wind') or []),
            'sensors': dict(data.get('sensors') or {}),
            'geofence': dict(data.get('geofence') or {}),
            'nodes': dict(data.get('nodes') or {}),
            'success': data.get('success') or {},
        }
    except (TypeError, ValueError) as error:
        raise ScenarioError(f'{path}: {error}')
    unknown = set(scenario['geofence']) - GEOFENCE_FIELDS
    if unknown or (scenario['geofence'] and 'box' not in scenario['geofence']):
        raise ScenarioError(f'{path}: geofence takes box: [x1, y1, z1, x2, y2, z2] [m] and '
                            f'margin [m], got {sorted(scenario["geofence"])}')
    for node, section in scenario['nodes'].items():
        if node not in NODES:
            raise ScenarioError(f'{path}: unknown node {node!r}; nodes: {sorted(NODES)}')
        if section is not None and not (isinstance(section, dict) and all(
                isinstance(name, str) and name for name in section)):
            raise ScenarioError(f'{path}: nodes.{node} must be a mapping of parameter names '
                                f'to values (or empty), got {section!r}')
    try:
        preset_parameters(scenario['preset'])
    except ScenarioError as error:
        raise ScenarioError(f'{path}: {error}') from None
    try:
        scenario['success'] = check_success(scenario['success'])
    except CriteriaError as error:
        raise ScenarioError(f'{path}: {error}')
    if not scenario['setpoints'] and 'reference' in scenario['nodes']:
        raise ScenarioError(f'{path}: the reference node needs at least one set-point')
    try:
        scenario['events'], scenario['parameter_changes'] = split_events(scenario)
    except ValueError as error:
        raise ScenarioError(f'{path}: {error}')
    return scenario


def split_events(scenario):
    """(the world's events, for the plant; {node: [{t, name, value}]} of the set_parameter
    events, for each node's parameter_schedule). The changes are checked here for their
    fields and target; each node checks its own parameter and value when the run is checked."""
    world, changes = [], {}
    for n, event in enumerate(scenario['events']):
        if not (isinstance(event, dict) and event.get('kind') == 'set_parameter'):
            world.append(event)  # checked by the plant
            continue
        if set(event) != SET_PARAMETER_FIELDS:
            raise ValueError(f'event {n} (set_parameter) needs exactly the fields '
                             f'{", ".join(sorted(SET_PARAMETER_FIELDS))}, got '
                             f'{", ".join(sorted(map(str, event)))}')
        node = event['node']
        started = [name for name in scenario['nodes'] if name in SCHEDULED_NODES]
        if node not in started:
            raise ValueError(f'event {n} (set_parameter): node {node!r} is not one the run '
                             f'starts that takes scheduled changes ({", ".join(started)})')
        change = {'t': event['t'], 'name': event['name'], 'value': event['value']}
        try:
            parse_parameter_schedule([change])
        except ValueError as error:
            raise ValueError(f'event {n} (set_parameter): {str(error).partition(": ")[2]}')
        if change['t'] > scenario['duration']:
            raise ValueError(f'event {n} (set_parameter): t = {change["t"]:g} s is after the '
                             f'run ends ({scenario["duration"]:g} s)')
        changes.setdefault(node, []).append(change)
    return world, changes


def node_parameters(scenario, realtime=False):
    """{node: {parameter: value}} for every node the scenario starts: its preset's values,
    then what the scenario's fields mean for each node, then the node's section under
    ``nodes:``."""
    vehicle, rate = scenario['vehicle'], scenario['control_rate']
    lockstep = not realtime
    initial = scenario['initial_state']
    path = yaml.safe_dump(scenario['path']) if scenario['path'] else ''
    generated = {
        'plant': {'vehicle': vehicle, 'control_rate': rate, 'duration': scenario['duration'],
                  'autostart': False, 'lockstep': lockstep,
                  'initial_position': [float(v) for v in initial.get('position', [0, 0, 0])],
                  'initial_yaw': float(initial.get('yaw', 0.0)),
                  'schedule': yaml.safe_dump(scenario['events']),
                  'target': yaml.safe_dump(scenario['target']) if scenario['target'] else '',
                  'seed': scenario['seed'],
                  'wind': yaml.safe_dump(scenario['wind']),
                  'sensors': yaml.safe_dump(scenario['sensors'])},
        'reference': {'control_rate': rate,
                      'setpoints': [v for row in scenario['setpoints'] for v in row],
                      'path': path, 'lockstep': lockstep, 'duration': scenario['duration']},
        'controller': {'vehicle': vehicle, 'control_rate': rate, 'lockstep': lockstep},
        'allocator': {'vehicle': vehicle, 'control_rate': rate, 'lockstep': lockstep},
        'observer': {'vehicle': vehicle, 'control_rate': rate, 'lockstep': lockstep},
        'tracker': {'lockstep': lockstep},
        'replanner': {'control_rate': rate, 'lockstep': lockstep, 'path': path},
        'operator': {'control_rate': rate},
        'teleop': {'control_rate': rate},
    }
    fence = scenario['geofence']
    if fence:  # (4.40): the reference generators clamp into it, the supervisor lands outside
        box = fence['box']  # checked by the nodes, like every generated parameter
        generated['reference']['geofence'] = generated['replanner']['geofence'] = box
        generated['observer']['geofence'] = box
        if 'margin' in fence:
            generated['observer']['geofence_margin'] = fence['margin']
    for node, changes in scenario['parameter_changes'].items():
        generated[node]['parameter_schedule'] = yaml.safe_dump(changes)
    preset = preset_parameters(scenario.get('preset', DEFAULT_PRESET))
    parameters = {}
    for node, overrides in scenario['nodes'].items():
        params = dict(preset.get(node, {}))
        params.update(generated[node])
        params.update(overrides or {})
        parameters[node] = params
    return parameters


"""A run's node parameters, written as the nodes read them, and checked by the nodes themselves
before any process starts.

:func:`run_parameters` merges the scenario's (:func:`qt_bringup.scenario.node_parameters`) and
the ``--set`` overrides. :func:`check_parameters` builds each node of the run once in this
process, from its installed entry point, with its package defaults and these parameters and
with discovery off, and refuses the run with the node's own message when the node refuses a
value or is given a parameter it does not declare: the registry is what the nodes declare,
there is no second list.
"""
import contextlib
import os
import tempfile
from importlib.metadata import entry_points

import rclpy
import rclpy.logging
import yaml
from rclpy.signals import SignalHandlerOptions
from ament_index_python.packages import get_package_share_directory

from qt_bringup.scenario import NODES, ScenarioError, node_parameters


def run_parameters(scenario, overrides, realtime=False):
    """{node: {parameter: value}}: the scenario's, then ``overrides`` ({node: {name: value}});
    every node on simulated time; the reference ends where the plant does. ScenarioError for a
    lockstep run whose teleop node has no scripted operator."""
    parameters = node_parameters(scenario, realtime)
    if 'teleop' in parameters and 'operator' not in parameters and not realtime:
        raise ScenarioError('teleop without the scripted operator takes its poses from outside '
                            '(./qt teleop, a VR system): run it with --realtime (in lockstep '
                            'the controller would wait at every step for a pose)')
    for node, extra in overrides.items():
        if node not in parameters:
            raise ScenarioError(f'--set names node {node!r}, which this scenario does not run '
                                f'(it runs {", ".join(sorted(parameters))})')
        parameters[node].update(extra)
    if 'reference' in parameters and 'duration' not in overrides.get('reference', {}):
        parameters['reference']['duration'] = parameters['plant']['duration']
    for params in parameters.values():
        params['use_sim_time'] = True
    return parameters


def parameter_files(node, params, directory):
    """Write ``params`` of ``node`` into ``directory``; [package defaults, that file]."""
    path = os.path.join(directory, f'{node}.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({node: {'ros__parameters': params}}, stream)
    package, exe = NODES[node]
    defaults = os.path.join(get_package_share_directory(package), 'config', f'{exe}.yaml')
    return ([defaults] if os.path.isfile(defaults) else []) + [path]


def node_class(node):
    """The rclpy Node class behind a node's installed executable."""
    package, exe = NODES[node]
    for entry in entry_points(group='console_scripts', name=exe):
        if entry.value.startswith(f'{package}.'):
            return entry.load().node_class
    raise ScenarioError(f'node {node!r}: no executable {exe} of {package} is installed '
                        f'(./qt setup builds the workspace)')


@contextlib.contextmanager
def _discovery_off():
    previous = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    try:
        yield
    finally:
        if previous is None:
            del os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
        else:
            os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = previous


# (node, parameter) values the graph rules of :func:`check_graph` reads, as the nodes set them
GRAPH_PARAMETERS = (('observer', 'supervise'), ('allocator', 'use_observer'),
                    ('controller', 'use_supervisor'), ('plant', 'control_rate'),
                    ('plant', 'camera.rate'), ('controller', 'track_period_steps'),
                    ('replanner', 'target_source'), ('replanner', 'target_period_steps'),
                    ('operator', 'period_steps'), ('controller', 'reference_period_steps'))


def check_graph(values):
    """ScenarioError when the nodes' settings ({(node, parameter): value}, as the nodes took
    them) contradict each other: the allocator follows a supervising observer (in its
    emergency modes it gives up yaw and assumes the faulty rotor's loss) while the controller
    ignores the supervisor and still holds a heading and the nominal reference; a reader of
    the tracker's tracks waits for them at another period than the camera's frames; the
    controller waits for the teleop's references at another period than the operator's."""
    if (values.get(('observer', 'supervise')) and values.get(('allocator', 'use_observer'))
            and values.get(('controller', 'use_supervisor')) is False):
        raise ScenarioError(
            'controller.use_supervisor is false while the observer supervises and the '
            'allocator follows it (allocator.use_observer): in an emergency the allocator '
            'would give up the yaw the controller still holds; set controller.use_supervisor: '
            'true, or observer.supervise: false')
    if ('plant', 'camera.rate') in values:  # the camera is on: its tracks' readers wait for
        rate, camera = values[('plant', 'control_rate')], values[('plant', 'camera.rate')]
        frame = max(1, round(rate / camera))
        readers = [('controller', 'track_period_steps')]  # declared with law ibvs only
        if values.get(('replanner', 'target_source')) == 'track':
            readers.append(('replanner', 'target_period_steps'))
        for node, name in readers:
            if values.get((node, name), frame) != frame:
                raise ScenarioError(
                    f'{node}.{name} = {values[(node, name)]} steps, but the camera gives a '
                    f'frame every {frame} steps (plant.control_rate / plant.camera.rate); a '
                    f'track it waits for would never come: set {node}.{name}: {frame}')
    operator = values.get(('operator', 'period_steps'))
    waits = values.get(('controller', 'reference_period_steps'), operator)
    if operator is not None and waits != operator:
        raise ScenarioError(
            f'controller.reference_period_steps = {waits}, but the operator (through teleop) '
            f'gives a reference every {operator} steps (operator.period_steps): set '
            f'controller.reference_period_steps: {operator}')


@contextlib.contextmanager
def built_node(node, params, directory):
    """Node ``node`` built in this process (discovery off) from its package defaults and
    ``params`` (files written into ``directory``), destroyed on exit; its constructor's
    exceptions pass through."""
    arguments = ['--ros-args', '--log-level', 'fatal']  # the nodes' start-up lines, unsaid
    for path in parameter_files(node, params, directory):
        arguments += ['--params-file', path]
    # --log-level sets the process's default logger level for good: put it back afterwards
    default_level = rclpy.logging.get_logger_effective_level('qt_check_default_level')
    with _discovery_off():
        # rclpy's signal handlers would turn a Ctrl-C into a node that "failed to start"
        rclpy.init(args=arguments, signal_handler_options=SignalHandlerOptions.NO)
        built = None
        try:
            built = node_class(node)()
            yield built
        finally:
            if built is not None:
                built.destroy_node()
            rclpy.try_shutdown()
            rclpy.logging.set_logger_level('', default_level)


def check_parameters(parameters):
    """ScenarioError naming the node, the parameter and what it accepts, for the first value
    a node of the run refuses or parameter it does not declare; then :func:`check_graph`."""
    from qt_common.params import check_overrides
    values = {}
    with tempfile.TemporaryDirectory(prefix='qt-check-') as directory:
        for node, params in parameters.items():
            node_class(node)  # a missing executable is named as such
            try:
                with built_node(node, params, directory) as built:
                    check_overrides(built)
                    values.update({(node, name): built.get_parameter(name).value
                                   for owner, name in GRAPH_PARAMETERS
                                   if owner == node and built.has_parameter(name)})
            except Exception as error:  # noqa: BLE001 - ParameterError, or a node's own bug
                message = str(error) if type(error).__name__ == 'ParameterError' else \
                    f'{node} failed to start: {type(error).__name__}: {error}'
                raise ScenarioError(message) from None
    check_graph(values)

"""Bag replay: a recorded run's inputs of one node played into a fresh process of it, and what
it publishes compared with what it published in the run (``./qt replay``).

The node starts from its installed executable with the parameters it ran with (the run's
``params/<node>.yaml`` over its package defaults) and any overrides, on a ROS domain of its
own. Its inputs and outputs are what it declares: once it is up, the topics it subscribes to
and publishes that the bag holds (``/rosout`` and ``/parameter_events`` aside). The inputs go
out by header stamp, each once the node has published, on every output, what the recording
had with an earlier stamp, or with the same stamp for an input that answers that output
(:func:`feedback_inputs`); should that not come within STALL, the input goes out anyway and
the stall is counted. A deterministic node then publishes the same bytes; a changed
one shows where its output departs (:func:`differences`).
"""
import bisect
import math
import os
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field

import rclpy
import yaml
from rclpy import _rclpy_pybind11 as _rclpy
from rclpy.serialization import deserialize_message

from qt_bringup.bag_reader import read_raw_with_types
from qt_bringup.bringup import executable
from qt_bringup.domains import DomainClaim
from qt_bringup.msg_definitions import message_class
from qt_bringup.run_parameters import parameter_files
from qt_bringup.scenario import NODES, ScenarioError
from qt_common import qos
from qt_common.wire import header_stamp_ns

IGNORED = {'/rosout', '/parameter_events'}
SETTLE = 0.5      # [s] the node's topics unchanged this long: it has declared them all
SHOWN_FIELDS = 8  # fields listed per difference
STALL = 1.0           # [s] wait for a due output, then send the next input anyway
MAX_STALLS = 5        # then the inputs go out without waiting
FEEDBACK_SHARE = 0.8  # see feedback_inputs



class ReplayError(RuntimeError):
    """The node under test did not come up, stopped answering, or died."""


@dataclass
class ReplayResult:
    """What a replay gave: per output topic the recorded and the replayed bytes."""
    inputs: list
    types: dict                      # topic -> type name
    recorded: dict                   # output topic -> [bytes]
    answers: dict = field(default_factory=dict)
    stopped: str = ''                # why the node stopped answering ('' if it did not)
    stalls: int = 0                  # inputs sent after a due output did not come in STALL


def run_node_parameters(run_dir, node, overrides=None):
    """{parameter: value} node ``node`` ran with in ``run_dir``, then ``overrides``."""
    path = os.path.join(run_dir, 'params', f'{node}.yaml')
    if node not in NODES:
        raise ScenarioError(f'--node {node!r}: nodes: {", ".join(sorted(NODES))}')
    if not os.path.isdir(os.path.join(run_dir, 'params')):
        raise ScenarioError(f'{run_dir} has no params/: not a run directory of qt run')
    if not os.path.isfile(path):
        ran = sorted(f[:-5] for f in os.listdir(os.path.join(run_dir, 'params'))
                     if f.endswith('.yaml') and f[:-5] in NODES)
        raise ScenarioError(f'{run_dir} did not run {node} (it ran {", ".join(ran)})')
    with open(path, encoding='utf-8') as stream:
        params = dict(yaml.safe_load(stream)[node]['ros__parameters'])
    params.update(overrides or {})
    return params


def _wait_for(condition, timeout, what, process):
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            raise ReplayError(f'the node exited with status {process.returncode} while '
                              f'waiting for {what}')
        if time.monotonic() > deadline:
            raise ReplayError(f'no {what} within {timeout:g} s')
        time.sleep(0.002)


def _declared_topics(node, name, process, timeout):
    """({subscribed topic}, {published topic}) of node ``name`` once stable for SETTLE."""
    seen, since = None, time.monotonic()

    def stable():
        nonlocal seen, since
        try:
            now = ({t for t, _ in node.get_subscriber_names_and_types_by_node(name, '/')},
                   {t for t, _ in node.get_publisher_names_and_types_by_node(name, '/')})
        except Exception:  # noqa: BLE001 - rclpy: the node is not in the graph yet
            return False
        if now != seen:
            seen, since = now, time.monotonic()
        return bool(now[1] - IGNORED) and time.monotonic() - since >= SETTLE
    _wait_for(stable, timeout, f'{name} in the graph', process)
    return seen


def replay(run_dir, node_name, overrides=None, timeout=10.0):
    """Play the inputs node ``node_name`` had in ``run_dir`` into a new process of it; the
    :class:`ReplayResult`. A node that stops answering ends the replay early (``stopped``)."""
    bag_dir = os.path.join(run_dir, 'bag')
    params = run_node_parameters(run_dir, node_name, overrides)
    recorded = read_raw_with_types(bag_dir)
    package, exe = NODES[node_name]
    with tempfile.TemporaryDirectory(prefix='qt-replay-') as directory, \
            DomainClaim() as domain:
        command = [executable(package, exe), '--ros-args', '-r', f'__node:={node_name}']
        for path in parameter_files(node_name, params, directory):
            command += ['--params-file', path]
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id))
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain.id)
        node = rclpy.create_node('qt_replay', context=context)
        log = open(os.path.join(directory, 'node.log'), 'w+', encoding='utf-8')
        process = subprocess.Popen(command, env=env, stdin=subprocess.DEVNULL, stdout=log,
                                   stderr=subprocess.STDOUT)
        try:
            result = _play(node, context, process, node_name, recorded, timeout)
            if result.stopped:
                log.seek(0)
                result.stopped += '; its log ends:\n' + ''.join(log.readlines()[-15:])
            return result
        except ReplayError as error:
            log.seek(0)
            raise ReplayError(f'{node_name}: {error}; its log ends:\n'
                              + ''.join(log.readlines()[-15:])) from None
        finally:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            log.close()
            node.destroy_node()
            rclpy.try_shutdown(context=context)


def _play(node, context, process, node_name, recorded, timeout):
    subscribed, published = _declared_topics(node, node_name, process, timeout)
    outputs = sorted((published - IGNORED - {'/clock'}) & set(recorded))
    inputs = sorted((subscribed - IGNORED - published) & set(recorded))
    if not outputs:
        raise ReplayError(f'the bag holds none of the topics it publishes '
                          f'({", ".join(sorted(published - IGNORED))})')
    types = {topic: recorded[topic][0] for topic in inputs + outputs}
    result = ReplayResult(inputs, types,
                          {t: [data for _, data in recorded[t][1]] for t in outputs})
    result.answers = {topic: [] for topic in outputs}
    publishers = {topic: node.create_publisher(
        message_class(types[topic]), topic, qos.CLOCK if topic == '/clock' else qos.LIVELY)
        for topic in inputs}
    subscriptions = [node.create_subscription(message_class(types[topic]), topic,
                                              lambda _: None, qos.LOCKSTEP, raw=True)
                     for topic in outputs]
    wait_set = _rclpy.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, context.handle)
    _wait_for(lambda: all(p.get_subscription_count() for p in publishers.values()) and
              all(s.get_publisher_count() for s in subscriptions), timeout,
              'match with every input and output', process)
    stamps = {topic: sorted(header_stamp_ns(data) for data in result.recorded[topic])
              for topic in outputs}
    due = dict.fromkeys(outputs, 0)

    def answered():
        """True when the node has published what is due (takes what it published)."""
        wait_set.clear_entities()
        for subscription in subscriptions:
            wait_set.add_subscription(subscription.handle)
        wait_set.wait(1_000_000)
        for topic, subscription in zip(outputs, subscriptions):
            taken = subscription.handle.take_message(subscription.msg_type, True)
            while taken is not None:
                result.answers[topic].append(taken[0])
                taken = subscription.handle.take_message(subscription.msg_type, True)
        return all(len(result.answers[t]) >= due[t] for t in outputs)

    feedback = feedback_inputs(recorded, inputs, outputs)
    messages = sorted((header_stamp_ns(data), topic in feedback, log_time, topic, data)
                      for topic in inputs for log_time, data in recorded[topic][1])
    try:
        for stamp, after, _, topic, data in messages:
            find = bisect.bisect_right if after else bisect.bisect_left
            due.update({t: find(stamps[t], stamp) for t in outputs})
            if result.stalls < MAX_STALLS:  # past them the node has changed: just play on
                try:
                    _wait_for(answered, STALL, 'answer', process)
                except ReplayError:
                    if process.poll() is not None:
                        raise
                    result.stalls += 1
            publishers[topic].publish(data)
        due.update({t: len(stamps[t]) for t in outputs})
        _wait_for(answered, timeout, 'answer to the last inputs', process)
    except ReplayError as error:
        result.stopped = str(error)
    return result


def feedback_inputs(recorded, inputs, outputs):
    """The inputs that answer the node's output of their own stamp (the plant's motors/command
    its odom, the reference's sim/status the references it publishes ahead): those recorded
    after that output at FEEDBACK_SHARE of the stamps or more. The recorder now and then
    receives an input after an output computed from it, hence a share, not every stamp."""
    first_output = {}
    for topic in outputs:
        for log_time, data in recorded[topic][1]:
            stamp = header_stamp_ns(data)
            first_output[stamp] = min(log_time, first_output.get(stamp, log_time))
    feedback = set()
    for topic in inputs:
        after = [log_time > first_output[stamp] for stamp, log_time in
                 ((header_stamp_ns(data), log_time) for log_time, data in recorded[topic][1])
                 if stamp in first_output]
        if after and sum(after) >= FEEDBACK_SHARE * len(after):
            feedback.add(topic)
    return feedback


def _numbers(message, prefix=''):
    """{field path: value} of every number, bool and string of a typed message."""
    values = {}
    for name in message.get_fields_and_field_types():
        value = getattr(message, name)
        path = f'{prefix}{name}'
        if hasattr(value, 'get_fields_and_field_types'):
            values.update(_numbers(value, path + '.'))
        elif isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
            for index, item in enumerate(list(value)):
                if hasattr(item, 'get_fields_and_field_types'):
                    values.update(_numbers(item, f'{path}[{index}].'))
                else:
                    values[f'{path}[{index}]'] = item
        else:
            values[path] = value
    return values


def _shown(value):
    return repr(value) if isinstance(value, str) else repr(value.item() if hasattr(
        value, 'item') else value)


def _gap(a, b):
    if isinstance(a, str) or isinstance(b, str):
        return 0.0 if a == b else math.inf
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else math.inf
    return abs(a - b)


def differences(result):
    """Lines saying where the replayed output departs from the recorded one; [] if identical."""
    lines = []
    for topic, recorded in result.recorded.items():
        answers = result.answers.get(topic, [])
        first = next((k for k, (a, b) in enumerate(zip(answers, recorded)) if a != b), None)
        if first is None and len(answers) == len(recorded):
            continue
        cls = message_class(result.types[topic])
        lines.append(f'{topic}: {len(recorded)} messages recorded, {len(answers)} replayed')
        if first is None:
            lines.append(f'  the first {min(len(answers), len(recorded))} are identical')
            continue
        was = _numbers(deserialize_message(recorded[first], cls))
        now = _numbers(deserialize_message(answers[first], cls))
        stamp = header_stamp_ns(recorded[first]) / 1e9
        changed = [(name, was[name], now.get(name)) for name in was
                   if _gap(was[name], now.get(name, was[name])) > 0]
        lines.append(f'  first difference: message {first} (stamp {stamp:.6f} s), '
                     f'{len(changed)} fields:')
        lines += [f'    {name}: {_shown(a)} -> {_shown(b)}' for name, a, b in
                  changed[:SHOWN_FIELDS]]
        largest = {}
        for k, (a, b) in enumerate(zip(recorded, answers)):
            if a == b:
                continue
            was = _numbers(deserialize_message(a, cls))
            now = _numbers(deserialize_message(b, cls))
            for name in was:
                gap = _gap(was[name], now.get(name, was[name]))
                if gap > largest.get(name, (0.0, 0))[0]:
                    largest[name] = (gap, k)
        ranked = sorted(largest.items(), key=lambda item: -item[1][0])[:SHOWN_FIELDS]
        lines.append('  largest difference per field: ' + ', '.join(
            f'{name} {gap:.3g} (message {k})' for name, (gap, k) in ranked))
    if result.stopped:
        lines.append(f'the node stopped answering: {result.stopped}')
    return lines

"""Bag replay: feed a recorded run's topics into one node under test and collect its output.

The node runs as its own process (from its installed executable). Replay is lockstep: the
recorded messages go out in recorded order, and after each message on the trigger topic the
replay waits until the node has answered that stamp, so the node sees the same sequence of
inputs it saw in the recorded run and, being deterministic, must publish the same bytes.
"""
import importlib
import os
import subprocess
import time

import rclpy
from rclpy import _rclpy_pybind11 as _rclpy
from rclpy.serialization import deserialize_message

from qt_common import qos
from qt_common.conventions import stamp_to_ns
from qt_bringup.bag_reader import read_raw_with_types


def message_class(type_name):
    """The Python class of a ROS type name such as 'nav_msgs/msg/Odometry'."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class ReplayError(RuntimeError):
    """The node under test did not answer in time, or died."""


def _wait_for(condition, timeout, what, process):
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            raise ReplayError(f'the node under test exited with status {process.returncode} '
                              f'while waiting for {what}')
        if time.monotonic() > deadline:
            raise ReplayError(f'timed out after {timeout:g} s waiting for {what}')
        time.sleep(0.002)


def _by_stamp(recorded, output, publishers):
    """(stamp [ns], topic, data) of every input message, by stamp, then in recorded order."""
    items = []
    for topic, (_, messages) in recorded.items():
        if topic == output:
            continue
        for order, (_, data) in enumerate(messages):
            msg = deserialize_message(data, publishers[topic].msg_type)
            stamp = msg.clock if topic == '/clock' else msg.header.stamp
            items.append((stamp_to_ns(stamp), order, topic, data))
    return [(stamp, topic, data) for stamp, _, topic, data in sorted(items)]


def replay(bag_dir, command, inputs, output, trigger='/odom', timeout=10.0, env=None):
    """Play ``inputs`` (topic names) of ``bag_dir`` into the node started by ``command``.

    Returns the serialized messages the node published on ``output``, one per trigger message,
    in order. ``/clock`` from the bag is played along when it was recorded.
    """
    recorded = read_raw_with_types(bag_dir, list(inputs) + ['/clock', output])
    output_type = message_class(recorded[output][0]) if output in recorded else None
    if trigger not in recorded or output_type is None:
        raise ReplayError(f'{bag_dir} has no {trigger} or no {output} to compare with')
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('replay', context=context)
    answers = []
    subscription = node.create_subscription(output_type, output, lambda _: None, qos.LOCKSTEP,
                                            raw=True)
    # LIVELY offers the liveliness lease the lively inputs ask for; the others accept it
    publishers = {topic: node.create_publisher(message_class(type_name), topic,
                                               qos.CLOCK if topic == '/clock' else qos.LIVELY)
                  for topic, (type_name, _) in recorded.items() if topic != output}
    wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)

    def take_answers():
        wait_set.clear_entities()
        wait_set.add_subscription(subscription.handle)
        wait_set.wait(1_000_000)
        taken = subscription.handle.take_message(subscription.msg_type, True)
        while taken is not None:
            answers.append(taken[0])
            taken = subscription.handle.take_message(subscription.msg_type, True)
        return True

    def wait_for_answer(stamp):
        _wait_for(lambda: take_answers() and answers and stamp_to_ns(
            deserialize_message(answers[-1], output_type).header.stamp) >= stamp,
            timeout, f'the answer to {trigger} stamped {stamp} ns', process)

    process = subprocess.Popen(command, env=env or dict(os.environ), stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        _wait_for(lambda: all(p.get_subscription_count() > 0 for t, p in publishers.items()
                              if t != '/clock') and subscription.get_publisher_count() > 0,
                  timeout, 'the node to subscribe to every input', process)
        pending = None  # the trigger stamp whose answer is still due
        for stamp, topic, data in _by_stamp(recorded, output, publishers):
            if pending is not None and stamp > pending:
                wait_for_answer(pending)
                pending = None
            publishers[topic].publish(data)
            if topic == trigger:
                pending = stamp
        if pending is not None:
            wait_for_answer(pending)
    finally:
        process.terminate()
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return answers

"""The recorder node as its own process: lossless recording, clean stop, hard-kill recovery."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from qt_msgs.msg import MotorCommand
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Int64

from qt_bringup.bag_recover import recover
from qt_bringup.domains import DomainClaim

COUNT = 3000
BATCH = 100


@pytest.fixture(scope='module')
def node():
    """A node of the test process that publishes what the recorder records."""
    context = rclpy.Context()
    rclpy.init(context=context)
    test_node = rclpy.create_node('recorder_test', context=context)
    yield test_node
    test_node.destroy_node()
    rclpy.shutdown(context=context)


def start_recorder(output_dir, *params, env=None):
    """Start the recorder node as a separate process (without output_dir if None)."""
    if output_dir is not None:
        params = ('-p', f'output_dir:={output_dir}', *params)
    return subprocess.Popen(
        [sys.executable, '-m', 'qt_bringup.nodes.recorder', '--ros-args', *params],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_subscribed(publishers, process, timeout=15.0):
    """Wait until the recorder subscribed to each publisher's topic."""
    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() < 1 for p in publishers):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, 'the recorder did not subscribe'
        time.sleep(0.02)


def publishers(node):
    """A reliable volatile Int64 topic and a reliable transient-local depth-100 topic."""
    volatile = node.create_publisher(Int64, '/rec_test/volatile', QoSProfile(depth=COUNT))
    latched = node.create_publisher(MotorCommand, '/rec_test/latched', QoSProfile(
        depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    return volatile, latched


def publish_batch(volatile, latched, first):
    """Publish messages first..first+BATCH-1 on both topics.

    The volatile publisher keeps all COUNT messages; the depth-100 one is waited on until the
    recorder acknowledged them, so that its history never drops one not yet delivered.
    """
    for i in range(first, first + BATCH):
        volatile.publish(Int64(data=i))
        latched.publish(MotorCommand(mode=str(i)))
    assert latched.wait_for_all_acked(Duration(seconds=5.0))


def recorded(bag):
    """{topic: [decoded messages]} of a bag, in log time order, read with rosbags."""
    out = {}
    with AnyReader([Path(bag)]) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(
                reader.deserialize(raw, connection.msgtype))
    return out


def processes_naming(text):
    """Pids of live processes whose command line contains text."""
    pids = []
    for entry in Path('/proc').iterdir():
        try:
            if entry.name.isdigit() and text in (entry / 'cmdline').read_text():
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def test_sigint_records_every_message_once_in_order_and_exits_0(node, tmp_path):
    """Given the recorder subscribed, when 3000 messages are published fast on two topics, a
    clock and a log line, with SIGINT coming before the last batch (which the drain must
    catch), then it exits 0, no process is left, and the bag has each message exactly once,
    in order, with the offered QoS of the publishers other than itself, /rosout and /clock."""
    bag = tmp_path / 'sigint_bag'
    process = start_recorder(bag)
    volatile, latched = publishers(node)
    clock = node.create_publisher(Clock, '/clock', 10)
    try:
        wait_subscribed([volatile, latched, clock], process)
        for first in range(0, COUNT - BATCH, BATCH):
            publish_batch(volatile, latched, first)
        clock.publish(Clock())
        # /rosout's publisher is rcl's, not ours to count: wait for the recorder's reader in the
        # graph (it can come a discovery period after the others), then log (the topic is
        # transient local: a reader matched a moment after the line still gets it)
        deadline = time.monotonic() + 15.0
        while not any(info.node_name == 'recorder'
                      for info in node.get_subscriptions_info_by_topic('/rosout')):
            assert time.monotonic() < deadline, 'the recorder did not subscribe to /rosout'
            time.sleep(0.02)
        node.get_logger().info('recorder test log line')
        process.send_signal(signal.SIGINT)
        time.sleep(0.05)
        publish_batch(volatile, latched, COUNT - BATCH)
        _, err = process.communicate(timeout=15)
    finally:
        process.kill()
        for publisher in (volatile, latched, clock):
            node.destroy_publisher(publisher)
    assert process.returncode == 0, err
    assert not processes_naming(str(bag))
    assert f'recording every topic into {bag}' in err
    assert '/rec_test/volatile 3000' in err and '/rec_test/latched 3000' in err
    messages = recorded(bag)
    assert [m.data for m in messages['/rec_test/volatile']] == list(range(COUNT))
    assert [m.mode for m in messages['/rec_test/latched']] == [str(i) for i in range(COUNT)]
    assert len(messages['/clock']) == 1
    assert any(m.msg == 'recorder test log line' for m in messages['/rosout'])
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    offers = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
              for t in info['topics_with_message_count']}
    assert offers['/rec_test/latched'][0]['durability'] == 'transient_local'
    assert offers['/rec_test/volatile'][0]['reliability'] == 'reliable'
    assert offers['/rec_test/volatile'][0]['durability'] == 'volatile'
    assert len(offers['/rosout']) == len(offers['/parameter_events']) == 1  # the test node's
    with open(bag / 'sigint_bag_0.mcap', 'rb') as stream:
        times = [m.log_time for _, _, m in make_reader(stream).iter_messages(log_time_order=False)]
    assert times == sorted(times) and times[0] > 1_600_000_000 * 10**9


def test_sigkill_mid_stream_is_recovered(node, tmp_path):
    """Given the recorder (excluding one topic) killed hard while messages stream in, recover()
    rewrites its bag, which rosbags reads: an unbroken prefix of what was published on the
    recorded topic, at least a second of it, and nothing of the excluded one."""
    bag = tmp_path / 'killed_bag'
    process = start_recorder(bag, '-p', 'exclude_topics:=[/rec_test/latched]')
    volatile, latched = publishers(node)
    try:
        wait_subscribed([volatile], process)
        for first in range(0, 25 * BATCH, BATCH):
            publish_batch(volatile, latched, first)
            time.sleep(0.1)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        process.kill()
        process.communicate()
        for publisher in (volatile, latched):
            node.destroy_publisher(publisher)
    assert process.returncode == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    count = recover(bag)
    messages = recorded(bag)
    assert count == sum(len(m) for m in messages.values())
    assert '/rec_test/latched' not in messages
    values = [m.data for m in messages['/rec_test/volatile']]
    assert values == list(range(len(values))) and len(values) >= 5 * BATCH


def test_alone_it_records_nothing_of_its_own(tmp_path):
    """Given a domain where the recorder is the only node, when it records a second and gets
    SIGTERM, then it exits 0 with a readable bag without topics: it does not record its own
    /parameter_events (and has no /rosout publisher)."""
    with DomainClaim(environ={}) as empty:
        env = dict(os.environ, ROS_DOMAIN_ID=str(empty.id))
        process = start_recorder(tmp_path / 'alone', env=env)
        deadline = time.monotonic() + 15.0
        while not (tmp_path / 'alone').exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(1.0)
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=15)
    assert process.returncode == 0, err
    assert recorded(tmp_path / 'alone') == {}
    info = yaml.safe_load((tmp_path / 'alone' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['topics_with_message_count'] == []


@pytest.mark.parametrize('case, params, error', [
    ('missing', (), 'output_dir is required'),
    ('existing', (), 'already exists'),
    ('new', ('-p', 'discovery_period:=0.001'), 'discovery_period must be within'),
])
def test_bad_parameters_are_a_clear_error(tmp_path, case, params, error):
    """Given no output_dir, an existing one, or a discovery period out of range, the recorder
    exits non-zero saying why, and creates nothing."""
    (tmp_path / 'existing').mkdir()
    process = start_recorder(None if case == 'missing' else tmp_path / case, *params)
    _, err = process.communicate(timeout=15)
    assert process.returncode != 0 and error in err
    assert os.listdir(tmp_path) == ['existing']

"""`qt node|topic|param` against a live run, and `qt bag info`: the ros2 habits without ros2;
the run's Foxglove live view (`qt run --live PORT`) read by a WebSocket client.

One lockstep wind hover (ch5_wind_hover, its duration raised so that it outlives the tests) is
flown in the background on the suite's ROS domain; the tools find it there (ROS_DOMAIN_ID)."""
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time

import pytest
import yaml

from conftest import ROOT

FIXTURE = os.path.join(ROOT, 'bags', 'fixtures', 'hover_short')
NODES = ['/allocator', '/controller', '/observer', '/plant', '/recorder', '/reference']


def qt(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'qt_bringup.cli', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


class LiveRun:
    """The background run: its node list, its directory, and stop() (idempotent)."""

    def __init__(self, run, out, nodes, port=None):
        self.run, self.out, self.nodes, self.port = run, out, nodes, port

    def stop(self):
        if self.run.poll() is None:
            self.run.send_signal(signal.SIGINT)
        self.run.communicate(timeout=60)
        return self.run.returncode


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    out = tmp_path_factory.mktemp('live') / 'run'
    with socket.socket() as probe:  # a free port for the live view
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', 'ch5_wind_hover',
                            '--out', str(out), '--set', 'plant.duration=600',
                            '--live', str(port)], cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            listed = qt('node', 'list')
            if set(NODES) <= set(listed.stdout.split()) and (out / 'bag').exists():
                break
            assert run.poll() is None, run.stderr.read()
        else:
            pytest.fail(f'the run did not come up: {listed.stdout} {listed.stderr}')
        live_run = LiveRun(run, out, listed.stdout.split(), port)
        yield live_run
    finally:
        LiveRun(run, out, []).stop()


def test_node_list_names_every_node_of_the_run(live):
    assert set(NODES) <= set(live.nodes)


def test_topic_list_gives_each_topic_with_its_type(live):
    result = qt('topic', 'list', '-t')
    assert result.returncode == 0, result.stderr
    assert '/odom [nav_msgs/msg/Odometry]' in result.stdout.splitlines()
    assert '/motors/command [qt_msgs/msg/MotorCommand]' in result.stdout.splitlines()


def test_topic_echo_once_prints_one_message_or_one_field(live):
    whole = qt('topic', 'echo', '/odom', '--once')
    assert whole.returncode == 0, whole.stderr
    assert whole.stdout.count('---') == 1
    message = yaml.safe_load(whole.stdout.split('---')[0])
    assert message['header']['frame_id'] == 'map' and 'twist' in message
    field = qt('topic', 'echo', '/odom', '--once', '--field', 'pose.pose.position')
    position = yaml.safe_load(field.stdout.split('---')[0])
    assert set(position) == {'x', 'y', 'z'} and 0.5 < position['z'] < 1.5


def test_topic_hz_reports_the_control_rate_by_the_stamps(live):
    result = qt('topic', 'hz', '/odom', '--duration', '2')
    assert result.returncode == 0, result.stderr
    assert 'by their stamps: 500.000 Hz' in result.stdout, result.stdout


def test_param_get_and_set_on_a_running_node(live):
    assert qt('param', 'get', 'controller', 'law').stdout.strip() == \
        'String value is: linear_feedback'
    assert qt('param', 'get', 'observer', 'enabled').stdout.strip() == 'Boolean value is: True'
    changed = qt('param', 'set', 'observer', 'enabled', 'false')
    assert changed.returncode == 0 and 'Set parameter successful' in changed.stdout
    assert qt('param', 'get', 'observer', 'enabled').stdout.strip() == 'Boolean value is: False'
    assert 'tilt_input' in qt('param', 'list', 'observer').stdout.split()


def test_a_refused_value_exits_1_with_the_nodes_reason(live):
    result = qt('param', 'set', 'allocator', 'mode', 'bogus')
    assert result.returncode == 1
    assert "it accepts one of 'inverse', 'clip'" in result.stderr
    start_only = qt('param', 'set', 'controller', 'control_rate', '250.0')
    assert start_only.returncode == 1 and 'read at start only' in start_only.stderr
    assert 'changed at run time: law' in start_only.stderr
    assert qt('param', 'get', 'controller', 'control_rate').stdout.strip() == \
        'Double value is: 500.0'  # unchanged
    ibvs = qt('param', 'set', 'controller', 'law', 'ibvs')
    assert ibvs.returncode == 1 and 'ibvs reads target/track' in ibvs.stderr


def test_the_law_is_switched_in_flight(live):
    switched = qt('param', 'set', 'controller', 'law', 'quaternion_backstepping')
    assert switched.returncode == 0, switched.stderr
    assert qt('param', 'get', 'controller', 'law').stdout.strip() == \
        'String value is: quaternion_backstepping'


def test_what_is_not_there_is_named_with_what_is(live):
    topic = qt('topic', 'echo', '/nope', '--once')
    assert topic.returncode == 2 and 'topic /nope is not in the graph' in topic.stderr
    assert '/odom' in topic.stderr
    node = qt('param', 'get', 'planner', 'x')
    assert node.returncode == 2 and 'node /planner is not in the graph' in node.stderr
    assert '/controller' in node.stderr
    name = qt('param', 'get', 'controller', 'lawn')
    assert name.returncode == 2 and "no parameter 'lawn'" in name.stderr


def test_the_live_view_serves_the_topics_to_a_foxglove_client(live):
    """A client speaking the Foxglove SDK's WebSocket protocol is told every channel with the
    recorder's ros2msg definition, subscribes, and decodes /odom and /motors/command."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from websockets.sync.client import connect
    from qt_bringup.msg_definitions import message_definition
    from qt_msgs.msg import MotorCommand
    wanted = {'/odom': Odometry, '/motors/command': MotorCommand}
    with connect(f'ws://127.0.0.1:{live.port}', subprotocols=['foxglove.sdk.v1'],
                 open_timeout=10) as client:
        assert json.loads(client.recv(timeout=10))['op'] == 'serverInfo'
        channels = {}
        while not set(wanted) <= set(channels):
            message = json.loads(client.recv(timeout=10))
            if message['op'] == 'advertise':
                channels.update({c['topic']: c for c in message['channels']})
        for topic, msg_class in wanted.items():
            channel = channels[topic]
            type_name = f'{msg_class.__module__.split(".")[0]}/msg/{msg_class.__name__}'
            assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == \
                ('cdr', 'ros2msg', type_name)
            assert channel['schema'] == message_definition(type_name)
        ids = {n: channels[topic]['id'] for n, topic in enumerate(wanted)}
        client.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': n, 'channelId': channel} for n, channel in ids.items()]}))
        decoded = {}
        while len(decoded) < len(wanted):
            frame = client.recv(timeout=10)
            if isinstance(frame, bytes) and frame[0] == 1:  # message data
                subscription, _ = struct.unpack_from('<IQ', frame, 1)
                topic = list(wanted)[subscription]
                decoded[topic] = deserialize_message(frame[13:], wanted[topic])
    assert decoded['/odom'].header.frame_id == 'map'
    assert -0.1 < decoded['/odom'].pose.pose.position.z < 2.0
    assert len(decoded['/motors/command'].command) == 4
    assert all(0.0 <= c <= 1.0 for c in decoded['/motors/command'].command)


def test_the_parameter_set_took_effect_from_a_step_on_as_recorded(live):
    """After `param set observer enabled false`, the bag shows the observer's compensation fed
    back up to one step and not from the next on, and the law switched in flight (the run is
    stopped here)."""
    from qt_bringup.bag_reader import read_messages
    assert qt('param', 'set', 'observer', 'enabled', 'false').returncode == 0
    assert live.stop() == 130  # interrupted, as a user's Ctrl-C
    messages = read_messages(live.out / 'bag', ['/observer/disturbance', '/control/nominal'])
    estimates = messages['/observer/disturbance']
    laws = [m.law for m in messages['/control/nominal']]
    assert laws[0] == 'linear_feedback' and laws[-1] == 'quaternion_backstepping'
    flags = [m.enabled for m in estimates]
    changes = [(k, flags[k]) for k in range(1, len(flags)) if flags[k] != flags[k - 1]]
    assert changes and not flags[-1], (flags[0], changes)
    assert flags[changes[-1][0] - 1] and len(changes) <= 2, (flags[0], changes)


def test_bag_info_lists_the_topics_with_types_and_counts():
    result = qt('bag', 'info', FIXTURE)
    assert result.returncode == 0, result.stderr
    assert 'Storage id:        mcap' in result.stdout
    assert 'Topic: /odom | Type: nav_msgs/msg/Odometry | Count: ' in result.stdout
    assert qt('bag', 'info', ROOT).returncode == 2

"""`qt bag play`: a recorded run's inputs played into a lockstep controller started with the
run's parameters give back the commands it recorded, byte for byte; `--clock` publishes the
run's simulated time; `--live` serves what is played to a Foxglove client."""
import json
import os
import socket
import subprocess
import sys
import time

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from conftest import ROOT, spin_until
from qt_bringup.bag_reader import read_raw
from qt_common import qos
from qt_common.wire import header_stamp_ns

FIXTURE = os.path.join(ROOT, 'bags', 'fixtures', 'hover_short')
READER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)  # what came before the match too


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def advertised(port, timeout=10.0):
    """The topics a Foxglove live view on ``port`` advertises, once it accepts a client."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect
    deadline = time.monotonic() + timeout
    while True:
        try:
            client = connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                             open_timeout=2)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)
    topics = set()
    with client:
        try:
            while True:  # the server advertises its channels one message each, then is quiet
                message = client.recv(timeout=1.0)
                if isinstance(message, str) and json.loads(message)['op'] == 'advertise':
                    topics |= {c['topic'] for c in json.loads(message)['channels']}
        except (TimeoutError, ConnectionClosed):  # quiet, or the play is over
            return topics


def test_played_into_a_controller_it_gives_back_the_recorded_commands(ros_node, start_node):
    from ament_index_python.packages import get_package_share_directory
    from qt_msgs.msg import ControlEffort
    from rosgraph_msgs.msg import Clock
    node, executor = ros_node
    answers, clock = [], []
    node.create_subscription(ControlEffort, '/control/nominal', answers.append, READER,
                             raw=True)
    node.create_subscription(Clock, '/clock', clock.append, qos.CLOCK)
    defaults = os.path.join(get_package_share_directory('qt_control'), 'config',
                            'controller.yaml')
    controller = start_node('qt_control', 'controller', '--params-file', defaults,
                            '--params-file', os.path.join(FIXTURE, 'params', 'controller.yaml'))
    assert spin_until(executor, lambda: node.count_subscribers('/odom') and
                      node.count_subscribers('/reference') and
                      node.count_publishers('/control/nominal')), controller.poll()
    port = free_port()
    play = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'bag', 'play', FIXTURE,
                             '--topics', '/odom', '/reference', '--clock', '--rate', '0.5',
                             '--live', str(port)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert advertised(port) == {'/odom', '/reference'}
        out, err = play.communicate(timeout=60)
    finally:
        if play.poll() is None:
            play.kill()
    assert play.returncode == 0, out + err
    recorded = read_raw(os.path.join(FIXTURE, 'bag'), ['/control/nominal', '/odom'])
    assert spin_until(executor, lambda: len(answers) >= len(recorded['/control/nominal']))
    assert answers == recorded['/control/nominal']
    assert 'played' in out and 'on ROS domain' in out
    stamps = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock]
    assert stamps == sorted(set(stamps))
    assert stamps[-1] == max(header_stamp_ns(data) for data in recorded['/odom'])


@pytest.mark.parametrize('arguments, named', [
    (['--topics', '/nope'], '/nope: not in the bag; it holds'),
    (['--rate', '0'], '--rate 0: the pace factor must be > 0'),
    (['--live', '70000'], '--live 70000: a port is 1-65535'),
])
def test_what_cannot_be_played_is_refused_naming_it(arguments, named):
    result = subprocess.run([sys.executable, '-m', 'qt_bringup.cli', 'bag', 'play', FIXTURE,
                             *arguments], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and named in result.stderr, result.stderr

"""The hover scenario end to end: real node processes, real DDS, the bag read back by rosbags."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from pathlib import Path

from bag_checks import check_rosbag2_conventions
from conftest import ROOT, pids_with, qt_run
from qt_bringup.bag_reader import read_raw

LOCKSTEP_TOPICS = ('/odom', '/imu', '/reference', '/control/nominal', '/motors/command')


@pytest.fixture(scope='module')
def hover(tmp_path_factory):
    out = tmp_path_factory.mktemp('hover') / 'run'
    result = qt_run('hover', '--out', str(out))
    assert result.returncode == 0, result.stderr[-3000:]
    return out, result


def decoded_bag(bag_dir):
    """{topic: [messages]}, decoding every recorded message with rosbags."""
    messages = {}
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([Path(bag_dir)], default_typestore=typestore) as reader:
        for connection, _, raw in reader.messages():
            messages.setdefault(connection.topic, []).append(
                reader.deserialize(raw, connection.msgtype))
    return messages


def test_run_prints_its_directory_and_passes(hover):
    out, result = hover
    assert result.stdout.strip().splitlines()[-1] == str(out)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['outcome'] == 'passed' and summary['crashed'] is False
    assert summary['modes_entered'] == []  # no supervisor in this graph


def test_every_recorded_topic_decodes_with_rosbags(hover):
    out, _ = hover
    messages = decoded_bag(out / 'bag')
    assert set(LOCKSTEP_TOPICS) | {'/clock', '/sim/status'} <= set(messages)
    for topic in LOCKSTEP_TOPICS:  # 10 s at 500 Hz, not one lost
        assert len(messages[topic]) == 5000, topic


def test_the_bag_follows_rosbag2_conventions(hover):
    """Given the run's bag, it passes the rosbag2 checks (the same as a recovered bag)."""
    out, _ = hover
    summary = json.loads((out / 'summary.json').read_text())
    assert check_rosbag2_conventions(out / 'bag') == sum(summary['message_counts'].values())


def test_hover_error_under_5_cm_after_5_s(hover):
    """Given the take-off to (0, 0, 1), the recorded odom is within 5 cm of it after 5 s."""
    out, _ = hover
    messages = decoded_bag(out / 'bag')
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in messages['/odom']])
    p = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                  for m in messages['/odom']])
    error = np.linalg.norm(p - [0.0, 0.0, 1.0], axis=1)
    assert error[t < 0.01].min() > 0.9  # it started on the ground
    assert error[t >= 5.0].max() < 0.05


def test_two_runs_at_once_give_the_bytes_of_a_solo_run(hover, tmp_path):
    """Given the module's solo hover run, when two `qt run hover` start at once without a
    ROS_DOMAIN_ID (each claims a domain of its own), one on the typed message path and one on
    the codecs, loading the two cores with twelve processes, then both pass and every lockstep
    topic each recorded is byte-identical to the solo run's: no cross-talk, no dependence on
    load, and the codecs give rclpy's bytes."""
    solo, _ = hover
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    runs = {}
    for path in ('typed', 'codec'):
        out = tmp_path / path
        runs[path] = (out, subprocess.Popen(
            [sys.executable, '-m', 'qt_bringup.cli', 'run', 'hover', '--out', str(out)],
            cwd=ROOT, env=dict(env, QT_MESSAGE_PATH=path), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True))
    expected = read_raw(solo / 'bag', LOCKSTEP_TOPICS)
    domains = set()
    for path, (out, process) in runs.items():
        _, stderr = process.communicate(timeout=900)
        assert process.returncode == 0, (path, stderr[-3000:])
        summary = json.loads((out / 'summary.json').read_text())
        domains.add(summary['ros_domain_id'])
        recorded = read_raw(out / 'bag', LOCKSTEP_TOPICS)
        for topic in LOCKSTEP_TOPICS:
            assert recorded[topic] == expected[topic], (path, topic)
    assert len(domains) == 2 and int(os.environ['ROS_DOMAIN_ID']) not in domains


def test_sigint_mid_flight_leaves_a_bag_and_no_process(tmp_path):
    """Given a run in flight, when `qt run` gets SIGINT, then it exits 130, the bag opens and
    every node process is gone."""
    out = tmp_path / 'run'
    process = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', 'hover',
                                '--out', str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    mcap = out / 'bag' / 'bag_0.mcap'
    deadline = time.monotonic() + 60
    while not (mcap.exists() and mcap.stat().st_size > 300_000):
        assert process.poll() is None and time.monotonic() < deadline, 'the run never got going'
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr[-2000:]
    assert json.loads((out / 'summary.json').read_text())['outcome'] == 'interrupted'
    messages = decoded_bag(out / 'bag')
    assert 0 < len(messages['/odom']) < 5000
    assert pids_with(str(out)) == []

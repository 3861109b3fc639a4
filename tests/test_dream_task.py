"""``ch4_dream_task``: the DrEAM task of Fig. 4.24 flown by the scripted operator through the
teleop node (section 4.3), judged from its bag; and ``./qt teleop`` at a terminal."""
import json
import math
import os
import pty
import select
import subprocess
import sys
import time

import pytest

from conftest import ROOT, qt_run, spin_until
from qt_bringup.bag_reader import read_messages
from qt_common.conventions import stamp_to_ns
from qt_planner.dream import Q_REAL_FROM_VIRTUAL, rotate

TOPICS = ['/operator/pose', '/operator/phantom', '/reference', '/odom', '/rosout']


@pytest.fixture(scope='module')
def task(tmp_path_factory):
    out = tmp_path_factory.mktemp('dream') / 'run'
    result = qt_run('ch4_dream_task', '--out', str(out))
    summary = json.loads((out / 'summary.json').read_text())
    return result, summary, read_messages(out / 'bag', TOPICS)


def test_the_task_meets_its_criteria(task):
    result, summary, _ = task
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert {c['name'] for c in summary['criteria'] if c['passed']} == {
        'no_crash', 'waypoints', 'heading', 'inside'}, summary['criteria']


def test_the_operator_drives_the_reference_at_100_hz_mapped_by_4_38(task):
    messages = task[2]
    poses = {stamp_to_ns(m.header.stamp): m for m in messages['/operator/pose']}
    references = {stamp_to_ns(m.header.stamp): m for m in messages['/reference']}
    assert sorted(poses) == sorted(references)
    assert {b - a for a, b in zip(sorted(poses), sorted(poses)[1:])} == {10_000_000}
    for stamp in sorted(poses)[::50]:
        p, r = poses[stamp].pose.position, references[stamp].position
        assert (r.x, r.y, r.z) == pytest.approx(rotate(Q_REAL_FROM_VIRTUAL, (p.x, p.y, p.z)))


def test_the_phantom_is_the_real_drone_in_the_virtual_frame(task):
    messages = task[2]
    odom = {stamp_to_ns(m.header.stamp): m for m in messages['/odom']}
    phantoms = messages['/operator/phantom']
    assert len(phantoms) == pytest.approx(len(odom) / 5, abs=1)
    for phantom in phantoms[::50]:
        real = odom[stamp_to_ns(phantom.header.stamp)].pose.pose.position
        p = phantom.pose.position
        assert rotate(Q_REAL_FROM_VIRTUAL, (p.x, p.y, p.z)) == pytest.approx(
            (real.x, real.y, real.z))
    assert not [r.msg for r in messages['/rosout'] if 'left the scene' in r.msg]


def test_an_operator_out_of_step_with_the_controller_is_refused():
    """The controller would wait at every step for references that come every 5: `qt run`'s
    checks refuse it before anything starts."""
    from qt_bringup.bringup import parse_overrides
    from qt_bringup.run_parameters import check_parameters, run_parameters
    from qt_bringup.scenario import ScenarioError, load_scenario
    with pytest.raises(ScenarioError, match='operator.period_steps'):
        check_parameters(run_parameters(load_scenario('ch4_dream_task'), parse_overrides(
            ['controller.reference_period_steps=1'])))


def test_keys_at_a_terminal_move_the_virtual_drone_and_show_the_phantom(ros_node):
    """`qt teleop` in a pseudo-terminal: 'w' moves the virtual drone 0.5 m along the real x
    (its pose on operator/pose), a phantom published is shown, 'x' quits with status 0."""
    from geometry_msgs.msg import PoseStamped
    from qt_common import qos
    node, executor = ros_node
    poses = []
    node.create_subscription(PoseStamped, 'operator/pose', poses.append, qos.LOCKSTEP)
    phantom = node.create_publisher(PoseStamped, 'operator/phantom', qos.LOCKSTEP)
    leader, follower = pty.openpty()
    process = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'teleop', '--step',
                                '0.5'], cwd=ROOT, stdin=follower, stdout=follower,
                               stderr=subprocess.PIPE)
    os.close(follower)
    screen = b''

    def read():
        nonlocal screen
        while select.select([leader], [], [], 0.05)[0]:
            try:
                screen += os.read(leader, 65536)
            except OSError:
                return

    def real_x():
        p = poses[-1].pose.position
        return rotate(Q_REAL_FROM_VIRTUAL, (p.x, p.y, p.z))[0]
    try:
        assert spin_until(executor, lambda: poses), process.stderr
        assert real_x() == pytest.approx(0.0)
        os.write(leader, b'w')
        assert spin_until(executor, lambda: abs(real_x() - 0.5) < 1e-9)
        message = PoseStamped()
        message.pose.position.x, message.pose.position.y, message.pose.position.z = 0.0, 1.0, 2.0
        message.pose.orientation.w = 1.0
        deadline = time.monotonic() + 10
        while b'phantom        x  +2.00' not in screen and time.monotonic() < deadline:
            phantom.publish(message)
            executor.spin_once(timeout_sec=0.05)
            read()
        assert b'phantom        x  +2.00  y  +0.00  z  +1.00' in screen, screen[-600:]
        assert b'scene (4.40)' in screen
        os.write(leader, b'x')
        assert process.wait(timeout=10) == 0
    finally:
        if process.poll() is None:
            process.kill()
        os.close(leader)
    assert not math.isnan(real_x())

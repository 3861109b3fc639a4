"""Bag replay (`qt replay`, qt_bringup.replay): each committed fixture's recorded inputs played
into a fresh process of each of its nodes give the recorded output, byte for byte; a changed
gain shows where and by how much it departs (bags/fixtures/README.md)."""
import subprocess
import sys

import pytest

from conftest import ROOT
from qt_bringup.fixtures import load_fixtures
from qt_bringup.replay import differences, replay

FIXTURES = load_fixtures(ROOT)
CASES = [(name, node) for name, spec in FIXTURES.items() for node in spec['replay']]


@pytest.mark.parametrize('fixture, node', CASES, ids=[f'{f}-{n}' for f, n in CASES])
def test_each_node_replays_its_fixture_to_the_recorded_bytes(fixture, node):
    """Given a fixture run, when the inputs its node took are played into a new process of
    it, then it publishes exactly the recorded messages on every output topic."""
    result = replay(FIXTURES[fixture]['path'], node)
    assert result.inputs and result.recorded
    assert all(len(messages) > 0 for messages in result.recorded.values())
    assert differences(result) == []


def test_every_node_of_the_chain_has_a_replay_fixture():
    assert {node for _, node in CASES} >= {'reference', 'controller', 'observer', 'allocator',
                                           'replanner', 'tracker'}


def test_a_changed_gain_makes_the_replay_fail_with_a_readable_difference():
    """Given the take-off fixture, when the controller is replayed with a stiffer altitude
    loop, then `qt replay` exits 1 and names the first message and the thrust that changed,
    with its old and new values and the largest difference."""
    result = subprocess.run(
        [sys.executable, '-m', 'qt_bringup.cli', 'replay', FIXTURES['hover_short']['path'],
         '--node', 'controller', '--set', 'controller.linear_feedback.z=[5.0, 3.2]'],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result.stdout + result.stderr
    assert 'first difference: message 0 (stamp 0.000000 s), 1 fields:' in result.stdout
    assert '    thrust: ' in result.stdout
    assert 'largest difference per field: thrust ' in result.stdout


@pytest.mark.parametrize('arguments, expected', [
    (['--node', 'tracker'], 'did not run tracker (it ran allocator, controller, plant, '
                            'reference)'),
    (['--node', 'controller', '--set', 'allocator.mode=clip'],
     '--set names allocator: a replay runs only --node controller'),
    (['--node', 'controller', '--set', 'controller.lwa=se3'], "unknown parameter 'lwa'"),
])
def test_a_bad_replay_is_refused_with_exit_2(arguments, expected):
    result = subprocess.run([sys.executable, '-m', 'qt_bringup.cli', 'replay',
                             FIXTURES['hover_short']['path'], *arguments],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and expected in result.stderr, result.stderr


def test_a_field_that_turns_nan_is_named_as_a_difference():
    """Given a recorded thrust and a replayed NaN, the difference names the thrust (NaN
    compares unequal to every number, so an absolute difference alone would hide it)."""
    import math

    from rclpy.serialization import serialize_message
    from qt_bringup.replay import ReplayResult
    from qt_msgs.msg import ControlEffort
    was, now = ControlEffort(thrust=4.9), ControlEffort(thrust=math.nan)
    result = ReplayResult(['/odom'], {'/control/nominal': 'qt_msgs/msg/ControlEffort'},
                          {'/control/nominal': [serialize_message(was)]},
                          {'/control/nominal': [serialize_message(now)]})
    lines = differences(result)
    assert '    thrust: 4.9 -> nan' in lines and 'largest difference per field: thrust inf' \
        in lines[-1], lines

"""What the rest of the graph does when a node dies in flight (the death matrix of
docs/ARCHITECTURE.md), read from the bag; one module-scoped flight per row."""
import json
import os
import subprocess
import sys

import numpy as np

import pytest

from bag_checks import check_rosbag2_conventions
from conftest import ROOT, kill_node_when
from qt_bringup.bag_reader import read_messages, stamps

DURATION = 6.0   # [s] simulated
KILL_AT = 3.0    # [s] simulated


def fly_and_kill(out, node, scenario='hover', kill_at=KILL_AT, duration=DURATION,
                 step_bytes=1400):
    """Run ``scenario`` for ``duration`` and SIGKILL ``node`` once the bag holds about
    ``kill_at`` seconds of flight (judged by its size: ``step_bytes`` recorded per step at
    500 Hz, written in chunks of 1 s); the flight goes on without it. Returns (exit status,
    output)."""
    env = dict(os.environ, QT_RUN_FLY_ON_DEATH=node)
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', scenario, '--out',
                            str(out), '--set', f'plant.duration={duration}'], cwd=ROOT, env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    mcap = out / 'bag' / 'bag_0.mcap'
    output = kill_node_when(run, str(out / 'params' / f'{node}.yaml'), lambda: (
        mcap.exists() and mcap.stat().st_size > kill_at * 500 * step_bytes))
    return run.returncode, output


@pytest.fixture(scope='module')
def recorder_killed(tmp_path_factory):
    out = tmp_path_factory.mktemp('recorder_killed') / 'run'
    status, output = fly_and_kill(out, 'recorder')
    return out, status, output


def test_a_dead_recorder_fails_the_run_but_not_the_flight(recorder_killed):
    """Given the recorder SIGKILLed in flight, the flight goes on to its duration (the plant
    says so), and the run fails naming the death and the recovery of the bag."""
    out, status, output = recorder_killed
    summary = json.loads((out / 'summary.json').read_text())
    assert status == 1, output[-3000:]
    assert any('recorder died during the run' in p for p in summary['problems']), summary
    assert any('recovered' in p for p in summary['problems']), summary
    plant_log = (out / 'logs' / 'plant.log').read_text()
    assert f'duration {DURATION:g} s reached' in plant_log


def test_the_bag_of_a_dead_recorder_is_recovered_and_follows_rosbag2(recorder_killed):
    """Given the recovered bag, it passes the rosbag2 checks a closed bag passes and holds the
    flight up to about the kill (every message of the complete chunks, each 1 s of log time)."""
    out, _, _ = recorder_killed
    assert (out / 'bag' / 'bag_0.mcap.damaged').exists()
    assert check_rosbag2_conventions(out / 'bag') > 0
    odom = stamps(read_messages(out / 'bag', ['/odom'])['/odom'])
    assert odom[0] == 0.0 and KILL_AT - 2.5 < odom[-1] < DURATION


LOE_AT = 4.5  # [s] the fault of ch5_loe40_hover


@pytest.fixture(scope='module')
def observer_killed(tmp_path_factory):
    out = tmp_path_factory.mktemp('observer_killed') / 'run'
    status, output = fly_and_kill(out, 'observer', 'ch5_loe40_hover', kill_at=2.0,
                                  duration=8.0, step_bytes=2600)
    return out, status, output


def test_without_the_observer_the_plain_law_flies_on(observer_killed):
    """Given the observer SIGKILLed at about 2-3 s in ch5_loe40_hover, then the controller and
    the allocator take its inputs out of their steps (logged) and fly the plain law: a motor
    command for every step to the end, none of them the descent's, control/nominal every step,
    no crash through the 40 % LoE at 4.5 s, and the run fails naming the death."""
    out, status, output = observer_killed
    summary = json.loads((out / 'summary.json').read_text())
    assert status == 1 and any('observer died' in p for p in summary['problems']), output[-3000:]
    assert summary['crashed'] is False
    messages = read_messages(out / 'bag', ['/motors/command', '/control/nominal',
                                           '/supervisor/state'])
    commands = messages['/motors/command']
    t = stamps(commands)
    assert len(commands) == 8 * 500 and np.allclose(np.diff(t), 0.002)
    assert not any(m.safe_fallback for m in commands)
    assert len(messages['/control/nominal']) == 8 * 500
    last_state = stamps(messages['/supervisor/state'])[-1]
    assert 1.0 < last_state < LOE_AT, last_state
    assert 'supervisor: its publisher is lost' in (out / 'logs' / 'controller.log').read_text()
    allocator_log = (out / 'logs' / 'allocator.log').read_text()
    assert 'compensation: its publisher is lost' in allocator_log

"""What the rest of the graph does when a node dies in flight (the death matrix of
docs/ARCHITECTURE.md), read from the bag; one module-scoped flight per row."""
import json
import os
import signal
import subprocess
import sys

import numpy as np

import pytest

from bag_checks import check_rosbag2_conventions
from rclpy.executors import SingleThreadedExecutor

from conftest import ROOT, kill_node_when, spin_until
from qt_bringup.bag_reader import read_messages, stamps

DURATION = 6.0   # [s] simulated
KILL_AT = 3.0    # [s] simulated


def fly_and_kill(out, node, scenario='hover', kill_at=KILL_AT, duration=DURATION, settings=(),
                 signal_number=signal.SIGKILL):
    """Run ``scenario`` for ``duration`` with the further ``--set`` ``settings``, on the
    suite's domain, and send ``signal_number`` (SIGKILL; SIGSTOP hangs it) to ``node`` once
    the plant's sim/status passes ``kill_at`` [s]; the flight goes on without it. Returns
    (exit status, output)."""
    import rclpy
    from qt_common import qos
    from qt_msgs.msg import SimStatus
    env = dict(os.environ, QT_RUN_FLY_ON_DEATH=node)
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', scenario, '--out',
                            str(out), '--set', f'plant.duration={duration}',
                            *[word for s in settings for word in ('--set', s)]], cwd=ROOT, env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node('death_probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    status = []
    probe.create_subscription(SimStatus, 'sim/status', status.append, qos.LATCHED)
    try:
        output = kill_node_when(run, str(out / 'params' / f'{node}.yaml'), lambda: spin_until(
            executor, lambda: status and status[-1].step / 500.0 >= kill_at, 0.05),
            signal_number=signal_number)
    finally:
        executor.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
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


@pytest.fixture(scope='module', params=['killed', 'hung'])
def observer_gone(request, tmp_path_factory):
    """ch5_loe40_hover whose observer is SIGKILLed (killed) or SIGSTOPped (hung) at 2.5 s."""
    out = tmp_path_factory.mktemp(f'observer_{request.param}') / 'run'
    signal_number = signal.SIGKILL if request.param == 'killed' else signal.SIGSTOP
    status, output = fly_and_kill(out, 'observer', 'ch5_loe40_hover', kill_at=2.5,
                                  duration=8.0, signal_number=signal_number)
    return request.param, out, status, output


def test_without_the_observer_the_plain_law_flies_on(observer_gone):
    """Given the observer SIGKILLed, or hung by SIGSTOP, at 2.5 s in ch5_loe40_hover, then the
    controller and the allocator take its inputs out of their steps (logged) and fly the plain
    law: a motor command for every step to the end, none of them the descent's,
    control/nominal every step, no crash through the 40 % LoE at 4.5 s, and the run fails
    naming the death, or the hung node that had to be killed at the end."""
    how, out, status, output = observer_gone
    summary = json.loads((out / 'summary.json').read_text())
    named = 'observer died' if how == 'killed' else 'observer did not stop'
    assert status == 1 and any(named in p for p in summary['problems']), output[-3000:]
    assert summary['crashed'] is False
    messages = read_messages(out / 'bag', ['/motors/command', '/control/nominal',
                                           '/supervisor/state'])
    commands = messages['/motors/command']
    t = stamps(commands)
    assert len(commands) == 8 * 500 and np.allclose(np.diff(t), 0.002)
    assert not any(m.safe_fallback for m in commands)
    assert len(messages['/control/nominal']) == 8 * 500
    last_state = stamps(messages['/supervisor/state'])[-1]
    assert 2.5 <= last_state < 2.6, last_state
    assert 'supervisor: its publisher is lost' in (out / 'logs' / 'controller.log').read_text()
    allocator_log = (out / 'logs' / 'allocator.log').read_text()
    assert 'compensation: its publisher is lost' in allocator_log


@pytest.fixture(scope='module')
def reference_killed(tmp_path_factory):
    out = tmp_path_factory.mktemp('reference_killed') / 'run'
    status, output = fly_and_kill(out, 'reference', kill_at=3.0, duration=10.0,
                                  settings=['controller.reference_loss_land_after=2.0'])
    return out, status, output


def test_without_the_reference_the_controller_holds_it_then_lands(reference_killed):
    """Given the reference node SIGKILLed at 3 s of a hover at 1 m, then the
    controller flies its last reference on (the vehicle holds 1 m), and 2 s after the loss
    lands straight down at 0.5 m/s: control/nominal every step, no crash, on the ground with
    the motors stopped at the end, and the run fails naming the death."""
    out, status, output = reference_killed
    summary = json.loads((out / 'summary.json').read_text())
    assert status == 1 and any('reference died' in p for p in summary['problems']), \
        output[-3000:]
    assert summary['crashed'] is False and summary['max_impact_speed'] < 0.6, summary
    messages = read_messages(out / 'bag', ['/control/nominal', '/sim/ground_truth',
                                           '/reference'])
    nominal = messages['/control/nominal']
    assert len(nominal) == 10 * 500 and nominal[-1].thrust == 0.0
    last_reference = stamps(messages['/reference'])[-1]
    assert 3.0 <= last_reference < 3.2, last_reference  # 20 steps ahead of the plant
    t = stamps(messages['/sim/ground_truth'])
    z = np.array([m.pose.pose.position.z for m in messages['/sim/ground_truth']])
    held = (t > last_reference) & (t < last_reference + 1.5)
    assert np.abs(z[held] - 1.0).max() < 0.05   # the last reference is flown on
    assert z[-1] < 0.05
    log = (out / 'logs' / 'controller.log').read_text()
    assert 'reference: its publisher is lost' in log and 'landing at 0.5 m/s' in log


@pytest.fixture(scope='module')
def tracker_killed(tmp_path_factory):
    out = tmp_path_factory.mktemp('tracker_killed') / 'run'
    status, output = fly_and_kill(out, 'tracker', 'ch4_vision_circles', kill_at=6.0,
                                  duration=9.0)
    return out, status, output


def test_without_the_tracker_the_pursuit_holds_its_position(tracker_killed):
    """Given the tracker SIGKILLed at 6 s while IBVS follows the AGV (ch4_vision_circles),
    then the controller flies on with the last track it got, which grows old: IBVS holds the
    position where it lost the target (section 4.2's behaviour without a detection):
    control/nominal every step, no crash, the vehicle nearly still 1 s after the loss."""
    out, status, output = tracker_killed
    summary = json.loads((out / 'summary.json').read_text())
    assert status == 1 and any('tracker died' in p for p in summary['problems']), output[-3000:]
    assert summary['crashed'] is False
    messages = read_messages(out / 'bag', ['/control/nominal', '/sim/ground_truth',
                                           '/target/track'])
    assert len(messages['/control/nominal']) == 9 * 500
    tracks = messages['/target/track']
    assert any(m.detected for m in tracks)
    last_track = stamps(tracks)[-1]
    assert 5.9 < last_track < 6.1, last_track
    t = stamps(messages['/sim/ground_truth'])
    speed = np.array([np.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)
                      for m in messages['/sim/ground_truth']])
    assert speed[t > last_track + 1.5].max() < 0.15
    assert 'track: its publisher is lost' in (out / 'logs' / 'controller.log').read_text()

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
LOE_AT = 4.5     # [s] the fault of ch5_loe40_hover
OBSERVER_FLIGHT = 6.0  # [s] 1.5 s through the fault
# After the other tests, with nothing else running: a node is killed once the plant's sim/status
# passes a time, and the flight goes on meanwhile (a starved probe kills late); the odom row
# flies on the wall clock.
pytestmark = pytest.mark.alone
DROPOUT = """description: hover at 1 m; the position source stops at 4 s for good
duration: 14.0
seed: 1
initial_state: {position: [0.0, 0.0, 1.0], yaw: 0.0}
setpoints: [[0.0, 0.0, 0.0, 1.0, 0.0]]
sensors: {mocap: {}, imu: {}}
events: [{t: 4.0, kind: odom_dropout, value: 0.0}]
nodes: {plant: {}, reference: {}, controller: {}, allocator: {}}
success: {no_crash: true}
"""
# row: (node that dies, how, scenario, kill at [s], duration [s], --set, qt run options)
ROWS = {
    'recorder': ('recorder', signal.SIGKILL, 'hover', KILL_AT, DURATION, (), ()),
    'observer_killed': ('observer', signal.SIGKILL, 'ch5_loe40_hover', 2.5, OBSERVER_FLIGHT, (),
                        ()),
    'observer_hung': ('observer', signal.SIGSTOP, 'ch5_loe40_hover', 2.5, OBSERVER_FLIGHT, (),
                      ()),
    'reference': ('reference', signal.SIGKILL, 'hover', 3.0, 8.0,
                  ('controller.reference_loss_land_after=1.0',), ()),
    'tracker': ('tracker', signal.SIGKILL, 'ch4_vision_circles', 6.0, 9.0, (), ()),
    'odom_dropout': (None, None, 'dropout', None, 14.0, (), ('--realtime',)),
}


def fly_and_kill(out, row):
    """Fly ``ROWS[row]`` on a ROS domain of its own and send its signal (SIGKILL; SIGSTOP
    hangs the node) to its node once the plant's sim/status passes its time; the flight goes
    on without it. Returns (run dir, exit status, output)."""
    import rclpy
    from qt_bringup.domains import DomainClaim
    from qt_common import qos
    from qt_msgs.msg import SimStatus
    node, signal_number, scenario, kill_at, duration, settings, options = ROWS[row]
    if scenario == 'dropout':
        scenario = str(out.parent / 'dropout.yaml')
        (out.parent / 'dropout.yaml').write_text(DROPOUT)
    with DomainClaim(environ={}) as domain:
        env = dict(os.environ, QT_RUN_FLY_ON_DEATH=node or '', ROS_DOMAIN_ID=str(domain.id))
        run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', scenario,
                                '--out', str(out), '--set', f'plant.duration={duration}',
                                *[w for s in settings for w in ('--set', s)], *options],
                               cwd=ROOT, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        if node is None:
            return out, run.wait(timeout=600), run.communicate()[0]
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain.id)
        probe = rclpy.create_node('death_probe', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        status = []
        probe.create_subscription(SimStatus, 'sim/status', status.append, qos.LATCHED)
        try:
            output = kill_node_when(run, str(out / 'params' / f'{node}.yaml'), lambda: (
                spin_until(executor, lambda: status and status[-1].step / 500 >= kill_at, 0.05)),
                signal_number=signal_number)
        finally:
            executor.shutdown()
            probe.destroy_node()
            rclpy.try_shutdown(context=context)
    return out, run.returncode, output


# Opt-in (./qt test --opt-in): after the observer's death, one run in about five on a loaded
# two-core machine stalled in session 6 (the loss reported 9 s after the kill instead of 1.5 s,
# then the plant's timeout); not seen in 40 runs since, pairs beside more load included. The
# log line that acts on a loss now says when it was reported and how often it flapped.
OPT_IN_ROWS = ('observer_killed', 'observer_hung')


def fly_rows(tmp_path_factory, rows):
    """{row: (run dir, exit status, output)} of ``rows``: the lockstep rows two at a time,
    then the real-time rows alone (beside another graph on two cores one missed its period by
    300 ms at p99, and the plant flew stale commands)."""
    from concurrent.futures import ThreadPoolExecutor
    outs = {row: tmp_path_factory.mktemp(row) / 'run' for row in rows}
    realtime = [row for row in rows if '--realtime' in ROWS[row][6]]
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {row: pool.submit(fly_and_kill, out, row) for row, out in outs.items()
                   if row not in realtime}
        flown = {row: future.result() for row, future in futures.items()}
    return {**flown, **{row: fly_and_kill(outs[row], row) for row in realtime}}


@pytest.fixture(scope='module')
def deaths(tmp_path_factory):
    """Every row but the opt-in ones."""
    return fly_rows(tmp_path_factory, [row for row in ROWS if row not in OPT_IN_ROWS])


@pytest.fixture(scope='module')
def observer_deaths(tmp_path_factory):
    return fly_rows(tmp_path_factory, OPT_IN_ROWS)


@pytest.fixture(scope='module')
def recorder_killed(deaths):
    return deaths['recorder']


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


@pytest.fixture(scope='module', params=['killed', 'hung'])
def observer_gone(request, observer_deaths):
    """ch5_loe40_hover whose observer is SIGKILLed (killed) or SIGSTOPped (hung) at 2.5 s."""
    return (request.param, *observer_deaths[f'observer_{request.param}'])


@pytest.mark.opt_in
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
    assert len(commands) == OBSERVER_FLIGHT * 500 and np.allclose(np.diff(t), 0.002)
    assert not any(m.safe_fallback for m in commands)
    assert len(messages['/control/nominal']) == OBSERVER_FLIGHT * 500
    last_state = stamps(messages['/supervisor/state'])[-1]
    # killed at 2.5 s (later when the probe is starved), at any rate before the fault
    assert 2.4 < last_state < LOE_AT - 0.5, last_state
    assert 'supervisor: its publisher is lost' in (out / 'logs' / 'controller.log').read_text()
    allocator_log = (out / 'logs' / 'allocator.log').read_text()
    assert 'compensation: its publisher is lost' in allocator_log


@pytest.fixture(scope='module')
def reference_killed(deaths):
    return deaths['reference']


def test_without_the_reference_the_controller_holds_it_then_lands(reference_killed):
    """Given the reference node SIGKILLed at 3 s of a hover at 1 m, then the
    controller flies its last reference on (the vehicle holds 1 m), and 1 s after the loss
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
    assert len(nominal) == 8 * 500 and nominal[-1].thrust == 0.0
    last_reference = stamps(messages['/reference'])[-1]
    assert 3.0 <= last_reference < 3.2, last_reference  # 20 steps ahead of the plant
    t = stamps(messages['/sim/ground_truth'])
    z = np.array([m.pose.pose.position.z for m in messages['/sim/ground_truth']])
    held = (t > last_reference) & (t < last_reference + 1.0)
    assert np.abs(z[held] - 1.0).max() < 0.05   # the last reference is flown on
    assert z[-1] < 0.05
    log = (out / 'logs' / 'controller.log').read_text()
    assert 'reference: its publisher is lost' in log and 'landing at 0.5 m/s' in log


@pytest.fixture(scope='module')
def tracker_killed(deaths):
    return deaths['tracker']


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


def test_without_odom_in_real_time_the_allocator_lands_on_the_imu(deaths):
    """Given a real-time hover at 1 m whose position source stops at 4 s, then after
    odom_timeout the allocator levels the vehicle on the IMU and sinks at 0.3 m/s on the
    vertical speed it integrates from the accelerometer, sees the touchdown (that speed back
    to zero) and stops the motors: no crash, a gentle touchdown, on the ground at the end
    (outcomes only: the run is on the wall clock)."""
    out, status, output = deaths['odom_dropout']
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['crashed'] is False and summary['max_impact_speed'] < 0.6, output[-3000:]
    messages = read_messages(out / 'bag', ['/sim/ground_truth', '/motors/command', '/odom'])
    assert stamps(messages['/odom'])[-1] < 4.0
    z = [m.pose.pose.position.z for m in messages['/sim/ground_truth']]
    assert z[-1] < 0.05
    last = messages['/motors/command'][-1]
    assert last.safe_fallback and list(last.command) == [0.0] * 4, last
    log = (out / 'logs' / 'allocator.log').read_text()
    assert 'level descent at 0.3 m/s on the IMU' in log and 'motors stopped' in log

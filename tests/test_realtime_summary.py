"""The summary of a real-time run: chain latency from the recorder's receive times."""
import json
import os
import subprocess
import sys

import pytest

from conftest import qt_run
from nav_msgs.msg import Odometry
from qt_common.wire import codec_for
from qt_msgs.msg import MotorCommand
from qt_bringup.bag_reader import read_for_summary
from qt_bringup.bag_writer import BagWriter
from qt_bringup.scheduling import FLIGHT_PRIORITY, fifo_prefix, policy_of
from qt_bringup.summary import realtime_figures, realtime_warnings

PERIOD = 2_000_000   # [ns] at 500 Hz
T0 = 1_700_000_000_000_000_000
INFINITE = {'sec': 2147483647, 'nsec': 4294967295}
QOS = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
       'deadline': INFINITE, 'lifespan': INFINITE, 'liveliness': 'automatic',
       'liveliness_lease_duration': INFINITE, 'avoid_ros_namespace_conventions': False}


def stamped(codec, step):
    msg = codec.new()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(step * PERIOD, 10 ** 9)
    return codec.encode(msg)


def write_run(directory, latencies_ns):
    """A bag of odom stamped t_k received at T0 + t_k, and the command of step k received
    latencies_ns[k] later (None: never)."""
    odom, command = codec_for(Odometry), codec_for(MotorCommand)
    with BagWriter(directory) as writer:
        writer.add_topic('/odom', 'nav_msgs/msg/Odometry', [QOS])
        writer.add_topic('/motors/command', 'qt_msgs/msg/MotorCommand', [QOS])
        for step, latency in enumerate(latencies_ns):
            writer.write('/odom', stamped(odom, step), T0 + step * PERIOD)
            if latency is not None:
                writer.write('/motors/command', stamped(command, step),
                             T0 + step * PERIOD + latency)


def received(bag):
    """The header stamps and log times of the bag's odom and commands, as a summary reads them."""
    return read_for_summary(bag, (), ('/odom', '/motors/command'))[1]


def test_latencies_and_the_share_within_the_period(tmp_path):
    """Given 100 steps answered 0.5 ms after their state but for 3 answered 3 ms after and 1
    never answered, then the median is 0.5 ms, the maximum 3 ms, 96 % of the steps are
    answered within the 2 ms period, and p99 above the period is a warning."""
    latencies = [500_000] * 100
    latencies[10] = latencies[20] = latencies[30] = 3_000_000
    latencies[50] = None
    write_run(tmp_path / 'bag', latencies)
    figures = realtime_figures(received(tmp_path / 'bag'), 500.0, stale_commands=4)
    assert figures['steps'] == 100 and figures['steps_answered'] == 99
    assert figures['latency_ms']['median'] == pytest.approx(0.5)
    assert figures['latency_ms']['max'] == pytest.approx(3.0)
    assert figures['answered_within_period'] == pytest.approx(0.96)
    assert figures['stale_commands'] == 4
    assert figures['latency_ms']['p99'] > 2.0
    assert 'exceeds the period' in realtime_warnings(figures)[0]
    latencies = [500_000] * 100
    write_run(tmp_path / 'quick', latencies)
    assert realtime_warnings(realtime_figures(received(tmp_path / 'quick'), 500.0, 0)) == []


@pytest.mark.alone  # on the wall clock
def test_a_short_real_time_hover_has_its_figures_in_the_summary(tmp_path):
    """Given `qt run hover --realtime` for 3 s, then its summary has a realtime section over
    the 1500 states with every one answered and the plant's stale-command count, no crash,
    and what it did not keep up with is a warning, not a problem (outcomes only: no
    latency is asserted)."""
    out = tmp_path / 'run'
    result = qt_run('hover', '--realtime', '--out', str(out), '--set', 'plant.duration=3')
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['crashed'] is False, result.stderr[-3000:]
    realtime = summary['realtime']
    assert realtime['steps'] >= 1490 and realtime['steps_answered'] >= 0.95 * realtime['steps']
    assert isinstance(realtime['stale_commands'], int)
    assert not any('exceeds the period' in p for p in summary['problems'])
    flight = {name: policy for name, policy in realtime['scheduling'].items()
              if name != 'recorder'}
    assert set(flight) == {'plant', 'reference', 'controller', 'allocator'}
    assert realtime['scheduling']['recorder'] == 'normal'
    _, why_not = fifo_prefix(FLIGHT_PRIORITY)
    if why_not is None:  # root, CAP_SYS_NICE or ulimit -r: every flight node under SCHED_FIFO
        assert set(flight.values()) == {f'SCHED_FIFO {FLIGHT_PRIORITY}'}, flight
    else:                # else a warning says why they ran at normal priority
        assert set(flight.values()) == {'normal'}, flight
        assert any(why_not in warning for warning in summary['warnings']), summary['warnings']


def test_the_fifo_prefix_starts_a_process_under_sched_fifo_or_says_why_not():
    assert policy_of(os.getpid()) == 'normal'
    prefix, why_not = fifo_prefix(FLIGHT_PRIORITY)
    if why_not is not None:
        assert prefix == [] and ('not permitted' in why_not or 'chrt' in why_not), why_not
        return
    child = subprocess.run(prefix + [sys.executable, '-c', 'import os; from qt_bringup.'
                                     'scheduling import policy_of; print(policy_of(os.getpid()))'],
                           capture_output=True, text=True, check=True)
    assert child.stdout.strip() == f'SCHED_FIFO {FLIGHT_PRIORITY}'

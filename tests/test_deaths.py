"""What the rest of the graph does when a node dies in flight (the death matrix of
docs/ARCHITECTURE.md), read from the bag; one module-scoped flight per row."""
import json
import subprocess
import sys

import pytest

from bag_checks import check_rosbag2_conventions
from conftest import ROOT, kill_node_when
from qt_bringup.bag_reader import read_messages, stamps

DURATION = 6.0   # [s] simulated
KILL_AT = 3.0    # [s] simulated


def fly_and_kill(out, node, kill_at=KILL_AT, duration=DURATION):
    """Run hover for ``duration`` and SIGKILL ``node`` once the bag holds about ``kill_at``
    seconds of flight (judged by its size); returns (exit status, output)."""
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', 'hover', '--out',
                            str(out), '--set', f'plant.duration={duration}'], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    mcap = out / 'bag' / 'bag_0.mcap'
    # odom, imu and the chain's messages: about 1.4 kB per step at 500 Hz
    output = kill_node_when(run, str(out / 'params' / f'{node}.yaml'), lambda: (
        mcap.exists() and mcap.stat().st_size > kill_at * 500 * 1400))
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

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

from conftest import ROOT, qt_run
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
    assert not [r.msg for r in messages['/rosout'] if 'outside the geofence' in r.msg]


def test_an_operator_out_of_step_with_the_controller_is_refused():
    """The controller would wait at every step for references that come every 5, or in
    lockstep for a person's poses: `qt run`'s checks refuse both before anything starts."""
    from qt_bringup.bringup import parse_overrides
    from qt_bringup.run_parameters import check_parameters, run_parameters
    from qt_bringup.scenario import ScenarioError, load_scenario
    with pytest.raises(ScenarioError, match='operator.period_steps'):
        check_parameters(run_parameters(load_scenario('ch4_dream_task'), parse_overrides(
            ['controller.reference_period_steps=1'])))
    with pytest.raises(ScenarioError, match='run it with --realtime'):  # poses from outside
        run_parameters(load_scenario('dream_keyboard'), {})
    run_parameters(load_scenario('dream_keyboard'), {}, realtime=True)


@pytest.mark.alone  # on the wall clock
def test_keys_at_a_terminal_fly_the_vehicle_and_show_its_phantom(tmp_path):
    """`qt teleop` in a pseudo-terminal on dream_keyboard flown in real time: four presses of
    'w' (0.25 m each) carry the virtual drone from S (-1, -1, 1) to (0, -1, 1), the vehicle
    follows, the screen shows its phantom on the way and the scene's bounds, 'x' quits."""
    out = tmp_path / 'run'
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', 'dream_keyboard',
                            '--realtime', '--out', str(out), '--set', 'plant.duration=9'],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    leader, follower = pty.openpty()
    keys = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'teleop', '--start', '-1',
                             '-1', '1', '--heading', '-56.3', '--step', '0.25'], cwd=ROOT,
                            stdin=follower, stdout=follower, stderr=subprocess.PIPE)
    os.close(follower)
    screen = b''

    def read(seconds):
        nonlocal screen
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if select.select([leader], [], [], 0.05)[0]:
                try:
                    screen += os.read(leader, 65536)
                except OSError:
                    return
    try:
        deadline = time.monotonic() + 60
        while b'phantom        x  -1.00' not in screen and time.monotonic() < deadline \
                and run.poll() is None:
            read(0.2)  # the run is up and its teleop node maps the vehicle back
        for _ in range(4):
            os.write(leader, b'w')
            read(0.3)
        read(2.0)
        os.write(leader, b'x')
        assert keys.wait(timeout=10) == 0
        _, err = run.communicate(timeout=120)
    finally:
        for process in (keys, run):
            if process.poll() is None:
                process.kill()
        os.close(leader)
    assert run.returncode == 0, err[-3000:]
    assert b'virtual drone  x  +0.00  y  -1.00  z  +1.00' in screen, screen[-800:]
    assert b'scene (4.40)   x [-2, 2]  y [-2, 2]  z [0, 2.5] m' in screen
    shown = {line.split()[2] for line in screen.decode(errors='replace').splitlines()
             if line.startswith('\x1b[H\x1b[Jphantom') or line.startswith('phantom        x')}
    assert len(shown) > 3, shown  # the phantom moved with the vehicle
    final = read_messages(out / 'bag', ['/odom'])['/odom'][-1]  # no sensors: the true state
    position = final.pose.pose.position
    assert math.dist((position.x, position.y, position.z), (0.0, -1.0, 1.0)) < 0.1

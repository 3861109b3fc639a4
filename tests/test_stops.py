"""Every node stops cleanly after SIGINT, also while it starts and with both cores busy
(opt-in: 20 flights); what killed nodes leave in shared memory is removed."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT, pids_with, qt_run

RUNS = 20


@pytest.mark.opt_in
def test_twenty_short_runs_under_load_all_stop_cleanly(tmp_path):
    """Given a busy loop on every core, when 20 short hover runs are flown back to back,
    then in every one each node exits by itself after SIGINT: no node killed by the
    bring-up's 10 s timeout, no non-zero exit when stopped, the recorder's bag closed."""
    load = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(os.cpu_count() or 2)]
    stops = []
    try:
        for index in range(RUNS):
            out = tmp_path / f'run{index}'
            result = qt_run('hover', '--out', str(out), '--set', 'plant.duration=1')
            summary = json.loads((out / 'summary.json').read_text())
            unclean = [p for p in summary['problems'] if 'stop' in p or 'recorder' in p]
            stops.append((index, unclean, result.stderr[-500:] if unclean else ''))
    finally:
        for process in load:
            process.kill()
            process.wait()
    assert [s for s in stops if s[1]] == []


def test_a_run_interrupted_while_its_nodes_start_stops_each_of_them_cleanly(tmp_path):
    """Given a run whose nodes have just been started (still importing), when it is
    interrupted (SIGINT: Ctrl-C, or a sweep that stops), then every node takes the stop once
    its handlers are in place: the run exits 130, no node was killed or exited non-zero.
    (Before, a node cut short in an import exited -2, or the import swallowed the signal and
    the node flew on until the bring-up killed it 10 s later.)"""
    out = tmp_path / 'run'
    environment = dict(os.environ)
    environment.pop('ROS_DOMAIN_ID', None)  # a domain of its own, as qt_runs
    command = [sys.executable, '-m', 'qt_bringup.cli', 'run', 'hover', '--out', str(out)]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          cwd=ROOT, env=environment) as run:
        deadline = time.monotonic() + 120
        while not pids_with(str(out / 'params')):  # a node's --params-file
            assert run.poll() is None and time.monotonic() < deadline, run.stderr.read()
            time.sleep(0.002)
        run.send_signal(signal.SIGINT)
        _, stderr = run.communicate(timeout=300)
    assert run.returncode == 130, stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['outcome'] == 'interrupted'
    assert [p for p in summary['problems'] if 'stop' in p] == [], summary['problems']


def test_the_sweep_removes_only_abandoned_shared_memory_segments(tmp_path):
    """Given data segments locked by this process, locked by another live process, abandoned
    long ago, abandoned a moment ago, and a port segment, then the sweep takes only the one
    abandoned long ago."""
    import fcntl
    import time

    from qt_common.shared_memory import SETTLE, remove_segments
    names = ('mine', 'other', 'old', 'new', 'port7411')
    for name in names:
        for suffix in ('', '_el'):
            (tmp_path / f'fastrtps_{name}{suffix}').write_bytes(b'')
    old = time.time() - 2 * SETTLE
    os.utime(tmp_path / 'fastrtps_old_el', (old, old))
    mine = open(tmp_path / 'fastrtps_mine_el')
    fcntl.flock(mine, fcntl.LOCK_EX)
    other = subprocess.Popen([sys.executable, '-c', (
        'import fcntl, sys, time; f = open(sys.argv[1]); fcntl.flock(f, fcntl.LOCK_EX); '
        'print(flush=True); time.sleep(60)'), str(tmp_path / 'fastrtps_other_el')],
        stdout=subprocess.PIPE, text=True)
    try:
        other.stdout.readline()  # locked
        assert remove_segments(shm=tmp_path) == 1
    finally:
        other.kill()
        other.wait()
        mine.close()
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(f'fastrtps_{n}{s}' for n in ('mine', 'other', 'new', 'port7411')
                          for s in ('', '_el'))



def test_a_node_killed_after_its_messages_were_delivered_is_a_warning(tmp_path):
    """Given a node that did not exit 0 when stopped, then the run is failed for it (a
    problem) unless it was killed, by the bring-up or its own watchdog, after its log said
    every message it published was acknowledged (Fast DDS's deadlock deleting the
    participant): then it is a warning naming the deadlock."""
    import signal

    from types import SimpleNamespace

    from qt_bringup.bringup import unclean_stop
    from qt_common.node_main import DEADLOCKED, DELIVERED

    def process(name, text):
        (tmp_path / name).write_text(text)
        return SimpleNamespace(log_path=tmp_path / name, python_stacks=lambda: '(stacks)',
                               tail=lambda: '(tail)')
    flying = process('flying.log', '[INFO] [1.0] [observer]: started\n')
    destroying = process('destroying.log', f'[INFO] [1.0] [controller]: started\n'
                                           f'stopping: {DELIVERED} 0.051 s after the signal\n')
    kind, text = unclean_stop('observer', None, flying)
    assert kind == 'problems' and text.startswith('observer did not stop within 10 s')
    assert text.endswith('(stacks)')
    kind, text = unclean_stop('observer', 1, flying)
    assert (kind, text) == ('problems', 'observer exited with status 1 when stopped\n(tail)')
    assert unclean_stop('controller', 1, destroying)[0] == 'problems'
    for status, by in ((None, 'the bring-up after 60 s'), (-signal.SIGKILL, 'its watchdog')):
        kind, text = unclean_stop('controller', status, destroying, timeout=60.0)
        assert kind == 'warnings' and f'killed by {by}' in text and DEADLOCKED in text


def test_a_node_still_destroying_itself_after_its_deadline_is_killed(tmp_path):
    """Given a process that does not exit (as one deadlocked in Fast DDS's participant
    deletion), when end_if_stuck's time is up, then its log says why after what it held and
    it is killed; a process gone by then is left alone."""
    from qt_common.node_main import DEADLOCKED, end_if_stuck
    log = tmp_path / 'node.log'
    log.write_text('the flight\n')
    with open(log, 'a') as stream:
        stuck = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                                 stderr=stream)
    gone = subprocess.Popen([sys.executable, '-c', 'pass'])
    gone.wait()
    end_if_stuck(gone.pid, after=0.2)
    end_if_stuck(stuck.pid, after=0.2)
    try:
        assert stuck.wait(timeout=10) == -9
    finally:
        stuck.kill()
    assert log.read_text() == ('the flight\nstopping: still destroying the node after 0.2 s '
                               f'({DEADLOCKED}): killed by its watchdog\n')

"""Every node stops cleanly after SIGINT, also with both cores busy (opt-in: 20 flights)."""
import json
import os
import subprocess
import sys

import pytest

from conftest import qt_run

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

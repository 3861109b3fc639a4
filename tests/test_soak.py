"""A 30-minute flight: no node's memory grows, lockstep holds, the bag is complete (opt-in)."""
import json
import subprocess
import sys
import time

import pytest

from conftest import ROOT, pids_with

SAMPLE = 10.0          # [s] wall time between memory samples
WARM_UP = 120.0        # [s] wall: growth is counted from here (imports, caches, DDS pools)
MAX_GROWTH_MB = 50.0   # per node, from the warm-up to the end


def rss_mb(pid):
    with open(f'/proc/{pid}/status', encoding='ascii') as stream:
        for line in stream:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return None


@pytest.mark.opt_in
def test_thirty_minutes_of_flight_leave_nothing_growing(tmp_path):
    """Given soak_hover (1800 s: wind, two faults, the observer in the loop, recorded), when it
    is flown, then it passes with no problem (no lockstep timeout, the bag complete to its
    end) and no node's resident memory grows by more than 50 MB after the warm-up. The
    samples are written to rss.json in the run directory."""
    out = tmp_path / 'run'
    run = subprocess.Popen([sys.executable, '-m', 'qt_bringup.cli', 'run', 'soak_hover',
                            '--out', str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    samples, started = {}, time.monotonic()
    while run.poll() is None:
        for node in ('plant', 'reference', 'controller', 'observer', 'allocator', 'recorder'):
            pids = pids_with(str(out / 'params' / f'{node}.yaml'))
            if len(pids) == 1:
                try:
                    samples.setdefault(node, []).append(
                        (round(time.monotonic() - started, 1), rss_mb(pids[0])))
                except OSError:
                    pass
        time.sleep(SAMPLE)
    output = run.communicate()[0]
    (out / 'rss.json').write_text(json.dumps(samples))
    summary = json.loads((out / 'summary.json').read_text())
    assert run.returncode == 0 and summary['problems'] == [], output[-3000:]
    growth = {}
    for node, values in samples.items():
        steady = [mb for t, mb in values if t >= WARM_UP and mb is not None]
        growth[node] = round(steady[-1] - steady[0], 1) if len(steady) > 1 else None
    print(f'RSS growth after {WARM_UP:g} s [MB]: {growth}; wall {summary["wall_time"]} s')
    assert all(g is not None and g < MAX_GROWTH_MB for g in growth.values()), growth

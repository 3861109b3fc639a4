"""The peer task in the graph: ``peer_circle`` (RotorPy's circle on its Hummingbird) flown by the
se3 law through the nodes, judged from its bag. RotorPy's side is in ``./qt bench peer_circle``
(an environment of its own, not part of the suite); docs/SCENARIOS.md, "Peer comparison"."""
import json

import numpy as np
import pytest

from conftest import qt_run
from qt_bringup.bag_reader import read_messages
from qt_bringup.peer import WINDOW, window_errors
from qt_bringup.scenario import load_scenario
from qt_planner.paths import path_from_config

ROTORPY_SE3_RMSE = 0.0223  # [m] RotorPy 3.0.0's SE3 on the same task (docs/SCENARIOS.md)


@pytest.fixture(scope='module')
def peer_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('peer_circle') / 'run'
    result = qt_run('peer_circle', '--out', str(out))
    return result, out


def test_the_run_passes_its_stated_outcome(peer_run):
    result, out = peer_run
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['problems'] == [] and not summary['crashed']


def test_the_reference_carries_the_paths_jerk(peer_run):
    """Given the recorded /reference, its jerk is the circle's analytic jerk at each stamp
    (the se3 law's rate feed-forward comes from it)."""
    _, out = peer_run
    path = path_from_config(load_scenario('peer_circle')['path'])
    references = read_messages(out / 'bag', ['/reference'])['/reference']
    assert len(references) > 1000
    for msg in references[::97]:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        jerk = (msg.jerk.x, msg.jerk.y, msg.jerk.z)
        assert jerk == pytest.approx(path.at(t).jerk, abs=1e-9)


def test_se3_tracks_closer_than_rotorpys_se3(peer_run):
    """Given the bag, the position error from 5 to 20 s has an RMSE below RotorPy's SE3 on the
    same task (2.23 cm, measured by the bench; ours 0.57 cm when written)."""
    _, out = peer_run
    errors = window_errors(out / 'bag')
    assert errors.size >= (WINDOW[1] - WINDOW[0]) * 500 * 0.99
    assert float(np.sqrt(np.mean(errors ** 2))) < ROTORPY_SE3_RMSE

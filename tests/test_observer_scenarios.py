"""Chapter 5 scenarios with the UDE observer in the graph, compared with it switched off."""
import json

import numpy as np
import pytest

from conftest import qt_runs
from qt_bringup.bag_reader import position_errors, read_messages

SETTLED = 5.0  # [s] after take-off, when the comparison starts


def hover_rmse(out):
    messages = read_messages(out / 'bag', ['/sim/ground_truth', '/reference', '/supervisor/state',
                                           '/control/compensation', '/observer/disturbance'])
    t, error = position_errors(messages['/sim/ground_truth'], messages['/reference'])
    window = t >= SETTLED
    return float(np.sqrt(np.mean(np.sum(error[window] ** 2, axis=1)))), messages


@pytest.fixture(scope='module')
def wind_runs(tmp_path_factory):
    outs = {enabled: tmp_path_factory.mktemp(f'wind_{enabled}') / 'run'
            for enabled in (True, False)}
    results = qt_runs(*[('ch5_wind_hover', '--out', str(out),
                         '--set', f'observer.enabled={str(enabled).lower()}')
                        for enabled, out in outs.items()])
    # the scenario states the thesis's outcome (RMSE under 0.2 m after 5 s): it holds with the
    # observer and not without it (exit status 1, no other problem)
    for enabled, result in zip(outs, results):
        assert result.returncode == (0 if enabled else 1), result.stderr[-3000:]
    summary = json.loads((outs[False] / 'summary.json').read_text())
    assert summary['problems'] == [] and not summary['criteria'][1]['passed']
    return outs


def test_observer_halves_the_hover_error_in_wind(wind_runs):
    """Given the same gusts, blower and turbulence (same seed), the hover RMSE after take-off
    with the UDE compensation is at least 2x smaller than with the observer switched off
    (section 5.2.1: the observer keeps the vehicle in a small neighbourhood of the set-point)."""
    with_observer, messages_on = hover_rmse(wind_runs[True])
    without, messages_off = hover_rmse(wind_runs[False])
    assert with_observer * 2 < without, (with_observer, without)
    for run in wind_runs.values():
        assert json.loads((run / 'summary.json').read_text())['crashed'] is False


def test_switched_off_observer_still_estimates_in_open_loop(wind_runs):
    """Given observer.enabled=false, the compensation it publishes is zero and the supervisor
    reports compensation off, while the observer keeps running every step."""
    _, messages = hover_rmse(wind_runs[False])
    compensation = messages['/control/compensation']
    assert len(compensation) == len(messages['/supervisor/state']) > 1000
    assert all(m.thrust == 0.0 for m in compensation)
    assert not any(m.compensation_enabled for m in messages['/supervisor/state'])
    wind_estimate = [abs(m.position_axes.x) for m in messages['/observer/disturbance']]
    assert max(wind_estimate) > 0.1  # [m/s^2] the blower's push, estimated all the same

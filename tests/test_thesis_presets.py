"""The thesis's tables as printed (`--preset thesis`) flown on the scenarios of their laws:
the outcomes docs/SCENARIOS.md ("The thesis's tables as printed") records (its NS row, a
refusal, is in tests/test_run_refusals.py). Opt-in: eight flights, about 3 min."""
import json

import pytest

from conftest import qt_runs
from qt_bringup.bag_reader import odometry_positions, read_messages

# linear_feedback's defaults back, to fly Table 4.1's MPC weights alone
TUNED_LINEAR_FEEDBACK = ('--set', 'controller.linear_feedback.xy=[2.25, 2.4]',
                         '--set', 'controller.linear_feedback.z=[4.0, 3.2]',
                         '--set', 'controller.linear_feedback.roll_pitch=[64.0, 12.0]',
                         '--set', 'controller.linear_feedback.yaw=[9.0, 6.0]')
# scenario, extra arguments -> the outcome of the scenario's own criteria with the preset
FLIGHTS = {
    ('ch3_setpoints_lb', ()): 'failed',      # k4 = 0.1: too slow to reach the last set-point
    ('ch3_setpoints_hsc', ()): 'passed',
    ('ch3_quat_circle', ()): 'passed',
    ('ch3_finite_time', ()): 'failed',
    ('ch4_vision_circles', ()): 'passed',
    ('hover', ()): 'failed',                 # Table 5.1's normalized gains read in SI
    ('mpc_step', TUNED_LINEAR_FEEDBACK): 'failed',        # Table 4.1: narrowly
    ('ch4_mpc_helix', TUNED_LINEAR_FEEDBACK): 'failed',
}


@pytest.fixture(scope='module')
def flights(tmp_path_factory):
    outs = {key: tmp_path_factory.mktemp(key[0]) / 'run' for key in FLIGHTS}
    results = qt_runs(*[(scenario, '--preset', 'thesis', '--out', str(outs[scenario, extra]),
                         *extra) for scenario, extra in FLIGHTS])
    return {key: (result, outs[key]) for key, result in zip(FLIGHTS, results)}


@pytest.mark.opt_in
def test_each_printed_table_gives_the_recorded_outcome(flights):
    """Given each law's scenario flown with the thesis preset, its criteria give the recorded
    outcome, and none crashes."""
    outcomes = {}
    for key, (result, out) in flights.items():
        summary = json.loads((out / 'summary.json').read_text())
        assert summary['preset'] == 'thesis' and not summary['crashed'], (key, summary)
        assert result.returncode == (0 if summary['outcome'] == 'passed' else 1)
        outcomes[key] = summary['outcome']
    assert outcomes == FLIGHTS


@pytest.mark.opt_in
def test_ibvs_with_table_4_2_tracks_the_agv_closer_than_the_default(flights):
    """Given ch4_vision_circles with Table 4.2's alpha as printed, the horizontal distance to
    the AGV after 6 s has an RMSE below 4 cm (measured 1.9 cm; the default's: 8.4 cm)."""
    import numpy as np
    _, out = flights['ch4_vision_circles', ()]
    messages = read_messages(out / 'bag', ['/sim/ground_truth', '/target/odom'])
    tg, truth = odometry_positions(messages['/sim/ground_truth'])
    tt, agv = odometry_positions(messages['/target/odom'])
    vehicle = np.array([np.interp(tt, tg, truth[:, k]) for k in range(2)]).T
    distance = np.hypot(*(vehicle - agv[:, :2]).T)[tt >= 6.0]
    assert np.sqrt(np.mean(distance ** 2)) < 0.04

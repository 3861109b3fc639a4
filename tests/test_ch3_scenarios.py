"""Chapter 3 scenarios in the graph: the thesis's qualitative findings of sections 3.1.5, 3.2.1
and 3.3.3, each scenario run once (module-scoped) and judged from its bag.

The laws' cores are flown in-process in tests/test_laws_euler.py and tests/test_laws_advanced.py;
these runs check that the same findings hold with the nodes, the lockstep graph and the gains
of the controller's preset file (src/qt_control/config/controller.yaml).
"""
import json
import math

import numpy as np
import pytest

from conftest import CLEAR_MARGIN, qt_runs
from qt_bringup.bag_reader import read_messages, stamps
from qt_bringup.metrics import euler_from_quaternions, metrics_from_messages, tracking_signals
from qt_control.hyperbolic import HyperbolicGains

SETPOINT_LAWS = ('lb', 'nlb', 'ns', 'hsc')   # ch3_setpoints_<law>
TOPICS = ['/odom', '/sim/ground_truth', '/reference', '/control/nominal', '/target/odom']
FIRST_LAP = 2 * math.pi  # [s] the circle's period at omega = 1 rad/s (the path starts at 0)
T_BAR = 5.0              # [s] finite_time.convergence_time of the preset


def run(tmp_path_factory, *scenarios):
    """Run each of ``scenarios`` once (two at a time); returns [(summary, decoded messages)].

    A run that broke lockstep (the allocator's controlled descent replaced a silent
    controller, a node went on without an input: wall-clock timeouts on a loaded machine) does
    not show the law: its summary lists the problem and the run fails here, with that reason,
    rather than in a comparison of millimetre indices.
    """
    outs = [tmp_path_factory.mktemp(scenario) / 'run' for scenario in scenarios]
    results = qt_runs(*[(scenario, '--out', str(out)) for scenario, out in zip(scenarios, outs)])
    runs = []
    for out, result in zip(outs, results):
        assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
        summary = json.loads((out / 'summary.json').read_text())
        runs.append((summary, read_messages(out / 'bag', TOPICS)))
    return runs


@pytest.fixture(scope='module')
def setpoint_runs(tmp_path_factory):
    runs = run(tmp_path_factory, *[f'ch3_setpoints_{law}' for law in SETPOINT_LAWS])
    return dict(zip(SETPOINT_LAWS, runs))


@pytest.fixture(scope='module')
def path_runs(tmp_path_factory):
    return run(tmp_path_factory, 'ch3_quat_circle', 'ch3_finite_time')


@pytest.fixture(scope='module')
def circle_run(path_runs):
    return path_runs[0]


@pytest.fixture(scope='module')
def finite_time_run(path_runs):
    return path_runs[1]


def z_indices(messages):
    """{'iae', 'ise', ...} of the z error over the whole run."""
    return metrics_from_messages(messages)['axes']['z']


def desired_attitudes(messages):
    """(stamps [s], (w, x, y, z) N x 4) of control/nominal's desired_attitude."""
    nominal = messages['/control/nominal']
    q = np.array([[m.desired_attitude.w, m.desired_attitude.x, m.desired_attitude.y,
                   m.desired_attitude.z] for m in nominal])
    return stamps(nominal), q


# ---------------------------------------------------------------- section 3.1.5
def test_no_setpoint_run_crashes(setpoint_runs):
    """Given the section 3.1.5 set-points (x = -2 -> 2, 4, 5 m at z = 1 m), no law crashes."""
    for law, (summary, _) in setpoint_runs.items():
        assert summary['crashed'] is False, (law, summary['crash_reason'])


def test_bounded_laws_have_smaller_z_indices_than_nlb(setpoint_runs):
    """Given the section 3.1.5 runs, NS and HSC have smaller z-axis IAE and ISE than NLB (the
    part of Table 3.2's ranking that holds on our plant; for LB see the next test)."""
    z = {law: z_indices(messages) for law, (_, messages) in setpoint_runs.items()}
    for index in ('iae', 'ise'):
        for bounded in ('ns', 'hsc'):
            assert z[bounded][index] < z['nlb'][index], (index, z)


@pytest.mark.xfail(strict=True, reason=(
    'Table 3.2 (NS and HSC smaller z-axis IAE/ISE than LB) does not hold on our plant: z IAE '
    'LB 0.00183, NS 0.00190, HSC 0.00469 m s; ISE LB 5.2e-7, NS 5.7e-7, HSC 3.3e-6 m^2 s '
    '(seed 1, docs/SCENARIOS.md). (3.1) divides by the measured cos(theta) cos(phi) and '
    'decouples z exactly on the rigid body, and LB flies with 3 deg of pitch; HSC projects |U| '
    'on the actual, lagging body axis and has the softer z loop of its preset. Reported, not '
    'weakened: strict, so it fails if the finding starts to hold.'))
def test_bounded_laws_have_smaller_z_indices_than_lb_table_3_2(setpoint_runs):
    """Given the section 3.1.5 runs, NS and HSC have clearly (CLEAR_MARGIN) smaller z-axis IAE
    and ISE than LB and NLB (Table 3.2: the saturated and the virtual laws keep the altitude best)."""
    z = {law: z_indices(messages) for law, (_, messages) in setpoint_runs.items()}
    for index in ('iae', 'ise'):
        for bounded in ('ns', 'hsc'):
            for classical in ('lb', 'nlb'):
                assert z[bounded][index] < (1 - CLEAR_MARGIN) * z[classical][index], (index, z)


def test_hsc_pitch_stays_inside_its_design_bound(setpoint_runs):
    """Given HSC's run, the vehicle's pitch stays inside theta_bar_d = 10 deg (the bound it was
    designed for, (3.63)) and the desired pitch it publishes inside the law's tight bound
    atan((s11 + s21 + a) / (g - s13 - s23 - a)) = 9.8 deg; it did tilt to move (> 1 deg)."""
    _, messages = setpoint_runs['hsc']
    gains = HyperbolicGains()
    pitch = tracking_signals(messages)['attitude'][:, 1]
    _, q_d = desired_attitudes(messages)
    pitch_d = euler_from_quaternions(q_d)[:, 1]
    assert np.abs(pitch).max() < gains.max_pitch
    assert np.abs(pitch_d).max() <= gains.pitch_bound() + 1e-9
    assert np.abs(pitch).max() > math.radians(1.0)


# ---------------------------------------------------------------- section 3.2.1
def test_quaternion_circle_is_tracked_with_a_continuous_desired_attitude(circle_run):
    """Given the section 3.2.1 circle (a = 1 m, z = 1.2 m, 1 rad/s, psi_d along the path,
    1.75 turns), the run does not crash, psi_d turns more than once, the desired quaternion
    on control/nominal never jumps between consecutive steps (no sign flip: each step moves
    it by less than 0.005, a flip would be about 2) and the xy RMSE after the first lap is
    below 0.15 m."""
    summary, messages = circle_run
    assert summary['crashed'] is False, summary['crash_reason']
    yaw = np.array([m.yaw for m in messages['/reference']])
    assert np.ptp(np.unwrap(yaw)) > 2 * math.pi
    _, q_d = desired_attitudes(messages)
    assert np.abs(np.linalg.norm(q_d, axis=1) - 1.0).max() < 1e-9
    assert np.abs(np.diff(q_d, axis=0)).max() < 0.005
    tracking = tracking_signals(messages)
    after = tracking['t'] >= FIRST_LAP
    xy = tracking['error'][after, :2]
    assert after.sum() > 1000
    assert np.sqrt(np.mean(np.sum(xy ** 2, axis=1))) < 0.15


# ---------------------------------------------------------------- section 3.3.3
def test_finite_time_reaches_the_flying_target_by_t_bar_plus_one_second(finite_time_run):
    """Given the section 3.3.3 simulation (from (-3, -3, 1) to the flying target at (1, 1, 1),
    t_bar = 5 s), the run does not crash and from t_bar + 1 s on the vehicle is within 0.2 m
    of the target published on target/odom."""
    summary, messages = finite_time_run
    assert summary['crashed'] is False, summary['crash_reason']
    target = messages['/target/odom'][-1].pose.pose.position
    target = np.array([target.x, target.y, target.z])
    assert target == pytest.approx((1.0, 1.0, 1.0))
    tracking = tracking_signals(messages)
    distance = np.linalg.norm(tracking['position'] - target, axis=1)
    late = tracking['t'] >= T_BAR + 1.0
    assert late.sum() > 100
    assert distance[late].max() < 0.2
    assert distance[0] > 5.0  # it started 5.7 m away

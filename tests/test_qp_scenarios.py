"""Chapter 5.4 scenarios: the bounded allocation against plain clipping (issue #6).

``ch5_gust_qp`` (section 5.4.1): hover in an intermittent 60 km/h leaf-blower gust, UDE
observer on, allocated with thesis_qp and with clip (wrench_qp's bounds are covered by
test_allocation.py and the node tests; in this gust it flew as the other two).
``ch5_two_rotor_helix`` (5.4.2): the helix with 40 % LoE on M1 at 28 s and 20 % on M2 at 44 s, observer and supervisor on,
with thesis_qp (the thesis's architecture, (5.16)-(5.22)) and with clip.
"""
import json

import numpy as np
import pytest

from conftest import CLEAR_MARGIN, qt_runs
from qt_bringup.bag_reader import read_messages, stamps
from qt_bringup.metrics import metrics_from_messages, tracking_signals
from qt_common.vehicle import load_vehicle
from qt_control.allocation import MotorAllocator
from qt_msgs.msg import SupervisorState

GUST_START = 6.0        # [s] the blower's first burst (ch5_gust_qp.yaml)
GUST_MODES = ('thesis_qp', 'clip')
HELIX_MODES = ('thesis_qp', 'clip')
HELIX_START, FAULT_1, FAULT_2 = 8.0, 28.0, 44.0   # [s] ch5_two_rotor_helix.yaml
# Helix bound. Even fault-free the linear state feedback (5.3) lags the 0.5 m/s, 1 rad/s
# helix: 3-D RMSE 0.157 m from 8 s to 28 s
# (measured, seed 1). "Keeps tracking" after the faults: the 3-D RMSE from the first fault to
# the end at most 25 % above the same run's fault-free helix RMSE, and no error above 0.35 m
# (measured with thesis_qp: 0.170 m = 1.08 x, largest 0.287 m).
FAULT_RMSE_RATIO = 1.25
FAULT_MAX_ERROR = 0.35   # [m]
NO_HELIX_SATURATION = ('measured: no motor saturates in ch5_two_rotor_helix (largest command '
                       '0.905, M1 after its 40 % LoE), so clip flies exactly as thesis_qp '
                       '(3-D RMSE 0.1695 m after the first fault in both, no crash)')
# Measured (seed 1): in our model the 60 km/h jet (16.7 m/s at the vehicle, linear drag
# 0.10 N/(m/s): 1.7 N, a 22 deg lean; no jet torque on the rotors is modelled) never drives a
# wanted motor command out of [0, 1]: thesis_qp, wrench_qp (not run here) and clip command
# within [0.469, 0.706], the QP modes take the exact-inverse shortcut every step, and the runs
# are identical (z IAE 0.3643 m s, RMSE 0.0397 m from 6 s in each). The thesis's finding does
# not show here.
NO_GUST_SATURATION = ('measured: no motor saturates in ch5_gust_qp (commands 0.469-0.706), '
                      'so thesis_qp and clip fly identically (z IAE 0.3643, '
                      'RMSE 0.0397 each)')
TOPICS = ['/sim/ground_truth', '/reference', '/control/nominal',
          '/control/compensation', '/motors/command', '/supervisor/state']


def run_modes(tmp_path_factory, scenario, modes):
    """{mode: (summary, messages)} of ``scenario`` flown with each allocation mode, two at a
    time."""
    outs = [tmp_path_factory.mktemp(f'{scenario}_{mode}') / 'run' for mode in modes]
    results = qt_runs(*[(scenario, '--out', str(out), '--set', f'allocator.mode={mode}')
                        for mode, out in zip(modes, outs)])
    runs = {}
    for mode, out, result in zip(modes, outs, results):
        summary = json.loads((out / 'summary.json').read_text())
        # a crash fails the no_crash criterion (exit 1): that is a result here, not an error
        assert summary['problems'] == [], (mode, summary['problems'], result.stderr[-3000:])
        runs[mode] = (summary, read_messages(out / 'bag', TOPICS))
    return runs


@pytest.fixture(scope='module')
def gust_runs(tmp_path_factory):
    return run_modes(tmp_path_factory, 'ch5_gust_qp', GUST_MODES)


@pytest.fixture(scope='module')
def helix_runs(tmp_path_factory):
    return run_modes(tmp_path_factory, 'ch5_two_rotor_helix', HELIX_MODES)


def replay_allocation(messages, mode):
    """The allocator's computation of each step again, offline: (recorded, unclamped, wanted).

    u_R = u_n + u_zeta (when the supervisor enables the compensation), allocated with the rotor
    effectiveness the supervisor assumed, as the node does; ``unclamped`` is the mode's own
    result before the node's final [0, 1] clamp, ``wanted`` the exact inverse.
    """
    vehicle = load_vehicle('ardrone2')
    nominal = messages['/control/nominal']
    by_stamp = {topic: dict(zip(stamps(messages[topic]), messages[topic]))
                for topic in ('/control/compensation', '/supervisor/state', '/motors/command')}
    compensation = by_stamp['/control/compensation']
    supervisor = by_stamp['/supervisor/state']
    commands = by_stamp['/motors/command']
    allocator, effectiveness = MotorAllocator(vehicle), (1.0,) * 4
    recorded, unclamped, wanted = [], [], []
    for msg, t in zip(nominal, stamps(nominal)):
        wrench = np.array([msg.thrust, msg.torque.x, msg.torque.y, msg.torque.z])
        state = supervisor.get(t)
        if state is not None:
            assumed = tuple(state.rotor_effectiveness)
            if assumed != effectiveness and all(0.0 < e <= 1.0 for e in assumed):
                effectiveness = assumed
                allocator = allocator.degraded(
                    assumed, give_up_yaw=state.mode != SupervisorState.MODE_SAFE)
            extra = compensation.get(t)
            if extra is not None and state.compensation_enabled:
                wrench += [extra.thrust, extra.torque.x, extra.torque.y, extra.torque.z]
        allocation = allocator.allocate(wrench, mode)
        recorded.append(commands[t].command)
        unclamped.append(allocation.command)
        wanted.append(allocation.wanted)
    return np.array(recorded), np.array(unclamped), np.array(wanted)


def commands_of(messages):
    commands = messages['/motors/command']
    return (np.array([m.command for m in commands]), np.array([m.saturated for m in commands]),
            np.array([m.safe_fallback for m in commands]))


# ----------------------------------------------------------------------------- ch5_gust_qp
def test_gust_qp_commands_never_leave_the_motor_bounds(gust_runs):
    """Given the gust run allocated with thesis_qp, every motor command is finite and in
    [0, 1], none is a safe fallback (a QP solution more than 1e-6 outside the bounds would be
    one), and the allocation replayed offline from the recorded u_n, u_zeta and supervisor
    state gives the recorded command *before* the node's final clamp: the QP itself stayed in
    bounds; the saturation flags are those of the exact inverse."""
    mode = 'thesis_qp'
    summary, messages = gust_runs[mode]
    assert summary['crashed'] is False
    command, saturated, fallback = commands_of(messages)
    assert np.all(np.isfinite(command)) and command.min() >= 0.0 and command.max() <= 1.0
    assert not fallback.any()
    recorded, unclamped, wanted = replay_allocation(messages, mode)
    assert unclamped.min() >= 0.0 and unclamped.max() <= 1.0
    assert np.abs(unclamped - recorded).max() < 1e-6
    assert np.array_equal(saturated, (wanted < 0.0) | (wanted > 1.0))
    print(f'{mode}: {int(saturated.any(axis=1).sum())} steps with the wanted command out of '
          f'bounds (wanted in [{wanted.min():.3f}, {wanted.max():.3f}]); commands in '
          f'[{command.min():.3f}, {command.max():.3f}]')


@pytest.mark.xfail(strict=True, reason=NO_GUST_SATURATION)
@pytest.mark.parametrize('mode', GUST_MODES)
def test_gust_drives_the_exact_inverse_out_of_the_motor_bounds(gust_runs, mode):
    """The thesis's Fig. 5.46: the gust makes u_R's motor commands exceed their limits, so the
    allocation modes differ (and are flagged saturated)."""
    _, messages = gust_runs[mode]
    _, saturated, _ = commands_of(messages)
    assert saturated.any(axis=1).sum() > 0


@pytest.mark.xfail(strict=True, reason=NO_GUST_SATURATION)
def test_gust_z_indices_are_smaller_with_a_qp_than_with_clip(gust_runs):
    """Given the same gust (same seed), the z-axis IAE and RMSE from the first burst on are
    clearly (CLEAR_MARGIN) smaller with thesis_qp than with clip (the thesis's Fig. 5.43-5.44: the
    degradation "especially in z" is smoother with u_R*)."""
    z = {mode: metrics_from_messages(messages, after=GUST_START)['axes']['z']
         for mode, (_, messages) in gust_runs.items()}
    print({mode: {'iae': round(v['iae'], 5), 'rmse': round(v['rmse'], 5)}
           for mode, v in z.items()})
    assert z['thesis_qp']['iae'] < (1 - CLEAR_MARGIN) * z['clip']['iae'], z
    assert z['thesis_qp']['rmse'] < (1 - CLEAR_MARGIN) * z['clip']['rmse'], z


# --------------------------------------------------------------------- ch5_two_rotor_helix
def helix_figures(summary, messages):
    """Crash, and 3-D RMSE / largest error of the helix before and after the first fault."""
    tracking = tracking_signals(messages)
    t, error = tracking['t'], np.linalg.norm(tracking['error'][:, :3], axis=1)

    def window(a, b):
        e = error[(t >= a) & (t < b)]
        return float(np.sqrt(np.mean(e ** 2))), float(e.max())
    before, before_max = window(HELIX_START, FAULT_1)
    after, after_max = window(FAULT_1, np.inf)
    return {'crashed': summary['crashed'], 'crash_reason': summary.get('crash_reason', ''),
            'rmse_before_faults': before, 'rmse_after_fault': after,
            'max_error_after_fault': after_max, 'last_stamp': float(t[-1])}


def test_helix_qp_survives_both_faults_and_keeps_tracking(helix_runs):
    """Given the helix with 40 % LoE on M1 at 28 s and 20 % on M2 at 44 s, with the observer
    and thesis_qp, the vehicle does not crash, flies to the end, and after the first fault its
    3-D RMSE stays within FAULT_RMSE_RATIO of its own fault-free helix RMSE and no error
    exceeds FAULT_MAX_ERROR; every command is in bounds and none is a fallback."""
    summary, messages = helix_runs['thesis_qp']
    figures = helix_figures(summary, messages)
    print('thesis_qp helix:', figures)
    assert figures['crashed'] is False, figures
    assert figures['last_stamp'] >= 54.9
    assert figures['rmse_after_fault'] < FAULT_RMSE_RATIO * figures['rmse_before_faults'], figures
    assert figures['max_error_after_fault'] < FAULT_MAX_ERROR, figures
    command, _, fallback = commands_of(messages)
    assert not fallback.any() and command.min() >= 0.0 and command.max() <= 1.0


@pytest.mark.xfail(strict=True, reason=NO_HELIX_SATURATION)
def test_helix_clip_degrades_or_crashes(helix_runs):
    """Given the same helix and faults with the observer but clip, the vehicle crashes or
    tracks clearly (CLEAR_MARGIN) worse than with thesis_qp after the first fault (the thesis: u_R crashed after the
    first LoE, before the second could be applied)."""
    qp = helix_figures(*helix_runs['thesis_qp'])
    clip = helix_figures(*helix_runs['clip'])
    print('clip helix:', clip)
    assert clip['crashed'] or (clip['rmse_after_fault']
                               > (1 + CLEAR_MARGIN) * qp['rmse_after_fault']), (clip, qp)

"""The chapter 5 cores of qt_observer: UDE (5.4)-(5.12), rotor-fault observer (5.13)-(5.15) and
the safe/emergency supervisor (no ROS needed).

UDE tests run on a sampled double integrator b/s^2 (zero-order-hold input, the disturbance
integrated analytically between samples). The fault-observer and detection tests fly the real
plant (qt_sim.dynamics.Quadrotor, RK4, motor lag, drag) at hover under the linear feedback
(5.3) of qt_control with the UDE fed back on all six axes and a clipping inverse allocation,
with a rotor at a given LoE: a closed-loop simulation, not a quasi-static computation.
"""
from collections import namedtuple
import functools
import math

import numpy as np
import pytest

from qt_common.conventions import GRAVITY, euler_from_quaternion
from qt_common.state import VehicleState
from qt_common.vehicle import effectiveness_matrix, load_vehicle
from qt_control.law import hover_reference
from qt_control.linear_feedback import LinearFeedback
from qt_observer.rotor_faults import RotorFaultObserver, RotorFaultParams
from qt_observer.supervisor import (MODE_EMERGENCY, MODE_LANDED, MODE_LANDING, MODE_SAFE,
                                    MODE_SAFE_ZONE, Supervisor, SupervisorParams,
                                    default_loe_threshold)
from qt_observer.ude import (AXES, AxisParams, UdeObserver, applied_axis_inputs,
                             attitude_to_tilt, axis_velocities, table_5_1, tilt_to_attitude,
                             wrench_part)
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds

VEHICLE = load_vehicle('ardrone2')
DT = 0.002  # [s] observer / controller step (the plant takes two 1 ms RK4 steps per step)


# ---------------------------------------------------------------------- double integrator

class DoubleIntegrator:
    """dv/dt = b (u + d(t)), u held over each step, d integrated analytically (or constant)."""

    def __init__(self, b, x=0.0, v=0.0):
        self.b, self.x, self.v, self.t = b, x, v, 0.0

    def step(self, dt, u, d=0.0, d_integral=None):
        """``d_integral(t0, t1)``: (int d dt, int int d dt dt) over the step, for a varying d."""
        if d_integral is None:
            i1, i2 = d * dt, 0.5 * d * dt * dt
        else:
            i1, i2 = d_integral(self.t, self.t + dt)
        self.x += self.v * dt + self.b * (0.5 * u * dt * dt + i2)
        self.v += self.b * (u * dt + i1)
        self.t += dt


def only_axis(axis, value, default=0.0):
    out = [default] * 6
    out[AXES.index(axis)] = value
    return tuple(out)


def hover_loop(axis, b, t_end, disturbance=0.0, d_integral=None, disturbance_at=None,
               enabled=True, noise=0.0, limit=math.inf, feed_commanded=False, seed=1,
               reference=0.0, enable_at=None):
    """Regulate one axis to ``reference`` with a PD law plus the UDE feedback.

    Returns arrays (t, x, v, u_zeta, command, applied) sampled at the observer's steps.
    """
    params = table_5_1(VEHICLE)
    ude = UdeObserver(params, DT, enabled=enabled)
    T = params[AXES.index(axis)].T
    plant = DoubleIntegrator(b)
    rng = np.random.default_rng(seed)
    kp, kd = 4.0, 3.2  # closed loop s^2 + 3.2 s + 4 on the axis' acceleration
    applied = command = 0.0
    rows = []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        if enable_at is not None and t >= enable_at:
            ude.enabled = True
        v_meas = plant.v + noise * rng.standard_normal()
        fed = command if feed_commanded else applied
        est = ude.update(only_axis(axis, v_meas), only_axis(axis, fed))
        i = AXES.index(axis)
        command = (-kp * (plant.x - reference) - kd * v_meas) / b + est.feedback[i]
        applied = min(limit, max(-limit, command))
        d_now = disturbance if disturbance_at is None or t >= disturbance_at else 0.0
        plant.step(DT, applied, d_now, d_integral)
        rows.append((t, plant.x, plant.v, est.u_zeta[i], command, applied))
    return np.array(rows).T, T


def test_table_5_1_preset_keeps_T_and_takes_b_from_the_plant():
    """Given ardrone2, when the default preset is built, then T is Table 5.1's and b is SI:
    g for x/y (the printed 10 is g within 2 %), 1/m for z, 1/J_ii for the attitude axes."""
    params = dict(zip(AXES, table_5_1(VEHICLE)))
    assert [params[a].T for a in AXES] == [0.5, 0.5, 0.3, 0.1, 0.1, 0.5]
    assert params['x'].b == pytest.approx(9.80665) and params['y'].b == params['x'].b
    assert abs(params['x'].b - 10.0) / 10.0 < 0.02
    assert params['z'].b == pytest.approx(1 / 0.420)
    assert [params[a].b for a in ('roll', 'pitch', 'yaw')] == pytest.approx(
        [1 / 2.2376e-3, 1 / 2.9852e-3, 1 / 4.8037e-3])


@pytest.mark.parametrize('axis', AXES)
def test_constant_disturbance_is_estimated_within_2_percent_after_5T(axis):
    """Given a b/s^2 axis under PD + UDE feedback and a constant input disturbance d, when 5T
    have passed, then u_zeta = -d within 2 %; it is the exact sampled lag -(1 - e^(-t/T)) d,
    and the axis is back on its set-point (the disturbance is rejected)."""
    b = dict(zip(AXES, table_5_1(VEHICLE)))[axis].b
    d = 0.3 / b * 2.0  # an input disturbance worth 0.6 (m/s^2 or rad/s^2) on the axis
    (t, x, _, u_zeta, _, _), T = hover_loop(axis, b, t_end=8.0, disturbance=d)
    k5 = int(round(5 * T / DT))
    assert abs(u_zeta[k5] + d) <= 0.02 * abs(d)
    # Exact discretization: the first sample only initializes, from then on -(1 - a^k) d.
    expected = -(1.0 - np.exp(-t / T)) * d
    assert np.abs(u_zeta - expected).max() <= 1e-9 * abs(d)
    assert abs(x[-1]) < 1e-3 * abs(d * b)


def test_slowly_varying_disturbance_is_tracked_with_the_filter_lag():
    """Given z under PD + UDE and d(t) = D sin(w t) with w T = 0.15 (integrated continuously
    between samples), when the transient is over, then |u_zeta + d| stays within the filter's
    lag error |jwT/(1 + jwT)| D (+5 %), and u_zeta matches -G_f d within 1 % of D."""
    b, w, D = 1 / VEHICLE.mass, 0.5, 1.0

    def d_integral(t0, t1):
        i1 = D * (math.cos(w * t0) - math.cos(w * t1)) / w
        # int_t0^t1 int_t0^s d = D/w^2 (sin w t0 - sin w t1) + D/w cos(w t0) (t1 - t0)
        i2 = (D / w ** 2 * (math.sin(w * t0) - math.sin(w * t1))
              + D / w * math.cos(w * t0) * (t1 - t0))
        return i1, i2

    (t, _, _, u_zeta, _, _), T = hover_loop('z', b, t_end=20.0, d_integral=d_integral)
    late = t > 5.0
    error = np.abs(u_zeta + D * np.sin(w * t))[late]
    lag_bound = D * w * T / math.hypot(1.0, w * T)
    assert error.max() <= 1.05 * lag_bound
    steady = -D * (np.sin(w * t) - w * T * np.cos(w * t)) / (1 + (w * T) ** 2)
    assert np.abs(u_zeta - steady)[late].max() <= 0.01 * D


def test_without_disturbance_the_estimate_stays_near_zero_under_velocity_noise():
    """Given z at hover with no disturbance and white velocity noise sigma = 0.01 m/s, when the
    UDE runs for 40 s, then u_zeta is zero-mean and its spread is the filtered derivative's
    (1 - a)/dt sigma sqrt(2/(1 + a))/b within 10 %: about 0.34 % of the hover thrust."""
    b, sigma = 1 / VEHICLE.mass, 0.01
    (t, _, _, u_zeta, _, _), T = hover_loop('z', b, t_end=40.0, noise=sigma)
    a = math.exp(-DT / T)
    expected_std = (1 - a) / DT * sigma * math.sqrt(2 / (1 + a)) / b
    late = u_zeta[t > 1.0]
    assert late.std() == pytest.approx(expected_std, rel=0.10)
    assert abs(late.mean()) < 0.05 * expected_std
    assert np.abs(late).max() < 6 * expected_std
    assert expected_std / (VEHICLE.mass * 9.80665) < 0.004


def test_disabled_observer_still_estimates_in_open_loop():
    """Given the UDE disabled and the plain PD law facing d, when 5T have passed, then the
    estimate is -d within 2 % although nothing is fed back (the PD alone keeps an offset)."""
    b, d = 1 / VEHICLE.mass, -0.5
    (t, x, _, u_zeta, command, _), T = hover_loop('z', b, t_end=6.0, disturbance=d,
                                                  enabled=False)
    k5 = int(round(5 * T / DT))
    assert abs(u_zeta[k5] + d) <= 0.02 * abs(d)
    assert abs(x[-1] - d * b / 4.0) < 1e-3  # PD offset: kp x = b d
    ude = UdeObserver(table_5_1(VEHICLE), DT, enabled=False)
    ude.update((0.0,) * 6, (0.0,) * 6)
    est = ude.update((0.0, 0.0, 0.1, 0.0, 0.0, 0.0), (0.0,) * 6)
    assert est.feedback == (0.0,) * 6 and est.u_zeta[2] != 0.0 and not est.enabled


def test_enabling_during_flight_is_bumpless_and_removes_the_offset():
    """Given the UDE running open loop with the PD offset of a constant d, when it is enabled
    at 5 s, then the offset decays to zero without a jump larger than the offset itself."""
    b, d = 1 / VEHICLE.mass, -0.5
    (t, x, _, _, _, _), _ = hover_loop('z', b, t_end=12.0, disturbance=d, enabled=False,
                                       enable_at=5.0)
    offset = abs(d * b / 4.0)
    assert abs(x[t < 5.0][-1]) == pytest.approx(offset, rel=0.01)
    assert np.abs(x[t >= 5.0]).max() <= offset * 1.001
    assert abs(x[-1]) < 0.01 * offset


def test_anti_wind_up_fed_the_applied_command_it_does_not_wind_up():
    """Given z with the thrust deviation limited to +-2 N, d = -1.2 N and a 3 m step that
    saturates for about a second, when the UDE is fed the applied (saturated) command, then
    |u_zeta| never exceeds |d|, the estimate holds -d within 2 % after 5T and the overshoot is
    under 5 cm; fed the unsaturated command instead, it winds up (u_zeta above 3 |d|, error of
    the estimate above 2 N, overshoot above 0.5 m)."""
    b, d, limit = 1 / VEHICLE.mass, -1.2, 2.0
    runs = {}
    for fed_commanded in (False, True):
        (t, x, _, u_zeta, _, applied), T = hover_loop(
            'z', b, t_end=12.0, disturbance=d, limit=limit, feed_commanded=fed_commanded,
            reference=3.0)
        runs[fed_commanded] = (t, x, u_zeta, applied)
    t, x, u_zeta, applied = runs[False]
    assert (np.abs(applied) >= limit - 1e-12).sum() * DT > 0.5  # it really saturated
    assert np.abs(u_zeta).max() <= abs(d) * (1 + 1e-9)
    assert np.abs(u_zeta[t >= 5 * T] + d).max() <= 0.02 * abs(d)
    assert x.max() - 3.0 < 0.05
    t, x, u_zeta, _ = runs[True]
    assert np.abs(u_zeta).max() > 3 * abs(d)
    assert np.abs(u_zeta + d).max() > 2.0
    assert x.max() - 3.0 > 0.5


def test_update_refuses_bad_input_and_keeps_its_state():
    """Given a running UDE, when it gets a NaN or a wrong length, then ValueError and the next
    good update continues as if the bad one never came."""
    a = UdeObserver(table_5_1(VEHICLE), DT)
    b = UdeObserver(table_5_1(VEHICLE), DT)
    for obs in (a, b):
        obs.update((0.0,) * 6, (0.0,) * 6)
    with pytest.raises(ValueError):
        a.update((math.nan,) + (0.0,) * 5, (0.0,) * 6)
    with pytest.raises(ValueError):
        a.update((0.0,) * 5, (0.0,) * 6)
    v, u = (0.1, 0.0, 0.2, 0.0, 0.3, 0.0), (0.0, 0.01, 0.0, 0.001, 0.0, 0.0)
    assert a.update(v, u) == b.update(v, u)
    with pytest.raises(ValueError):
        UdeObserver([AxisParams(1.0, 0.0)] * 6, DT)
    a.reset()
    assert a.update(v, u).u_zeta == (0.0,) * 6


def test_a_banked_level_flight_reads_no_vertical_disturbance():
    """Given the vehicle level in height but banked 10 deg (a turn), holding z with the
    thrust m g / cos(tilt), then the z estimate stays 0 with the vertical share of the thrust
    as the z input (ERRATA, "UDE inputs"); the thesis's linearization (vertical = 1) reads the
    extra thrust as a disturbance of -(1/cos - 1) g, which fed back would cancel it."""
    tilt = math.radians(10.0)
    thrust = VEHICLE.mass * GRAVITY / math.cos(tilt)
    estimates = {}
    for vertical in (math.cos(tilt), 1.0):
        ude = UdeObserver(table_5_1(VEHICLE), DT)
        for _ in range(int(round(3.0 / DT))):  # 10 T of the z filter
            applied = applied_axis_inputs((thrust, 0.0, 0.0, 0.0), tilt, 0.0, 0.0,
                                          VEHICLE.mass, vertical)
            estimate = ude.update((0.0,) * 6, applied)
        estimates[vertical] = estimate.disturbance[2]
    assert estimates[math.cos(tilt)] == pytest.approx(0.0, abs=1e-9)
    assert estimates[1.0] == pytest.approx(-(1 / math.cos(tilt) - 1) * GRAVITY, rel=1e-3)


def test_tilt_mappings_are_inverse_and_follow_the_frame_signs():
    """Given the REP-103 chain signs x'' = +g theta, y'' = -g phi (heading frame), then a tilt
    toward world +x is a pitch at yaw 0 and a roll (phi > 0: toward body -y = world +x) at
    yaw 90 deg, and the two mappings are inverse at any yaw."""
    assert tilt_to_attitude(0.1, 0.0, 0.0) == pytest.approx((0.0, 0.1))
    assert tilt_to_attitude(0.0, 0.1, 0.0) == pytest.approx((-0.1, 0.0))
    assert tilt_to_attitude(0.1, 0.0, math.pi / 2) == pytest.approx((0.1, 0.0))
    for yaw in (-2.0, 0.3, 1.7):
        roll, pitch = tilt_to_attitude(0.05, -0.02, yaw)
        assert attitude_to_tilt(roll, pitch, yaw) == pytest.approx((0.05, -0.02))


# ---------------------------------------------------------------------- closed loop on the plant

Run = namedtuple('Run', 't position fault decision crashed')


def fly(rotor=0, loe=0.0, t_fault=1.0, t_end=3.0, observer_on=True, noise=False,
        assumed=None, supervisor=None, z0=1.5, payload=0.0, tilt_input='reference'):
    """Hover at (0, 0, z0) on the real plant; rotor ``rotor`` (1..4) at ``loe`` from t_fault
    (or, with ``payload`` [kg] > 0, that mass hung under rotor ``rotor``'s hub instead).

    ``assumed(t)`` -> the rotor effectiveness the allocator assumes (default ones); with a
    ``supervisor`` its decisions are recorded (the loop does not obey them). ``tilt_input``
    as the observer node's parameter (reference: as the chapter-5 scenarios fly (5.3)).
    """
    sim = Quadrotor(VEHICLE, position=(0.0, 0.0, z0))
    sim.set_state(rotor_speeds=commanded_rotor_speeds(VEHICLE, (VEHICLE.hover_command,) * 4))
    law = LinearFeedback(VEHICLE)
    ka = law.gains.roll_pitch[0]
    jx, jy, _ = VEHICLE.inertia
    f_max = VEHICLE.max_rotor_thrust
    ude = UdeObserver(table_5_1(VEHICLE), DT, enabled=observer_on)
    faults = RotorFaultObserver(VEHICLE, DT)
    reference = hover_reference((0.0, 0.0, z0))
    rng = np.random.default_rng(7)
    applied, command, eff = (0.0,) * 6, (VEHICLE.hover_command,) * 4, (1.0,) * 4
    ts, positions, estimates, decisions = [], [], [], []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        if rotor and t >= t_fault:
            if payload and not sim.payload[0]:
                sim.set_payload(payload, VEHICLE.rotor_positions()[rotor - 1] + (0.0,))
            elif not payload:
                sim.rotor_loss_of_effectiveness[rotor - 1] = loe
        velocity, rates = sim.velocity, sim.angular_velocity
        if noise:  # motion-capture velocity 0.02 m/s, gyro 0.01 rad/s
            velocity = tuple(v + 0.02 * rng.standard_normal() for v in velocity)
            rates = tuple(r + 0.01 * rng.standard_normal() for r in rates)
        state = VehicleState(k, sim.position, velocity, sim.quaternion, rates)
        estimate = ude.update(axis_velocities(state), applied)
        fault = faults.update(wrench_part(estimate.u_zeta), command, eff)
        if supervisor is not None:
            decisions.append(supervisor.update(t, fault, state, reference))
        out = law.update(state, reference)
        roll, pitch, yaw = euler_from_quaternion(state.quaternion)
        vertical = math.cos(roll) * math.cos(pitch)
        fb = estimate.feedback
        d_roll, d_pitch = tilt_to_attitude(fb[0], fb[1], yaw)
        wrench = np.array([out.thrust + fb[2],
                           out.torque[0] + jx * ka * d_roll + fb[3],
                           out.torque[1] + jy * ka * d_pitch + fb[4],
                           out.torque[2] + fb[5]])
        eff = (1.0,) * 4 if assumed is None else tuple(assumed(t))
        matrix = effectiveness_matrix(VEHICLE, eff) * f_max  # command -> wrench, as assumed
        c = np.clip(np.linalg.solve(matrix, wrench), 0.0, 1.0)
        command = tuple(float(x) for x in c)
        if tilt_input == 'reference':
            roll_ref, pitch_ref, _ = euler_from_quaternion(out.desired_quaternion)
            roll, pitch = roll_ref + d_roll, pitch_ref + d_pitch
        applied = applied_axis_inputs(matrix @ c, roll, pitch, yaw, VEHICLE.mass, vertical)
        sim.step(DT / 2, command)
        sim.step(DT / 2, command)
        ts.append(t + DT)
        positions.append(sim.position)
        estimates.append(fault)
    return Run(np.array(ts), np.array(positions), estimates, decisions, sim.crashed)


fly_cached = functools.lru_cache(maxsize=None)(fly)  # for runs with hashable arguments only


def first_time(run, predicate):
    for t, e in zip(run.t, run.fault):
        if predicate(e):
            return t
    return None


@pytest.mark.parametrize('rotor', [1, 2, 3, 4])
def test_fault_observer_singles_out_each_rotor_at_40_percent(rotor):
    """Given the plant hovering under (5.3) + UDE, when rotor ``rotor`` loses 40 % at 0.5 s,
    then within 0.5 s it is named faulty, 2 s later its LoE estimate is 0.40 +- 0.10 and every
    other rotor's is below 0.05, nothing was named before the fault, and the vehicle holds
    its set-point within 0.2 m."""
    run = fly_cached(rotor, 0.4, t_fault=0.5, t_end=2.5)
    named = first_time(run, lambda e: e.faulty_rotor == rotor)
    assert named is not None and named - 0.5 <= 0.5
    assert all(e.faulty_rotor == 0 for t, e in zip(run.t, run.fault) if t <= 0.5)
    final = run.fault[-1]
    assert final.faulty_rotor == rotor
    assert abs(final.loss_of_effectiveness[rotor - 1] - 0.4) <= 0.10
    others = [x for i, x in enumerate(final.loss_of_effectiveness) if i != rotor - 1]
    assert max(others) < 0.05
    assert not run.crashed
    assert np.abs(run.position - (0.0, 0.0, 1.5)).max() < 0.2


def test_thesis_5_15_signal_is_three_quarters_of_the_deficit_not_the_loe():
    """Given rotor 1 at LoE 0.4 compensated at hover (commanded f_h/0.6), when (5.15) is read
    in hover-thrust fractions, then M_hat_zeta_1 = 3/4 * 0.4/0.6 = 0.50 and the other three
    -1/3 of it: dropping u_zeta1 also drops a quarter of the faulty rotor's own deficit, so the
    printed estimator is neither the LoE (0.40) nor "almost the exact value of the fault"."""
    final = fly_cached(1, 0.4, t_fault=0.5, t_end=2.5).fault[-1]
    assert final.fault_signal[0] == pytest.approx(0.75 * 0.4 / 0.6, abs=0.02)
    for other in final.fault_signal[1:]:
        assert other == pytest.approx(-final.fault_signal[0] / 3, abs=0.01)
    assert final.loss_of_effectiveness[0] == pytest.approx(0.4, abs=0.01)
    # M_hat_th = u_zeta1 carries the other quarter: lambda f_1 = 0.4 f_h / 0.6 [N].
    f_hover = VEHICLE.mass * 9.80665 / 4
    assert final.thrust_disturbance == pytest.approx(0.4 / 0.6 * f_hover, rel=0.03)


def test_no_fault_under_sensor_noise_names_no_rotor():
    """Given the hover with velocity and gyro noise and no fault, when 2 s pass, then no rotor is
    named and every LoE estimate stays below the detection threshold."""
    run = fly(0, 0.0, t_end=2.0, noise=True)
    assert all(e.faulty_rotor == 0 for e in run.fault)
    worst = max(max(e.loss_of_effectiveness) for e in run.fault[50:])
    assert worst < RotorFaultParams().detection_threshold


def test_loe_estimate_is_unchanged_when_the_allocator_assumes_the_loss():
    """Given rotor 2 at LoE 0.4 and, from 2 s on, an allocator that assumes effectiveness 0.6 for
    it (UDE fed the wrench the allocator assumed, observer told the effectiveness), then the
    LoE estimate stays 0.40 +- 0.03 through the switch: no double counting, no spike."""
    run = fly(2, 0.4, t_fault=0.5, t_end=3.5,
              assumed=lambda t: (1.0, 0.6, 1.0, 1.0) if t >= 2.0 else (1.0,) * 4)
    after = [e.loss_of_effectiveness[1] for t, e in zip(run.t, run.fault) if t >= 1.5]
    assert min(after) > 0.37 and max(after) < 0.43
    assert run.fault[-1].faulty_rotor == 2


def test_a_payload_over_a_rotor_reads_as_partial_loe_but_no_emergency():
    """Given 100 g hung under M3's hub at hover (ch5_mass_hover-like; in roll, pitch and thrust
    the same wrench as M3 losing 0.98 N, but without its drag torque), when the observer
    compensates it, then M3's LoE reads 0.38 +- 0.05 (yaw in the fit tells it from a loss;
    roll/pitch alone would read 0.56), the supervisor stays SAFE and the vehicle holds."""
    run = fly(3, t_fault=0.5, t_end=3.5, payload=0.1, supervisor=Supervisor(VEHICLE))
    assert run.fault[-1].loss_of_effectiveness[2] == pytest.approx(0.38, abs=0.05)
    assert all(d.mode == MODE_SAFE for d in run.decision)
    assert not run.crashed and abs(run.position[-1] - (0.0, 0.0, 1.5)).max() < 0.1


# ---------------------------------------------------------------------- supervisor

def test_default_threshold_is_the_four_axis_hover_limit_minus_a_margin():
    """Given T/W = 2.0, epsilon_m = 1 - 1/2 - 0.05 = 0.45."""
    assert VEHICLE.thrust_to_weight == pytest.approx(2.0, abs=0.01)
    assert default_loe_threshold(VEHICLE) == pytest.approx(0.45, abs=0.005)
    assert Supervisor(VEHICLE).loe_threshold == default_loe_threshold(VEHICLE)


def test_supervisor_enters_emergency_within_half_a_second_at_60_percent():
    """Given the plant hovering with the observer, when M1 loses 60 % at 1 s, then the supervisor
    switches to EMERGENCY within 0.5 s, naming M1, giving up yaw for psi_dot_d = 10 rad/s and
    assuming for M1 the effectiveness 1 - LoE at entry (below 1 - epsilon_m, above 0.4: the
    estimate is still rising), the others 1."""
    run = fly(1, 0.6, t_fault=1.0, t_end=1.6, supervisor=Supervisor(VEHICLE))
    entered = [(t, d) for t, d in zip(run.t, run.decision) if d.mode == MODE_EMERGENCY]
    assert entered
    t_entry, decision = entered[0]
    assert t_entry - 1.0 <= 0.5
    assert 'M1' in decision.reason and decision.changed
    assert decision.reference.yaw_rate_mode and decision.reference.yaw_rate == 10.0
    assert decision.reference.position == pytest.approx((0.0, 0.0, 1.5))
    assert 0.4 - 0.03 <= decision.rotor_effectiveness[0] < 1.0 - default_loe_threshold(VEHICLE)
    assert decision.rotor_effectiveness[1:] == (1.0, 1.0, 1.0)
    assert decision.compensation_enabled


def test_supervisor_stays_safe_at_30_percent():
    """Given the same hover, when M1 loses 30 %, then the supervisor stays SAFE (the UDE
    compensates it) and the allocator is told to assume full effectiveness."""
    run = fly(1, 0.3, t_fault=0.5, t_end=2.5, supervisor=Supervisor(VEHICLE))
    assert all(d.mode == MODE_SAFE for d in run.decision)
    assert run.decision[-1].rotor_effectiveness == (1.0,) * 4
    assert run.decision[-1].reference is None
    assert run.fault[-1].loss_of_effectiveness[0] == pytest.approx(0.3, abs=0.05)


def test_the_thesis_rule_compares_epsilon_m_0_4_with_the_5_15_signal():
    """Given fault_rule thesis_5_15 (epsilon_m = 0.4 on the (5.15) signal, as printed), then at
    30 % LoE the signal (0.75 x 0.3 / 0.7 = 0.32) keeps SAFE, and at 40 % (0.50) it enters
    EMERGENCY within 0.5 s naming the signal, where the LoE fit stays below its default 0.45;
    an unknown rule is refused naming the rules."""
    thesis = SupervisorParams(fault_rule='thesis_5_15')
    assert Supervisor(VEHICLE, thesis).loe_threshold == 0.4
    calm = fly(1, 0.3, t_fault=0.5, t_end=2.5, supervisor=Supervisor(VEHICLE, thesis))
    assert all(d.mode == MODE_SAFE for d in calm.decision)
    assert calm.fault[-1].fault_signal[0] == pytest.approx(0.75 * 0.3 / 0.7, abs=0.02)
    run = fly(1, 0.4, t_fault=0.5, t_end=1.5, supervisor=Supervisor(VEHICLE, thesis))
    entered = [(t, d) for t, d in zip(run.t, run.decision) if d.mode == MODE_EMERGENCY]
    assert entered and entered[0][0] - 0.5 <= 0.5
    assert '(5.15) signal of M1' in entered[0][1].reason
    fitted = fly(1, 0.4, t_fault=0.5, t_end=1.5, supervisor=Supervisor(VEHICLE))
    assert all(d.mode == MODE_SAFE for d in fitted.decision)
    with pytest.raises(ValueError, match='loe_fit, thesis_5_15'):
        Supervisor(VEHICLE, SupervisorParams(fault_rule='5.15'))


Estimate = namedtuple('Estimate', 'loss_of_effectiveness')
State = namedtuple('State', 'position velocity')
FAULT = Estimate((0.6, 0.0, 0.0, 0.0))
HEALTHY = Estimate((0.0,) * 4)


def enter_emergency(supervisor, z=2.0):
    """Drive ``supervisor`` into EMERGENCY at hover (0, 0, z) with LoE 0.6 on M1; returns t."""
    t = 0.0
    while supervisor.mode == MODE_SAFE:
        supervisor.update(t, FAULT, State((0.0, 0.0, z), (0.0, 0.0, 0.0)))
        t += 0.01
        assert t < 1.0
    return t


def test_assumed_effectiveness_follows_the_estimate_for_a_second_then_freezes():
    """Given EMERGENCY entered at LoE 0.5 on M2 while the estimate still rises to 0.6, when the
    estimate later jumps to 0.95 (the emergency manoeuvre disturbs it), then the allocator is
    told effectiveness 0.4 for M2 (the settled estimate), not 0.05, and 1 for the others."""
    supervisor = Supervisor(VEHICLE)
    hover = State((0.0, 0.0, 2.0), (0.0, 0.0, 0.0))
    t = 0.0
    for t in np.arange(0.0, 3.0, 0.01):
        loe = 0.5 if t < 0.3 else (0.6 if t < 2.0 else 0.95)
        decision = supervisor.update(t, Estimate((0.0, loe, 0.0, 0.0)), hover)
    assert decision.mode != MODE_SAFE
    assert decision.rotor_effectiveness == pytest.approx((1.0, 0.4, 1.0, 1.0))


def test_short_excursions_above_the_threshold_do_not_trigger():
    """Given LoE 0.6 for 0.05 s (less than the 0.1 s persistence), then the mode stays SAFE."""
    supervisor = Supervisor(VEHICLE)
    hover = State((0.0, 0.0, 2.0), (0.0, 0.0, 0.0))
    for k in range(100):
        estimate = FAULT if k % 10 < 5 else HEALTHY  # 50 ms on, 50 ms off
        assert supervisor.update(k * 0.01, estimate, hover).mode == MODE_SAFE


@pytest.mark.parametrize('state, why', [
    (State((0.0, 0.0, 1.6), (0.0, 0.0, -1.5)), 'falling'),
    (State((0.0, 0.0, 0.4), (0.0, 0.0, -0.2)), 'below the minimum'),
])
def test_landing_at_once_when_altitude_cannot_be_held(state, why):
    """Given EMERGENCY at 2 m, when the vehicle falls faster than 1 m/s or sinks below 0.5 m,
    then LANDING at once from where it is, descending at 0.5 m/s, yaw still given up."""
    supervisor = Supervisor(VEHICLE, SupervisorParams(safe_zone=(2.0, 0.0, 2.0)))
    t = enter_emergency(supervisor)
    decision = supervisor.update(t, FAULT, state)
    assert decision.mode == MODE_LANDING and decision.changed
    assert why in decision.reason and 'landing at once' in decision.reason
    later = supervisor.update(t + 0.4, FAULT, state)
    assert later.reference.position == pytest.approx(
        (0.0, 0.0, state.position[2] - 0.2))
    assert later.reference.velocity == (0.0, 0.0, -0.5) and later.reference.yaw_rate_mode


def test_landing_when_altitude_is_not_recovered_in_time():
    """Given EMERGENCY at 2 m and the vehicle stuck at 1.2 m (not falling), when 3 s pass, then
    LANDING ('not recovered')."""
    supervisor = Supervisor(VEHICLE)
    t0 = enter_emergency(supervisor)
    stuck = State((0.0, 0.0, 1.2), (0.0, 0.0, 0.0))
    modes = [(t, supervisor.update(t, FAULT, stuck)) for t in np.arange(t0, t0 + 3.5, 0.01)]
    landing = [t for t, d in modes if d.mode == MODE_LANDING]
    assert landing and landing[0] - t0 == pytest.approx(3.0, abs=0.02)
    assert 'not recovered' in supervisor.reason


def test_safe_zone_procedure_then_landing_then_landed():
    """Given a safe zone (2, 0, 2) and a vehicle that follows the override (first-order, 1 m/s
    at most), when M1 is lost at hover (0, 0, 2) with a 0.4 m altitude dip, then EMERGENCY
    (recover 2 m), SAFE_ZONE (to (2, 0, 2)), LANDING at (2, 0) at 0.5 m/s and LANDED, in that
    order; compensation is allowed until LANDED and the yaw rate is 10 rad/s in flight."""
    supervisor = Supervisor(VEHICLE, SupervisorParams(safe_zone=(2.0, 0.0, 2.0)))
    position, velocity = np.array([0.0, 0.0, 2.0]), np.zeros(3)
    t, dt, modes, seen = 0.0, 0.01, [], {}
    dip_until = None
    while t < 30.0:
        decision = supervisor.update(t, FAULT, State(tuple(position), tuple(velocity)))
        if not modes or modes[-1] != decision.mode:
            modes.append(decision.mode)
            seen[decision.mode] = decision
        if decision.mode == MODE_LANDED:
            break
        if decision.reference is None:
            target = np.array([0.0, 0.0, 2.0])
        else:
            target = np.array(decision.reference.position)
        if decision.mode == MODE_EMERGENCY and dip_until is None:
            dip_until = t + 0.4  # the fault's transient: sink at 0.8 m/s for 0.4 s
        if dip_until is not None and t < dip_until:
            velocity = np.array([0.0, 0.0, -0.8])
        else:
            velocity = np.clip((target - position) / 0.5, -1.0, 1.0)
        position = position + velocity * dt
        position[2] = max(position[2], 0.0)
        if position[2] == 0.0:
            velocity[2] = 0.0
        t += dt
    assert modes == [MODE_SAFE, MODE_EMERGENCY, MODE_SAFE_ZONE, MODE_LANDING, MODE_LANDED]
    emergency = seen[MODE_EMERGENCY].reference
    assert emergency.yaw_rate_mode and emergency.yaw_rate == 10.0
    assert emergency.position == pytest.approx((0.0, 0.0, 2.0))
    assert seen[MODE_SAFE_ZONE].reference.position == (2.0, 0.0, 2.0)
    assert 'safe zone' in seen[MODE_SAFE_ZONE].reason
    landing = seen[MODE_LANDING]
    assert 'safe zone reached' in landing.reason
    assert landing.reference.position[:2] == (2.0, 0.0)
    assert landing.reference.descent_rate == 0.5 and landing.compensation_enabled
    landed = seen[MODE_LANDED]
    assert not landed.compensation_enabled and landed.reference.position == (2.0, 0.0, 0.0)
    assert abs(position[0] - 2.0) < 0.2 and position[2] <= SupervisorParams().landed_altitude


def test_without_safe_zone_the_recovered_vehicle_lands_where_it_is():
    """Given no safe zone, when the altitude is recovered, then LANDING straight away."""
    supervisor = Supervisor(VEHICLE)
    t = enter_emergency(supervisor)
    hover = State((0.1, -0.1, 2.0), (0.0, 0.0, 0.0))
    while supervisor.mode == MODE_EMERGENCY:
        decision = supervisor.update(t, FAULT, hover)
        t += 0.01
    assert decision.mode == MODE_LANDING and 'no safe zone' in decision.reason
    assert decision.reference.position[:2] == (0.1, -0.1)


def test_on_the_ground_no_compensation_and_no_fault_check():
    """Given the vehicle resting on the ground (z = 0) with a spurious LoE estimate of 0.9,
    then the mode stays SAFE with compensation not allowed; once airborne it is allowed."""
    supervisor = Supervisor(VEHICLE)
    ground = State((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for k in range(100):
        decision = supervisor.update(k * 0.01, Estimate((0.9, 0.0, 0.0, 0.0)), ground)
        assert decision.mode == MODE_SAFE and not decision.compensation_enabled
    airborne = supervisor.update(1.0, HEALTHY, State((0.0, 0.0, 0.5), (0.0, 0.0, 0.3)))
    assert airborne.mode == MODE_SAFE and airborne.compensation_enabled

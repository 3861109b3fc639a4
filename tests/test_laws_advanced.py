"""The advanced laws of chapters 3-4: HSC (3.39)-(3.76), quaternion backstepping (3.80)-(3.99),
finite time (3.101)-(3.122) and IBVS (4.29), with the ERRATA fixes.

Unit tests per law (hover equilibrium, correcting signs, bounds for any state), the claims of
ERRATA shown on the printed equations, and closed loops on the real plant (Quadrotor with
MotorAllocator 'clip', 500 Hz control, two 1 kHz physics steps per control step).
"""
import dataclasses
import math
import random

import numpy as np
import pytest

from qt_common.camera import DownwardCamera, ImageTrack
from qt_common.conventions import GRAVITY, euler_from_quaternion, euler_rates
from qt_common.conventions import quaternion_from_euler
from qt_common.conventions import quaternion_multiply, rotation_matrix
from qt_common.vehicle import load_vehicle
from qt_control.allocation import MotorAllocator
from qt_control.finite_time import FiniteTimeGains, FiniteTimeSlidingMode, FiniteTimeTrajectory
from qt_control.finite_time import chi_3_115, quintic_mu, switching
from qt_control.hyperbolic import HyperbolicGains, HyperbolicSaturation
from qt_control.hyperbolic import angles_from_thrust_vector, torque_for_euler_acceleration
from qt_control.ibvs import ImageBasedVisualServoing, ImageServoGains
from qt_control.law import Reference, hover_reference
from qt_control.laws import LAWS as REGISTRY
from qt_control.quaternion_backstepping import QuaternionBackstepping
from qt_control.quaternion_backstepping import QuaternionBacksteppingGains, attitude_error
from qt_control.quaternion_backstepping import desired_quaternion_2_60
from qt_control.quaternion_backstepping import printed_desired_quaternion_3_83
from qt_control.quaternion_backstepping import printed_torque_3_99, tilt_quaternion_2_59
from qt_control.quaternion_backstepping import torque_3_97
from qt_planner.paths import Circle
from qt_sim.camera import CameraModel, R_BODY_OPTICAL
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds
from plant_loop import RATE, hold, state_at, state_of
from test_law_presets import preset_gains

VEHICLE = load_vehicle('ardrone2')
CAMERA = CameraModel()
AGV_TOP = 0.10      # [m] height of the tracked chessboard (qt_sim.camera top_height)
LAWS = ('hyperbolic', 'quaternion_backstepping', 'finite_time', 'ibvs')


def make_ibvs(gains=ImageServoGains()):
    camera = DownwardCamera((CAMERA.fx, CAMERA.fy), (CAMERA.cx, CAMERA.cy), R_BODY_OPTICAL,
                            CAMERA.offset_body, AGV_TOP)
    return ImageBasedVisualServoing(VEHICLE, camera, gains)


def make_law(name):
    return {'hyperbolic': lambda: HyperbolicSaturation(VEHICLE),
            'quaternion_backstepping': lambda: QuaternionBackstepping(VEHICLE),
            'finite_time': lambda: FiniteTimeSlidingMode(VEHICLE),
            'ibvs': make_ibvs}[name]()


def track_of(state, target, previous=None, dt=1.0 / RATE):
    """The ImageTrack the plant's camera gives of ``target`` (world point) from ``state``.

    Rates by backward difference with ``previous`` (an ImageTrack), 0 without one.
    """
    pixels, front = CAMERA.project(np.array([target]), state.position, state.quaternion)
    u, v = pixels[0]
    inside = bool(front[0]) and -0.5 <= u <= CAMERA.width - 0.5 and -0.5 <= v <= CAMERA.height - 0.5
    if previous is not None and inside and previous.detected:
        du, dv = (u - previous.u) / dt, (v - previous.v) / dt
    else:
        du = dv = 0.0
    return ImageTrack(state.stamp, inside, float(u), float(v), du, dv)


def fly(law, reference_at, duration, position=(0.0, 0.0, 0.0), yaw=0.0, airborne=False,
        target=None, vehicle=VEHICLE, record=None):
    """Fly ``law`` on the plant for ``duration`` [s]; returns (sim, positions (N, 3)).

    500 Hz control, two 1 kHz RK4 steps per control step, 'clip' allocation. ``airborne``
    starts with the rotors at hover speed; ``target`` (a world point) feeds an IBVS law the
    camera's track of it. ``record(law, state, reference, output)`` is called every step.
    """
    sim = Quadrotor(vehicle, position=position, yaw=yaw)
    if airborne:
        sim.set_state(rotor_speeds=commanded_rotor_speeds(vehicle, (vehicle.hover_command,) * 4))
    allocator = MotorAllocator(vehicle)
    dt = 1.0 / RATE
    positions, track = [], None
    for k in range(int(round(duration * RATE))):
        state = state_of(sim, k * dt)
        reference = reference_at(k * dt)
        if target is not None:
            track = track_of(state, target, track)
            law.set_track(track)
        output = law.update(state, reference)
        if record is not None:
            record(law, state, reference, output)
        hold(sim, allocator.allocate((output.thrust, *output.torque), 'clip').command)
        positions.append(state.position)
        if sim.crashed:
            break
    return sim, np.array(positions)


def tilt_of(q):
    """Angle [rad] between body z and world z of the (w, x, y, z) quaternion ``q``."""
    return math.acos(max(-1.0, min(1.0, rotation_matrix(q)[2][2])))


# ---------------------------------------------------------------- every law: equilibrium, signs
@pytest.mark.parametrize('name', LAWS)
@pytest.mark.parametrize('yaw', [0.0, 0.7])
def test_zero_error_gives_hover_thrust_and_zero_torque(name, yaw):
    """Given the vehicle level and still on its set-point (IBVS: the target at the principal
    point) at heading ``yaw``, when the law runs, then u1 = m g, tau = 0 and q_d is the hover
    attitude at that heading."""
    law = make_law(name)
    state = state_at((0.3, -0.2, 1.5), angles=(0.0, 0.0, yaw))
    if name == 'ibvs':
        law.set_track(ImageTrack(0, True, CAMERA.cx, CAMERA.cy, 0.0, 0.0))
    output = law.update(state, hover_reference((0.3, -0.2, 1.5), yaw))
    assert output.thrust == pytest.approx(VEHICLE.mass * GRAVITY, rel=1e-9)
    assert output.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert output.desired_quaternion == pytest.approx(quaternion_from_euler(0.0, 0.0, yaw),
                                                      abs=1e-4)


def correcting_output(name, offset):
    """(thrust - m g, tau_x, tau_y) of law ``name`` for a small position error ``offset`` [m].

    finite_time: the target is ``-offset`` away and the generator has run 0.2 s with the
    vehicle still (x_c starts at the vehicle, so the first step has no error). IBVS: the target
    is seen ``-offset`` away horizontally; the altitude error acts directly.
    """
    law = make_law(name)
    home = np.array((0.0, 0.0, 1.5))
    position = tuple(home + offset)
    if name == 'finite_time':
        for k in range(100):
            output = law.update(state_at(position, stamp=k * 2_000_000), hover_reference(home))
    elif name == 'ibvs':
        state = state_at(position)
        law.set_track(track_of(state, (home[0], home[1], AGV_TOP)))
        output = law.update(state, hover_reference(home))
    else:
        output = law.update(state_at(position), hover_reference(home))
    return output.thrust - VEHICLE.mass * GRAVITY, output.torque[0], output.torque[1]


@pytest.mark.parametrize('name', LAWS)
@pytest.mark.parametrize('offset, axis, sign', [
    ((0.1, 0.0, 0.0), 2, -1),   # ahead of the set-point: pitch nose up (x'' = +g theta)
    ((-0.1, 0.0, 0.0), 2, +1),
    ((0.0, 0.1, 0.0), 1, +1),   # left of it: roll right (y'' = -g phi)
    ((0.0, -0.1, 0.0), 1, -1),
    ((0.0, 0.0, -0.1), 0, +1),  # below it: more thrust than hover
    ((0.0, 0.0, 0.1), 0, -1),
])
def test_a_small_error_gives_a_correcting_output(name, offset, axis, sign):
    """Given a 10 cm error on one axis, the output pushes back toward the set-point, and the
    other horizontal torque stays (almost) zero."""
    values = correcting_output(name, np.array(offset))
    assert np.sign(values[axis]) == sign
    assert abs(values[axis]) > 1e-4
    if axis:
        assert abs(values[3 - axis]) < 0.05 * abs(values[axis])


# ---------------------------------------------------------------- HSC: bounds and rates
def random_state_and_reference(rng):
    """A state and reference anywhere: far, fast, tilted, spinning, with large accelerations."""
    def vec(scale):
        return tuple(rng.uniform(-scale, scale) for _ in range(3))
    angles = (rng.uniform(-1.4, 1.4), rng.uniform(-1.4, 1.4), rng.uniform(-math.pi, math.pi))
    state = state_at(vec(100.0), vec(30.0), angles, vec(10.0), stamp=rng.randrange(10**10))
    reference = Reference(vec(100.0), vec(30.0), vec(50.0), rng.uniform(-10, 10),
                          rng.uniform(-3, 3))
    return state, reference


def test_hsc_never_exceeds_its_design_bounds_for_any_state():
    """Given 3000 seeded random states and references (errors to 200 m, speeds to 60 m/s,
    reference accelerations to 50 m/s^2, any attitude and heading), HSC's theta_d, phi_d and
    u1 stay within theta_bar_d, phi_bar_d (10 deg) and u1_max, and the bounds of (3.63)/(3.72)
    are nearly reached (they are tight, not just safe)."""
    rng = random.Random(3)
    gains = HyperbolicGains()
    law = HyperbolicSaturation(VEHICLE, gains)
    worst_pitch = worst_roll = worst_thrust = 0.0
    for _ in range(3000):
        output = law.update(*random_state_and_reference(rng))
        worst_pitch = max(worst_pitch, abs(law.desired.pitch))
        worst_roll = max(worst_roll, abs(law.desired.roll))
        worst_thrust = max(worst_thrust, output.thrust)
        roll, pitch, _ = euler_from_quaternion(output.desired_quaternion)
        assert abs(pitch) <= gains.max_pitch and abs(roll) <= gains.max_roll
        assert output.thrust >= VEHICLE.mass * (GRAVITY - 2.0 - 0.3) - 1e-9
    assert worst_pitch <= gains.pitch_bound() + 1e-12 and gains.pitch_bound() <= gains.max_pitch
    assert worst_roll <= gains.roll_bound() + 1e-12 and gains.roll_bound() <= gains.max_roll
    assert worst_thrust <= law.max_thrust
    assert worst_pitch > 0.9 * gains.pitch_bound() and worst_roll > 0.9 * gains.roll_bound()


@pytest.mark.parametrize('change, equation', [
    (dict(sigma1=(0.5, 0.5, 5.0), sigma2=(0.5, 0.5, 5.0), k1=(5.0, 5.0, 10.0)), r'\(3\.61\)'),
    (dict(max_pitch=math.radians(5.0)), r'\(3\.63\)/\(3\.72\): tan\(max_pitch\)'),
    (dict(max_roll=math.radians(5.0)), r'\(3\.63\)/\(3\.72\): tan\(max_roll\)'),
    (dict(sigma1=(4.0, 4.0, 1.0), sigma2=(4.0, 4.0, 1.0), k2=(1.0, 1.0, 1.0), max_pitch=1.2,
          max_roll=1.2), r'\(3\.62\)'),
    (dict(attitude_k1=(80.0, 60.0, 9.0)), r'\(3\.77\)'),
    (dict(k1=(1.0, 5.0, 2.0), sigma2=(1.0, 0.5, 1.0)), r'\(3\.57\)'),
])
def test_hsc_gains_that_break_a_bound_condition_are_refused(change, equation):
    """Given gains violating one corrected condition of (3.57)-(3.77), loading them raises a
    ValueError naming that equation."""
    gains = dataclasses.replace(HyperbolicGains(), **change)
    with pytest.raises(ValueError, match=equation):
        HyperbolicSaturation(VEHICLE, gains)


def test_desired_angle_rates_and_accelerations_are_the_derivatives_of_the_angles():
    """Given U(t) along a smooth random curve, angles_from_thrust_vector's rates and
    accelerations ((3.76) corrected: phi_d' negated) match central differences of theta_d and
    phi_d (3.42)/(3.43)."""
    rng = random.Random(5)
    for _ in range(50):
        a = [[rng.uniform(-2, 2) for _ in range(3)] for _ in range(3)]
        def u_at(t):
            return [a[i][0] + a[i][1] * math.sin(t) + a[i][2] * t * t + (8.0 if i == 2 else 0.0)
                    for i in range(3)]
        def du_at(t):
            return [a[i][1] * math.cos(t) + 2 * a[i][2] * t for i in range(3)]
        def ddu_at(t):
            return [-a[i][1] * math.sin(t) + 2 * a[i][2] for i in range(3)]
        t, h = rng.uniform(-1, 1), 1e-4
        (_, dth, ath), (_, dph, aph) = angles_from_thrust_vector(u_at(t), du_at(t), ddu_at(t))
        plus = angles_from_thrust_vector(u_at(t + h), du_at(t + h), ddu_at(t + h))
        minus = angles_from_thrust_vector(u_at(t - h), du_at(t - h), ddu_at(t - h))
        assert dth == pytest.approx((plus[0][0] - minus[0][0]) / (2 * h), abs=1e-6)
        assert dph == pytest.approx((plus[1][0] - minus[1][0]) / (2 * h), abs=1e-6)
        assert ath == pytest.approx((plus[0][1] - minus[0][1]) / (2 * h), abs=1e-5)
        assert aph == pytest.approx((plus[1][1] - minus[1][1]) / (2 * h), abs=1e-5)


def test_hsc_model_based_angle_rates_match_the_flown_angles():
    """Given HSC flying a drag-free plant from a (0.6, -0.8, -0.2) m error while the reference
    heading turns at 0.2 rad/s, the law's theta_d', phi_d' (from U' with p2' from the model)
    match the finite differences of its theta_d, phi_d within 2 % of their peak, while the
    printed (3.76) phi_d' (not negated) is off by twice the peak."""
    vehicle = dataclasses.replace(VEHICLE, linear_drag=(0.0, 0.0, 0.0))
    law = HyperbolicSaturation(vehicle)
    desired = []
    fly(law, lambda t: Reference((0.0, 0.0, 1.0), (0, 0, 0), (0, 0, 0), 0.3 + 0.2 * t, 0.2), 2.0,
        position=(0.6, -0.8, 1.2), airborne=True, vehicle=vehicle,
        record=lambda law, *_: desired.append(law.desired))
    d = np.array([(x.pitch, x.roll, x.pitch_rate, x.roll_rate) for x in desired])[100:]
    pitch_rate, roll_rate = np.gradient(d[:, 0], 1 / RATE), np.gradient(d[:, 1], 1 / RATE)
    inner = slice(2, -2)
    for analytic, numeric in ((d[:, 2], pitch_rate), (d[:, 3], roll_rate)):
        peak = np.abs(numeric[inner]).max()
        assert peak > 0.02
        assert np.abs(analytic - numeric)[inner].max() < 0.02 * peak
    assert np.abs(-d[:, 3] - roll_rate)[inner].max() > 1.9 * np.abs(roll_rate[inner]).max()


def test_torque_for_euler_acceleration_gives_that_acceleration():
    """Given random attitudes, rates and wanted ZYX angle accelerations, the torque of
    torque_for_euler_acceleration makes the rigid body J Omega' = tau - Omega x J Omega
    produce exactly those angle accelerations."""
    rng = random.Random(11)
    j = VEHICLE.inertia
    for _ in range(200):
        angles = (rng.uniform(-1, 1), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3))
        rates = tuple(rng.uniform(-3, 3) for _ in range(3))
        wanted = tuple(rng.uniform(-50, 50) for _ in range(3))
        eta_rates = euler_rates(angles, rates)
        tau = torque_for_euler_acceleration(angles, eta_rates, rates, wanted, j)
        jw = [j[i] * rates[i] for i in range(3)]
        gyro = np.cross(rates, jw)
        omega_dot = [(tau[i] - gyro[i]) / j[i] for i in range(3)]
        h = 1e-6
        q = quaternion_from_euler(*angles)
        q_next = np.add(q, 0.5 * h * np.array(quaternion_multiply(q, (0.0, *rates))))
        q_next = tuple(q_next / np.linalg.norm(q_next))
        rates_next = tuple(w + h * a for w, a in zip(rates, omega_dot))
        numeric = (np.array(euler_rates(euler_from_quaternion(q_next), rates_next))
                   - np.array(eta_rates)) / h
        assert numeric == pytest.approx(wanted, abs=1e-3 * (1 + np.abs(wanted).max()))


def test_hsc_pitch_stays_inside_its_design_bound_in_the_setpoint_sequence():
    """Given the section 3.1.5 experiment (start x = -2 m, z = 1 m, set-points x = 2, 4, 5 m
    at 0, 14 and 20 s), when HSC flies it on the plant, then the vehicle's pitch and theta_d
    stay inside theta_bar_d = 10 deg, z stays within 2 cm, and x ends within 5 cm of 5 m."""
    law = HyperbolicSaturation(VEHICLE)
    pitch, pitch_d = [], []

    def record(law, state, reference, output):
        pitch.append(euler_from_quaternion(state.quaternion)[1])
        pitch_d.append(law.desired.pitch)

    def setpoints(t):
        return hover_reference((2.0 if t < 14 else (4.0 if t < 20 else 5.0), 0.0, 1.0))

    sim, positions = fly(law, setpoints, 27.0, position=(-2.0, 0.0, 1.0), airborne=True,
                         record=record)
    assert not sim.crashed
    bound = law.gains.max_pitch
    assert np.abs(pitch).max() < bound and np.abs(pitch_d).max() <= law.gains.pitch_bound()
    assert np.abs(pitch).max() > math.radians(1.0)  # it did tilt to move
    assert np.abs(positions[:, 2] - 1.0).max() < 0.02
    assert abs(positions[-1, 0] - 5.0) < 0.05


# ---------------------------------------------------------------- quaternion backstepping
def test_tilt_quaternion_is_unit_and_turns_body_z_onto_mu():
    """Given 2000 seeded random directions mu with mu_z > 0, q_t of (2.59) corrected is unit,
    has q_t0 >= 0 and no yaw component, and rotates e3 onto mu (v_W = q v_B q*); q_d = q_t q_z
    keeps body z on mu and puts the heading of body x at psi_d."""
    rng = random.Random(7)
    for _ in range(2000):
        mu = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.05, 1)])
        mu /= np.linalg.norm(mu)
        q_t = tilt_quaternion_2_59(mu)
        assert np.linalg.norm(q_t) == pytest.approx(1.0, abs=1e-12)
        assert q_t[0] >= 0 and q_t[3] == 0.0
        assert np.array(rotation_matrix(q_t))[:, 2] == pytest.approx(mu, abs=1e-12)
        yaw = rng.uniform(-math.pi, math.pi)
        q_d = desired_quaternion_2_60(mu, yaw)
        q_z = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        assert np.abs(q_d).max() <= 1.0 and q_d[0] >= 0
        assert np.abs(np.array(q_d) - quaternion_multiply(q_t, q_z)).max() < 1e-12 or \
            np.abs(np.array(q_d) + quaternion_multiply(q_t, q_z)).max() < 1e-12
        assert np.array(rotation_matrix(q_d))[:, 2] == pytest.approx(mu, abs=1e-12)


def test_printed_3_83_is_not_unit_doubles_the_tilt_and_tilts_the_wrong_way():
    """Given mu tilted 28.6 deg toward +x, the printed (3.83) has |q|^2 = 1.154, asks (once
    normalized) for 51 deg, and turns body z away from mu (toward -x); the corrected q_t asks
    for 28.6 deg toward +x."""
    angle = math.radians(28.6)
    mu = (math.sin(angle), 0.0, math.cos(angle))
    printed = np.array(printed_desired_quaternion_3_83(mu))
    assert printed @ printed == pytest.approx(1.154, abs=1e-3)
    normalized = tuple(printed / np.linalg.norm(printed))
    assert math.degrees(tilt_of(normalized)) == pytest.approx(51.2, abs=0.1)
    assert rotation_matrix(normalized)[0][2] < -0.7     # body z leans toward -x
    corrected = tilt_quaternion_2_59(mu)
    assert math.degrees(tilt_of(corrected)) == pytest.approx(28.6, abs=1e-9)
    assert rotation_matrix(corrected)[0][2] == pytest.approx(mu[0], abs=1e-12)


def attitude_response(torque, q_d, duration, dt=2e-4):
    """Final attitude error [deg] of the rigid body (no motors) under ``torque(q, q_e, Omega)``
    from rest at q = 1, or None if it tips over (error > 170 deg)."""
    jx, jy, jz = VEHICLE.inertia
    q, (p, r_, s_) = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for _ in range(int(duration / dt)):
        tx, ty, tz = torque(q, attitude_error(q_d, q), (p, r_, s_))
        p, r_, s_ = (p + dt * (tx + (jy - jz) * r_ * s_) / jx,
                     r_ + dt * (ty + (jz - jx) * s_ * p) / jy,
                     s_ + dt * (tz + (jx - jy) * p * r_) / jz)
        dq = quaternion_multiply(q, (0.0, p, r_, s_))
        q = tuple(a + 0.5 * dt * b for a, b in zip(q, dq))
        n = math.sqrt(sum(c * c for c in q))
        q = tuple(c / n for c in q)
        error = 2 * math.degrees(math.acos(min(1.0, abs(attitude_error(q_d, q)[0]))))
        if not error < 170:
            return None
    return error


def test_printed_3_99_is_unstable_with_table_3_5_gains_and_leaves_the_error_otherwise():
    """Given a 20 deg roll step on the rigid body: the printed (3.99) with Table 3.5's gains
    (K1 = 30, 30, 10, K2 = 0.2) tips over within 2 s; with K1 K2 < 1 (K1 = 2) it settles with
    19.7 deg of error (it regulates q, not q_e, toward 1); the corrected (3.97) with the same
    Table 3.5 gains, and with our defaults, removes the error."""
    j = VEHICLE.inertia
    q_d = quaternion_from_euler(math.radians(20), 0.0, 0.0)
    k1, k2 = (30.0, 30.0, 10.0), (0.2, 0.2, 0.2)
    assert attitude_response(lambda q, e, w: printed_torque_3_99(q, e, w, j, k1, k2),
                             q_d, 2.0) is None
    residual = attitude_response(
        lambda q, e, w: printed_torque_3_99(q, e, w, j, (2.0,) * 3, k2), q_d, 4.0)
    assert residual == pytest.approx(19.7, abs=0.1)
    assert attitude_response(lambda q, e, w: torque_3_97(e, w, j, k1, k2), q_d, 2.0) < 0.01
    defaults = QuaternionBacksteppingGains()
    assert attitude_response(lambda q, e, w: torque_3_97(e, w, j, defaults.k1, defaults.k2),
                             q_d, 1.0) < 0.01


def test_torque_3_97_does_not_depend_on_the_sign_of_q_d():
    """Given random q, q_d and rates, (3.97) gives the same torque for q_d and -q_d (so the
    hemisphere choice of the published q_d cannot kick the vehicle)."""
    rng = random.Random(13)
    gains = QuaternionBacksteppingGains()
    for _ in range(500):
        q = tuple(np.array([rng.gauss(0, 1) for _ in range(4)]) / 1.0)
        q = tuple(np.array(q) / np.linalg.norm(q))
        q_d = np.array([rng.gauss(0, 1) for _ in range(4)])
        q_d = tuple(q_d / np.linalg.norm(q_d))
        w = tuple(rng.uniform(-5, 5) for _ in range(3))
        a = torque_3_97(attitude_error(q_d, q), w, VEHICLE.inertia, gains.k1, gains.k2)
        b = torque_3_97(attitude_error(tuple(-c for c in q_d), q), w, VEHICLE.inertia,
                        gains.k1, gains.k2)
        assert a == pytest.approx(b, abs=1e-12)


def test_quaternion_thrust_is_m_u_dot_body_z_not_printed_3_81():
    """Given the vehicle on its set-point but rolled 20 deg, u1 = m U . (R e3) = m g cos 20 deg
    (ERRATA (3.81)); the printed u1 = |U|/m would be g/m = 23 N, 5.7 times the weight."""
    output = QuaternionBackstepping(VEHICLE).update(
        state_at((0.0, 0.0, 1.0), angles=(math.radians(20), 0.0, 0.0)),
        hover_reference((0.0, 0.0, 1.0)))
    assert output.thrust == pytest.approx(VEHICLE.mass * GRAVITY * math.cos(math.radians(20)))
    assert GRAVITY / VEHICLE.mass > 5.5 * VEHICLE.mass * GRAVITY


def test_quaternion_law_desired_attitude_is_unit_and_bounded_for_any_state():
    """Given 3000 seeded random states and references, q_d is unit, its tilt is within the
    40 deg safety limit, u1 >= 0, and consecutive calls never flip the hemisphere."""
    rng = random.Random(17)
    law = QuaternionBackstepping(VEHICLE)
    previous = None
    for _ in range(3000):
        output = law.update(*random_state_and_reference(rng))
        q_d = np.array(output.desired_quaternion)
        assert q_d @ q_d == pytest.approx(1.0, abs=1e-12)
        assert tilt_of(tuple(q_d)) <= law.gains.max_tilt + 1e-9
        assert output.thrust >= 0.0
        if previous is not None:
            assert q_d @ previous >= 0.0
        previous = q_d


def circle_reference(t, radius=1.0, height=1.2):
    """Circle of (3.2.1), omega = 1 rad/s, psi_d along the path (atan2 of the velocity),
    wrapped to (-pi, pi]."""
    c, s = math.cos(t), math.sin(t)
    return Reference((radius * c, radius * s, height), (-radius * s, radius * c, 0.0),
                     (-radius * c, -radius * s, 0.0), math.atan2(c, -s), 1.0)


def test_quaternion_law_tracks_the_circle_with_a_continuous_desired_quaternion():
    """Given the section 3.2.1 circle (radius 1 m, z = 1.2 m, 1 rad/s, psi_d along the path)
    for 1.6 laps, when the quaternion law flies it: no crash, xy RMSE after the first lap under
    0.15 m (per axis and as a distance), and q_d unit with no step larger than 0.005 between
    consecutive control steps although psi_d wraps at +-pi twice; without the continuity rule
    (q_d0 >= 0 every step) q_d jumps by 2 at those wraps."""
    law = QuaternionBackstepping(VEHICLE)
    desired, yaw_d, mu = [], [], []

    def record(law, state, reference, output):
        desired.append(output.desired_quaternion)
        yaw_d.append(reference.yaw)
        mu.append(np.array(rotation_matrix(output.desired_quaternion))[:, 2])

    duration = 1.6 * 2 * math.pi
    sim, positions = fly(law, circle_reference, duration, position=(1.0, 0.0, 1.2),
                         yaw=math.pi / 2, airborne=True, record=record)
    assert not sim.crashed
    t = np.arange(len(positions)) / RATE
    after = t >= 2 * math.pi
    wanted = np.array([circle_reference(x).position for x in t[after]])
    error = positions[after] - wanted
    rmse = np.sqrt(np.mean(error[:, :2] ** 2, axis=0))
    assert rmse.max() < 0.15 and np.sqrt(np.mean(np.sum(error[:, :2] ** 2, axis=1))) < 0.15
    desired = np.array(desired)
    assert np.abs(np.linalg.norm(desired, axis=1) - 1.0).max() < 1e-12
    assert np.abs(np.diff(desired, axis=0)).max() < 0.005
    assert np.sum(np.abs(np.diff(yaw_d)) > math.pi) >= 2        # psi_d wrapped
    memoryless = np.array([desired_quaternion_2_60(m, y) for m, y in zip(mu, yaw_d)])
    assert np.abs(np.diff(memoryless, axis=0)).max() > 1.9


def test_with_its_rate_fed_forward_the_quaternion_law_leaves_only_the_gyroscopic_torque():
    """Given the vehicle exactly at q_d and turning at q_d's own rate Omega_d, (3.97) with the
    rate feed-forward (beyond the thesis) gives the gyroscopic term alone, while the thesis's
    regulator (Omega_d = 0) brakes the rate with -(J K1 / 2 + K2) Omega."""
    gains = QuaternionBacksteppingGains()
    rates = (0.3, -0.2, 1.0)
    identity = (1.0, 0.0, 0.0, 0.0)
    jx, jy, jz = VEHICLE.inertia
    p, q, r = rates
    gyro = ((jz - jy) * q * r, (jx - jz) * r * p, (jy - jx) * p * q)
    tracked = torque_3_97(identity, rates, VEHICLE.inertia, gains.k1, gains.k2, rates)
    assert tracked == pytest.approx(gyro, abs=1e-15)
    regulated = torque_3_97(identity, rates, VEHICLE.inertia, gains.k1, gains.k2)
    assert regulated == pytest.approx(tuple(
        g - (j * k1 / 2 + k2) * w
        for g, j, k1, k2, w in zip(gyro, VEHICLE.inertia, gains.k1, gains.k2, rates)))


def test_the_quaternion_laws_attitude_follows_the_vehicles_inertia():
    """Given the same preset on the AR.Drone and on a vehicle with other inertias, and the same
    attitude error and rates, each torque is in the ratio of the inertias: the same angular
    acceleration, so the attitude loop keeps its poles on any vehicle (gains from the vehicle);
    on the AR.Drone the torque is (3.97) with Table 3.5's adapted gains, unscaled."""
    other = dataclasses.replace(VEHICLE, inertia=(3.65e-3, 3.68e-3, 7.03e-3))
    state = state_at(angles=(0.05, -0.03, 0.2), rates=(0.4, -0.1, 0.3))
    reference = hover_reference((0.0, 0.0, 1.0))
    base = QuaternionBackstepping(VEHICLE).update(state, reference)
    scaled = QuaternionBackstepping(other).update(state, reference)
    gains = QuaternionBacksteppingGains()
    unscaled = torque_3_97(attitude_error(base.desired_quaternion, state.quaternion),
                           state.angular_velocity, VEHICLE.inertia, gains.k1, gains.k2)
    assert base.torque == unscaled
    p, q, r = state.angular_velocity
    for axis, (j1, j2) in enumerate(zip(VEHICLE.inertia, other.inertia)):
        # without the gyroscopic terms, which the law cancels on each vehicle with its own J
        gyro1 = ((VEHICLE.inertia[2] - VEHICLE.inertia[1]) * q * r,
                 (VEHICLE.inertia[0] - VEHICLE.inertia[2]) * r * p,
                 (VEHICLE.inertia[1] - VEHICLE.inertia[0]) * p * q)[axis]
        gyro2 = ((other.inertia[2] - other.inertia[1]) * q * r,
                 (other.inertia[0] - other.inertia[2]) * r * p,
                 (other.inertia[1] - other.inertia[0]) * p * q)[axis]
        assert (scaled.torque[axis] - gyro2) / j2 == pytest.approx(
            (base.torque[axis] - gyro1) / j1, rel=1e-12)


def test_the_rate_feed_forward_makes_the_quaternion_law_track_a_circle_closer():
    """Given the drag-free plant on the 1 m circle at 1 m/s with a fixed heading, when the
    quaternion law flies it with the reference's jerk, then with rate_feed_forward its error is
    several times smaller than the thesis's regulator's (the attitude no longer lags the
    turning thrust direction)."""
    vehicle = dataclasses.replace(VEHICLE, linear_drag=(0.0, 0.0, 0.0))
    circle = Circle((0.0, 0.0, 1.0), 1.0, 1.0, yaw=0.0)
    rmse = {}
    for feed_forward in (False, True):
        law = QuaternionBackstepping(vehicle, dataclasses.replace(
            QuaternionBacksteppingGains(), rate_feed_forward=feed_forward))
        sim, positions = fly(law, lambda t: Reference(*circle.at(t)), 12.0,
                             position=circle.at(0.0).position, airborne=True, vehicle=vehicle)
        assert not sim.crashed
        t = np.arange(len(positions)) / RATE
        wanted = np.array([circle.at(x).position for x in t])
        error = np.linalg.norm(positions - wanted, axis=1)[t >= 5.0]
        rmse[feed_forward] = np.sqrt(np.mean(error ** 2))
    assert rmse[True] < rmse[False] / 3


# ---------------------------------------------------------------- finite time
def test_quintic_mu_matches_the_printed_coefficients_and_its_jerk_bound():
    """Given rho(0) = -4 m and t_bar = 5 s, mu of (3.101) starts at rho(0) with zero rate and
    acceleration (c1 = 3 c0/t_bar, c2 = 6 c0/t_bar^2 = (3 c1 t_bar - 3 c0)/t_bar^2), ends at
    zero with zero rate and acceleration, and sup |mu'''| = 60 |rho(0)| / t_bar^3; its printed
    derivatives agree with central differences."""
    rho0, t_bar = -4.0, 5.0
    assert quintic_mu(rho0, t_bar, 0.0)[:3] == pytest.approx((rho0, 0.0, 0.0), abs=1e-12)
    assert quintic_mu(rho0, t_bar, t_bar - 1e-9)[:3] == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    times = np.linspace(0, t_bar - 1e-9, 2001)
    jerks = [abs(quintic_mu(rho0, t_bar, t)[3]) for t in times]
    assert max(jerks) == pytest.approx(60 * abs(rho0) / t_bar ** 3, rel=1e-6)
    h = 1e-5
    for t in (0.7, 2.5, 4.1):
        values = [quintic_mu(rho0, t_bar, t + k * h) for k in (-1, 1)]
        for order in range(3):
            assert quintic_mu(rho0, t_bar, t)[order + 1] == pytest.approx(
                (values[1][order] - values[0][order]) / (2 * h), abs=1e-6)
    c0 = -rho0 / t_bar ** 3
    c1 = 3 * c0 / t_bar
    assert 6 * c0 / t_bar ** 2 == pytest.approx((3 * c1 * t_bar - 3 * c0) / t_bar ** 2)


def test_chi_matches_the_printed_derivatives_3_117_3_118():
    """Given c = 0.0002 and t* = 2.5 s, chi', chi'' of chi_3_115 equal the printed (3.117) and
    (3.118) on (0, t*), and chi is zero at and after t*."""
    c, ts = 0.0002, 2.5
    for t in np.linspace(0.05, 2.45, 25):
        a, e = math.pi * t / ts, math.exp(-math.sin(math.pi * t / ts) ** 3)
        d1 = -3 * math.pi * c / (2 * ts) * math.sin(a) * math.sin(2 * a) * e
        d2 = (9 * math.pi ** 2 * c / (4 * ts ** 2) * math.sin(a) ** 2 * math.sin(2 * a) ** 2 * e
              - 3 * math.pi ** 2 * c / (2 * ts ** 2)
              * (math.cos(a) * math.sin(2 * a) + 2 * math.cos(2 * a) * math.sin(a)) * e)
        chi = chi_3_115(t, c, ts)
        assert chi[1] == pytest.approx(d1, abs=1e-12) and chi[2] == pytest.approx(d2, abs=1e-12)
    assert chi_3_115(ts, c, ts) == (0.0, 0.0, 0.0) and chi_3_115(3.0, c, ts) == (0.0, 0.0, 0.0)


def test_sign_or_tanh_is_a_gains_option_of_the_sliding_law():
    """Given a 0.01 rad roll error alone (at rest on the set-point, phi_c = 0), the sliding term
    of (3.120) (its sign corrected) adds -alpha J_x sign(S' + |S|^(1/2) sign S) to tau_x with
    sign_smoothing = 0 and -alpha J_x tanh(. / 0.5) with the default; both push the roll back.
    S = 0.01 rad, S' = -phi_c' (the rolled thrust accelerates the model sideways)."""
    state = state_at((0.0, 0.0, 1.0), angles=(0.01, 0.0, 0.0))
    reference = hover_reference((0.0, 0.0, 1.0))

    def roll_torque(**change):
        law = FiniteTimeSlidingMode(VEHICLE, dataclasses.replace(FiniteTimeGains(), **change))
        output = law.update(state, reference)
        assert law.desired.roll == 0.0
        return output.torque[0], -law.desired.roll_rate + math.sqrt(0.01)

    for smoothing in (0.0, 0.5):
        with_alpha, surface = roll_torque(sign_smoothing=smoothing)
        without, _ = roll_torque(sign_smoothing=smoothing, attitude_alpha=(0.0, 0.0, 0.0))
        expected = -3.0 * VEHICLE.inertia[0] * switching(surface, smoothing)
        assert with_alpha - without == pytest.approx(expected, rel=1e-6)
        assert with_alpha - without < 0
    assert switching(0.1, 0.0) == 1.0 and switching(0.1, 0.5) == math.tanh(0.2)


def run_generator(distance, alpha, alpha_factor=2.0, smoothing=0.5, t_bar=5.0, duration=7.0):
    """Largest |x_c - mu - x_T| [m] over the run and |x_c - x_T| [m] after t_bar."""
    trajectory = FiniteTimeTrajectory((distance, 0.0), (0.0, 0.0), t_bar, alpha, alpha_factor,
                                      smoothing)
    deviation = final = 0.0
    for _ in range(int(duration * RATE)):
        trajectory.step(1.0 / RATE)
        x = trajectory.sample()[0][0]
        deviation = max(deviation, abs(x - quintic_mu(distance, t_bar, trajectory.time)[0]))
        if trajectory.time >= t_bar:
            final = max(final, abs(x))
    return deviation, final


@pytest.mark.parametrize('distance', [0.01, 1.0, 4.0, 10.0])
def test_trajectory_generator_converges_at_t_bar(distance):
    """Given a target 1 cm ... 10 m away and t_bar = 5 s, the generator (3.101)-(3.107) with
    the default alpha (max(10 m/s^3, 2 sup|mu'''|)) and tanh smoothing stays on the quintic mu
    within 1 mm + 0.05 % of the distance and sits on the target within 2 mm from t_bar on."""
    deviation, final = run_generator(distance, FiniteTimeGains().trajectory_alpha)
    assert deviation < 1e-3 + 5e-4 * distance and final < 2e-3


def test_alpha_just_above_sup_jerk_is_not_enough():
    """Given a 1 m move in 5 s, alpha = 2 sup|mu'''| (ERRATA's condition alpha > sup|mu'''|
    met twice over, no absolute floor) lets the generator leave the manifold and miss the
    target by more than 0.5 m after t_bar, with sign or tanh alike; alpha = 10 m/s^3 does not."""
    for smoothing in (0.0, 0.5):
        assert run_generator(1.0, 0.0, 2.0, smoothing)[1] > 0.5
    assert run_generator(1.0, 10.0, 2.0, 0.0)[1] < 1e-3


def test_finite_time_law_reaches_the_flying_target_by_t_bar_plus_one_second():
    """Given the section 3.3.3 simulation (vehicle hovering at (-3, -3, 1), target at (1, 1, 1),
    t_bar = 5 s), when the finite-time law flies it, then it is within 0.2 m of the target at
    t_bar + 1 s (and stays), z within 5 cm, and x_c is on the target from t_bar on."""
    law = FiniteTimeSlidingMode(VEHICLE)
    generated = []
    sim, positions = fly(law, lambda t: hover_reference((1.0, 1.0, 1.0)), 7.0,
                         position=(-3.0, -3.0, 1.0), airborne=True,
                         record=lambda law, *_: generated.append(law.trajectory.sample()[0]))
    assert not sim.crashed
    distance = np.linalg.norm(positions - (1.0, 1.0, 1.0), axis=1)
    assert distance[int(6.0 * RATE):].max() < 0.2
    assert np.abs(positions[:, 2] - 1.0).max() < 0.05
    assert np.abs(np.array(generated[int(5.0 * RATE) + 1:]) - (1.0, 1.0)).max() < 1e-3


def test_finite_time_restarts_the_trajectory_when_the_target_moves():
    """Given the law running toward (1, 0, 1), when the target jumps to (2, 0, 1), the
    generator restarts from its current x_c toward the new target; a 5 cm move does not."""
    law = FiniteTimeSlidingMode(VEHICLE)
    state = state_at((0.0, 0.0, 1.0))
    for k in range(50):
        law.update(state._replace(stamp=k * 2_000_000), hover_reference((1.0, 0.0, 1.0)))
    first = law.trajectory
    law.update(state._replace(stamp=50 * 2_000_000), hover_reference((1.05, 0.0, 1.0)))
    assert law.trajectory is first
    law.update(state._replace(stamp=51 * 2_000_000), hover_reference((2.0, 0.0, 1.0)))
    assert law.trajectory is not first and law.trajectory.target == (2.0, 0.0)
    assert law.trajectory.sample()[0][0] == pytest.approx(first.sample()[0][0])


# ---------------------------------------------------------------- IBVS
def test_image_error_is_the_vehicle_offset_from_the_target_even_tilted():
    """Given the plant's camera seeing a target point from random tilted, rotating poses, the
    corrected (4.29) error (pixels about the principal point, scaled, de-rotated) equals the
    true horizontal offset vehicle - target within 1 mm, and its rate the true relative
    velocity within 1 mm/s; the level form of ERRATA matches only at zero roll and pitch."""
    rng = random.Random(19)
    law = make_ibvs()
    level = make_ibvs(ImageServoGains(attitude_compensation=False))
    target = np.array((0.4, -0.3, AGV_TOP))
    dt = 1e-6
    for _ in range(200):
        angles = (rng.uniform(-0.25, 0.25), rng.uniform(-0.25, 0.25), rng.uniform(-3, 3))
        position = target + (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(1, 2))
        velocity = tuple(rng.uniform(-1, 1) for _ in range(3))
        rates = tuple(rng.uniform(-2, 2) for _ in range(3))
        state = state_at(position, velocity, angles, rates)
        q_next = np.add(state.quaternion,
                        0.5 * dt * np.array(quaternion_multiply(state.quaternion, (0.0, *rates))))
        later = state._replace(position=tuple(position + dt * np.array(velocity)),
                               quaternion=tuple(q_next / np.linalg.norm(q_next)))
        now, then = track_of(state, target), track_of(later, target)
        track = now._replace(u_rate=(then.u - now.u) / dt, v_rate=(then.v - now.v) / dt)
        (ex, ey), (dex, dey) = law.image_error_4_29(state, track)
        assert (ex, ey) == pytest.approx(tuple(position[:2] - target[:2]), abs=1e-3)
        assert (dex, dey) == pytest.approx(velocity[:2], abs=1e-3)
    flat = state_at((0.7, -0.1, 1.6), angles=(0.0, 0.0, 0.9))
    track = track_of(flat, target)
    assert level.image_error_4_29(flat, track)[0] == pytest.approx(
        law.image_error_4_29(flat, track)[0], abs=1e-9)


def test_ibvs_holds_its_position_when_the_target_is_not_detected():
    """Given no detection (or a track older than track_timeout), the law holds the position
    where it first ran: at that point it hovers (u1 = m g, tau = 0); pushed 10 cm ahead it
    pitches back; a fresh detection takes over again."""
    law = make_ibvs()
    reference = hover_reference((0.0, 0.0, 1.5))
    law.set_track(ImageTrack(0, False, CAMERA.cx, CAMERA.cy, 0.0, 0.0))
    output = law.update(state_at((0.5, 0.2, 1.5)), reference)
    assert output.thrust == pytest.approx(VEHICLE.mass * GRAVITY)
    assert output.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    output = law.update(state_at((0.6, 0.2, 1.5), stamp=2_000_000), reference)
    assert output.torque[1] < -1e-4 and law.hold == (0.5, 0.2)
    stale = ImageTrack(0, True, CAMERA.cx, CAMERA.cy, 0.0, 0.0)
    law.set_track(stale)
    law.update(state_at((0.6, 0.2, 1.5), stamp=600_000_000), reference)  # 0.6 s > 0.5 s old
    assert law.hold == (0.5, 0.2) and law.image_error is None
    law.set_track(stale._replace(stamp=600_000_000))
    output = law.update(state_at((0.6, 0.2, 1.5), stamp=600_000_000), reference)
    assert law.hold is None and output.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_ibvs_centres_the_target_and_the_level_form_loses_it():
    """Given the vehicle hovering at 1.5 m, 0.3 m and 0.2 m off a target on the AGV's top,
    with the plant's camera in the loop: the corrected IBVS (tilt-compensated) brings the
    vehicle over the target within 2 cm in 6 s without losing it; the level form of ERRATA's
    fix reads the vehicle's own rotation as target motion, loses the target within a second
    and does not get back over it."""
    target = (0.0, 0.0, AGV_TOP)
    seen = []
    sim, positions = fly(make_ibvs(), lambda t: hover_reference((0.0, 0.0, 1.5), 0.3), 6.0,
                         position=(0.3, -0.2, 1.5), yaw=0.3, airborne=True, target=target,
                         record=lambda law, *_: seen.append(law.track.detected))
    assert not sim.crashed and all(seen)
    assert np.linalg.norm(positions[-1, :2]) < 0.02 and abs(positions[-1, 2] - 1.5) < 0.02
    seen = []
    sim, positions = fly(make_ibvs(ImageServoGains(attitude_compensation=False)),
                         lambda t: hover_reference((0.0, 0.0, 1.5), 0.3), 3.0,
                         position=(0.3, -0.2, 1.5), yaw=0.3, airborne=True, target=target,
                         record=lambda law, *_: seen.append(law.track.detected))
    assert not all(seen[:int(RATE)])
    assert sim.crashed or np.linalg.norm(positions[-1, :2]) > 0.1


# ---------------------------------------------------------------- every law on the plant
EVERY_LAW = tuple(REGISTRY)  # every registered law, chapters 3-5
OFFSET_STARTS = {'airborne': (1.0, 0.0, 1.0), 'ground': (1.0, 0.0, 0.0)}  # [m] goal (0, 0, 1)
# [s] LB and NS settle within 5 cm of a 1 m offset in about 13 s (the plant's drag moves their
# slowest design poles to -0.25); every other law within 6 s.
OFFSET_DURATION = {'linear_backstepping': 20.0, 'nested_saturation': 20.0}


def preset_law(name):
    """Law ``name`` built from its preset in src/qt_control/config/controller.yaml (the gains
    the controller node runs; IBVS with the plant's camera)."""
    if name == 'ibvs':
        return make_ibvs(preset_gains('ibvs'))
    law_class, _ = REGISTRY[name]
    return law_class(VEHICLE, gains=preset_gains(name))


def ibvs_target_for(name):
    return (0.2, -0.1, AGV_TOP) if name == 'ibvs' else None


@pytest.mark.parametrize('name', EVERY_LAW)
def test_every_law_takes_off_and_holds_hover(name):
    """Given the vehicle resting on the ground and a hover set-point 1 m above (IBVS: 1.5 m,
    with the AGV 0.22 m off to the side, seen once airborne), when the law, built from its
    preset, flies 8 s, then it does not crash, overshoots less than 0.3 m and holds within
    5 cm of the set-point (IBVS: over the target)."""
    law = preset_law(name)
    height = 1.5 if name == 'ibvs' else 1.0
    sim, positions = fly(law, lambda t: hover_reference((0.0, 0.0, height)), 8.0,
                         target=ibvs_target_for(name))
    assert not sim.crashed, sim.crash_reason
    assert positions[:, 2].max() < height + 0.3
    goal = np.array((0.2, -0.1) if name == 'ibvs' else (0.0, 0.0))
    assert np.linalg.norm(positions[-1, :2] - goal) < 0.05
    assert abs(positions[-1, 2] - height) < 0.05


@pytest.mark.parametrize('name, start', [(name, 'airborne') for name in EVERY_LAW]
                         + [(name, 'ground') for name in EVERY_LAW if name != 'ibvs'])
def test_every_law_returns_from_a_1_m_offset(name, start):
    """Given the vehicle 1 m to the side of a hover set-point at (0, 0, 1) m, hovering at
    (1, 0, 1) or resting on the ground at (1, 0, 0) (IBVS: hovering 1 m above its altitude,
    the target in view), when the law, built from its preset, flies 8 s on the real plant
    (LB and NS: 20 s, see OFFSET_DURATION), then it does not crash and ends within 5 cm of
    the set-point (IBVS: over the target at 1.5 m)."""
    law = preset_law(name)
    if name == 'ibvs':
        position, goal = (0.3, -0.3, 2.5), (0.2, -0.1, 1.5)
        reference = hover_reference((0.0, 0.0, 1.5))
    else:
        position, goal = OFFSET_STARTS[start], (0.0, 0.0, 1.0)
        reference = hover_reference(goal)
    sim, positions = fly(law, lambda t: reference, OFFSET_DURATION.get(name, 8.0),
                         position=position, airborne=start == 'airborne',
                         target=ibvs_target_for(name))
    assert not sim.crashed, sim.crash_reason
    assert np.linalg.norm(positions[-1] - goal) < 0.05

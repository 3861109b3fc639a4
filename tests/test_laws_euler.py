"""The chapter 3 Euler-angle laws (classical (3.1), NLB, LB, NS): hover equilibrium, correcting
signs, bounds for every state, closed-loop stability, flights on the real plant, and the
instability of the laws as printed that justifies each sign fix."""
from collections import namedtuple
import math
import random

import numpy as np
import pytest

from qt_common.conventions import GRAVITY, quaternion_from_euler, rotation_matrix
from qt_common.state import VehicleState
from qt_common.vehicle import load_vehicle
from qt_control.allocation import MotorAllocator
from qt_control.backstepping import LinearBackstepping, LinearBacksteppingGains
from qt_control.backstepping import NonlinearBackstepping, NonlinearBacksteppingGains
from qt_control.backstepping import linear_backstepping_acceleration
from qt_control.backstepping import linear_backstepping_angle
from qt_control.backstepping import linear_backstepping_coefficients
from qt_control.backstepping import nonlinear_backstepping_acceleration
from qt_control.backstepping import nonlinear_backstepping_angle
from qt_control.backstepping import nonlinear_backstepping_coefficients
from qt_control.classical import CHAIN_SIGN_X, CHAIN_SIGN_Y, ClassicalAltitudeYaw, ClassicalGains
from qt_common.conventions import euler_rates
from qt_control.classical import chain_acceleration
from qt_control.law import Reference, hover_reference
from qt_control.nested_saturation import NestedSaturation, NestedSaturationGains
from qt_control.nested_saturation import nested_saturation_acceleration, nested_saturation_angle
from qt_control.nested_saturation import saturation
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds
from plant_loop import state_at

VEHICLE = load_vehicle('ardrone2')
LAWS = (LinearBackstepping, NonlinearBackstepping, NestedSaturation)
LAW_IDS = [law.name for law in LAWS]
CONTROL_RATE = 500.0  # [Hz]
PHYSICS_STEPS = 2     # physics steps per control step: 1 kHz
TABLE_3_1_NLB = (0.04, 0.035, 0.4, 0.1)
TABLE_3_1_LB = (1.0, 1.2, 0.8, 0.1)
TABLE_3_1_NS = (0.15, 0.22, 0.1, 0.3)


# ----------------------------------------------------------------------------- equilibrium
@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
@pytest.mark.parametrize('yaw', [0.0, 2.5])
def test_zero_error_gives_hover_thrust_and_zero_torque(law_class, yaw):
    """Given the vehicle level on its set-point at the reference heading, when the law runs,
    then u1 = m g, the torque is zero and the desired attitude is level at that heading."""
    output = law_class(VEHICLE).update(state_at((1.0, -2.0, 1.0), angles=(0.0, 0.0, yaw)),
                                       hover_reference((1.0, -2.0, 1.0), yaw))
    assert output.thrust == pytest.approx(VEHICLE.mass * GRAVITY, rel=1e-12)
    assert output.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)
    assert output.desired_quaternion == pytest.approx(quaternion_from_euler(0.0, 0.0, yaw),
                                                      abs=1e-12)


def test_classical_altitude_yaw_alone():
    """Given (3.1) alone, when the vehicle is 10 cm low and pitched 20 deg, then
    u1 = m (g + 0.1 k1) / cos(20 deg) and the roll and pitch torques are 0."""
    law = ClassicalAltitudeYaw(VEHICLE)
    k1, _ = ClassicalGains().z
    output = law.update(state_at((0.0, 0.0, 0.9), angles=(0.0, math.radians(20), 0.0)),
                        hover_reference((0.0, 0.0, 1.0)))
    assert output.thrust == pytest.approx(
        VEHICLE.mass * (GRAVITY + 0.1 * k1) / math.cos(math.radians(20)), rel=1e-12)
    assert output.torque[:2] == (0.0, 0.0)


# ----------------------------------------------------------------------------- signs
# (position offset [m], velocity offset [m/s], angles [rad], reference yaw [rad], output, sign)
CASES = [
    ((0.1, 0, 0), (0, 0, 0), (0, 0, 0), 0.0, 'tau_y', -1),   # ahead: nose up (x'' = +g theta)
    ((-0.1, 0, 0), (0, 0, 0), (0, 0, 0), 0.0, 'tau_y', +1),
    ((0, 0.1, 0), (0, 0, 0), (0, 0, 0), 0.0, 'tau_x', +1),   # left: roll right (y'' = -g phi)
    ((0, -0.1, 0), (0, 0, 0), (0, 0, 0), 0.0, 'tau_x', -1),
    ((0, 0, 0), (0.1, 0, 0), (0, 0, 0), 0.0, 'tau_y', -1),   # moving forward: brake
    ((0, 0, 0), (0, 0.1, 0), (0, 0, 0), 0.0, 'tau_x', +1),
    ((0, 0, -0.1), (0, 0, 0), (0, 0, 0), 0.0, 'thrust', +1),  # below: more thrust
    ((0, 0, 0.1), (0, 0, 0), (0, 0, 0), 0.0, 'thrust', -1),
    ((0, 0, 0), (0, 0, -0.1), (0, 0, 0), 0.0, 'thrust', +1),  # sinking: more thrust
    ((0, 0, 0), (0, 0, 0), (0.05, 0, 0), 0.0, 'tau_x', -1),  # rolled right of level: back
    ((0, 0, 0), (0, 0, 0), (0, 0.05, 0), 0.0, 'tau_y', -1),
    ((0, 0, 0), (0, 0, 0), (0, 0, 0.1), 0.0, 'tau_z', -1),   # yawed left of the heading
    # Heading frame: at yaw 90 deg, world +x is the vehicle's right: roll left (tau_x < 0).
    ((0.1, 0, 0), (0, 0, 0), (0, 0, math.pi / 2), math.pi / 2, 'tau_x', -1),
    ((0, 0.1, 0), (0, 0, 0), (0, 0, math.pi / 2), math.pi / 2, 'tau_y', -1),
]


@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
@pytest.mark.parametrize('offset, velocity, angles, yaw, output, sign', CASES)
def test_a_small_error_gives_a_correcting_output(law_class, offset, velocity, angles, yaw,
                                                 output, sign):
    """Given one small error (position, velocity, tilt or heading), when the law runs, then the
    output on that axis pushes back toward the set-point with the REP-103 chain signs."""
    law = law_class(VEHICLE)
    result = law.update(state_at(np.add((0.0, 0.0, 1.0), offset), velocity, angles),
                        hover_reference((0.0, 0.0, 1.0), yaw))
    value = {'thrust': result.thrust - VEHICLE.mass * GRAVITY, 'tau_x': result.torque[0],
             'tau_y': result.torque[1], 'tau_z': result.torque[2]}[output]
    assert np.sign(value) == sign
    assert abs(value) > 1e-6


@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
def test_desired_attitude_tilts_toward_the_set_point(law_class):
    """Given the vehicle 1 m behind and 1 m right of its set-point, when the law runs, then the
    desired attitude pitches nose down (theta_d > 0, x'' = +g theta) and rolls left
    (phi_d < 0, y'' = -g phi), by less than 45 degrees."""
    law = law_class(VEHICLE)
    result = law.update(state_at((-1.0, -1.0, 1.0)), hover_reference((0.0, 0.0, 1.0)))
    w, x, y, z = result.desired_quaternion
    assert w * w + x * x + y * y + z * z == pytest.approx(1.0)
    assert y > 0 and x < 0
    assert 2 * math.asin(abs(y)) < math.radians(45)


ANGLE_OF = {
    'linear_backstepping': (linear_backstepping_acceleration, linear_backstepping_angle,
                            linear_backstepping_coefficients(LinearBacksteppingGains().x)),
    'nonlinear_backstepping': (nonlinear_backstepping_acceleration, nonlinear_backstepping_angle,
                               nonlinear_backstepping_coefficients(NonlinearBacksteppingGains().x)),
    'nested_saturation': (nested_saturation_acceleration, nested_saturation_angle,
                          NestedSaturationGains().x),
}


@pytest.mark.parametrize('name', sorted(ANGLE_OF))
def test_reported_angle_is_where_the_law_is_at_rest(name):
    """Given random errors (seeded; for NS also random bounds), when the law's reported attitude
    set-point is applied with zero rate, then its angular acceleration is zero: the reported
    angle is the law's own."""
    acceleration, angle, gains = ANGLE_OF[name]
    rng = random.Random(3)
    for _ in range(4000):
        if name == 'nested_saturation' and rng.random() < 0.5:
            gains = random_bounds(rng)  # every saturation level in play
        sign = rng.choice((CHAIN_SIGN_X, CHAIN_SIGN_Y))
        e_p, e_v = rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 1), rng.uniform(-3, 3)
        a_ref = rng.uniform(-2, 2)
        a = angle(gains, sign, e_p, e_v, a_ref)
        assert acceleration(gains, sign, e_p, e_v, a_ref, a, 0.0) == pytest.approx(0.0, abs=1e-9)


# ----------------------------------------------------------------------------- bounds
def random_state(rng):
    """A seeded random state, one in four extreme (km away, 1 km/s, 1000 rad/s, upside down)."""
    extreme = rng.random() < 0.25
    scale = (1e4, 1e3, 1e3) if extreme else (10.0, 5.0, 10.0)
    q = np.array([rng.gauss(0, 1) for _ in range(4)])
    q /= np.linalg.norm(q)
    if rng.random() < 0.1:  # exactly at the gimbal lock, pitch +-90 deg
        q = quaternion_from_euler(rng.uniform(-3, 3), rng.choice((-1, 1)) * math.pi / 2, 0.3)
    return VehicleState(0, tuple(rng.uniform(-1, 1) * scale[0] for _ in range(3)),
                        tuple(rng.uniform(-1, 1) * scale[1] for _ in range(3)), tuple(q),
                        tuple(rng.uniform(-1, 1) * scale[2] for _ in range(3)))


def random_reference(rng):
    return Reference(tuple(rng.uniform(-10, 10) for _ in range(3)),
                     tuple(rng.uniform(-3, 3) for _ in range(3)),
                     tuple(rng.uniform(-3, 3) for _ in range(3)),
                     rng.uniform(-math.pi, math.pi), rng.uniform(-1, 1))


def random_bounds(rng):
    """Random (a, b, c, d) that satisfy a >= 2b >= 4c >= 8d."""
    d = 10 ** rng.uniform(-3, 1)
    c = d * (2 + rng.expovariate(1))
    b = c * (2 + rng.expovariate(1))
    return (b * (2 + rng.expovariate(1)), b, c, d)


def test_nested_saturation_torque_never_exceeds_its_bound():
    """Given 4000 seeded random states (a quarter extreme, some at the gimbal lock), references
    and valid bounds, when NS runs, then |tau_x| <= J_x a_roll and |tau_y| <= J_y a_pitch and
    every output is finite; the bound is reached for far-away states."""
    rng = random.Random(1)
    reached = 0
    for i in range(4000):
        gains = NestedSaturationGains() if i % 2 else NestedSaturationGains(
            x=random_bounds(rng), y=random_bounds(rng))
        law = NestedSaturation(VEHICLE, gains)
        output = law.update(random_state(rng), random_reference(rng))
        bound_x, bound_y = law.torque_bound
        assert bound_x == VEHICLE.inertia[0] * gains.y[0]
        assert abs(output.torque[0]) <= bound_x and abs(output.torque[1]) <= bound_y
        assert all(math.isfinite(v) for v in (output.thrust, *output.torque,
                                              *output.desired_quaternion))
        reached += abs(output.torque[1]) == bound_y
    assert reached > 1000


@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
def test_every_output_is_finite_for_any_state(law_class):
    """Given 2000 seeded random states incl. extreme ones and the gimbal lock, when the law runs,
    then it raises nothing, the outputs are finite, the desired quaternion is unit and (3.1)'s
    thrust stays within 2 m (g + r1) (tilt compensation stops at 60 deg)."""
    rng = random.Random(2)
    law = law_class(VEHICLE)
    k1, k2 = law.gains.z
    for _ in range(2000):
        state, reference = random_state(rng), random_reference(rng)
        output = law.update(state, reference)
        assert all(math.isfinite(v) for v in (output.thrust, *output.torque))
        assert sum(c * c for c in output.desired_quaternion) == pytest.approx(1.0)
        r1 = (reference.acceleration[2] - k1 * (state.position[2] - reference.position[2])
              - k2 * (state.velocity[2] - reference.velocity[2]))
        assert abs(output.thrust) <= 2 * VEHICLE.mass * abs(GRAVITY + r1) * (1 + 1e-12)


def test_saturation_is_the_unit_slope_clip():
    """sigma_M(u) = u inside [-M, M], +-M outside: the form (3.15)-(3.20) rely on."""
    assert [saturation(u, 0.5) for u in (-3.0, -0.5, 0.2, 0.5, 7.0)] == [-0.5, -0.5, 0.2, 0.5, 0.5]


# ----------------------------------------------------------------------------- gains
@pytest.mark.parametrize('gains, match', [
    (NestedSaturationGains(x=TABLE_3_1_NS), 'a >= 2b'),
    (NestedSaturationGains(y=(1.0, 0.5, 0.25, 0.2)), 'a >= 2b'),
    (NestedSaturationGains(x=(2.4, 1.2, 0.6, 0.0)), 'finite'),
    (NestedSaturationGains(x=(2.4, 1.2, 0.6)), 'four'),
    (NestedSaturationGains(z=(4.0, -1.0)), 'z'),
    (NonlinearBacksteppingGains(x=(0.04, 0.035, 0.4, -0.1)), 'x'),
    (NonlinearBacksteppingGains(y=(1.0, 1.0, 1.0, math.inf)), 'y'),
    (LinearBacksteppingGains(yaw=(9.0, math.nan)), 'yaw'),
    (LinearBacksteppingGains(x=(1.0, 1.2, 0.8)), 'x'),
    (ClassicalGains(z=(0.0, 3.2)), 'z'),
])
def test_invalid_gains_are_refused(gains, match):
    """Given gains that break a law's assumptions (Table 3.1's NS bounds among them), check()
    raises ValueError naming the gain."""
    with pytest.raises(ValueError, match=match):
        gains.check()


def test_defaults_pass_their_checks_and_nlb_coefficients_follow_3_12():
    """The default gains are valid; (3.12) of Table 3.1's NLB weights gives k_bar1 = k_bar4."""
    for gains in (NestedSaturationGains(), NonlinearBacksteppingGains(), LinearBacksteppingGains(),
                  ClassicalGains()):
        gains.check()
    k_bar = nonlinear_backstepping_coefficients(TABLE_3_1_NLB)
    assert k_bar == pytest.approx((11.2304, 14.4607, 10.8018, 11.2304), abs=1e-4)


# ----------------------------------------------------------------------------- the chain
def test_chain_signs_match_the_plant():
    """Given the real plant at roll 0.1 rad, pitch 0.2 rad, yaw 0, rotors at the thrust of (3.1)
    with r1 = 0.5 m/s^2, when it moves for 1 us from rest, then its acceleration is (3.2)/(3.3)
    as re-derived: x'' = +(g + r1) tan(theta), y'' = -(g + r1) tan(phi)/cos(theta), z'' = r1."""
    roll, pitch, r1 = 0.1, 0.2, 0.5
    sim = Quadrotor(VEHICLE, position=(0.0, 0.0, 5.0))
    thrust = VEHICLE.mass * (GRAVITY + r1) / (math.cos(roll) * math.cos(pitch))
    command = MotorAllocator(VEHICLE).allocate((thrust, 0.0, 0.0, 0.0)).command
    sim.set_state(quaternion=quaternion_from_euler(roll, pitch, 0.0),
                  rotor_speeds=commanded_rotor_speeds(VEHICLE, command))
    dt = 1e-6
    sim.step(dt, command)
    acceleration = np.array(sim.velocity) / dt
    expected_x, expected_y = chain_acceleration(r1, roll, pitch)
    assert acceleration == pytest.approx((expected_x, expected_y, r1), rel=1e-4, abs=1e-4)
    assert np.sign(expected_x) == CHAIN_SIGN_X and np.sign(expected_y) == CHAIN_SIGN_Y


def test_euler_rates_invert_the_body_rates():
    """Given ZYX angles and Euler rates, the body rates Omega = W eta' map back through
    euler_rates to the same Euler rates."""
    roll, pitch = 0.3, -0.4
    eta_dot = (0.2, -0.7, 1.1)
    p = eta_dot[0] - eta_dot[2] * math.sin(pitch)
    q = eta_dot[1] * math.cos(roll) + eta_dot[2] * math.cos(pitch) * math.sin(roll)
    r = -eta_dot[1] * math.sin(roll) + eta_dot[2] * math.cos(pitch) * math.cos(roll)
    assert euler_rates((roll, pitch), (p, q, r)) == pytest.approx(eta_dot, abs=1e-12)


def chain_eigenvalues(law, sign, h=1e-6):
    """Eigenvalues at 0 of the linearized chain p' = v, v' = sign g tan(a), a'' = law(...)."""
    def field(x):
        p, v, a, rate = x
        return np.array([v, sign * GRAVITY * math.tan(a), rate, law(p, v, a, rate)])
    jacobian = np.zeros((4, 4))
    for i in range(4):
        step = np.zeros(4)
        step[i] = h
        jacobian[:, i] = (field(step) - field(-step)) / (2 * h)
    return np.linalg.eigvals(jacobian)


def nlb_3_8_as_printed(k_bar):
    """(3.8) exactly as printed, regulation (y_d = 0), for the thesis's y'' = +g tan(phi)."""
    k1, k2, k3, k4 = k_bar

    def law(y1, y2, phi1, phi2):
        sec2 = 1.0 + math.tan(phi1) ** 2
        return (k2 * y2 + k3 * y1 - k4 * GRAVITY * math.tan(phi1) - 4 * GRAVITY * sec2 * phi2
                - 2 * phi2 ** 2 * phi1) / (GRAVITY * sec2)
    return law


def ns_3_23_as_printed(bounds):
    """(3.23) exactly as printed ("+ x2" in sigma_g), for the thesis's x'' = -g theta."""
    e, f, g, h = bounds

    def law(x1, x2, theta1, theta2):
        return -saturation(theta2 + saturation(theta1 + theta2 + saturation(
            theta2 + 2 * theta1 + x2 + saturation(
                theta2 + 3 * theta1 - 3 * x2 / GRAVITY - x1 / GRAVITY, h), g), f), e)
    return law


def ns_3_22_as_printed(bounds):
    """(3.22) exactly as printed ("y2 sigma_d(...)"), for the thesis's y'' = +g phi."""
    a, b, c, d = bounds

    def law(y1, y2, phi1, phi2):
        return -saturation(phi2 + saturation(phi1 + phi2 + saturation(
            phi2 + 2 * phi1 + y2 * saturation(
                phi2 + 3 * phi1 + 3 * y2 / GRAVITY + y1 / GRAVITY, d), c), b), a)
    return law


def lb_3_36_as_printed(k_bar):
    """(3.36) exactly as printed, for the thesis's x'' = -g theta."""
    k1, k2, k3, k4 = k_bar
    return lambda x1, x2, theta1, theta2: (-k1 / GRAVITY * x1 - k2 / GRAVITY * x2
                                           + k3 * theta1 + k4 * theta2)


def test_nlb_3_8_as_printed_is_unstable():
    """Given (3.8) as printed with k_i = 1 (k_bar = 9, 10, 5, 9) on the thesis's own chain
    y'' = +g tan(phi), its linearization has the real pole +1.04 (ERRATA); the corrected law
    with the same gains has all four poles at Re = -1 on that chain and on ours."""
    k_bar = nonlinear_backstepping_coefficients((1.0, 1.0, 1.0, 1.0))
    assert k_bar == (9.0, 10.0, 5.0, 9.0)
    printed = chain_eigenvalues(nlb_3_8_as_printed(k_bar), +1)
    assert printed.real.max() == pytest.approx(1.040, abs=2e-3)
    for sign in (+1, -1):
        fixed = chain_eigenvalues(lambda p, v, a, rate, s=sign: nonlinear_backstepping_acceleration(
            k_bar, s, p, v, 0.0, a, rate), sign)
        assert fixed.real == pytest.approx([-1.0] * 4, abs=1e-5)


def test_table_3_1_nlb_values_are_lyapunov_weights_not_coefficients():
    """Given Table 3.1's NLB values (0.04, 0.035, 0.4, 0.1): used as the k_bar of (3.8) they
    violate (3.9) and the loop is unstable (poles 0.23 +- 0.39i); used as the k_i of (3.7), (3.12)
    gives poles -1 +- 1.05i, -1 +- 2.03i, the reading our defaults take."""
    as_coefficients = chain_eigenvalues(lambda p, v, a, rate: nonlinear_backstepping_acceleration(
        TABLE_3_1_NLB, +1, p, v, 0.0, a, rate), +1)
    assert as_coefficients.real.max() == pytest.approx(0.229, abs=2e-3)
    k_bar = nonlinear_backstepping_coefficients(TABLE_3_1_NLB)
    as_weights = chain_eigenvalues(lambda p, v, a, rate: nonlinear_backstepping_acceleration(
        k_bar, CHAIN_SIGN_X, p, v, 0.0, a, rate), CHAIN_SIGN_X)
    assert sorted(as_weights.imag) == pytest.approx([-2.030, -1.053, 1.053, 2.030], abs=2e-3)
    assert as_weights.real == pytest.approx([-1.0] * 4, abs=1e-5)
    assert NonlinearBacksteppingGains().x == TABLE_3_1_NLB


def test_ns_as_printed_is_unstable_and_the_fix_is_not():
    """Given Table 3.1's bounds, (3.23) as printed on the thesis's x'' = -g theta has the poles
    +0.59 and +0.18 (ERRATA), and (3.22) as printed has no position feedback (a double pole at
    0); the corrected law has its four poles at -1 on both signs of the chain."""
    printed = chain_eigenvalues(ns_3_23_as_printed(TABLE_3_1_NS), -1)
    positive = sorted(printed.real[printed.real > 0])
    assert positive == pytest.approx([0.178, 0.587], abs=2e-3)
    assert chain_eigenvalues(ns_3_22_as_printed(TABLE_3_1_NS), +1).real.max() == pytest.approx(
        0.0, abs=1e-6)
    for sign in (+1, -1):
        fixed = chain_eigenvalues(lambda p, v, a, rate, s=sign: nested_saturation_acceleration(
            NestedSaturationGains().x, s, p, v, 0.0, a, rate), sign)
        assert fixed.real == pytest.approx([-1.0] * 4, abs=5e-3)


def test_lb_3_36_as_printed_is_unstable_and_table_k4_is_the_slowest_pole():
    """Given Table 3.1's LB gains, (3.36) as printed on the thesis's x'' = -g theta has the pole
    +4.0; the corrected law has the poles -k_i, so the table's k4 = 0.1 is a 10 s mode (why the
    default k4 is 1.0) and the defaults give -0.8, -1, -1, -1.2."""
    k_bar = linear_backstepping_coefficients(TABLE_3_1_LB)
    assert chain_eigenvalues(lb_3_36_as_printed(k_bar), -1).real.max() == pytest.approx(
        3.996, abs=2e-3)
    fixed = chain_eigenvalues(lambda p, v, a, rate: linear_backstepping_acceleration(
        k_bar, -1, p, v, 0.0, a, rate), -1)
    assert sorted(fixed.real) == pytest.approx([-1.2, -1.0, -0.8, -0.1], abs=1e-5)
    defaults = linear_backstepping_coefficients(LinearBacksteppingGains().x)
    fixed = chain_eigenvalues(lambda p, v, a, rate: linear_backstepping_acceleration(
        defaults, CHAIN_SIGN_X, p, v, 0.0, a, rate), CHAIN_SIGN_X)
    assert sorted(fixed.real) == pytest.approx([-1.2, -1.0, -1.0, -0.8], abs=1e-3)


@pytest.mark.parametrize('law, gains', [
    (nonlinear_backstepping_acceleration, nonlinear_backstepping_coefficients(TABLE_3_1_NLB)),
    (linear_backstepping_acceleration, linear_backstepping_coefficients(TABLE_3_1_LB)),
    (nested_saturation_acceleration, NestedSaturationGains().x),
])
def test_thesis_chain_signs_in_our_frame_are_unstable(law, gains):
    """Given a law corrected for the thesis's x'' = -g theta (s = -1), when it flies our chain
    x'' = +g theta, then one pole is in the right half-plane: the frame's sign matters."""
    eigenvalues = chain_eigenvalues(lambda p, v, a, rate: law(gains, -1, p, v, 0.0, a, rate),
                                    CHAIN_SIGN_X)
    assert eigenvalues.real.max() > 0.3


def rigid_body_field(law, x, reference):
    """d/dt of x = [position, velocity, (roll, pitch, yaw), body rates] for (2.16) without drag."""
    position, velocity, angles, rates = x[0:3], x[3:6], x[6:9], x[9:12]
    q = quaternion_from_euler(*angles)
    output = law.update(VehicleState(0, tuple(position), tuple(velocity), q, tuple(rates)),
                        reference)
    thrust_direction = np.array(rotation_matrix(q))[:, 2]
    inertia = np.array(VEHICLE.inertia)
    return np.concatenate([
        velocity, output.thrust * thrust_direction / VEHICLE.mass - (0.0, 0.0, GRAVITY),
        euler_rates(angles, rates),
        (np.array(output.torque) - np.cross(rates, inertia * rates)) / inertia])


@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
@pytest.mark.parametrize('yaw', [0.0, 1.0])
def test_closed_loop_linearization_is_stable(law_class, yaw):
    """Given the rigid body (2.16) (R e3 thrust, J diagonal) at hover with heading yaw, when the
    closed loop with the law is linearized numerically, then every eigenvalue has Re < -0.5 and
    the z and yaw poles are those of ClassicalGains (-1.6 +- 1.2i, -3, -3)."""
    law = law_class(VEHICLE)
    reference = hover_reference((0.0, 0.0, 1.0), yaw)
    x0 = np.zeros(12)
    x0[2], x0[8] = 1.0, yaw
    h = 1e-6
    jacobian = np.zeros((12, 12))
    for i in range(12):
        step = np.zeros(12)
        step[i] = h
        jacobian[:, i] = (rigid_body_field(law, x0 + step, reference)
                          - rigid_body_field(law, x0 - step, reference)) / (2 * h)
    eigenvalues = np.linalg.eigvals(jacobian)
    assert eigenvalues.real.max() < -0.5
    for pole in (-1.6 + 1.2j, -1.6 - 1.2j, -3.0):
        assert np.abs(eigenvalues - pole).min() < 1e-3


# ----------------------------------------------------------------------------- flights
Flight = namedtuple('Flight', 'sim final_error max_altitude_error max_tilt max_lateral')


def fly(law, start, reference_at, duration, yaw=0.0):
    """Fly ``law`` on the real plant: 500 Hz control, 1 kHz physics, MotorAllocator 'clip'.

    The vehicle starts hovering at ``start`` (rotors at hover speed). Returns the plant and the
    worst altitude error, tilt and |y| seen, and the final position error.
    """
    sim = Quadrotor(VEHICLE, position=start, yaw=yaw)
    sim.set_state(rotor_speeds=commanded_rotor_speeds(VEHICLE, (VEHICLE.hover_command,) * 4))
    allocator = MotorAllocator(VEHICLE)
    dt = 1.0 / (CONTROL_RATE * PHYSICS_STEPS)
    worst_z = worst_tilt = worst_y = 0.0
    for k in range(int(round(duration * CONTROL_RATE))):
        reference = reference_at(k / CONTROL_RATE)
        state = VehicleState(int(k * 1e9 / CONTROL_RATE), sim.position, sim.velocity,
                             sim.quaternion, sim.angular_velocity)
        output = law.update(state, reference)
        command = allocator.allocate((output.thrust, *output.torque), 'clip').command
        for _ in range(PHYSICS_STEPS):
            sim.step(dt, command)
        if sim.crashed:
            break
        worst_z = max(worst_z, abs(sim.position[2] - reference.position[2]))
        worst_tilt = max(worst_tilt, sim.tilt)
        worst_y = max(worst_y, abs(sim.position[1]))
    final = np.linalg.norm(np.subtract(sim.position, reference.position))
    return Flight(sim, final, worst_z, math.degrees(worst_tilt), worst_y)


@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
def test_holds_hover_from_a_1_m_offset(law_class):
    """Given the vehicle hovering 1 m off its set-point on each axis (below, behind, right) with
    a 0.3 rad heading error, when the law flies it for 20 s on the real plant, then it does not
    crash, its altitude error never exceeds the initial 1 m by more than 5 cm, and it ends
    within 5 cm of the set-point, at rest."""
    flight = fly(law_class(VEHICLE), (1.0, -1.0, 1.0),
                 lambda t: hover_reference((0.0, 0.0, 2.0), 0.3), 20.0)
    assert not flight.sim.crashed, flight.sim.crash_reason
    assert flight.max_altitude_error < 1.05
    assert flight.final_error < 0.05
    assert np.linalg.norm(flight.sim.velocity) < 0.05


def setpoints_3_1_5(t):
    """The set-points of section 3.1.5 at time t [s]: x = 2, 4, 5 m (8 s each), y = 0, z = 1 m."""
    x = 2.0 if t < 8.0 else (4.0 if t < 16.0 else 5.0)
    return hover_reference((x, 0.0, 1.0))


@pytest.mark.parametrize('law_class', LAWS, ids=LAW_IDS)
def test_flies_the_3_1_5_set_points(law_class):
    """Given the section 3.1.5 experiment (start x = -2 m, z = 1 m; set-points x = 2, 4, 5 m,
    8 s each), when the law flies it on the real plant, then it does not crash, stays in the
    x-z plane (|y| < 1 mm) within 10 cm of z = 1 m and 30 deg of level, and ends within 0.5 m
    of x = 5 m."""
    flight = fly(law_class(VEHICLE), (-2.0, 0.0, 1.0), setpoints_3_1_5, 24.0)
    assert not flight.sim.crashed, flight.sim.crash_reason
    assert flight.max_lateral < 1e-3
    assert flight.max_altitude_error < 0.1
    assert flight.max_tilt < 30.0
    assert flight.final_error < 0.5

"""Unit tests of the quadrotor plant core qt_sim.dynamics (no ROS needed).

Every test runs for both vehicle parameter sets of qt_common/vehicles.
"""
import dataclasses
import math
import os

import numpy as np
import pytest

from qt_common.conventions import GRAVITY, MOTOR_NAMES, euler_from_quaternion
from qt_common.conventions import quaternion_from_euler, rotation_matrix
from qt_common.vehicle import VEHICLE_DIR, effectiveness_matrix, load_vehicle
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds

DT = 1e-3  # [s] default physics step


@pytest.fixture(params=['ardrone2', 'hummingbird'])
def params(request):
    return load_vehicle(request.param)


def undamped(params):
    """The vehicle without rotational drag: the rigid body alone."""
    return dataclasses.replace(params, rotational_drag=(0.0, 0.0, 0.0))


def hover_speeds(params):
    """Rotor speeds [rad/s] at the hover command."""
    return commanded_rotor_speeds(params, (params.hover_command,) * 4)


def airborne_hover(params, z=10.0, **kwargs):
    """A vehicle at height z [m], level, rotors pre-spun to hover speed."""
    sim = Quadrotor(params, position=(0.0, 0.0, z), **kwargs)
    sim.set_state(rotor_speeds=hover_speeds(params))
    return sim


def run(sim, seconds, command, dt=DT):
    for _ in range(int(round(seconds / dt))):
        sim.step(dt, command)


# ---------------------------------------------------------------- rigid body and integrator
def test_torque_free_spin_conserves_momentum_and_energy(params):
    """Given rotors off, no ground and a spin about a non-principal axis,
    When RK4 integrates 10 s at dt = 1e-3 s,
    Then the world-frame angular momentum R J Omega and the rotational energy
    1/2 Omega^T J Omega drift by less than 1e-6 (relative) (rotational drag off)."""
    sim = Quadrotor(undamped(params), position=(0.0, 0.0, 100.0), ground=False)
    sim.set_state(quaternion=quaternion_from_euler(0.3, -0.2, 1.0),
                  angular_velocity=(2.0, -1.0, 3.0))
    J = np.diag(sim.inertia)

    def momentum_and_energy():
        omega = np.array(sim.angular_velocity)
        momentum = np.array(rotation_matrix(sim.quaternion)) @ J @ omega
        return momentum, 0.5 * omega @ J @ omega

    momentum0, energy0 = momentum_and_energy()
    run(sim, 10.0, (0.0,) * 4)
    momentum, energy = momentum_and_energy()
    assert sim.time == pytest.approx(10.0)
    assert np.linalg.norm(momentum - momentum0) / np.linalg.norm(momentum0) < 1e-6
    assert abs(energy - energy0) / energy0 < 1e-6
    # the body really tumbled: Omega in the body frame changed direction
    assert np.linalg.norm(np.array(sim.angular_velocity) - (2.0, -1.0, 3.0)) > 0.1
    assert math.sqrt(sum(c * c for c in sim.quaternion)) == pytest.approx(1.0, abs=1e-15)


def test_quaternion_kinematics_sign(params):
    """Given a body roll rate of +0.5 rad/s (then a yaw rate of +0.5 rad/s), rotors off,
    When 1 s is integrated,
    Then roll (then yaw) is +0.5 rad: q_dot = +1/2 q (x) [0, Omega] (ERRATA (2.51))
    (rotational drag off)."""
    for axis in (0, 2):
        rate = [0.0, 0.0, 0.0]
        rate[axis] = 0.5
        sim = Quadrotor(undamped(params), position=(0.0, 0.0, 100.0), ground=False)
        sim.set_state(angular_velocity=rate)
        run(sim, 1.0, (0.0,) * 4)
        angles = euler_from_quaternion(sim.quaternion)
        expected = [0.0, 0.0, 0.0]
        expected[axis] = 0.5
        assert angles == pytest.approx(expected, abs=1e-12)


def test_rotational_drag_damps_a_spin_with_time_constant_jz_over_gamma(params):
    """Given a pure yaw spin r0 (rotors off, no ground) on a vehicle with yaw damping gamma,
    the yaw rate decays as r0 exp(-t gamma / J_z); so a constant yaw torque tau settles the
    spin at tau / gamma instead of spinning it up for ever."""
    gamma = params.rotational_drag[2]
    assert gamma > 0
    sim = Quadrotor(params, position=(0.0, 0.0, 100.0), ground=False)
    sim.set_state(angular_velocity=(0.0, 0.0, 10.0))
    time_constant = params.inertia[2] / gamma
    run(sim, round(time_constant, 3), (0.0,) * 4)
    expected = 10.0 * math.exp(-round(time_constant, 3) / time_constant)
    assert sim.angular_velocity[2] == pytest.approx(expected, rel=1e-6)


def test_hover_holds_equilibrium(params):
    """Given the hover command on all four rotors, pre-spun to hover speed, in the air,
    When 2 s are simulated,
    Then the position drifts by less than 1 mm and the accelerometer reads (0, 0, g)."""
    sim = airborne_hover(params)
    run(sim, 2.0, (params.hover_command,) * 4)
    assert np.linalg.norm(np.array(sim.position) - (0.0, 0.0, 10.0)) < 1e-3
    assert np.linalg.norm(sim.angular_velocity) < 1e-9
    assert sim.specific_force == pytest.approx((0.0, 0.0, GRAVITY), abs=1e-9)
    assert not sim.on_ground and not sim.crashed


def test_free_fall_matches_parabola(params):
    """Given rotors off, no ground and no drag,
    When the vehicle falls for 3 s,
    Then z = -g t^2 / 2 to 1e-9 relative (RK4 is exact on a parabola) and the accelerometer
    reads zero."""
    sim = Quadrotor(dataclasses.replace(params, linear_drag=(0.0, 0.0, 0.0)), ground=False)
    for _ in range(6):
        run(sim, 0.5, (0.0,) * 4)
        t = sim.time
        expected = -0.5 * GRAVITY * t * t
        assert abs(sim.position[2] - expected) <= 1e-9 * abs(expected)
        assert sim.velocity[2] == pytest.approx(-GRAVITY * t, rel=1e-9)
    assert sim.position[:2] == (0.0, 0.0)
    assert sim.specific_force == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


# ---------------------------------------------------------------- motors and rotors
@pytest.mark.parametrize('direction', ['up', 'down'])
def test_motor_step_follows_time_constant(params, direction):
    """Given rotors settled at command 0.2 (0.8), in the air,
    When the command steps to 0.8 (0.2),
    Then after one time constant (tau_up, resp. tau_down) each rotor has covered
    63.2 % +- 0.5 % of the speed step (1 - 1/e)."""
    low, high = 0.2, 0.8
    start, end = (low, high) if direction == 'up' else (high, low)
    tau = params.motor_time_constant_up if direction == 'up' else params.motor_time_constant_down
    sim = Quadrotor(params, position=(0.0, 0.0, 50.0), ground=False)
    sim.set_state(rotor_speeds=commanded_rotor_speeds(params, (start,) * 4))
    w0 = sim.rotor_speeds[0]
    w_target = commanded_rotor_speeds(params, (end,))[0]
    steps = max(1, round(tau / DT))
    for _ in range(steps):
        sim.step(tau / steps, (end,) * 4)
    for w in sim.rotor_speeds:
        fraction = (w - w0) / (w_target - w0)
        assert abs(fraction - (1.0 - math.exp(-1.0))) < 0.005
        assert fraction == pytest.approx(1.0 - math.exp(-1.0), abs=1e-6)  # RK4 accuracy


def test_rotor_speed_limits(params):
    """Given commands outside [0, 1] and a minimum rotor speed of 20 % of the maximum,
    When commanded speeds are computed and a full command is held for 1 s,
    Then commands are clamped, speeds stay in [min, max] and settle at max."""
    assert commanded_rotor_speeds(params, (-0.5, 0.0, 0.25, 2.0)) == pytest.approx(
        (0.0, 0.0, 0.5 * params.max_rotor_speed, params.max_rotor_speed))
    limited = dataclasses.replace(params, min_rotor_speed=0.2 * params.max_rotor_speed)
    assert commanded_rotor_speeds(limited, (0.0, 0.01, 0.25, 1.0)) == pytest.approx(
        (0.2 * params.max_rotor_speed, 0.2 * params.max_rotor_speed,
         0.5 * params.max_rotor_speed, params.max_rotor_speed))
    sim = Quadrotor(limited, position=(0.0, 0.0, 50.0), ground=False)
    assert sim.rotor_speeds == (limited.min_rotor_speed,) * 4
    for _ in range(1000):
        sim.step(DT, (1.5, 1.0, 1.0, 1.0))
        assert all(limited.min_rotor_speed <= w <= limited.max_rotor_speed
                   for w in sim.rotor_speeds)
    assert sim.rotor_speeds == pytest.approx((limited.max_rotor_speed,) * 4, rel=1e-9)


# Torque signs of each rotor, derived from the geometry (FLU body, right-hand rule):
# tau_x = sum y_i f_i: less thrust on a left rotor (y > 0) gives tau_x < 0 (left side drops);
# tau_y = -sum x_i f_i: less thrust on a front rotor (x > 0) gives tau_y > 0 (nose drops);
# tau_z = -sum s_i k_Q w_i^2: a counter-clockwise rotor (M1, M3) pushes the body clockwise
# (-z); losing half of it leaves a net tau_z > 0; for clockwise M2, M4 tau_z < 0.
LOSS_TORQUE_SIGNS = {
    0: (-1, +1, +1),  # M1 front-left, counter-clockwise
    1: (+1, +1, -1),  # M2 front-right, clockwise
    2: (+1, -1, +1),  # M3 rear-right, counter-clockwise
    3: (-1, -1, -1),  # M4 rear-left, clockwise
}


@pytest.mark.parametrize('rotor', range(4))
def test_loss_of_effectiveness_torque_signs(params, rotor):
    """Given hover commands, rotors pre-spun, and rotor i at 50 % loss of effectiveness,
    When the wrench is computed and 20 ms are flown,
    Then thrust is 3.5 rotor-hover thrusts, the torques have the signs of LOSS_TORQUE_SIGNS
    with magnitudes l/sqrt(2) f/2 (roll, pitch) and k_Q w^2/2 (yaw), and the body rates
    follow the same signs."""
    sim = airborne_hover(params)
    sim.rotor_loss_of_effectiveness[rotor] = 0.5
    w = hover_speeds(params)[0]
    f = params.thrust_coefficient * w * w
    u1, tau_x, tau_y, tau_z = sim.wrench()
    assert u1 == pytest.approx(3.5 * f, rel=1e-12)
    signs = LOSS_TORQUE_SIGNS[rotor]
    lever = params.arm_length / math.sqrt(2.0)
    assert (tau_x, tau_y, tau_z) == pytest.approx(
        (signs[0] * lever * f / 2, signs[1] * lever * f / 2,
         signs[2] * params.drag_torque_coefficient * w * w / 2), rel=1e-9), MOTOR_NAMES[rotor]
    run(sim, 0.02, (params.hover_command,) * 4)
    rates = sim.angular_velocity
    assert tuple(int(math.copysign(1, r)) for r in rates) == signs, MOTOR_NAMES[rotor]
    assert min(abs(r) for r in rates) > 1e-3


def test_wrench_equals_effectiveness_matrix(params):
    """Given random rotor speeds and random loss of effectiveness,
    When the plant's rotor wrench is evaluated, and one tiny step is taken from rest,
    Then it equals effectiveness_matrix(params, 1 - LoE) @ (k_T w^2) to 1e-12, and the
    body's accelerations are that wrench divided by J and m (minus g)."""
    rng = np.random.default_rng(20240607)
    for _ in range(20):
        speeds = rng.uniform(0.0, params.max_rotor_speed, 4)
        loe = rng.uniform(0.0, 1.0, 4)
        sim = Quadrotor(params, position=(0.0, 0.0, 10.0), yaw=rng.uniform(-3, 3))
        sim.set_state(rotor_speeds=speeds)
        sim.rotor_loss_of_effectiveness = list(loe)
        thrusts = params.thrust_coefficient * speeds**2  # f = k_T w^2 [N], (2.1)
        expected = effectiveness_matrix(params, 1.0 - loe) @ thrusts
        wrench = np.array(sim.wrench())
        scale = np.abs(expected).max()
        np.testing.assert_allclose(wrench, expected, rtol=1e-12, atol=1e-14 * scale)
        # hold the rotor speeds: command (w / w_max)^2
        command = tuple((speeds / params.max_rotor_speed) ** 2)
        dt = 1e-7
        sim.step(dt, command)
        np.testing.assert_allclose(np.array(sim.angular_velocity) * sim.inertia / dt,
                                   expected[1:], rtol=1e-6, atol=1e-9 * scale)
        assert sim.velocity[2] / dt == pytest.approx(expected[0] / params.mass - GRAVITY,
                                                     rel=1e-6, abs=1e-6)


# ---------------------------------------------------------------- disturbances
def test_payload_torque_matches_offset(params):
    """Given a 0.1 kg payload 5 cm above rotor M1's hub,
    When the vehicle is level (hovering) and then tilted,
    Then the payload torque is r x F with F = R^T (-m_p g e3) to 1e-9 (level:
    (-m_p g y1, +m_p g x1, 0), i.e. left side and nose drop), the step's angular
    acceleration is that torque over the grown inertia, and mass and inertia grow."""
    m_p = 0.1
    x1, y1 = params.rotor_positions()[0]
    offset = (x1, y1, 0.05)
    sim = airborne_hover(params)
    sim.set_payload(m_p, offset)
    assert sim.mass == pytest.approx(params.mass + m_p, rel=1e-15)
    ixx, iyy, izz = params.inertia
    assert sim.inertia == pytest.approx((ixx + m_p * (y1**2 + 0.05**2),
                                         iyy + m_p * (x1**2 + 0.05**2),
                                         izz + m_p * (x1**2 + y1**2)), rel=1e-15)
    level = (-m_p * GRAVITY * y1, m_p * GRAVITY * x1, 0.0)
    assert sim.payload_torque() == pytest.approx(level, rel=1e-9, abs=1e-15)
    assert level[0] < 0 and level[1] > 0
    dt = 1e-6
    sim.step(dt, (params.hover_command,) * 4)
    alpha = np.array(sim.angular_velocity) / dt
    np.testing.assert_allclose(alpha * sim.inertia, level, rtol=1e-9, atol=1e-12)
    # tilted: compare with numpy's cross product
    q = quaternion_from_euler(0.4, -0.3, 1.2)
    sim.set_state(quaternion=q)
    force_body = np.array(rotation_matrix(q)).T @ (0.0, 0.0, -m_p * GRAVITY)
    np.testing.assert_allclose(sim.payload_torque(), np.cross(offset, force_body),
                               rtol=1e-9, atol=1e-15)
    sim.set_payload(0.0)
    assert sim.mass == params.mass and sim.payload_torque() == (0.0, 0.0, 0.0)


def test_impulse_wind_and_external_force(params):
    """Given a hovering vehicle,
    When an impulse of m * 1 N s/kg along x is applied, then wind of 2 m/s along y blows,
    then the rotors stop while an external force m g holds the vehicle up,
    Then the velocity jumps by exactly J/m, the wind accelerates it at d_y 2 / m and drags it
    along as 2 (1 - exp(-d_y t / m)), and the external force keeps a vehicle without thrust
    in place."""
    sim = airborne_hover(params)
    sim.apply_impulse((params.mass * 1.0, 0.0, 0.0))
    assert sim.velocity == pytest.approx((1.0, 0.0, 0.0), abs=1e-15)

    sim = airborne_hover(params)
    sim.wind = (0.0, 2.0, 0.0)
    dt = 1e-6
    sim.step(dt, (params.hover_command,) * 4)
    assert sim.velocity[1] / dt == pytest.approx(params.linear_drag[1] * 2.0 / params.mass,
                                                 rel=1e-5)
    run(sim, 10.0, (params.hover_command,) * 4)
    expected = 2.0 * (1.0 - math.exp(-params.linear_drag[1] * sim.time / params.mass))
    assert sim.velocity[1] == pytest.approx(expected, rel=1e-6)  # first-order drift with the wind

    sim = Quadrotor(params, position=(0.0, 0.0, 3.0))
    sim.external_force = (0.0, 0.0, params.mass * GRAVITY)
    run(sim, 1.0, (0.0,) * 4)
    assert sim.position == pytest.approx((0.0, 0.0, 3.0), abs=1e-12)


def test_quadratic_airframe_drag_grows_with_the_square_of_the_airspeed(params):
    """Given only the airframe's quadratic drag k (no linear drag), a hovering vehicle in a
    wind U along y is pushed at k U^2 / m at first (4x more at 2U), and drifts towards the
    wind speed as the closed form U k t U / (m + k t U) of dv/dt = k (U - v)^2 / m."""
    k = 0.006
    vehicle = dataclasses.replace(params, linear_drag=(0.0, 0.0, 0.0), quadratic_drag=k)
    dt = 1e-6
    pushes = []
    for wind in (5.0, 10.0):
        sim = airborne_hover(vehicle)
        sim.wind = (0.0, wind, 0.0)
        sim.step(dt, (params.hover_command,) * 4)
        pushes.append(sim.velocity[1] / dt)
    assert pushes[0] == pytest.approx(k * 25.0 / params.mass, rel=1e-5)
    assert pushes[1] == pytest.approx(4.0 * pushes[0], rel=1e-5)
    sim = airborne_hover(vehicle)
    sim.wind = (0.0, 5.0, 0.0)
    run(sim, 2.0, (params.hover_command,) * 4)
    a = k * 5.0 * sim.time
    assert sim.velocity[1] == pytest.approx(5.0 * a / (params.mass + a), rel=1e-6)


# ---------------------------------------------------------------- ground and crashes
def test_resting_on_ground_with_low_thrust_stays_put(params):
    """Given the vehicle resting on the ground, wind 3 m/s and an offset payload,
    When half the hover command is held for 2 s,
    Then it has not moved (position, attitude exactly kept), rests with zero velocity,
    the rotors spun up, the accelerometer reads (0, 0, g), and there was no impact."""
    sim = Quadrotor(params, yaw=0.7)
    q0 = sim.quaternion
    sim.wind = (3.0, 0.0, 0.0)
    sim.set_payload(0.05, (0.1, 0.0, 0.0))
    assert sim.on_ground
    run(sim, 2.0, (0.5 * params.hover_command,) * 4)
    assert sim.position == (0.0, 0.0, 0.0)
    assert sim.quaternion == q0
    assert sim.velocity == (0.0, 0.0, 0.0) and sim.angular_velocity == (0.0, 0.0, 0.0)
    assert sim.on_ground and not sim.crashed and sim.impact_speed == 0.0
    assert sim.rotor_speeds == pytest.approx(
        commanded_rotor_speeds(params, (0.5 * params.hover_command,) * 4), rel=1e-6)
    assert sim.specific_force == pytest.approx((0.0, 0.0, GRAVITY), abs=1e-12)


def test_enough_thrust_lifts_off(params):
    """Given the vehicle resting on the ground,
    When 1.3 times the hover command is held for 1 s,
    Then it has lifted off and climbed more than 0.5 m."""
    sim = Quadrotor(params)
    run(sim, 1.0, (1.3 * params.hover_command,) * 4)
    assert not sim.on_ground and sim.position[2] > 0.5 and not sim.crashed


def test_drop_from_2m_crashes(params):
    """Given the vehicle 2 m up with rotors off,
    When it falls to the ground,
    Then the impact speed is sqrt(2 g h) (without drag, to 1e-4) or a little less (with drag),
    above 1.5 m/s: crashed; afterwards the motors stay off under full command and it rests."""
    no_drag = dataclasses.replace(params, linear_drag=(0.0, 0.0, 0.0))
    for vehicle in (no_drag, params):
        sim = Quadrotor(vehicle, position=(0.0, 0.0, 2.0))
        assert not sim.on_ground
        while not sim.on_ground:
            sim.step(DT, (0.0,) * 4)
        free_fall = math.sqrt(2.0 * GRAVITY * 2.0)
        if vehicle is no_drag:
            assert sim.impact_speed == pytest.approx(free_fall, rel=1e-4)
        assert 1.5 < sim.impact_speed <= free_fall * (1 + 1e-4)
        assert sim.crashed and 'impact' in sim.crash_reason
        run(sim, 1.0, (1.0,) * 4)
        assert sim.on_ground and sim.position == (0.0, 0.0, 0.0)
        assert sim.rotor_speeds == (0.0,) * 4


def test_gentle_touchdown_does_not_crash(params):
    """Given the vehicle 0.3 m up, rotors at hover speed,
    When 90 % of the hover command lets it sink to the ground and is held 1 s longer,
    Then it touches down below 1 m/s (about sqrt(2 * 0.1 g * 0.3) = 0.77 m/s), is not crashed,
    and rests levelled where it landed."""
    sim = airborne_hover(params, z=0.3)
    command = (0.9 * params.hover_command,) * 4
    while not sim.on_ground:
        sim.step(DT, command)
        assert sim.time < 5.0
    landed = sim.position
    assert 0.3 < sim.impact_speed < 1.0
    assert not sim.crashed and sim.crash_reason == ''
    run(sim, 1.0, command)
    assert sim.on_ground and sim.position == landed and sim.tilt == 0.0


def test_tilt_beyond_90_degrees_crashes(params):
    """Given the vehicle in the air rolled 100 degrees,
    When one step is taken and it then falls,
    Then it is crashed for tilt, the motors are off, and it ends resting levelled."""
    sim = Quadrotor(params, position=(0.0, 0.0, 1.0))
    sim.set_state(quaternion=quaternion_from_euler(math.radians(100.0), 0.0, 0.0),
                  rotor_speeds=hover_speeds(params))
    assert sim.tilt == pytest.approx(math.radians(100.0))
    sim.step(DT, (params.hover_command,) * 4)
    assert sim.crashed and 'tilt' in sim.crash_reason
    assert sim.rotor_speeds == (0.0,) * 4
    run(sim, 2.0, (1.0,) * 4)
    assert sim.on_ground and sim.tilt == 0.0 and sim.rotor_speeds == (0.0,) * 4


@pytest.mark.parametrize('value', [-0.01, float('nan'), True, 'high'])
def test_a_bad_quadratic_drag_is_refused_naming_it(tmp_path, value):
    """A vehicle file whose quadratic_drag is negative, not finite or not a number is refused
    at load, naming the field."""
    text = open(os.path.join(VEHICLE_DIR, 'ardrone2.yaml'), encoding='utf-8').read()
    text = text.replace('quadratic_drag: 0.0 ', f'quadratic_drag: {value} ', 1)
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match='quadratic_drag'):
        load_vehicle(str(path))


def test_the_mean_specific_force_integrates_to_the_velocity_change_touchdown_included():
    """Given a vehicle dropped from 0.3 m with the motors off, sampled every 2 ms with the
    mean specific force (the IMU's), then gravity-free flight reads about 0, the integral of
    (R f - g) follows the world vertical speed during the fall, and comes back to 0 at the
    touchdown, which the instant specific force does not see."""
    from qt_common.conventions import rotation_matrix
    sim = Quadrotor(load_vehicle('ardrone2'), position=(0.0, 0.0, 0.3))
    integrated, instant = 0.0, 0.0
    for k in range(200):
        sim.start_interval()
        sim.step(0.001)
        sim.step(0.001)
        r = rotation_matrix(sim.quaternion)
        mean, now = sim.mean_specific_force(), sim.specific_force
        integrated += 0.002 * (sum(r[2][i] * mean[i] for i in range(3)) - GRAVITY)
        instant += 0.002 * (sum(r[2][i] * now[i] for i in range(3)) - GRAVITY)
        if k == 100:
            assert not sim.on_ground
            assert integrated == pytest.approx(sim.velocity[2], abs=1e-3)
    assert sim.on_ground and sim.velocity[2] == 0.0
    assert integrated == pytest.approx(0.0, abs=1e-3)
    assert instant < -2.0  # the touchdown is missed: about the impact speed, 2.4 m/s

"""The geometric SE(3) law (qt_control.geometric, Lee, Leok and McClamroch 2010): its attitude
error on SO(3), its feed-forward, gains that follow the vehicle, and closed loops on the plant.
Pure (no ROS graph)."""
import dataclasses
import math
import random

import numpy as np
import pytest

from qt_common.conventions import GRAVITY, euler_from_quaternion, quaternion_from_euler
from qt_common.conventions import quaternion_from_rotation_matrix, quaternion_multiply
from qt_common.conventions import rotation_matrix
from qt_common.state import VehicleState
from qt_common.vehicle import load_vehicle
from qt_control.geometric import GeometricControl, GeometricGains, attitude_error
from qt_control.geometric import desired_rotation
from qt_control.kinematics import flat_rates
from qt_control.law import Reference, hover_reference
from qt_planner.paths import Circle
from test_laws_advanced import fly

VEHICLE = load_vehicle('ardrone2')
# The plant without airframe drag: a disturbance no law models, which would hide what the
# feed-forward does.
DRAGLESS = dataclasses.replace(VEHICLE, linear_drag=(0.0, 0.0, 0.0),
                               rotational_drag=(0.0, 0.0, 0.0))


def random_quaternion(rng):
    q = [rng.gauss(0, 1) for _ in range(4)]
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


def test_the_attitude_error_is_the_sine_of_the_angle_times_the_body_axis():
    """Given R = R_d Rot(n, a) (a turn by a about the body axis n), e_R of Lee (11) is
    sin(a) n: zero only at R = R_d (and at the antipodal a = pi), on SO(3), with no Euler
    angle anywhere."""
    rng = random.Random(7)
    for _ in range(500):
        q_d = random_quaternion(rng)
        n = np.array([rng.gauss(0, 1) for _ in range(3)])
        n /= np.linalg.norm(n)
        a = rng.uniform(0.0, math.pi)
        turn = (math.cos(a / 2), *(math.sin(a / 2) * n))
        e_r = attitude_error(rotation_matrix(q_d),
                             rotation_matrix(quaternion_multiply(q_d, turn)))
        assert e_r == pytest.approx(tuple(math.sin(a) * n), abs=1e-12)


def test_the_desired_rates_are_the_rate_of_the_desired_rotation():
    """Given a circle's reference with its heading along the path, W_d from the jerk and the
    yaw rate equals R_d^T dR_d/dt taken by central differences along the reference."""
    circle = Circle((0.0, 0.0, 1.0), 1.0, 1.3, yaw='tangent')
    m = VEHICLE.mass

    def force(t):
        a = circle.at(t).acceleration
        return (m * a[0], m * a[1], m * (a[2] + GRAVITY))

    def rotation(t):
        return np.array(desired_rotation(force(t), circle.at(t).yaw))

    h = 1e-6
    for t in (0.3, 1.1, 2.0, 4.7):
        w = rotation(t).T @ (rotation(t + h) - rotation(t - h)) / (2 * h)
        point = circle.at(t)
        expected = flat_rates(tuple(map(tuple, rotation(t))), force(t), point.jerk,
                              point.yaw_rate, m)
        assert (w[2, 1], w[0, 2], w[1, 0]) == pytest.approx(expected, abs=1e-6)


def on_reference_state(law, point):
    """The vehicle exactly on the reference ``point``: position, velocity, R = R_d, W = W_d."""
    reference = Reference(*point)
    force = law.desired_force(VehicleState(0, point.position, point.velocity,
                                           (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), reference)
    r_d = desired_rotation(force, point.yaw)
    rates = flat_rates(r_d, force, point.jerk, point.yaw_rate, law.mass)
    return VehicleState(0, point.position, point.velocity, quaternion_from_rotation_matrix(r_d),
                        rates), force


def test_on_the_reference_the_output_is_the_feed_forward():
    """Given the vehicle exactly on a feasible circle (position, velocity, attitude R_d and
    rates W_d), then the errors vanish: the thrust is m |a_d + g e3| and the torque is the
    gyroscopic term W x J W alone, and the desired attitude is the vehicle's."""
    law = GeometricControl(VEHICLE)
    circle = Circle((0.0, 0.0, 1.0), 1.0, 1.2, yaw='tangent')
    for t in (0.0, 0.9, 3.3):
        point = circle.at(t)
        state, force = on_reference_state(law, point)
        out = law.update(state, Reference(*point))
        a = point.acceleration
        assert out.thrust == pytest.approx(VEHICLE.mass * math.hypot(a[0], a[1], a[2] + GRAVITY))
        w, j = state.angular_velocity, VEHICLE.inertia
        gyro = np.cross(w, np.multiply(j, w))
        assert out.torque == pytest.approx(tuple(gyro), abs=1e-12)
        assert abs(np.dot(out.desired_quaternion, state.quaternion)) == pytest.approx(1.0)


def test_the_gains_follow_the_vehicle():
    """Given the same preset on two vehicles, the position and attitude gains scale with the
    mass and the inertia, so every loop keeps its natural frequency and damping."""
    light = GeometricControl(VEHICLE)
    heavy = GeometricControl(dataclasses.replace(VEHICLE, mass=2 * VEHICLE.mass,
                                                 inertia=tuple(3 * j for j in VEHICLE.inertia)))
    gains = GeometricGains()
    for axis in range(3):
        w, z = gains.position_frequency[axis], gains.position_damping[axis]
        assert light.k_x[axis] == pytest.approx(VEHICLE.mass * w * w)
        assert light.k_v[axis] == pytest.approx(2 * z * w * VEHICLE.mass)
        assert heavy.k_x[axis] == pytest.approx(2 * light.k_x[axis])
        assert heavy.k_r[axis] == pytest.approx(3 * light.k_r[axis])
        assert heavy.k_w[axis] == pytest.approx(3 * light.k_w[axis])


@pytest.mark.parametrize('field, value', [('position_frequency', (2.5, 0.0, 3.0)),
                                          ('attitude_damping', (0.8, 0.8)),
                                          ('max_tilt', math.pi / 2),
                                          ('min_vertical_acceleration', GRAVITY)])
def test_bad_gains_are_refused_with_the_field_named(field, value):
    with pytest.raises(ValueError, match=field):
        GeometricControl(VEHICLE, dataclasses.replace(GeometricGains(), **{field: value}))


def circle_rmse(law, vehicle, circle, with_jerk=True, duration=12.0, after=5.0):
    """RMSE [m] of the plant flown by ``law`` on ``circle`` after ``after`` s."""
    def reference(t):
        point = circle.at(t)
        return Reference(*point) if with_jerk else Reference(*point[:5])

    sim, positions = fly(law, reference, duration, position=circle.at(0.0).position,
                         airborne=True, vehicle=vehicle)
    assert not sim.crashed, sim.crash_reason
    times = np.arange(len(positions)) / 500.0
    wanted = np.array([circle.at(t).position for t in times])
    error = np.linalg.norm(positions - wanted, axis=1)[times >= after]
    return float(np.sqrt(np.mean(error ** 2)))


def test_the_jerk_feed_forward_makes_a_feasible_circle_exact():
    """Given the drag-free plant on a 1 m circle at 1 m/s, when se3 flies it with and without
    the reference's jerk, then with it the vehicle tracks within 5 mm (the attitude follows R_d;
    the motors' lag is what is left) and without it the error is five times larger or more
    (2.4 mm against 31 mm when written)."""
    circle = Circle((0.0, 0.0, 1.0), 1.0, 1.0, yaw=0.0)
    with_jerk = circle_rmse(GeometricControl(DRAGLESS), DRAGLESS, circle)
    without = circle_rmse(GeometricControl(DRAGLESS), DRAGLESS, circle, with_jerk=False)
    assert with_jerk < 0.005
    assert without > 5 * with_jerk


def test_no_singularity_through_large_yaw_changes():
    """Given a hover whose heading reference turns through +-pi several times (wrapping), the
    desired quaternion stays continuous and the vehicle follows the heading the short way: a
    set-point from 3.1 to -3.1 rad turns 0.08 rad, not 6.2."""
    law = GeometricControl(VEHICLE)
    previous = None
    state = VehicleState(0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), quaternion_from_euler(0, 0, 3.1),
                         (0.0, 0.0, 0.0))
    for k in range(400):
        yaw = math.remainder(0.05 * k, 2 * math.pi)
        out = law.update(state, hover_reference((0.0, 0.0, 1.0), yaw))
        assert all(math.isfinite(v) for v in (out.thrust, *out.torque))
        if previous is not None:
            assert np.dot(out.desired_quaternion, previous) > 0.99
        previous = out.desired_quaternion
    yaws = []
    sim, _ = fly(GeometricControl(VEHICLE), lambda t: hover_reference((0.0, 0.0, 1.0), -3.1),
                 3.0, position=(0.0, 0.0, 1.0), yaw=3.1, airborne=True,
                 record=lambda law, s, r, o: yaws.append(euler_from_quaternion(s.quaternion)[2]))
    assert not sim.crashed
    assert min(abs(y) for y in yaws) > 3.0  # never through 0: the short way across +-pi
    assert abs(math.remainder(yaws[-1] + 3.1, 2 * math.pi)) < 0.02


def test_se3_flies_another_vehicle_with_the_same_preset():
    """Given the hummingbird vehicle file and the same preset, se3 tracks the circle within
    3 cm (its drag unmodelled) without retuning."""
    vehicle = load_vehicle('hummingbird')
    circle = Circle((0.0, 0.0, 1.0), 1.0, 1.0, yaw=0.0)
    assert circle_rmse(GeometricControl(vehicle), vehicle, circle) < 0.03

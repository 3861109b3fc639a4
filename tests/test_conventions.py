"""Conventions and the rotor effectiveness matrix: signs that every other module relies on."""
import math

import numpy as np
import pytest

from qt_common.conventions import (GRAVITY, euler_from_quaternion, quaternion_from_euler,
                                   quaternion_from_rotation_matrix, quaternion_multiply,
                                   rotation_matrix)
from qt_common.vehicle import effectiveness_matrix, load_vehicle

VEHICLES = ('ardrone2', 'ardrone2_h60', 'hummingbird')


@pytest.mark.parametrize('angles', [(0.1, -0.2, 0.3), (-0.5, 0.4, -2.9), (0.0, 0.0, math.pi / 2)])
def test_euler_round_trip(angles):
    """Given ZYX angles, when turned into a quaternion and back, then they are recovered."""
    assert np.allclose(euler_from_quaternion(quaternion_from_euler(*angles)), angles, atol=1e-12)


def test_rotation_matrix_is_zyx_body_to_world():
    """Given pitch +0.3 rad (nose down in FLU), then body x points down in the world: R e1 has z < 0,
    and R equals Rz(psi) Ry(theta) Rx(phi) of (2.8)."""
    roll, pitch, yaw = 0.2, 0.3, -0.7
    r = np.array(rotation_matrix(quaternion_from_euler(roll, pitch, yaw)))
    c, s = np.cos, np.sin
    rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    assert np.allclose(r, rz @ ry @ rx, atol=1e-12)
    nose_down = np.array(rotation_matrix(quaternion_from_euler(0.0, 0.3, 0.0)))
    assert (nose_down @ [1, 0, 0])[2] < 0


def test_the_rotation_matrix_round_trips_through_the_quaternion():
    """Given random unit quaternions with w >= 0 (near every branch of Shepperd's method), the
    quaternion of their rotation matrix is the same quaternion."""
    rng = np.random.default_rng(3)
    for q in rng.normal(size=(2000, 4)):
        q = q / np.linalg.norm(q) * (1 if q[0] >= 0 else -1)
        assert quaternion_from_rotation_matrix(rotation_matrix(q)) == pytest.approx(q, abs=1e-12)


def test_quaternion_product_composes_rotations():
    """Given two rotations, the matrix of q1 (x) q2 is R1 R2 (active convention)."""
    q1, q2 = quaternion_from_euler(0.1, 0.2, 0.3), quaternion_from_euler(-0.4, 0.5, 1.0)
    product = np.array(rotation_matrix(quaternion_multiply(q1, q2)))
    assert np.allclose(product, np.array(rotation_matrix(q1)) @ rotation_matrix(q2), atol=1e-12)


@pytest.mark.parametrize('name', VEHICLES)
def test_each_rotor_produces_the_torque_its_position_predicts(name):
    """Given the mixer from geometry, a thrust step on each rotor gives the torque signs of (5.2):
    rotors on the left (M1, M4) roll right-side-up (tau_x > 0), front rotors (M1, M2) pitch the
    nose up (tau_y < 0 in FLU), and counter-clockwise rotors (M1, M3) yaw clockwise (tau_z < 0)."""
    h = effectiveness_matrix(load_vehicle(name))
    expected_signs = {0: (1, -1, -1), 1: (-1, -1, 1), 2: (-1, 1, -1), 3: (1, 1, 1)}
    for rotor, signs in expected_signs.items():
        thrust = np.zeros(4)
        thrust[rotor] = 1.0
        wrench = h @ thrust
        assert wrench[0] == pytest.approx(1.0)
        assert tuple(np.sign(wrench[1:])) == signs, f'M{rotor + 1}'


def test_effectiveness_matrix_matches_thesis_5_2_up_to_frame():
    """Given l = arm/sqrt(2), H equals the matrix of (5.2) with its pitch row negated (the
    thesis's "front - rear" pitch torque is -tau_y in FLU, ERRATA (2.2))."""
    vehicle = load_vehicle('ardrone2')
    l, c = vehicle.arm_length / math.sqrt(2), vehicle.torque_to_thrust
    thesis = np.array([[1, 1, 1, 1], [l, -l, -l, l], [l, l, -l, -l], [-c, c, -c, c]])
    ours = effectiveness_matrix(vehicle)
    assert np.allclose(ours[[0, 1, 3]], thesis[[0, 1, 3]])
    assert np.allclose(ours[2], -thesis[2])


def test_loss_of_effectiveness_scales_a_rotor_column():
    """Given LoE 40 % on M1, its column is 0.6 times the healthy one and the others are unchanged."""
    vehicle = load_vehicle('ardrone2')
    healthy = effectiveness_matrix(vehicle)
    faulty = effectiveness_matrix(vehicle, (0.6, 1.0, 1.0, 1.0))
    assert np.allclose(faulty[:, 0], 0.6 * healthy[:, 0])
    assert np.allclose(faulty[:, 1:], healthy[:, 1:])


@pytest.mark.parametrize('name', VEHICLES)
def test_ardrone2_hovers_at_half_and_ardrone2_h60_at_six_tenths_of_full_thrust(name):
    """ardrone2 hovers at h = 0.50 of each rotor's full thrust (T/W 2), ardrone2_h60 at 0.60
    (T/W 1.67, docs/ERRATA.md "Vehicle"); every vehicle's hover command holds its weight."""
    vehicle = load_vehicle(name)
    shares = {'ardrone2': 0.50, 'ardrone2_h60': 0.60}
    if name in shares:
        assert vehicle.hover_command == pytest.approx(shares[name], abs=0.002)
    weight = vehicle.mass * GRAVITY
    assert vehicle.hover_command * 4 * vehicle.max_rotor_thrust == pytest.approx(weight)


def test_unknown_vehicle_names_the_known_ones():
    with pytest.raises(ValueError, match='ardrone2'):
        load_vehicle('no_such_vehicle')

"""The emergency modes' law: (5.3) on the thrust direction (qt_control/thrust_direction.py).

Near hover and without spin it is (5.3); spinning at the emergency yaw rate with 60 % LoE on
M1 it holds the vehicle level on the real plant, where (5.3) on the Euler angles does not.
"""
import math
import random

import numpy as np
import pytest

from qt_common.conventions import GRAVITY, rotation_matrix
from qt_common.vehicle import load_vehicle
from qt_control.allocation import MotorAllocator
from qt_control.law import Reference, hover_reference
from qt_control.linear_feedback import LinearFeedback
from qt_control.thrust_direction import ThrustDirectionFeedback, tilt_limited_direction
from plant_loop import RATE, airborne, hold, state_at, state_of

VEHICLE = load_vehicle('ardrone2')


def test_hover_needs_the_weight_and_no_torque():
    output = ThrustDirectionFeedback(VEHICLE).update(state_at((0.0, 0.0, 2.0)), hover_reference((0, 0, 2)))
    assert output.thrust == pytest.approx(VEHICLE.mass * GRAVITY, rel=1e-12)
    assert output.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)


def test_near_hover_without_spin_it_is_the_linear_feedback_5_3():
    """Small errors, r = 0: thrust and roll/pitch torques within 2 % of (5.3)'s."""
    rng = random.Random(3)
    linear, reduced = LinearFeedback(VEHICLE), ThrustDirectionFeedback(VEHICLE)
    for _ in range(50):
        yaw = rng.uniform(-math.pi, math.pi)
        s = state_at((rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), 2.0),
                  (rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), 0.0),
                  (rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), yaw),
                  (rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 0.0))
        reference = hover_reference((0.0, 0.0, 2.0), yaw)
        a, b = linear.update(s, reference), reduced.update(s, reference)
        assert b.thrust == pytest.approx(a.thrust, rel=2e-3)
        scale = max(abs(a.torque[0]), abs(a.torque[1]))
        assert np.allclose(b.torque[:2], a.torque[:2], atol=0.02 * scale)


def test_a_spinning_level_vehicle_gets_the_gyroscopic_torque_only():
    """Level, on the set-point, spinning at psi_dot_d with small p, q: the roll/pitch torque is
    Euler's omega x J omega plus the damping and lag terms, of the gyroscopic sign."""
    law = ThrustDirectionFeedback(VEHICLE)
    omega = np.array([0.0, 0.2, 9.0])
    output = law.update(state_at((0.0, 0.0, 2.0), rates=omega), Reference((0, 0, 2), (0, 0, 0), (0, 0, 0), 0.0, 9.0))
    _, da = law.gains.roll_pitch
    # q' wanted = -da q - r p = -da q; p' wanted = r q: the world-frame tilt rate is damped.
    omega_dot = np.array([omega[2] * omega[1], -da * omega[1], 0.0])
    inertia = np.array(VEHICLE.inertia)
    expected = inertia * omega_dot + np.cross(omega, inertia * omega)
    expected[:2] += law.motor_lag * omega[2] * np.array([expected[1], -expected[0]])
    assert output.torque[:2] == pytest.approx(tuple(expected[:2]), rel=1e-12)
    assert output.torque[2] == pytest.approx(0.0, abs=1e-15)  # r = psi_dot_d


def test_the_tilt_asked_for_is_limited():
    law = ThrustDirectionFeedback(VEHICLE, max_tilt=math.radians(20.0))
    output = law.update(state_at(position=(-30.0, 10.0, 2.0)), hover_reference((0, 0, 2)))
    tilt = math.acos(rotation_matrix(output.desired_quaternion)[2][2])
    assert tilt == pytest.approx(math.radians(20.0), abs=1e-9)
    direction = tilt_limited_direction((3.0, 4.0, 1.0), math.radians(20.0))
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    assert direction[0] / direction[1] == pytest.approx(0.75)


def test_a_wanted_force_without_upward_part_asks_for_level_and_no_thrust():
    """Falling far too slowly to follow (wanted acceleration below -g) or no force at all:
    the rotors cannot pull down, so the direction is e_3 (or the largest tilt towards a
    horizontal part) and the thrust is zero; nothing raises, nothing is upside down."""
    assert tilt_limited_direction((0.0, 0.0, -3.0), 0.5) == (0.0, 0.0, 1.0)
    assert tilt_limited_direction((0.0, 0.0, 0.0), 0.5) == (0.0, 0.0, 1.0)
    sideways = tilt_limited_direction((1.0, 0.0, -3.0), 0.5)
    assert sideways == pytest.approx((math.sin(0.5), 0.0, math.cos(0.5)))
    law = ThrustDirectionFeedback(VEHICLE)
    output = law.update(state_at(position=(0.0, 0.0, 50.0)), hover_reference((0, 0, 2)))
    assert output.thrust == 0.0
    assert rotation_matrix(output.desired_quaternion)[2][2] == pytest.approx(1.0)


@pytest.mark.parametrize('max_tilt', [0.0, math.pi / 2, float('nan'), -0.1])
def test_an_out_of_range_tilt_limit_is_refused(max_tilt):
    with pytest.raises(ValueError, match='max_tilt'):
        ThrustDirectionFeedback(VEHICLE, max_tilt=max_tilt)


def spin_with_fault(law, duration=6.0, loe=0.6):
    """Hover at (0, 0, 2) with ``loe`` on M1 from t = 0, the allocator degraded as the
    supervisor sets it (wrench_qp, yaw given up), psi_dot_d = 10 rad/s. Returns (sim, the
    largest tilt [deg] after 1 s, the horizontal drift [m] at the end, final yaw rate)."""
    sim = airborne(VEHICLE, (0.0, 0.0, 2.0))
    sim.rotor_loss_of_effectiveness = [loe, 0.0, 0.0, 0.0]
    allocator = MotorAllocator(VEHICLE).degraded((1.0 - loe, 1.0, 1.0, 1.0), give_up_yaw=True)
    reference = Reference((0.0, 0.0, 2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 10.0)
    dt, tilt = 1.0 / RATE, 0.0
    for k in range(int(duration * RATE)):
        output = law.update(state_of(sim, k * dt), reference)
        hold(sim, allocator.allocate((output.thrust, *output.torque), 'wrench_qp').command)
        if k * dt > 1.0:
            tilt = max(tilt, math.degrees(sim.tilt))
        if sim.crashed:
            break
    return sim, tilt, math.hypot(*sim.position[:2]), sim.angular_velocity[2]


def test_spinning_with_a_60_percent_fault_it_stays_level_and_in_place():
    """The E_M flight of ch5_loe60_emergency without the detection delay: spinning at about
    9 rad/s, the tilt stays under 1 deg and the vehicle within 2 cm of its set-point."""
    sim, tilt, drift, r = spin_with_fault(ThrustDirectionFeedback(VEHICLE))
    assert not sim.crashed
    assert r > 8.0
    assert tilt < 1.0 and drift < 0.02
    assert abs(sim.position[2] - 2.0) < 0.02


def test_the_euler_angle_law_5_3_loses_the_spinning_vehicle():
    """The reason for this law: (5.3) on the Euler angles, same flight, tilts several degrees
    and drifts tens of centimetres (it damps p, q to zero, so the tilt turns with the body)."""
    sim, tilt, drift, _ = spin_with_fault(LinearFeedback(VEHICLE))
    assert sim.crashed or (tilt > 3.0 and drift > 0.3)


@pytest.mark.parametrize('lead', [0.0, -1.0])
def test_without_the_motor_lag_lead_or_with_it_reversed_the_spin_is_unstable(lead):
    """The torque lead of the motor lag (the torque turns at -r in the body while the rotors
    follow it with ~35 ms of lag) is what keeps the spin's nutation damped: without it, or
    turned the other way, the same flight tips over."""
    law = ThrustDirectionFeedback(VEHICLE)
    law.motor_lag *= lead
    sim, tilt, drift, _ = spin_with_fault(law)
    assert sim.crashed or tilt > 10.0

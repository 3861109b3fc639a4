"""The linear state feedback (5.3): hover equilibrium, correcting signs, closed-loop stability."""
import numpy as np
import pytest

from qt_common.conventions import GRAVITY
from qt_common.vehicle import load_vehicle
from qt_control.law import hover_reference
from qt_control.linear_feedback import LinearFeedback, LinearFeedbackGains, gain_matrix
from plant_loop import state_at

VEHICLE = load_vehicle('ardrone2')


def test_zero_error_gives_hover_thrust_and_no_torque():
    """Given the vehicle on its set-point, when the law runs, then u = [m g, 0, 0, 0]."""
    output = LinearFeedback(VEHICLE).update(state_at(), hover_reference((0.0, 0.0, 1.0)))
    assert output.thrust == pytest.approx(VEHICLE.mass * GRAVITY)
    assert output.torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)


@pytest.mark.parametrize('offset, axis, sign', [
    ((0.1, 0.0, 0.0), 'tau_y', -1),  # ahead of the set-point: pitch nose up (x'' = +g theta)
    ((-0.1, 0.0, 0.0), 'tau_y', +1),
    ((0.0, 0.1, 0.0), 'tau_x', +1),  # left of it: roll right (y'' = -g phi)
    ((0.0, -0.1, 0.0), 'tau_x', -1),
    ((0.0, 0.0, -0.1), 'thrust', +1),  # below it: more thrust than hover
])
def test_a_small_error_gives_a_correcting_output(offset, axis, sign):
    """Given a 10 cm position error, the output pushes back toward the set-point."""
    law = LinearFeedback(VEHICLE)
    position = tuple(np.add((0.0, 0.0, 1.0), offset))
    output = law.update(state_at(position), hover_reference((0.0, 0.0, 1.0)))
    value = {'thrust': output.thrust - VEHICLE.mass * GRAVITY,
             'tau_x': output.torque[0], 'tau_y': output.torque[1]}[axis]
    assert np.sign(value) == sign


def test_yaw_error_is_wrapped():
    """Given yaw 179 deg and a reference of -179 deg, the error wraps to -2 deg and the law turns
    the short way: yaw torque > 0 (through 180 deg), as small as a 2 deg error asks."""
    law = LinearFeedback(VEHICLE)
    output = law.update(state_at(angles=(0.0, 0.0, np.radians(179))),
                        hover_reference((0.0, 0.0, 1.0), yaw=np.radians(-179)))
    assert output.torque[2] > 0
    assert abs(output.torque[2]) < VEHICLE.inertia[2] * 9.0 * np.radians(3)


@pytest.mark.parametrize('rate, wanted, sign', [(0.0, 10.0, +1), (12.0, 10.0, -1),
                                                 (10.0, 10.0, 0), (0.0, -2.0, -1)])
def test_yaw_rate_reference_enters_the_rate_error(rate, wanted, sign):
    """Given no heading error and a yaw-rate reference psi_dot_d (the emergency mode's spin, a
    path's heading rate), the yaw torque is -K_r (r - psi_dot_d): it spins the vehicle up
    toward psi_dot_d, brakes above it, and is zero on it."""
    law = LinearFeedback(VEHICLE)
    reference = hover_reference((0.0, 0.0, 1.0))._replace(yaw_rate=wanted)
    output = law.update(state_at(rates=(0.0, 0.0, rate)), reference)
    assert output.torque[2] == pytest.approx(
        -VEHICLE.inertia[2] * law.gains.yaw[1] * (rate - wanted))
    assert np.sign(round(output.torque[2], 12)) == sign


def hover_linearization(vehicle):
    """A, B of the hover linearization in the REP-103 frame (x'' = g theta, y'' = -g phi)."""
    a = np.zeros((12, 12))
    a[0:3, 3:6] = np.eye(3)
    a[6:9, 9:12] = np.eye(3)
    a[3, 7], a[4, 6] = GRAVITY, -GRAVITY
    b = np.zeros((12, 4))
    b[5, 0] = 1 / vehicle.mass
    b[9:12, 1:4] = np.diag(1 / np.array(vehicle.inertia))
    return a, b


@pytest.mark.parametrize('name', ['ardrone2', 'hummingbird'])
def test_closed_loop_is_stable(name):
    """Given the hover linearization, A - B K_L has every eigenvalue in the left half-plane."""
    vehicle = load_vehicle(name)
    a, b = hover_linearization(vehicle)
    k = gain_matrix(vehicle.mass, vehicle.inertia, LinearFeedbackGains())
    assert np.linalg.eigvals(a - b @ k).real.max() < -0.1


def test_gains_must_be_positive():
    with pytest.raises(ValueError, match='xy'):
        LinearFeedback(VEHICLE, LinearFeedbackGains(xy=(-1.0, 2.0)))

"""The linear state feedback (5.3): hover equilibrium, correcting signs, closed-loop stability."""
import dataclasses

import numpy as np
import pytest

from qt_common.conventions import GRAVITY
from qt_common.vehicle import load_vehicle
from qt_control.law import Reference, hover_reference
from qt_control.linear_feedback import LinearFeedback, LinearFeedbackGains, gain_matrix
from qt_planner.paths import Circle
from plant_loop import state_at
from test_laws_advanced import fly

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


def test_the_feed_forward_option_adds_the_references_acceleration_through_the_chain():
    """Given the vehicle on a reference that accelerates (no error), (5.3) alone asks for
    nothing beyond hover; with feed_forward (beyond the thesis) it asks for the tilt that gives
    that acceleration, a = g theta along the heading, and m a_z more thrust; off, the law is
    (5.3) exactly."""
    state = state_at(position=(0.0, 0.0, 1.0))
    reference = Reference((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.5, 0.0, 0.2), 0.0, 0.0)
    plain = LinearFeedback(VEHICLE).update(state, reference)
    assert plain.thrust == pytest.approx(VEHICLE.mass * GRAVITY)
    forward = LinearFeedback(VEHICLE, dataclasses.replace(LinearFeedbackGains(),
                                                          feed_forward=True))
    out = forward.update(state, reference)
    assert out.thrust == pytest.approx(VEHICLE.mass * (GRAVITY + 0.2))
    ka = LinearFeedbackGains().roll_pitch[0]
    assert out.torque[1] == pytest.approx(VEHICLE.inertia[1] * ka * 0.5 / GRAVITY)
    assert out.torque[0] == pytest.approx(0.0) and plain.torque[1] == pytest.approx(0.0)


def test_with_the_feed_forward_option_5_3_tracks_a_circle_closer():
    """Given the drag-free plant on the 1 m circle at 1 m/s (fixed heading), when (5.3) flies
    it with and without feed_forward, then with it the error is a tenth or less: (5.3) alone
    lags any curved path by a/k (the tracking issue's finding, 56 cm on the peer circle)."""
    vehicle = dataclasses.replace(VEHICLE, linear_drag=(0.0, 0.0, 0.0))
    circle = Circle((0.0, 0.0, 1.0), 1.0, 1.0, yaw=0.0)
    rmse = {}
    for feed_forward in (False, True):
        law = LinearFeedback(vehicle, dataclasses.replace(LinearFeedbackGains(),
                                                          feed_forward=feed_forward))
        sim, positions = fly(law, lambda t: Reference(*circle.at(t)), 12.0,
                             position=circle.at(0.0).position, airborne=True, vehicle=vehicle)
        assert not sim.crashed
        t = np.arange(len(positions)) / 500.0
        wanted = np.array([circle.at(x).position for x in t])
        error = np.linalg.norm(positions - wanted, axis=1)[t >= 5.0]
        rmse[feed_forward] = np.sqrt(np.mean(error ** 2))
    assert rmse[True] < rmse[False] / 10

"""The UDE with any law (qt_observer.ude's tilt inputs): on RotorPy's circle (the peer task,
``peer_circle``), switching the observer on never makes a law track worse by more than 5 %.
In-process loop as the graph runs it: law, UDE (measured tilt inputs, the node's default), its
compensation added as the observer node and the allocator add it, 'clip' allocation, the plant
at two RK4 steps per 500 Hz control step. Pure (no ROS graph)."""
import math

import numpy as np
import pytest

from qt_bringup.peer import WINDOW
from qt_common.conventions import euler_from_quaternion
from qt_common.state import VehicleState
from qt_common.vehicle import effectiveness_matrix, load_vehicle
from qt_control.law import Reference
from qt_control.laws import LAWS
from qt_observer.ude import (UdeObserver, applied_axis_inputs, axis_velocities, table_5_1,
                             tilt_to_attitude)
from qt_planner.paths import Circle
from plant_loop import RATE, airborne, hold
from test_law_presets import preset_gains

VEHICLE = load_vehicle('rotorpy_hummingbird')
CIRCLE = Circle((0.0, 0.0, 1.0), 1.0, 2 * math.pi * 0.2, yaw=0.0)  # peer_circle's path
ATTITUDE_GAIN = 64.0  # [1/s^2] the observer node's attitude_gain default
AFTER, DURATION = WINDOW  # [s] the peer comparison's error window


def circle_rmse(name, observer_on, tilt_input='measured'):
    """RMSE [m] after AFTER s of law ``name`` (its preset) on CIRCLE, with or without the UDE;
    inf if it crashes."""
    law = LAWS[name][0](VEHICLE, gains=preset_gains(name))
    sim = airborne(VEHICLE, CIRCLE.at(0.0).position)
    dt = 1.0 / RATE
    ude = UdeObserver(table_5_1(VEHICLE), dt, enabled=observer_on)
    matrix = effectiveness_matrix(VEHICLE) * VEHICLE.max_rotor_thrust
    jx, jy, _ = VEHICLE.inertia
    applied, errors = (0.0,) * 6, []
    for k in range(int(round(DURATION * RATE))):
        t = k * dt
        state = VehicleState(k, sim.position, sim.velocity, sim.quaternion,
                             sim.angular_velocity)
        fb = ude.update(axis_velocities(state), applied).feedback
        out = law.update(state, Reference(*CIRCLE.at(t)))
        roll, pitch, yaw = euler_from_quaternion(state.quaternion)
        d_roll, d_pitch = tilt_to_attitude(fb[0], fb[1], yaw)
        wrench = (out.thrust + fb[2], out.torque[0] + jx * ATTITUDE_GAIN * d_roll + fb[3],
                  out.torque[1] + jy * ATTITUDE_GAIN * d_pitch + fb[4], out.torque[2] + fb[5])
        command = np.clip(np.linalg.solve(matrix, wrench), 0.0, 1.0)
        vertical = math.cos(roll) * math.cos(pitch)
        if tilt_input == 'reference':
            roll_ref, pitch_ref, _ = euler_from_quaternion(out.desired_quaternion)
            roll, pitch = roll_ref + d_roll, pitch_ref + d_pitch
        applied = applied_axis_inputs(matrix @ command, roll, pitch, yaw, VEHICLE.mass, vertical)
        hold(sim, tuple(command))
        if sim.crashed:
            return math.inf
        if t + dt >= AFTER:
            errors.append(np.linalg.norm(np.subtract(sim.position, CIRCLE.at(t + dt).position)))
    return float(np.sqrt(np.mean(np.square(errors))))


@pytest.mark.parametrize('name', [name for name in LAWS if name != 'ibvs'])
def test_the_observer_never_makes_a_law_track_the_circle_worse(name):
    """Given the law's preset on the peer circle, the UDE on (measured tilt inputs) gives an
    RMSE at most 5 % above the law alone."""
    alone = circle_rmse(name, False)
    assert circle_rmse(name, True) <= 1.05 * alone


def test_against_its_commands_the_ude_undoes_a_laws_feed_forward():
    """The finding behind the measured tilt inputs (docs/ERRATA.md, "UDE inputs"): with the x/y
    models taken against the attitude references (tilt_input reference), se3, which commands
    its attitude ahead of the realized one on purpose, tracks several times worse."""
    assert circle_rmse('se3', True, 'reference') > 3 * circle_rmse('se3', True)

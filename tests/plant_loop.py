"""The in-process closed loop of the unit tests: pure control cores on the real plant core.

Also the vehicle states the law tests are built from (:func:`state_at`).

A loop step reads the plant's state as the controller sees it (:func:`state_of`), computes a
motor command and holds it over one control period in two RK4 steps (:func:`hold`), as the
graph's plant does at 1 kHz physics under 500 Hz control.
"""
from qt_common.conventions import quaternion_from_euler
from qt_common.state import VehicleState
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds

RATE = 500.0  # [Hz] control


def airborne(vehicle, position, **state):
    """A Quadrotor at ``position`` [m] with its rotors at hover speed (``state``: set_state)."""
    sim = Quadrotor(vehicle, position=position)
    sim.set_state(rotor_speeds=commanded_rotor_speeds(vehicle, (vehicle.hover_command,) * 4),
                  **state)
    return sim


def state_at(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0), angles=(0.0, 0.0, 0.0),
             rates=(0.0, 0.0, 0.0), stamp=0):
    """A VehicleState from ZYX Euler ``angles`` (roll, pitch, yaw) [rad], at ``stamp`` [ns]."""
    return VehicleState(stamp, tuple(position), tuple(velocity), quaternion_from_euler(*angles),
                        tuple(rates))


def state_of(sim, t):
    """The VehicleState of ``sim`` stamped ``t`` [s] (true state, no sensor model)."""
    return VehicleState(round(t * 1e9), sim.position, sim.velocity, sim.quaternion,
                        sim.angular_velocity)


def hold(sim, command, period=1.0 / RATE):
    """Apply the normalized motor ``command`` for one control ``period`` [s] (two RK4 steps)."""
    sim.step(period / 2, command)
    sim.step(period / 2, command)

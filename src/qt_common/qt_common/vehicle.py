"""Vehicle parameter sets (one YAML file per vehicle) and the rotor geometry derived from them.

The effectiveness matrix built here is the only allocation matrix of the stack: the simulator,
the allocator and the observers all call :func:`effectiveness_matrix`.
"""
from dataclasses import dataclass
import math
import os

import numpy as np
import yaml

from qt_common.conventions import GRAVITY, MOTOR_AZIMUTH, MOTOR_SPIN

VEHICLE_DIR = os.path.join(os.path.dirname(__file__), 'vehicles')


@dataclass(frozen=True)
class VehicleParams:
    """Physical constants of a quadrotor, SI units (see the YAML files for sources)."""

    name: str
    mass: float                      # [kg]
    inertia: tuple                   # [kg m^2] (Ixx, Iyy, Izz), principal axes = body axes
    arm_length: float                # [m]
    thrust_coefficient: float        # [N/(rad/s)^2] k_T, f = k_T w^2
    drag_torque_coefficient: float   # [N m/(rad/s)^2] k_Q, tau = k_Q w^2
    max_rotor_speed: float           # [rad/s]
    min_rotor_speed: float           # [rad/s]
    motor_time_constant_up: float    # [s]
    motor_time_constant_down: float  # [s]
    linear_drag: tuple               # [N/(m/s)] body x, y, z
    quadratic_drag: float            # [N/(m/s)^2] airframe drag 1/2 rho C_D A, isotropic
    rotational_drag: tuple           # [N m s/rad] damping of the body rates p, q, r

    @property
    def max_rotor_thrust(self):
        """Thrust of one rotor at full speed [N]."""
        return self.thrust_coefficient * self.max_rotor_speed ** 2

    @property
    def torque_to_thrust(self):
        """c_tf = k_Q / k_T [m], the yaw torque per newton of rotor thrust of (5.2)."""
        return self.drag_torque_coefficient / self.thrust_coefficient

    @property
    def thrust_to_weight(self):
        """Total thrust at full speed over weight [1]."""
        return 4 * self.max_rotor_thrust / (self.mass * GRAVITY)

    @property
    def hover_command(self):
        """Normalized per-rotor thrust command that holds the vehicle's weight [1]."""
        return 1.0 / self.thrust_to_weight

    def rotor_positions(self):
        """Body-frame (x, y) of each rotor hub [m], in motor order."""
        return tuple((self.arm_length * math.cos(a), self.arm_length * math.sin(a))
                     for a in MOTOR_AZIMUTH)


def _check_number(name, value, allow_zero=False):
    """A finite number (not a bool) > 0, or >= 0 with ``allow_zero``, else ValueError."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (number and math.isfinite(value) and (value > 0 or allow_zero and value == 0)):
        raise ValueError(f'vehicle parameter {name} must be a finite number '
                         f'{">=" if allow_zero else ">"} 0, got {value!r}')


def load_vehicle(name_or_path):
    """Load a vehicle by name (a file in ``vehicles/``) or by path to a YAML file."""
    path = name_or_path
    if not os.path.isfile(path):
        path = os.path.join(VEHICLE_DIR, f'{name_or_path}.yaml')
    if not os.path.isfile(path):
        known = sorted(f[:-5] for f in os.listdir(VEHICLE_DIR) if f.endswith('.yaml'))
        raise ValueError(f'unknown vehicle {name_or_path!r}; known vehicles: {", ".join(known)}')
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    fields = VehicleParams.__dataclass_fields__
    missing = sorted(set(fields) - set(data))
    if missing:
        raise ValueError(f'{path}: missing vehicle parameters {missing}')
    values = {key: data[key] for key in fields}
    for key in ('inertia', 'linear_drag', 'rotational_drag'):
        values[key] = tuple(float(v) for v in values[key])
        if len(values[key]) != 3:
            raise ValueError(f'{path}: {key} needs three values')
    for key in ('mass', 'arm_length', 'thrust_coefficient', 'drag_torque_coefficient',
                'max_rotor_speed', 'motor_time_constant_up', 'motor_time_constant_down'):
        _check_number(key, values[key])
    for i, value in enumerate(values['inertia']):
        _check_number(f'inertia[{i}]', value)
    for key in ('linear_drag', 'rotational_drag'):
        if not all(math.isfinite(v) and v >= 0 for v in values[key]):
            raise ValueError(f'{path}: {key} needs three finite values >= 0')
    _check_number('quadratic_drag', values['quadratic_drag'], allow_zero=True)
    values['quadratic_drag'] = float(values['quadratic_drag'])
    if not 0 <= values['min_rotor_speed'] < values['max_rotor_speed']:
        raise ValueError(f'{path}: need 0 <= min_rotor_speed < max_rotor_speed')
    return VehicleParams(**values)


def effectiveness_matrix(params, rotor_effectiveness=(1.0, 1.0, 1.0, 1.0)):
    """Map rotor thrusts f [N] to the wrench u_R = [u1, tau_x, tau_y, tau_z] (N, N m).

    This is H^T of (5.2)/(5.13), built from geometry (FLU body frame):
    u1 = sum f_i, tau_x = sum y_i f_i, tau_y = -sum x_i f_i, tau_z = -sum s_i c_tf f_i,
    with s_i = +1 for a rotor spinning counter-clockwise seen from above. A rotor with loss of
    effectiveness LoE_i contributes (1 - LoE_i) f_i: pass ``rotor_effectiveness`` = 1 - LoE.
    """
    columns = []
    for (x, y), spin, gain in zip(params.rotor_positions(), MOTOR_SPIN, rotor_effectiveness):
        columns.append([gain, gain * y, -gain * x, -gain * spin * params.torque_to_thrust])
    return np.array(columns, dtype=float).T

"""Geometric tracking control on SE(3): the peer baseline, not a law of the thesis.

T. Lee, M. Leok, N. H. McClamroch, "Geometric tracking control of a quadrotor UAV on SE(3)",
CDC 2010 (eqs. (15)-(18) there), the baseline of RotorPy's ``SE3Control``, of the MRS UAV
System's and of PX4's controllers. In this stack's frames (map ENU, base_link FLU, thrust along
body +z, R body to world):

    F   = m (-K_x e_x - K_v e_v + a_d + g e3)            desired force, world frame   (Lee 15)
    f   = F . R e3                                        thrust [N]                   (Lee 15)
    b3d = F / |F|,  b2d = b3d x c1 / |b3d x c1|,  b1d = b2d x b3d,  c1 = (cos psi_d, sin psi_d, 0)
    e_R = 1/2 vee(R_d^T R - R^T R_d),  e_W = W - R^T R_d W_d                           (Lee 11)
    M   = -K_R e_R - K_W e_W + W x J W - J (hat(W) R^T R_d W_d - R^T R_d dW_d/dt)       (Lee 16)

with e_x = x - x_d, e_v = v - v_d. Feed-forward from the reference: position, velocity,
acceleration (in F), jerk and yaw rate (in W_d: the rate at which b3d turns when F moves with
the reference's jerk, d b3d/dt = (dF - (b3d . dF) b3d)/|F| with dF = m j_d, gives
W_d = (-b2d . d b3d/dt, b1d . d b3d/dt, psi_d' b3d . e3) in the desired body frame, as in
Mellinger and Kumar 2011); dW_d/dt (the reference's snap) is taken as zero.

Gains follow the vehicle: they are given as closed-loop natural frequencies [rad/s] and damping
ratios per axis, and turned into K_x = m w^2, K_v = 2 zeta w m and K_R = J w^2, K_W = 2 zeta w J
(per body axis, J diagonal) with the vehicle's mass and inertia, so the same preset flies any
airframe with the same closed-loop poles (each loop linearized about hover). Defaults: position
w = 2.5 rad/s (x, y) and 3 rad/s (z), zeta 0.8 and 1.0 (RotorPy's kp_pos/kd_pos 6.5/4.0 and
15/9 per unit mass are w = 2.55, zeta 0.78 and w = 3.87, zeta 1.16); attitude w = 8 rad/s
(roll, pitch) and 4 rad/s (yaw), zeta 0.8, the attitude bandwidth linear_feedback's preset flies
under the AR.Drone's 30-40 ms motor lag (RotorPy's 544/46.6 is w = 23 rad/s for its 5 ms motors:
on the AR.Drone's lag it oscillates). The tilt of F is limited to ``max_tilt`` and F_z kept above
``min_vertical_acceleration`` m (added safety, as in quaternion_backstepping), so b3d never
reaches the horizontal plane where b2d is undefined.
"""
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY, quaternion_from_rotation_matrix, rotation_matrix
from qt_control.kinematics import body_rates, cross, dot, flat_rates, unit
from qt_control.law import ControlOutput
from qt_control.quaternion_backstepping import limit_thrust_direction


def _frequencies(name, values, count=3):
    if len(values) != count or not all(math.isfinite(v) and v > 0 for v in values):
        raise ValueError(f'se3 {name} = {values} must be {count} finite numbers > 0')


@dataclass(frozen=True)
class GeometricGains:
    """Closed-loop natural frequencies [rad/s] and damping ratios per axis (module docstring)."""

    position_frequency: tuple = (2.5, 2.5, 3.0)    # [rad/s] x, y, z (world frame)
    position_damping: tuple = (0.8, 0.8, 1.0)      # [1]
    attitude_frequency: tuple = (8.0, 8.0, 4.0)    # [rad/s] roll, pitch, yaw (body frame)
    attitude_damping: tuple = (0.8, 0.8, 0.8)      # [1]
    max_tilt: float = math.radians(40.0)           # [rad] safety limit on the tilt of F (added)
    min_vertical_acceleration: float = 2.0         # [m/s^2] safety floor of F_z / m (added)

    def check(self):
        for name in ('position_frequency', 'position_damping', 'attitude_frequency',
                     'attitude_damping'):
            _frequencies(name, getattr(self, name))
        if not (math.isfinite(self.max_tilt) and 0.0 < self.max_tilt < math.pi / 2):
            raise ValueError(f'se3 max_tilt = {self.max_tilt} must be in (0, pi/2) [rad]')
        if not (math.isfinite(self.min_vertical_acceleration)
                and 0.0 < self.min_vertical_acceleration < GRAVITY):
            raise ValueError(f'se3 min_vertical_acceleration = {self.min_vertical_acceleration}'
                             f' must be in (0, g) [m/s^2]')


def desired_rotation(force, yaw):
    """R_d = [b1d b2d b3d] (rows) for the desired force ``force`` (world) and heading ``yaw``."""
    b3 = unit(force)
    b2 = unit(cross(b3, (math.cos(yaw), math.sin(yaw), 0.0)))
    b1 = cross(b2, b3)
    return tuple((b1[i], b2[i], b3[i]) for i in range(3))


def attitude_error(r_d, r):
    """e_R = 1/2 vee(R_d^T R - R^T R_d) (Lee (11)); both rotations as rows."""
    # (R_d^T R)_ij = sum_k R_d[k][i] R[k][j]
    a = [[sum(r_d[k][i] * r[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return (0.5 * (a[2][1] - a[1][2]), 0.5 * (a[0][2] - a[2][0]), 0.5 * (a[1][0] - a[0][1]))


class GeometricControl:
    """The SE(3) tracking law of Lee, Leok and McClamroch (2010), gains from the vehicle."""

    name = 'se3'

    def __init__(self, vehicle, gains=GeometricGains()):
        gains.check()
        self.gains = gains
        self.mass = vehicle.mass
        self.inertia = tuple(vehicle.inertia)
        m = vehicle.mass
        self.k_x = tuple(m * w * w for w in gains.position_frequency)
        self.k_v = tuple(2 * z * w * m for w, z in zip(gains.position_frequency,
                                                       gains.position_damping))
        self.k_r = tuple(j * w * w for j, w in zip(self.inertia, gains.attitude_frequency))
        self.k_w = tuple(2 * z * w * j for j, w, z in zip(self.inertia, gains.attitude_frequency,
                                                          gains.attitude_damping))
        self.previous = None

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): q_d continues ``desired``."""
        self.previous = tuple(desired)

    def desired_force(self, state, reference):
        """F [N] of Lee (15) in map, after the safety limits on its direction."""
        m = self.mass
        acc = [-kx / m * (p - pd) - kv / m * (v - vd) + a
               for kx, kv, p, pd, v, vd, a in zip(self.k_x, self.k_v, state.position,
                                                  reference.position, state.velocity,
                                                  reference.velocity, reference.acceleration)]
        acc[2] += GRAVITY
        acc = limit_thrust_direction(acc, self.gains.max_tilt,
                                     self.gains.min_vertical_acceleration)
        return tuple(m * a for a in acc)

    def update(self, state, reference):
        """Thrust [N], torque [N m] and q_d for ``state`` (VehicleState) and ``reference``."""
        force = self.desired_force(state, reference)
        r = rotation_matrix(state.quaternion)
        r_d = desired_rotation(force, reference.yaw)
        w_d_body = body_rates(r, r_d, flat_rates(r_d, force, reference.jerk,
                                                 reference.yaw_rate, self.mass))
        e_r = attitude_error(r_d, r)
        w = state.angular_velocity
        e_w = tuple(a - b for a, b in zip(w, w_d_body))
        j = self.inertia
        jw = (j[0] * w[0], j[1] * w[1], j[2] * w[2])
        gyro = cross(w, jw)
        hat_w_wd = cross(w, w_d_body)
        torque = tuple(-kr * er - kw * ew + g - ji * h
                       for kr, er, kw, ew, g, ji, h in zip(self.k_r, e_r, self.k_w, e_w, gyro,
                                                          j, hat_w_wd))
        thrust = max(0.0, force[0] * r[0][2] + force[1] * r[1][2] + force[2] * r[2][2])
        q_d = quaternion_from_rotation_matrix(r_d)
        if self.previous is not None and dot(q_d[1:], self.previous[1:]) + \
                q_d[0] * self.previous[0] < 0:
            q_d = tuple(-c for c in q_d)
        self.previous = q_d
        return ControlOutput(thrust, torque, q_d)

"""(5.3) on the thrust direction: the emergency modes' law for a spinning vehicle.

Section 5.3's reconfiguration gives up yaw: the vehicle spins about its z axis (about 9 rad/s
for the ardrone2 at 60 % LoE under psi_dot_d = 10 rad/s). (5.3) as written acts on the Euler
angles and damps the body rates p, q towards zero. A tilt that is fixed in the world is seen from a body spinning at r
as a tilt that turns at -r, with body rates of size r times the tilt: the damping then holds
the tilt fixed in the body, so that it turns with the vehicle, and the gyroscopic torques
(J_z - J_y) q r, (J_x - J_z) p r (as large as the attitude loop's own at r = 9 rad/s) are not
compensated. Both make (5.3) lag the tilt reference by tens of degrees during the spin, and the
vehicle of ``ch5_loe60_emergency`` crashed (docs/ERRATA.md).

This law keeps (5.3)'s gains and closed-loop poles but writes its attitude loop on the thrust
direction n = R e_3 in the world frame, which is blind to the spin (reduced attitude):

* position loop of (5.3), in the world frame: a_d = a_ref - k_xy e_p - d_xy e_v (and z),
  f_d = m (a_d + g e_3), n_d = f_d / |f_d| (tilt limited to ``max_tilt``);
* u_1 = f_d . n, the wanted force along the present thrust axis;
* tilt loop: n'' = -k_a (n - n_d) - d_a n' in the world frame, i.e. in base_link, where
  R^T n'' = omega x (omega x e_3) + omega' x e_3 = (q' + r p, -p' + r q, .):
  q'_d = w_1 - r p and p'_d = r q - w_2 with w = -k_a R^T (n - n_d) - d_a (q, -p);
* torque: the roll and pitch rows of Euler's equation tau = J omega'_d + omega x J omega
  (with the gyroscopic term), turned ahead by the motor lag T: tau + T tau', where a torque
  fixed in the world has tau' = tau x omega in base_link; and tau_z = -J_z d_psi
  (r - psi_dot_d), the yaw loop of (5.3) on the rate alone.

Without spin and at small tilt, this is (5.3): the tests check the torques against
:class:`qt_control.linear_feedback.LinearFeedback` near hover, and the recovery of a vehicle
that spins at 9 rad/s, which (5.3) does not achieve.
"""
import math

from qt_common.conventions import GRAVITY, quaternion_multiply, rotation_matrix
from qt_control.law import ControlOutput
from qt_control.linear_feedback import LinearFeedbackGains


def tilt_limited_direction(force, max_tilt):
    """Unit vector (tuple) along ``force`` (world), tilted at most ``max_tilt`` [rad] from e_3.

    The rotors cannot pull down: a force with no upward part and no horizontal part gives e_3,
    one with a horizontal part the largest tilt towards it.
    """
    fx, fy, fz = force
    horizontal = math.hypot(fx, fy)
    if horizontal == 0.0 and fz <= 0.0:
        return (0.0, 0.0, 1.0)
    if horizontal == 0.0 or math.atan2(horizontal, max(fz, 1e-9)) <= max_tilt:
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        return (fx / norm, fy / norm, fz / norm)
    s = math.sin(max_tilt) / horizontal
    return (fx * s, fy * s, math.cos(max_tilt))


def rotation_between(a, b):
    """(w, x, y, z) quaternion of the smallest rotation that takes unit ``a`` to unit ``b``."""
    (ax, ay, az), (bx, by, bz) = a, b
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    w = 1.0 + ax * bx + ay * by + az * bz
    if w < 1e-9:                       # opposite: any perpendicular axis
        return (0.0, 1.0, 0.0, 0.0)
    norm = math.sqrt(w * w + cx * cx + cy * cy + cz * cz)
    return (w / norm, cx / norm, cy / norm, cz / norm)


class ThrustDirectionFeedback:
    """(5.3)'s gains on the thrust direction, with Euler's gyroscopic term (module docstring)."""

    name = 'thrust_direction'

    def __init__(self, vehicle, gains=LinearFeedbackGains(), max_tilt=math.radians(35.0)):
        gains.check()
        if not (math.isfinite(max_tilt) and 0.0 < max_tilt < math.pi / 2):
            raise ValueError(f'thrust_direction max_tilt must be in (0, pi/2) rad, '
                             f'got {max_tilt!r}')
        self.mass = vehicle.mass
        self.inertia = tuple(float(j) for j in vehicle.inertia)
        self.gains = gains
        self.max_tilt = float(max_tilt)
        self.motor_lag = 0.5 * (vehicle.motor_time_constant_up + vehicle.motor_time_constant_down)

    def wanted_force(self, state, reference):
        """f_d = m (a_d + g e_3) [N] in map: the position loop of (5.3) in the world frame."""
        kxy, dxy = self.gains.xy
        kz, dz = self.gains.z
        (x, y, z), (vx, vy, vz) = state.position, state.velocity
        (rx, ry, rz), (rvx, rvy, rvz) = reference.position, reference.velocity
        ax, ay, az = reference.acceleration
        m = self.mass
        return (m * (ax - kxy * (x - rx) - dxy * (vx - rvx)),
                m * (ay - kxy * (y - ry) - dxy * (vy - rvy)),
                m * (az - kz * (z - rz) - dz * (vz - rvz) + GRAVITY))

    def update(self, state, reference):
        """u_1 and tau for ``state`` (a VehicleState) and ``reference`` (a Reference)."""
        ka, da = self.gains.roll_pitch
        jx, jy, jz = self.inertia
        r_ = rotation_matrix(state.quaternion)
        n = (r_[0][2], r_[1][2], r_[2][2])
        force = self.wanted_force(state, reference)
        n_d = tilt_limited_direction(force, self.max_tilt)
        d = (n[0] - n_d[0], n[1] - n_d[1], n[2] - n_d[2])
        # R^T (n - n_d): its first two components, the tilt error in base_link.
        e1 = r_[0][0] * d[0] + r_[1][0] * d[1] + r_[2][0] * d[2]
        e2 = r_[0][1] * d[0] + r_[1][1] * d[1] + r_[2][1] * d[2]
        p, q, r = state.angular_velocity
        w1 = -ka * e1 - da * q
        w2 = -ka * e2 + da * p
        p_dot, q_dot = r * q - w2, w1 - r * p
        # Euler's equation tau = J omega' + omega x J omega, roll and pitch.
        tx = jx * p_dot + (jz - jy) * q * r
        ty = jy * q_dot + (jx - jz) * r * p
        lead = self.motor_lag * r
        torque = (tx + lead * ty, ty - lead * tx,
                  -jz * self.gains.yaw[1] * (r - reference.yaw_rate))
        thrust = max(0.0, force[0] * n[0] + force[1] * n[1] + force[2] * n[2])
        desired = quaternion_multiply(rotation_between(n, n_d), state.quaternion)
        return ControlOutput(thrust, torque, desired)

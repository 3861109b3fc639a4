"""Linear state feedback u_n = -K_L x of the thesis, (5.3).

With the errata's reading of (5.3)-(5.8), the state includes velocities and the law acts on
the error to the reference: u_n = u_0 - K_L (x - x_ref), where u_0 = [m g, 0, 0, 0] is the
hover wrench and x = [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]. K_L is the linearization
of a cascade: horizontal position errors ask for small tilts through the chain signs of the
REP-103 frame (x'' = +g theta, y'' = -g phi at hover), and the attitude loop turns the tilt
error into torque. Horizontal errors are taken in the reference heading's frame, so that the
law is the same linear law at any constant reference yaw.
"""
from dataclasses import dataclass
import math

import numpy as np

from qt_common.conventions import GRAVITY, euler_from_quaternion, quaternion_from_euler
from qt_control.law import ControlOutput


@dataclass(frozen=True)
class LinearFeedbackGains:
    """Per-axis gains: (proportional, derivative) pairs, SI units [1/s^2], [1/s]."""

    xy: tuple = (2.25, 2.4)
    z: tuple = (4.0, 3.2)
    roll_pitch: tuple = (64.0, 12.0)
    yaw: tuple = (9.0, 6.0)
    feed_forward: bool = False  # add the reference's acceleration and jerk (beyond (5.3))

    def check(self):
        for name in ('xy', 'z', 'roll_pitch', 'yaw'):
            kp, kd = getattr(self, name)
            if not (math.isfinite(kp) and math.isfinite(kd) and kp > 0 and kd > 0):
                raise ValueError(f'linear_feedback gains {name} = ({kp}, {kd}) must be finite '
                                 f'and > 0 (a positive K_L, as (5.3) requires)')


def gain_matrix(mass, inertia, gains):
    """K_L of (5.3): the 4 x 12 matrix with u_n = u_0 - K_L (x - x_ref), at reference yaw 0.

    Rows: thrust [N], tau_x, tau_y, tau_z [N m]. Columns: position (3), velocity (3),
    Euler angles (roll, pitch, yaw) (3), body rates (3).
    """
    gains.check()
    kxy, dxy = gains.xy
    kz, dz = gains.z
    ka, da = gains.roll_pitch
    ky, dy = gains.yaw
    jx, jy, jz = inertia
    k = np.zeros((4, 12))
    k[0, 2], k[0, 5] = mass * kz, mass * dz
    # roll: phi_ref = (kxy e_y + dxy e_vy) / g, tau_x = -Jx (ka (phi - phi_ref) + da p)
    k[1, 6], k[1, 9] = jx * ka, jx * da
    k[1, 1], k[1, 4] = -jx * ka * kxy / GRAVITY, -jx * ka * dxy / GRAVITY
    # pitch: theta_ref = -(kxy e_x + dxy e_vx) / g, tau_y = -Jy (ka (theta - theta_ref) + da q)
    k[2, 7], k[2, 10] = jy * ka, jy * da
    k[2, 0], k[2, 3] = jy * ka * kxy / GRAVITY, jy * ka * dxy / GRAVITY
    k[3, 8], k[3, 11] = jz * ky, jz * dy
    return k


def wrap_angle(angle):
    """``angle`` [rad] wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class LinearFeedback:
    """The linear state feedback law (5.3) with gains from a preset."""

    name = 'linear_feedback'

    def __init__(self, vehicle, gains=LinearFeedbackGains()):
        self.mass = vehicle.mass
        self.inertia = tuple(vehicle.inertia)
        self.gains = gains
        self.k = gain_matrix(vehicle.mass, vehicle.inertia, gains)

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): memoryless, nothing to set."""

    def error_state(self, state, reference):
        """x - x_ref, with horizontal errors in the reference heading's frame.

        The reference's body rates are (0, 0, psi_dot_ref): a yaw-rate reference (a path's
        heading rate, the emergency mode's psi_dot_d) enters the yaw rate error.
        """
        roll, pitch, yaw = euler_from_quaternion(state.quaternion)
        p, q, r = state.angular_velocity
        c, s = math.cos(reference.yaw), math.sin(reference.yaw)
        ex, ey, ez = (p - r for p, r in zip(state.position, reference.position))
        evx, evy, evz = (v - r for v, r in zip(state.velocity, reference.velocity))
        return np.array([c * ex + s * ey, -s * ex + c * ey, ez,
                         c * evx + s * evy, -s * evx + c * evy, evz,
                         roll, pitch, wrap_angle(yaw - reference.yaw),
                         p, q, r - reference.yaw_rate])

    def update(self, state, reference):
        """u_n of (5.3) for ``state`` (a VehicleState) and ``reference`` (a Reference)."""
        e = self.error_state(state, reference)
        u = -self.k @ e
        u[0] += self.mass * GRAVITY
        kxy, dxy = self.gains.xy
        roll_ref = (kxy * e[1] + dxy * e[4]) / GRAVITY
        pitch_ref = -(kxy * e[0] + dxy * e[3]) / GRAVITY
        if self.gains.feed_forward:
            roll_ref, pitch_ref = self.add_feed_forward(u, reference, roll_ref, pitch_ref)
        desired = quaternion_from_euler(roll_ref, pitch_ref, reference.yaw)
        return ControlOutput(float(u[0]), (float(u[1]), float(u[2]), float(u[3])), desired)

    def add_feed_forward(self, u, reference, roll_ref, pitch_ref):
        """Add to ``u`` (in place) the reference's acceleration and jerk through the same
        small-angle chain as the feedback (x'' = g theta, y'' = -g phi in the reference heading's
        frame, z'' = (u1 - m g)/m); returns the attitude references with their share."""
        c, s = math.cos(reference.yaw), math.sin(reference.yaw)
        ax, ay, az = reference.acceleration
        jx_, jy_, _ = reference.jerk
        pitch_ff = (c * ax + s * ay) / GRAVITY
        roll_ff = -(-s * ax + c * ay) / GRAVITY
        pitch_rate_ff = (c * jx_ + s * jy_) / GRAVITY
        roll_rate_ff = -(-s * jx_ + c * jy_) / GRAVITY
        ka, da = self.gains.roll_pitch
        jx, jy, _ = self.inertia
        u[0] += self.mass * az
        u[1] += jx * (ka * roll_ff + da * roll_rate_ff)
        u[2] += jy * (ka * pitch_ff + da * pitch_rate_ff)
        return roll_ref + roll_ff, pitch_ref + pitch_ff

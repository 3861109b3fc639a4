"""Kinematics the laws share: 3-vectors as tuples, and the body rates a reference's jerk asks
for (differential flatness, Mellinger and Kumar 2011)."""
import math


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def unit(a):
    n = math.sqrt(dot(a, a))
    return (a[0] / n, a[1] / n, a[2] / n)


def columns(r):
    """The columns of a 3 x 3 matrix given as rows."""
    return tuple(tuple(r[i][j] for i in range(3)) for j in range(3))


def flat_rates(r_d, force, jerk, yaw_rate, mass):
    """W_d [rad/s] in the desired body frame R_d (rows) for a desired thrust force ``force`` [N]
    (world) that moves by m j_d with the reference's ``jerk`` [m/s^3]: the rate at which
    b3d = F/|F| turns, d b3d/dt = (dF - (b3d . dF) b3d)/|F|, gives
    W_d = (-b2d . d b3d/dt, b1d . d b3d/dt, psi_d' b3d . e3)."""
    b1, b2, b3 = columns(r_d)
    norm = math.sqrt(dot(force, force))
    d_force = tuple(mass * j for j in jerk)
    along = dot(b3, d_force)
    d_b3 = tuple((d - along * b) / norm for d, b in zip(d_force, b3))
    return (-dot(b2, d_b3), dot(b1, d_b3), yaw_rate * b3[2])


def body_rates(r, r_d, w_d):
    """R^T R_d W_d: rates ``w_d`` of the desired frame R_d expressed in the body frame R."""
    in_world = tuple(sum(r_d[k][j] * w_d[j] for j in range(3)) for k in range(3))
    return tuple(sum(r[k][i] * in_world[k] for k in range(3)) for i in range(3))

"""The downward camera's geometry: where the point seen at a pixel lies on the target's plane.

One implementation for the IBVS law (qt_control.ibvs, (4.29) with the ERRATA fix) and the
replanner's world-frame target estimate (qt_planner.target_estimate). The pixel's ray,
rotated optical -> body -> world with the vehicle's full attitude R(q), is met with the plane
z = target_height; its rate follows from the image rates and Omega (d/dt R v = R (Omega x v)).
``attitude_compensation=False`` gives the level-camera form of ERRATA (4.29) instead,
Rz(psi) R_bc (Z/f) [u - c_x, v - c_y, f], which reads the vehicle's own rotation as target
motion (qt_control.ibvs says why that is unstable).

The defaults are the plant's camera (qt_sim.camera.CameraModel, the AR.Drone 2.0 bottom
camera, and the AGV's chessboard top), repeated here because qt_common does not depend on
qt_sim (a test compares them): 320 x 240 px, fx = fy = 256.05 px (64 deg horizontal field of
view), c = (159.5, 119.5) px, the lens 2 cm below the centre of mass, R_bc = R_BODY_OPTICAL
(optical x = -body y, optical y = -body x, optical z = -body z), the plane 0.10 m up.
"""
from collections import namedtuple
from dataclasses import dataclass
import math

from qt_common.conventions import euler_from_quaternion, euler_rates, rotation_matrix
from qt_common.conventions import stamp_to_ns

FOCAL_LENGTH = 256.05                          # [px] fx = fy, 320 px over 64 deg
PRINCIPAL_POINT = (159.5, 119.5)               # [px] c_x, c_y
ROTATION_BODY_OPTICAL = ((0.0, -1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, -1.0))  # body <- optical
LENS_OFFSET = (0.0, 0.0, -0.02)                # [m] lens in base_link
TARGET_HEIGHT = 0.10                           # [m] the AGV's chessboard top above the floor


ImageTrack = namedtuple('ImageTrack', [
    'stamp',     # [ns] time of the image the centroid was measured in
    'detected',  # bool: the detection rule of section 4.2 holds
    'u',         # [px] centroid column (4.21)/(4.22)
    'v',         # [px] centroid row
    'u_rate',    # [px/s]
    'v_rate',    # [px/s]
    'raw_u',     # [px] the centroid before the tracker's Kalman filter (NaN: not given)
    'raw_v',     # [px]
], defaults=(math.nan, math.nan))


def image_track(msg):
    """The :class:`ImageTrack` of a qt_msgs/TargetTrack (the tracker's Kalman estimate)."""
    return ImageTrack(stamp_to_ns(msg.header.stamp), bool(msg.detected), msg.u, msg.v,
                      msg.u_rate, msg.v_rate, msg.raw_u, msg.raw_v)


def _rotation(rows):
    m = tuple(tuple(float(v) for v in row) for row in rows)
    if len(m) != 3 or any(len(row) != 3 for row in m) or not all(
            math.isfinite(v) for row in m for v in row):
        raise ValueError(f'rotation_body_camera must be a finite 3 x 3 matrix, got {rows!r}')
    for i in range(3):
        for j in range(3):
            dot = sum(m[k][i] * m[k][j] for k in range(3))
            if abs(dot - (1.0 if i == j else 0.0)) > 1e-6:
                raise ValueError('rotation_body_camera must be a rotation (orthonormal columns)')
    return m


def _mat_vec(m, v):
    return tuple(m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3))


@dataclass(frozen=True)
class DownwardCamera:
    """A pinhole camera fixed on the vehicle, looking at the plane z = target_height."""

    focal_length: tuple = (FOCAL_LENGTH, FOCAL_LENGTH)  # [px] (fx, fy)
    principal_point: tuple = PRINCIPAL_POINT            # [px] (c_x, c_y)
    rotation_body_camera: tuple = ROTATION_BODY_OPTICAL  # v_body = R_bc v_optical (REP-103)
    offset: tuple = LENS_OFFSET                          # [m] lens position in base_link
    target_height: float = TARGET_HEIGHT                 # [m] the tracked plane above z = 0

    def __post_init__(self):
        fx, fy = (float(f) for f in self.focal_length)
        cx, cy = (float(c) for c in self.principal_point)
        if not all(math.isfinite(v) for v in (fx, fy, cx, cy)) or not (fx > 0 and fy > 0):
            raise ValueError('focal lengths must be > 0 and the principal point finite [px]')
        offset = tuple(float(v) for v in self.offset)
        if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
            raise ValueError(f'camera offset must be 3 finite numbers [m], got {self.offset!r}')
        if not math.isfinite(float(self.target_height)):
            raise ValueError(f'target_height = {self.target_height} must be finite [m]')
        object.__setattr__(self, 'focal_length', (fx, fy))
        object.__setattr__(self, 'principal_point', (cx, cy))
        object.__setattr__(self, 'rotation_body_camera', _rotation(self.rotation_body_camera))
        object.__setattr__(self, 'offset', offset)
        object.__setattr__(self, 'target_height', float(self.target_height))

    def point_on_plane(self, state, pixel, pixel_rate, attitude_compensation=True):
        """(d, d'): the horizontal position [m] of the point seen at ``pixel`` (u, v) [px]
        relative to the vehicle's centre of mass, world frame, and its rate [m/s] from
        ``pixel_rate`` (u', v') [px/s]; d' is the point's velocity less the vehicle's.

        None when the lens is not above the plane or the pixel's ray does not point down.
        ``state`` has position, velocity, quaternion (w, x, y, z), angular_velocity (body).
        """
        (fx, fy), (cx, cy) = self.focal_length, self.principal_point
        r = rotation_matrix(state.quaternion)
        p, q, rr = state.angular_velocity
        ray = ((pixel[0] - cx) / fx, (pixel[1] - cy) / fy, 1.0)
        dray = (pixel_rate[0] / fx, pixel_rate[1] / fy, 0.0)
        r_bc = self.rotation_body_camera
        ray_b, dray_b = _mat_vec(r_bc, ray), _mat_vec(r_bc, dray)
        offset_w = _mat_vec(r, self.offset)
        ox, oy, oz = self.offset
        doffset_w = _mat_vec(r, (q * oz - rr * oy, rr * ox - p * oz, p * oy - q * ox))
        height = state.position[2] + offset_w[2] - self.target_height
        dheight = state.velocity[2] + doffset_w[2]
        if not height > 1e-3:
            return None
        if attitude_compensation:
            # d_w = R R_bc ray, d_w' = R (Omega x R_bc ray) + R R_bc ray'; point = lens + s d_w.
            cross = (q * ray_b[2] - rr * ray_b[1], rr * ray_b[0] - p * ray_b[2],
                     p * ray_b[1] - q * ray_b[0])
            d = _mat_vec(r, ray_b)
            dd = _mat_vec(r, tuple(a + b for a, b in zip(cross, dray_b)))
            down = -d[2]
            if not down > 1e-6:
                return None
            s = height / down
            ds = (dheight * down + height * dd[2]) / (down * down)
            rel = (s * d[0], s * d[1])
            drel = (ds * d[0] + s * dd[0], ds * d[1] + s * dd[1])
        else:
            # Level camera: Rz(psi) R_bc (Z/f) [u - c_x, v - c_y, f], Z = lens height.
            w, x, y, z = state.quaternion
            yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
            yaw_rate = euler_rates(euler_from_quaternion(state.quaternion),
                                   state.angular_velocity)[2]
            c, sn = math.cos(yaw), math.sin(yaw)
            bx, by = height * ray_b[0], height * ray_b[1]
            dbx = dheight * ray_b[0] + height * dray_b[0]
            dby = dheight * ray_b[1] + height * dray_b[1]
            rel = (c * bx - sn * by, sn * bx + c * by)
            drel = (c * dbx - sn * dby - yaw_rate * rel[1], sn * dbx + c * dby + yaw_rate * rel[0])
        # point - vehicle = (point - lens) + (lens - vehicle), lens - vehicle = R offset.
        return ((rel[0] + offset_w[0], rel[1] + offset_w[1]),
                (drel[0] + doffset_w[0], drel[1] + doffset_w[1]))


"""Image-based visual servoing of the thesis, section 4.2, (4.29), with the ERRATA fix.

(4.29) is the position law (3.80) with the image centroid in place of the position error:
U_i = -(e_i' + e_i) - e_i' - (alpha1_i/alpha2_i) e_i (plus g on z), i.e. (3.80) with
x_d'' = 0. As printed it feeds raw pixels (u_c, v_c) into U. ERRATA (4.29): take the pixels
relative to the principal point, scale them by Z/f and rotate them camera -> body -> world
(yaw); the centroid is target - camera, so the horizontal error is

    e = -(Rz(psi) R_bc (Z/f) [u - c_x, v - c_y, f])_xy                       (level camera)

and e' follows from the image rates (u', v'), Z' = z' and psi'. That level form is what
ERRATA asks for, and it is unstable on our plant: the image rates carry the optical flow of
the vehicle's own rotation (f Omega, about 900 px/s at 3.5 rad/s), which the level form reads
as target motion (Z Omega, 5 m/s at 1.4 m), feeding the attitude rate back into the tilt it
asks for; from a 0.3 m offset the vehicle loses the target and crashes
(tests/test_laws_advanced.py). ``attitude_compensation`` (on by default, a change written
down) replaces Rz(psi) by the full R(q), intersects the pixel's ray with the target plane
z = target_height and differentiates it with Omega (d/dt R v = R (Omega x v)): exact for a
tilted, rotating vehicle, and equal to the level form when roll, pitch and Omega are zero.

The altitude is held at the reference's z (the z row of (4.29)); psi_d is the reference yaw
(the thesis uses the AGV's yaw). U goes through the quaternion backstepping cascade:
q_d = q_t (x) q_z (ERRATA: "q_d from (3.97)" should be (3.83)/(2.60)) and the attitude law
(3.97), both corrected (:mod:`qt_control.quaternion_backstepping`).

No detection (or a track older than ``track_timeout``, or a centroid whose ray cannot meet the
target plane): the law holds the horizontal position where the target was lost (or where it
first ran), with the same law (3.80), until the target is detected again.

The camera is a :class:`qt_common.camera.DownwardCamera` (its defaults are the plant's: the
AR.Drone 2.0 bottom camera looking at the AGV's chessboard top); its ``point_on_plane`` is the
ray-plane geometry above, shared with the replanner's target estimate.

Gains, thesis Table 4.2: alpha1 = 0.8, alpha2 = 0.1 -> swapped to alpha1 = 0.1, alpha2 = 0.8,
the values of Table 3.5 for the law (3.80) that (4.29) is built on (omega_n 1.06 rad/s, zeta
0.94). The swap was made because the printed ones (omega_n 3 rad/s, zeta 0.33) were expected
to tilt the vehicle 30 deg from a 0.5 m offset and lose the target; flown in the graph
(`--preset thesis`, docs/SCENARIOS.md) they do not: 13.7 deg, the target in 99 % of the
frames, and the AGV tracked 3-4x closer. The default stays until the chapter-4 scenarios are
re-verified with them. The attitude gains are those of
:class:`qt_control.quaternion_backstepping.QuaternionBacksteppingGains`.
"""
from dataclasses import dataclass, field
import math

from qt_common.camera import DownwardCamera
from qt_control.quaternion_backstepping import QuaternionBacksteppingGains, QuaternionCascade
from qt_control.quaternion_backstepping import position_control_3_80

@dataclass(frozen=True)
class ImageServoGains:
    """Gains of (4.29) per axis (x, y, z), Table 4.2, and the attitude cascade's gains."""

    alpha1: tuple = (0.1, 0.1, 0.1)     # [1] Table 4.2's alpha2 (Table 3.5's alpha1)
    alpha2: tuple = (0.8, 0.8, 0.8)     # [1] Table 4.2's alpha1 (Table 3.5's alpha2)
    attitude: QuaternionBacksteppingGains = field(default_factory=QuaternionBacksteppingGains)
    track_timeout: float = 0.5          # [s] an older track counts as not detected
    attitude_compensation: bool = True  # de-rotate the pixel ray with the full R(q)

    def check(self):
        for name in ('alpha1', 'alpha2'):
            values = getattr(self, name)
            if len(values) != 3 or not all(math.isfinite(v) and v > 0 for v in values):
                raise ValueError(f'ibvs {name} = {values} must be three finite numbers > 0')
        if not (math.isfinite(self.track_timeout) and self.track_timeout > 0):
            raise ValueError(f'ibvs track_timeout = {self.track_timeout} must be > 0 [s]')
        self.attitude.check()


class ImageBasedVisualServoing:
    """IBVS (4.29), corrected, with quaternion backstepping attitude and altitude hold.

    Parameters
    ----------
    vehicle : qt_common.vehicle.VehicleParams
    camera : qt_common.camera.DownwardCamera
    gains : ImageServoGains

    Call :meth:`set_track` with each new :class:`qt_common.camera.ImageTrack`, :meth:`update`
    every step.
    """

    name = 'ibvs'

    def __init__(self, vehicle, camera=DownwardCamera(), gains=ImageServoGains()):
        gains.check()
        self.camera = camera
        self.gains = gains
        self.cascade = QuaternionCascade(vehicle, gains.attitude)
        self.reset()

    def reset(self):
        self.track = None
        self.hold = None           # (x, y) [m] held while the target is not seen
        self.image_error = None    # (e, e') of the last update [m, m/s], world frame
        self.horizontal_acceleration = (0.0, 0.0)  # U_x, U_y [m/s^2] of the last update
        self.cascade.reset()

    def start(self, state, desired):
        """Take over the flight (:mod:`qt_control.law`): q_d continues ``desired``."""
        self.reset()
        self.cascade.reset(desired)

    def set_track(self, track):
        """The latest :class:`qt_common.camera.ImageTrack` (or None)."""
        self.track = track

    def detected(self, state):
        """True when the latest track has the target and is at most track_timeout old."""
        t = self.track
        return (t is not None and bool(t.detected)
                and (state.stamp - t.stamp) * 1e-9 <= self.gains.track_timeout
                and all(math.isfinite(v) for v in (t.u, t.v, t.u_rate, t.v_rate)))

    def image_error_4_29(self, state, track):
        """Horizontal (e, e') [m, m/s] of the vehicle from the target, from the image (ERRATA).

        None when the lens is not above the target plane or the pixel's ray does not point down
        (the centroid cannot be on the target plane).
        """
        seen = self.camera.point_on_plane(state, (track.u, track.v), (track.u_rate, track.v_rate),
                                          self.gains.attitude_compensation)
        if seen is None:
            return None
        # e = vehicle - target: the negated point seen, relative to the vehicle.
        (dx, dy), (ddx, ddy) = seen
        return (-dx, -dy), (-ddx, -ddy)

    def update(self, state, reference):
        """u1 [N], tau [N m] and q_d: (4.29) on the image when detected, else position hold."""
        ez, dez = state.position[2] - reference.position[2], state.velocity[2]
        error = self.image_error_4_29(state, self.track) if self.detected(state) else None
        if error is not None:
            (ex, ey), (dex, dey) = error
            self.hold = None
            self.image_error = error
        else:
            if self.hold is None:
                self.hold = tuple(state.position[:2])
            ex, ey = state.position[0] - self.hold[0], state.position[1] - self.hold[1]
            dex, dey = state.velocity[0], state.velocity[1]
            self.image_error = None
        u = position_control_3_80((ex, ey, ez), (dex, dey, dez), (0.0, 0.0, 0.0),
                                  self.gains.alpha1, self.gains.alpha2)
        self.horizontal_acceleration = (u[0], u[1])
        return self.cascade.output(state, u, reference.yaw)

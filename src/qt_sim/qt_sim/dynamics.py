"""Rigid-body quadrotor plant: the physics core of qt_sim (pure Python, no rclpy).

Model, SI units, frames of :mod:`qt_common.conventions` (world ``map`` ENU, body ``base_link``
FLU, R body to world, Hamilton quaternions (w, x, y, z), v_world = q (x) v_body (x) q*):

* rotors, thesis (2.1) with constant coefficients and loss of effectiveness LoE_i:
  f_i = (1 - LoE_i) k_T w_i^2 [N], drag torque (1 - LoE_i) k_Q w_i^2 [N m] on the body about
  -s_i z (s_i = ``MOTOR_SPIN``, +1 counter-clockwise seen from above);
* wrench, (5.1)/(5.2) as corrected in ERRATA (Chapter 2, (2.2) and Chapter 5, (5.2)):
  u = [sum f_i, sum y_i f_i, -sum x_i f_i, -sum s_i c_tf f_i], exactly the map of
  :func:`qt_common.vehicle.effectiveness_matrix` with ``rotor_effectiveness = 1 - LoE``;
* motors: commanded speed w_cmd,i = w_max sqrt(c_i), first-order lag
  dw_i/dt = (w_cmd,i - w_i) / tau, tau = ``motor_time_constant_up`` while w_cmd,i > w_i, else
  ``motor_time_constant_down``; speeds stay within [min_rotor_speed, max_rotor_speed];
* translation, (2.16) with the gravity sign of ERRATA (2.9)/(2.16)/(5.1), plus drag and
  disturbances: m dv/dt = R [0, 0, sum f_i] - m g e3 + F_drag + F_ext,
  F_drag = -R diag(linear_drag) R^T (v - v_wind) - quadratic_drag |v - v_wind| (v - v_wind)
  (a drag linear in the airspeed, and the airframe's quadratic drag);
* rotation, (2.16)/(2.51): J dOmega/dt = tau - Omega x J Omega - diag(rotational_drag) Omega
  (+ payload gravity torque), the drag term being the airframe's and rotors' aerodynamic
  damping of the body rates (what bounds the spin of a vehicle that has given up yaw), with
  the quaternion kinematics of ERRATA (2.51)/(2.52): dq/dt = +1/2 q (x) [0, Omega]
  (the thesis prints -1/2, which contradicts its own (2.26), (2.33), (2.53)).

The state (17 floats: position, velocity, quaternion, body rates, rotor speeds) is integrated
with one classical RK4 step per :meth:`Quadrotor.step`, written on Python floats: numpy on
3-vectors costs about a microsecond per operation, which would cap one vehicle at a few
thousand steps per second (see DESIGN.md, "Time, lockstep and determinism").

Not modelled: rotor inertia (gyroscopic and reaction torques of spinning up), blade flapping and
rotor drag, ground effect, friction other than "resting vehicles do not slide".
"""
import math

from qt_common.conventions import GRAVITY, MOTOR_COUNT, MOTOR_SPIN, rotation_matrix

# State layout of the flat float list integrated by RK4.
_POS, _VEL, _QUAT, _RATE, _ROTOR = 0, 3, 6, 10, 13
_STATE_SIZE = 17


def commanded_rotor_speeds(params, command):
    """Rotor speeds [rad/s] that the motors settle at for normalized commands ``command``.

    w_cmd,i = max_rotor_speed * sqrt(c_i), with c_i clamped to [0, 1] (NaN counts as 0) and
    the result to [min_rotor_speed, max_rotor_speed]. Since f = k_T w^2, the steady thrust is
    c_i * max_rotor_thrust: the command is a thrust fraction.
    """
    w_max, w_min = params.max_rotor_speed, params.min_rotor_speed
    speeds = []
    for c in command:
        if not c > 0.0:  # also NaN: motor off
            w = 0.0
        elif c >= 1.0:
            w = w_max
        else:
            w = w_max * math.sqrt(c)
        speeds.append(w_min if w < w_min else w)
    return tuple(speeds)


def _derivative(s, c):
    """Time derivative of the 17-float state ``s`` under the step constants ``c`` (see module)."""
    (_, _, _, vx, vy, vz, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4) = s
    (inv_m, g,
     t1, t2, t3, t4, x1, x2, x3, x4, y1, y2, y3, y4, z1, z2, z3, z4,
     inv_jx, inv_jy, inv_jz, jyz, jzx, jxy, dx, dy, dz, kd, gx, gy, gz, pg, prx, pry, prz,
     inv_up, inv_down,
     wind_x, wind_y, wind_z, fex, fey, fez, c1, c2, c3, c4) = c
    # Rotor thrust and torques, (2.1) and (5.1)/(5.2): coefficients already carry 1 - LoE.
    o1, o2, o3, o4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    thrust = t1 * o1 + t2 * o2 + t3 * o3 + t4 * o4
    tau_x = x1 * o1 + x2 * o2 + x3 * o3 + x4 * o4
    tau_y = y1 * o1 + y2 * o2 + y3 * o3 + y4 * o4
    tau_z = z1 * o1 + z2 * o2 + z3 * o3 + z4 * o4
    # Rotation matrix body to world of q (conventions.rotation_matrix, inlined).
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    r00, r01, r02 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
    r10, r11, r12 = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
    r20, r21, r22 = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)
    # Linear drag in the body frame: F_drag = -R diag(d) R^T (v - v_wind).
    ux, uy, uz = vx - wind_x, vy - wind_y, vz - wind_z
    bx = -dx * (r00 * ux + r10 * uy + r20 * uz)
    by = -dy * (r01 * ux + r11 * uy + r21 * uz)
    bz = -dz * (r02 * ux + r12 * uy + r22 * uz) + thrust
    # Translation (2.16): m dv/dt = R ([0, 0, T] + body drag) - m g e3 + F_ext + F_quad,
    # with the airframe's quadratic drag F_quad = -k |v - v_wind| (v - v_wind).
    if kd:
        k = kd * math.sqrt(ux * ux + uy * uy + uz * uz)
        fex, fey, fez = fex - k * ux, fey - k * uy, fez - k * uz
    ax = (r00 * bx + r01 * by + r02 * bz + fex) * inv_m
    ay = (r10 * bx + r11 * by + r12 * bz + fey) * inv_m
    az = (r20 * bx + r21 * by + r22 * bz + fez) * inv_m - g
    # Payload gravity torque r x (R^T (-m_p g e3)), pg = -m_p g.
    if pg:
        fx, fy, fz = pg * r20, pg * r21, pg * r22
        tau_x += pry * fz - prz * fy
        tau_y += prz * fx - prx * fz
        tau_z += prx * fy - pry * fx
    # Rotation (2.16)/(2.51): J dOmega/dt = tau - Omega x J Omega - diag(gamma) Omega, J diagonal.
    dp = (tau_x - gx * p + jyz * q * r) * inv_jx
    dq = (tau_y - gy * q + jzx * r * p) * inv_jy
    dr = (tau_z - gz * r + jxy * p * q) * inv_jz
    # Quaternion kinematics, ERRATA (2.51): dq/dt = +1/2 q (x) [0, Omega].
    hp, hq, hr = 0.5 * p, 0.5 * q, 0.5 * r
    # First-order motor lag with direction-dependent time constant.
    e1, e2, e3, e4 = c1 - w1, c2 - w2, c3 - w3, c4 - w4
    return (vx, vy, vz, ax, ay, az,
            -qx * hp - qy * hq - qz * hr,
            qw * hp + qy * hr - qz * hq,
            qw * hq - qx * hr + qz * hp,
            qw * hr + qx * hq - qy * hp,
            dp, dq, dr,
            e1 * (inv_up if e1 > 0.0 else inv_down),
            e2 * (inv_up if e2 > 0.0 else inv_down),
            e3 * (inv_up if e3 > 0.0 else inv_down),
            e4 * (inv_up if e4 > 0.0 else inv_down))


class Quadrotor:
    """One quadrotor: rigid body, four rotors with motor lag, disturbances and a ground plane.

    Parameters
    ----------
    params : qt_common.vehicle.VehicleParams
        Vehicle constants (SI units).
    position : sequence of 3 floats
        Initial position [m] in ``map`` (ENU).
    yaw : float
        Initial heading [rad] (rotation about world z; roll and pitch start at zero).
    crash_speed : float
        Vertical touchdown speed [m/s] above which an impact counts as a crash.
    ground : bool
        Model the ground plane z = 0. The vehicle starts resting on it when ``position`` has
        z <= 0 (z is then set to 0).

    Disturbance inputs (read at the start of every step):

    * ``rotor_loss_of_effectiveness``: list of 4 values in [0, 1] (clamped), LoE_i;
    * ``wind``: world-frame air velocity [m/s] seen by the linear drag;
    * ``external_force``: world-frame force [N], persistent until changed;
    * :meth:`apply_impulse` and :meth:`set_payload`.

    Ground plane (``ground=True``), applied after each RK4 step:

    * airborne and the step ends at z <= 0: touchdown. z = 0, the vertical speed at z = 0
      (interpolated within the step) is the impact speed (``impact_speed`` keeps the largest),
      velocity and body rates are zeroed, roll and pitch levelled, yaw kept;
    * resting and the step ends at z <= 0 (the net vertical force did not lift it off): the
      pose of the step's start is kept, velocity and rates stay 0, the rotor speeds evolve;
    * the step ends at z > 0: airborne (lift-off).

    Crash: an impact faster than ``crash_speed`` or, airborne, a tilt beyond 90 degrees (body z
    pointing below the horizon) sets ``crashed`` and ``crash_reason``. From then on the motors
    are off (rotor speeds 0, commands ignored) and the vehicle falls and rests on the ground.
    """

    def __init__(self, params, position=(0.0, 0.0, 0.0), yaw=0.0, crash_speed=1.5,
                 ground=True):
        if not (math.isfinite(crash_speed) and crash_speed > 0):
            raise ValueError(f'crash_speed must be a finite number > 0 [m/s], got {crash_speed!r}')
        self.params = params
        self.crash_speed = float(crash_speed)
        self.ground = bool(ground)
        self.rotor_loss_of_effectiveness = [0.0] * MOTOR_COUNT
        self.wind = (0.0, 0.0, 0.0)
        self.external_force = (0.0, 0.0, 0.0)
        # Rotor geometry: per-rotor coefficients of w_i^2 in [thrust, tau_x, tau_y, tau_z],
        # from the same positions and spins as qt_common.vehicle.effectiveness_matrix.
        k_t, k_q = params.thrust_coefficient, params.drag_torque_coefficient
        self._rotor_coefficients = tuple(
            (k_t, y * k_t, -x * k_t, -spin * k_q)
            for (x, y), spin in zip(params.rotor_positions(), MOTOR_SPIN))
        self._inv_tau_up = 1.0 / params.motor_time_constant_up
        self._inv_tau_down = 1.0 / params.motor_time_constant_down
        self._payload_mass = 0.0
        self._payload_offset = (0.0, 0.0, 0.0)
        self._update_mass_properties()
        self._time = 0.0
        self._interval_start = None  # (time, world velocity) of start_interval
        self._impact_speed = 0.0
        self._crashed = False
        self._crash_reason = ''
        self._on_ground = False
        self._s = [0.0] * _STATE_SIZE
        self._s[_QUAT] = 1.0
        half = 0.5 * float(yaw)
        self.set_state(position=position, quaternion=(math.cos(half), 0.0, 0.0, math.sin(half)))

    # ------------------------------------------------------------------ state access
    @property
    def time(self):
        """Simulated time [s] (sum of the steps taken)."""
        return self._time

    @property
    def position(self):
        """Position [m] in ``map`` (ENU)."""
        return tuple(self._s[_POS:_POS + 3])

    @property
    def velocity(self):
        """Velocity [m/s] in ``map`` (ENU)."""
        return tuple(self._s[_VEL:_VEL + 3])

    @property
    def quaternion(self):
        """Unit quaternion (w, x, y, z), body (FLU) to world (ENU)."""
        return tuple(self._s[_QUAT:_QUAT + 4])

    @property
    def angular_velocity(self):
        """Body angular velocity Omega = (p, q, r) [rad/s] in ``base_link``."""
        return tuple(self._s[_RATE:_RATE + 3])

    @property
    def rotor_speeds(self):
        """Rotor speeds w_i [rad/s], motor order of conventions (M1 front-left first)."""
        return tuple(self._s[_ROTOR:_ROTOR + 4])

    @property
    def specific_force(self):
        """Accelerometer reading [m/s^2] in ``base_link`` at the end of the last step.

        R^T (a + g e3): non-gravitational force over mass (thrust, drag, external force;
        impulses are not seen). Resting on the ground it is R^T (g e3), the normal force.
        """
        if self._specific_force is None:
            self._specific_force = self._compute_specific_force(*self._specific_force_source)
        return self._specific_force

    def start_interval(self):
        """Start the interval :meth:`mean_specific_force` averages over (an IMU sample)."""
        self._interval_start = (self._time, tuple(self._s[_VEL:_VEL + 3]))

    def mean_specific_force(self):
        """Accelerometer reading [m/s^2] in ``base_link`` averaged over the interval since
        :meth:`start_interval`: R^T (dv/dt + g e3), dv the change of the world velocity, R the
        attitude at its end. Unlike :attr:`specific_force` it sees what stops or kicks the
        vehicle within a step (a touchdown, a push), as an IMU's delta-velocity does, so that
        integrated it gives the velocity change; before any interval, the instant value."""
        start = self._interval_start
        if start is None or self._time <= start[0]:
            return self.specific_force
        t0, v0 = start
        r = rotation_matrix(self._s[_QUAT:_QUAT + 4])
        a = [(v - w) / (self._time - t0) for v, w in zip(self._s[_VEL:_VEL + 3], v0)]
        a[2] += GRAVITY
        return tuple(r[0][i] * a[0] + r[1][i] * a[1] + r[2][i] * a[2] for i in range(3))

    @property
    def mass(self):
        """Total mass [kg], payload included."""
        return self.params.mass + self._payload_mass

    @property
    def inertia(self):
        """Diagonal of the inertia [kg m^2] about the body axes, payload included."""
        return self._inertia

    @property
    def payload(self):
        """(mass [kg], body offset [m]) of the attached payload."""
        return self._payload_mass, self._payload_offset

    @property
    def on_ground(self):
        """True while the vehicle rests on the ground plane."""
        return self._on_ground

    @property
    def impact_speed(self):
        """Largest touchdown speed so far [m/s] (0 if it never touched down from the air)."""
        return self._impact_speed

    @property
    def crashed(self):
        """True after an impact faster than ``crash_speed`` or a tilt beyond 90 degrees."""
        return self._crashed

    @property
    def crash_reason(self):
        """Why the vehicle crashed ('' while it has not)."""
        return self._crash_reason

    @property
    def tilt(self):
        """Angle [rad] between body z and world z, in [0, pi]."""
        qx, qy = self._s[_QUAT + 1], self._s[_QUAT + 2]
        return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))

    def set_state(self, position=None, velocity=None, quaternion=None, angular_velocity=None,
                  rotor_speeds=None):
        """Overwrite any part of the state (None keeps it); the quaternion is normalized.

        Units as the properties of the same names. With ``ground`` on, a position at z <= 0
        puts the vehicle at rest on the ground (z = 0, roll and pitch levelled; velocity and
        rates are kept, so a step with net upward force lifts it off).
        """
        s = list(self._s)
        for value, start, size in ((position, _POS, 3), (velocity, _VEL, 3),
                                   (quaternion, _QUAT, 4), (angular_velocity, _RATE, 3),
                                   (rotor_speeds, _ROTOR, 4)):
            if value is not None:
                value = [float(v) for v in value]
                if len(value) != size or not all(math.isfinite(v) for v in value):
                    raise ValueError(f'need {size} finite values, got {value!r}')
                s[start:start + size] = value
        norm = math.sqrt(sum(v * v for v in s[_QUAT:_QUAT + 4]))
        if not norm > 0:
            raise ValueError('quaternion must be non-zero')
        s[_QUAT:_QUAT + 4] = [v / norm for v in s[_QUAT:_QUAT + 4]]
        w_min, w_max = self.params.min_rotor_speed, self.params.max_rotor_speed
        s[_ROTOR:] = [min(max(w, w_min), w_max) for w in s[_ROTOR:]]
        self._on_ground = self.ground and s[_POS + 2] <= 0.0
        if self._on_ground:
            s[_POS + 2] = 0.0
            s[_QUAT:_QUAT + 4] = _levelled(s[_QUAT:_QUAT + 4])
        self._s = s
        self._specific_force_source = (s, self._constants((0.0,) * MOTOR_COUNT), self._on_ground)
        self._specific_force = None

    # ------------------------------------------------------------------ disturbances
    def apply_impulse(self, vector_Ns):
        """Apply a world-frame impulse J [N s] now: the velocity jumps by J / m."""
        inv_m = 1.0 / self.mass
        s = list(self._s)
        for i in range(3):
            s[_VEL + i] += float(vector_Ns[i]) * inv_m
        self._s = s

    def set_payload(self, mass, offset_body=(0.0, 0.0, 0.0)):
        """Attach a point payload of ``mass`` [kg] at ``offset_body`` [m] (body frame).

        Replaces any previous payload (mass 0 removes it). Effects:

        * the total mass used in the translational equation becomes params.mass + mass;
        * gravity on the payload acts at the offset r: body torque r x (R^T (-m_p g e3));
        * inertia: the point mass adds its parallel-axis terms to the diagonal,
          m_p (r_y^2 + r_z^2, r_x^2 + r_z^2, r_x^2 + r_y^2); products of inertia are neglected
          (J stays diagonal).

        Simplification: the body origin (the state's reference point) is not moved to the new
        centre of mass and the inertial coupling m_p r x a of an accelerating origin is
        neglected. The torque is therefore exact for a hovering (non-accelerating) vehicle, the
        case that matters for control; in free fall the payload still tilts the vehicle, which a
        real one would not do.
        """
        mass = float(mass)
        offset = tuple(float(v) for v in offset_body)
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError(f'payload mass must be finite and >= 0 [kg], got {mass!r}')
        if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
            raise ValueError(f'payload offset needs three finite values [m], got {offset_body!r}')
        self._payload_mass = mass
        self._payload_offset = offset
        self._update_mass_properties()

    def payload_torque(self):
        """Body torque [N m] of gravity on the payload now: r x (R^T (-m_p g e3))."""
        r = rotation_matrix(self._s[_QUAT:_QUAT + 4])
        pg = -self._payload_mass * GRAVITY
        fx, fy, fz = pg * r[2][0], pg * r[2][1], pg * r[2][2]
        rx, ry, rz = self._payload_offset
        return (ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)

    def wrench(self):
        """Rotor wrench (u1 [N], tau_x, tau_y, tau_z [N m]) at the current rotor speeds and LoE.

        Equals ``effectiveness_matrix(params, 1 - LoE) @ (k_T w^2)``, (5.1)/(5.2); the payload
        torque is not included (see :meth:`payload_torque`).
        """
        u = [0.0, 0.0, 0.0, 0.0]
        for coefficients, gain, w in zip(self._rotor_coefficients, self._rotor_gains(),
                                         self._s[_ROTOR:]):
            o = gain * w * w
            for k in range(4):
                u[k] += coefficients[k] * o
        return tuple(u)

    # ------------------------------------------------------------------ integration
    def step(self, dt=1e-3, command=(0.0, 0.0, 0.0, 0.0)):
        """Advance the state by one RK4 step of ``dt`` [s] under normalized commands c_i in [0, 1].

        After a crash the commands are ignored (motors off). Ground contact and crash detection
        are applied after the step, as the class docstring describes.
        """
        if not dt > 0:
            raise ValueError(f'dt must be > 0 [s], got {dt!r}')
        if len(command) != MOTOR_COUNT:
            raise ValueError(f'need {MOTOR_COUNT} motor commands, got {len(command)}')
        s0 = self._s
        c = self._constants(command)
        h = 0.5 * dt
        k1 = _derivative(s0, c)
        k2 = _derivative([a + h * b for a, b in zip(s0, k1)], c)
        k3 = _derivative([a + h * b for a, b in zip(s0, k2)], c)
        k4 = _derivative([a + dt * b for a, b in zip(s0, k3)], c)
        h = dt / 6.0
        s = [a + h * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(s0, k1, k2, k3, k4)]
        qw, qx, qy, qz = s[6], s[7], s[8], s[9]
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        s[6], s[7], s[8], s[9] = qw * n, qx * n, qy * n, qz * n
        if self._crashed:
            s[13] = s[14] = s[15] = s[16] = 0.0
        else:
            w_min, w_max = self.params.min_rotor_speed, self.params.max_rotor_speed
            for i in range(13, 17):
                w = s[i]
                if w < w_min:
                    s[i] = w_min
                elif w > w_max:
                    s[i] = w_max
        self._time += dt
        if self.ground and s[2] <= 0.0:
            if self._on_ground:
                # Resting and not lifted off: friction holds the pose, the motors keep evolving.
                s[0:3] = s0[0:3]
                s[6:10] = s0[6:10]
            else:
                self._touch_down(s0, s)
            s[3] = s[4] = s[5] = s[10] = s[11] = s[12] = 0.0
            self._on_ground = True
        else:
            self._on_ground = False
            if not self._crashed and 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8]) < 0.0:
                self._crash(s, f'tilt {math.degrees(_tilt(s)):.1f} deg exceeds 90 deg')
        self._s = s
        self._specific_force_source = (s, c, self._on_ground)
        self._specific_force = None

    def _touch_down(self, s0, s):
        """Touchdown from the air during the last step: land, record the impact, check crash."""
        z0, z1 = s0[2], s[2]
        fraction = z0 / (z0 - z1) if z0 > z1 else 1.0
        impact = -(s0[5] + fraction * (s[5] - s0[5]))  # vertical speed at z = 0 [m/s]
        if impact > self._impact_speed:
            self._impact_speed = impact
        s[2] = 0.0
        s[6:10] = _levelled(s[6:10])
        if not self._crashed and impact > self.crash_speed:
            self._crash(s, f'impact at {impact:.2f} m/s exceeds crash speed '
                           f'{self.crash_speed:.2f} m/s')

    def _crash(self, s, reason):
        self._crashed = True
        self._crash_reason = reason
        s[13] = s[14] = s[15] = s[16] = 0.0

    def _rotor_gains(self):
        return [1.0 - (0.0 if loe < 0.0 else (1.0 if loe > 1.0 else loe))
                for loe in self.rotor_loss_of_effectiveness]

    def _update_mass_properties(self):
        m_p, (rx, ry, rz) = self._payload_mass, self._payload_offset
        ixx, iyy, izz = self.params.inertia
        self._inertia = (ixx + m_p * (ry * ry + rz * rz),
                         iyy + m_p * (rx * rx + rz * rz),
                         izz + m_p * (rx * rx + ry * ry))
        self._static_key = None  # rebuild the cached step constants

    def _constants(self, command):
        """The constant tuple of one step, in the order :func:`_derivative` unpacks it.

        The part that depends only on LoE, mass properties and vehicle is cached.
        """
        key = tuple(self.rotor_loss_of_effectiveness)
        if key != self._static_key:
            self._static_key = key
            self._static_constants = self._make_static_constants()
        if self._crashed:
            speeds = (0.0, 0.0, 0.0, 0.0)
        else:
            speeds = commanded_rotor_speeds(self.params, command)
        wind, force = self.wind, self.external_force
        return self._static_constants + (
            float(wind[0]), float(wind[1]), float(wind[2]),
            float(force[0]), float(force[1]), float(force[2])) + speeds

    def _make_static_constants(self):
        (ca, cb, cc, cd) = self._rotor_coefficients
        ga, gb, gc, gd = self._rotor_gains()
        jx, jy, jz = self._inertia
        dx, dy, dz = self.params.linear_drag
        gx, gy, gz = self.params.rotational_drag
        offset = self._payload_offset
        return (1.0 / self.mass, GRAVITY,
                ga * ca[0], gb * cb[0], gc * cc[0], gd * cd[0],
                ga * ca[1], gb * cb[1], gc * cc[1], gd * cd[1],
                ga * ca[2], gb * cb[2], gc * cc[2], gd * cd[2],
                ga * ca[3], gb * cb[3], gc * cc[3], gd * cd[3],
                1.0 / jx, 1.0 / jy, 1.0 / jz, jy - jz, jz - jx, jx - jy, dx, dy, dz,
                self.params.quadratic_drag, gx, gy, gz, -self._payload_mass * GRAVITY,
                offset[0], offset[1], offset[2],
                self._inv_tau_up, self._inv_tau_down)

    @staticmethod
    def _compute_specific_force(s, c, resting):
        r = rotation_matrix(s[_QUAT:_QUAT + 4])
        if resting:
            return (GRAVITY * r[2][0], GRAVITY * r[2][1], GRAVITY * r[2][2])
        d = _derivative(s, c)
        ax, ay, az = d[_VEL], d[_VEL + 1], d[_VEL + 2] + GRAVITY
        return tuple(r[0][i] * ax + r[1][i] * ay + r[2][i] * az for i in range(3))

def _tilt(s):
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8]))))


def _levelled(q):
    """The yaw-only quaternion with the heading of ``q`` (roll and pitch set to zero)."""
    w, x, y, z = q
    half = 0.5 * math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return [math.cos(half), 0.0, 0.0, math.sin(half)]

"""Uncertainty and disturbance estimator (UDE) of the thesis, (5.4)-(5.12): pure core, no rclpy.

Per axis (ERRATA Chapter 5, (5.10)-(5.12)) the plant is the double integrator G = b/s^2 with an
input disturbance: dv/dt = b (u + d), v the axis' velocity-like state, u the input actually
applied, d everything the model leaves out (wind, mass and inertia errors, a lost rotor, the
attitude loop's lag, gyroscopic coupling, motor lag). With A = [[0, 1], [0, 0]], B = [0; b],
B^+ = [0, 1/b], (5.10) reads u_zeta = u - (dv/dt)/b = -d, and (5.11) filters it with
G_f = 1/(Ts + 1). Since s G_f = (1 - G_f)/T, no differentiation is needed (ERRATA):

    u_zeta = LPF_T(u_applied) - (v - LPF_T(v)) / (T b)                      (5.11)/(5.12)

and for a perfect model u_zeta = -G_f d whatever the control: the estimate is a first-order lag
of the negated input disturbance, in the axis' own input units, and adding it to the nominal
input (u = u_n + u_zeta, (5.8)) cancels d below the filter's bandwidth 1/T.

Discretization, exact for a fixed step ``dt``: the applied input is held over each step (zero
order hold), so for a constant d over the step v is a straight line between samples. The low
pass of u is then exact in its zero-order-hold form and the low pass of v in its ramp-invariant
(first-order-hold) form, a = exp(-dt/T):

    LPF(u)_k = a LPF(u)_{k-1} + (1 - a) u_{k-1}                 (u_{k-1}: held over (t_{k-1}, t_k])
    LPF(v)_k = a LPF(v)_{k-1} + (1 - a) v_{k-1} + (1 - T (1 - a)/dt) (v_k - v_{k-1})

so on a sampled b/s^2 plant the estimate equals -G_f d sampled, to rounding (a test checks it).
The filter of u is fed the *applied*, saturated input, the "previous step" of ERRATA: the
closed loop u = u_n + u_zeta contains an integrator (5.12), and feeding the command it asked for
instead of the one the actuators delivered would wind it up (anti-wind-up, tested).

Axes, their states and their input units (``AXES`` order; SI, frames of qt_common.conventions):

=====  ====================  ============================================  =================
axis   v (velocity-like)     applied input u (and so u_zeta)               b
=====  ====================  ============================================  =================
x      vx [m/s], map         virtual tilt to world +x [rad]: x'' = g u_x   g [m/s^2/rad]
y      vy [m/s], map         virtual tilt to world +y [rad]: y'' = g u_y   g [m/s^2/rad]
z      vz [m/s], map         vertical thrust u1 cos phi cos theta - m g    1/m [1/kg]
roll   p [rad/s], base_link  tau_x [N m]                                   1/J_xx [1/kg m^2]
pitch  q [rad/s], base_link  tau_y [N m]                                   1/J_yy
yaw    r [rad/s], base_link  tau_z [N m]                                   1/J_zz
=====  ====================  ============================================  =================

So z, roll, pitch and yaw act on u_R = [u1, tau_x, tau_y, tau_z] of (5.8)/(5.13) and add to the
wrench directly; x and y act on the virtual angle inputs of the attitude loop, not on u_R (ERRATA).
The world-frame virtual tilts map to the roll and pitch references of the REP-103 frame
(x'' = +g theta, y'' = -g phi in the heading frame, as :mod:`qt_control.linear_feedback`) at
yaw psi by :func:`tilt_to_attitude`: theta = cos(psi) u_x + sin(psi) u_y,
phi = sin(psi) u_x - cos(psi) u_y (use the heading the attitude loop acts in; in the emergency
spin that is the measured yaw). The applied x, y inputs are the tilts that drove the
translation over the step, mapped with :func:`attitude_to_tilt`: by default (``TILT_INPUTS``
'measured') the vehicle's measured attitude, so that d holds only what really pushes the
vehicle (wind, drag, a payload) and the thrust/acceleration nonlinearity; with 'reference' the
tilt references passed to the attitude loop (after any tilt limit), so that d also holds the
attitude loop's lag behind them. The z input is the thrust's vertical part,
u1 cos phi cos theta - m g with the measured attitude (the thesis's linearization takes
cos phi cos theta = 1). Why (ERRATA, "UDE inputs"): a law that feeds the reference forward
commands its attitude ahead of the realized one and its thrust above m g on purpose; an estimate
taken against its commands reads that lead as a disturbance and cancels it (on RotorPy's circle
the UDE made se3's error 8x larger and made the chapter-3 Euler laws crash).

``UdeEstimate.disturbance`` = -b u_zeta is the lumped disturbance as an acceleration: [m/s^2]
on x, y, z (map) and [rad/s^2] on roll, pitch, yaw, the units of qt_msgs/DisturbanceEstimate.

Table 5.1 adaptation (:func:`table_5_1`): T is a time constant in seconds and does not depend
on the input units, so it is kept as printed (roll/pitch 0.1 s, yaw 0.5 s, x/y 0.5 s,
z 0.3 s). b is the model's input gain and depends on the units of Fl-AIR's inputs, which the
thesis does not give, so it is recomputed from our plant: x/y b = g = 9.81 m/s^2/rad (the
printed 10 is g to 2 %, which supports reading the x/y inputs as angles), z b = 1/m
(2.38 1/kg for ardrone2; printed 5), roll/pitch/yaw b = 1/J_ii (447, 335, 208 1/(kg m^2) for
ardrone2; printed 140, 140, 44: Fl-AIR's normalized torque units). A wrong b by a factor k
turns u_zeta into (1 - 1/k) G_f u - G_f d / k: the printed values would leave the estimate
biased by the control itself.
"""
from collections import namedtuple
from collections.abc import Mapping
from dataclasses import dataclass
import math

from qt_common.conventions import GRAVITY

AXES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
TILT_INPUTS = ('measured', 'reference')  # what the x/y models take as their applied input
AXIS_COUNT = len(AXES)
WRENCH_AXES = ('z', 'roll', 'pitch', 'yaw')  # the axes that add to u_R = [u1, tau_x, tau_y, tau_z]

# Table 5.1 as printed: (b in Fl-AIR's units, T [s]) per axis. See table_5_1() for ours.
TABLE_5_1 = {
    'x': (10.0, 0.5), 'y': (10.0, 0.5), 'z': (5.0, 0.3),
    'roll': (140.0, 0.1), 'pitch': (140.0, 0.1), 'yaw': (44.0, 0.5),
}


@dataclass(frozen=True)
class AxisParams:
    """Model and filter of one axis: G = b/s^2, G_f = 1/(T s + 1)."""

    b: float  # input gain [velocity units / s^2 per input unit], see the module table
    T: float  # filter time constant [s]

    def check(self, name='axis'):
        if not (isinstance(self.b, (int, float)) and math.isfinite(self.b) and self.b != 0):
            raise ValueError(f'UDE {name}: b must be finite and non-zero, got {self.b!r}')
        if not (isinstance(self.T, (int, float)) and math.isfinite(self.T) and self.T > 0):
            raise ValueError(f'UDE {name}: T must be finite and > 0 [s], got {self.T!r}')


def table_5_1(vehicle):
    """The default preset: Table 5.1's T, b from ``vehicle`` (a VehicleParams) in SI units.

    Returns six :class:`AxisParams` in :data:`AXES` order (see the module docstring for the
    adaptation and the units).
    """
    jx, jy, jz = vehicle.inertia
    b = {'x': GRAVITY, 'y': GRAVITY, 'z': 1.0 / vehicle.mass,
         'roll': 1.0 / jx, 'pitch': 1.0 / jy, 'yaw': 1.0 / jz}
    return tuple(AxisParams(b[axis], TABLE_5_1[axis][1]) for axis in AXES)


UdeEstimate = namedtuple('UdeEstimate', [
    'u_zeta',       # u_zeta of (5.11) per axis, in the axis' input units (always computed)
    'feedback',     # what the controller adds: u_zeta when enabled, zeros when disabled
    'disturbance',  # -b u_zeta: lumped disturbance [m/s^2] x, y, z and [rad/s^2] roll, pitch, yaw
    'enabled',      # the estimate is fed back
])

_ZEROS = (0.0,) * AXIS_COUNT


class UdeObserver:
    """The UDE (5.11) of the six axes, one exact discrete step per :meth:`update`.

    ``params``: six :class:`AxisParams` in :data:`AXES` order, or a mapping axis name ->
    AxisParams (every axis needed), e.g. ``table_5_1(vehicle)``. ``dt``: the fixed step [s].
    ``enabled`` only decides whether ``feedback`` carries the estimate: estimation continues
    while disabled (open loop, as in the thesis's experiments), so switching it on is bumpless.
    """

    def __init__(self, params, dt, enabled=True):
        if isinstance(params, Mapping):
            missing = [axis for axis in AXES if axis not in params]
            if missing:
                raise ValueError(f'UDE params miss the axes {missing}')
            params = [params[axis] for axis in AXES]
        params = tuple(params)
        if len(params) != AXIS_COUNT:
            raise ValueError(f'UDE needs {AXIS_COUNT} axis params ({", ".join(AXES)}), '
                             f'got {len(params)}')
        for axis, p in zip(AXES, params):
            p.check(axis)
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f'UDE dt must be finite and > 0 [s], got {dt!r}')
        self.params = params
        self.dt = float(dt)
        self.enabled = enabled
        self._b = tuple(float(p.b) for p in params)
        self._a = tuple(math.exp(-self.dt / p.T) for p in params)
        # Ramp-invariant weight of the step's change of v, 1 - T (1 - a)/dt.
        self._ramp = tuple(1.0 - p.T * (1.0 - a) / self.dt for p, a in zip(params, self._a))
        self._inv_tb = tuple(1.0 / (p.T * p.b) for p in params)
        self.reset()

    @property
    def enabled(self):
        """Whether the estimate is fed back (``feedback``); estimation never stops."""
        return self._enabled

    @enabled.setter
    def enabled(self, value):
        self._enabled = bool(value)

    @property
    def estimate(self):
        """The last :class:`UdeEstimate` (zeros before the first update)."""
        u = self._u_zeta
        return UdeEstimate(u, u if self._enabled else _ZEROS,
                           tuple(-b * x for b, x in zip(self._b, u)), self._enabled)

    def reset(self):
        """Forget the filter states: the next update starts a new estimate from zero."""
        self._started = False
        self._v_prev = list(_ZEROS)
        self._v_filtered = list(_ZEROS)
        self._u_filtered = list(_ZEROS)
        self._u_zeta = _ZEROS

    def update(self, velocities, applied_inputs):
        """One step of (5.11)/(5.12); returns the :class:`UdeEstimate` at this sample.

        ``velocities``: the six measured velocity-like states v_k now (vx, vy, vz [m/s] in
        map, p, q, r [rad/s] in base_link). ``applied_inputs``: the six inputs that were
        actually applied (saturated) over the step that just ended, in the axis units of the
        module table: the command computed at the previous call, as delivered. The first call
        after construction or :meth:`reset` only initializes the filters (LPF(v) = v,
        LPF(u) = 0) and returns zeros. Non-finite inputs raise ValueError and leave the state
        untouched.
        """
        v = [float(x) for x in velocities]
        u = [float(x) for x in applied_inputs]
        if len(v) != AXIS_COUNT or len(u) != AXIS_COUNT:
            raise ValueError(f'UDE update needs {AXIS_COUNT} velocities and {AXIS_COUNT} '
                             f'applied inputs, got {len(v)} and {len(u)}')
        if not math.isfinite(sum(v) + sum(u)):  # any NaN or inf
            raise ValueError(f'UDE update got a non-finite value: v={v}, u={u}')
        if not self._started:
            self._started = True
            self._v_prev = v
            self._v_filtered = list(v)
            self._u_filtered = list(_ZEROS)
            self._u_zeta = _ZEROS
            return self.estimate
        a, ramp, inv_tb = self._a, self._ramp, self._inv_tb
        vp, vf, uf = self._v_prev, self._v_filtered, self._u_filtered
        out = [0.0] * AXIS_COUNT
        for i in range(AXIS_COUNT):
            ai = a[i]
            uf[i] = ai * uf[i] + (1.0 - ai) * u[i]
            vf[i] = ai * vf[i] + (1.0 - ai) * vp[i] + ramp[i] * (v[i] - vp[i])
            out[i] = uf[i] - (v[i] - vf[i]) * inv_tb[i]
        self._v_prev = v
        self._u_zeta = tuple(out)
        return self.estimate


# ---------------------------------------------------------------------- axis mappings

def axis_velocities(state):
    """The six v of :data:`AXES` from a qt_common.state.VehicleState (world v, body rates)."""
    return tuple(state.velocity) + tuple(state.angular_velocity)


def tilt_to_attitude(tilt_x, tilt_y, yaw):
    """Roll and pitch [rad] that realize the world-frame virtual tilts [rad] at heading ``yaw``.

    Inverse of :func:`attitude_to_tilt`: theta = c u_x + s u_y, phi = s u_x - c u_y
    (x'' = +g theta, y'' = -g phi in the heading frame, REP-103). Use it to add the x/y
    compensation to the attitude loop's references: (d_roll, d_pitch) = tilt_to_attitude(
    feedback[0], feedback[1], yaw).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return s * tilt_x - c * tilt_y, c * tilt_x + s * tilt_y


def attitude_to_tilt(roll, pitch, yaw):
    """World-frame virtual tilts (u_x, u_y) [rad] of roll/pitch references at heading ``yaw``.

    Small-angle map of the x/y axes' input: u_x = c theta + s phi, u_y = s theta - c phi, so
    that (x'', y'') = g (u_x, u_y) at hover.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return c * pitch + s * roll, s * pitch - c * roll


def applied_axis_inputs(wrench, roll, pitch, yaw, mass, vertical=1.0):
    """The six applied inputs in the module's axis units.

    ``wrench``: (u1 [N], tau_x, tau_y, tau_z [N m]) the motors were commanded to produce, as
    the allocator assumed it (its saturated command through the effectiveness matrix with the
    effectiveness it assumed); ``roll``, ``pitch`` [rad]: the attitude that drove the
    translation (the measured one, or with tilt input 'reference' the references passed to the
    attitude loop, x/y compensation included); ``yaw`` [rad]: the heading they are taken at;
    ``mass`` [kg]: the model's mass (hover thrust m g); ``vertical``: cos phi cos theta of the
    measured attitude, the share of u1 that is vertical (1: the thesis's linearization).
    """
    tilt_x, tilt_y = attitude_to_tilt(roll, pitch, yaw)
    u1, tau_x, tau_y, tau_z = wrench
    return (tilt_x, tilt_y, u1 * vertical - mass * GRAVITY, tau_x, tau_y, tau_z)


def wrench_part(values):
    """The (z, roll, pitch, yaw) entries of a six-axis tuple: additions to [u1, tau_x, tau_y,
    tau_z] [N, N m] when ``values`` is u_zeta or feedback."""
    return (values[2], values[3], values[4], values[5])

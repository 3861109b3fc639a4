"""Safe / emergency supervisor of the thesis, section 5.3 (S_M, E_M, epsilon_m): pure core.

Modes (the numbers of qt_msgs/SupervisorState):

* SAFE (S_M): nominal control on all four axes, the UDE compensates (thesis: the robust
  architecture attenuates the faults below epsilon_m). Below ``airborne_altitude`` (resting on
  the ground, before take-off) compensation is not allowed and faults are not checked: the
  UDE would read the ground's reaction as a disturbance. Its open-loop estimate of that
  reaction fades as the thrust lifts the vehicle, so the hand-over at lift-off is smooth.
* EMERGENCY (E_M): entered when the estimated LoE of a rotor stays above epsilon_m for
  ``persistence`` seconds. ERRATA (5.15): the threshold is defined on the estimated LoE, not
  as mg + delta in newtons. Reconfiguration (thesis, steps 1-3): yaw is given up, the yaw rate
  is controlled at psi_dot_d = ``yaw_rate`` (10 rad/s) and the altitude of the reference at
  entry is recovered at the horizontal position of that reference.
* SAFE_ZONE (E_M): once the altitude is recovered (within ``recovery_tolerance`` for
  ``recovery_hold``), fly to the configured ``safe_zone`` set-point (without one: LANDING).
* LANDING (E_M): thesis step 4, descend at ``descent_rate`` from where landing began (the
  safe-zone set-point once it is reached for ``safe_zone_hold``). Also entered at once, from
  EMERGENCY or SAFE_ZONE, when the altitude cannot be held: falling faster than
  ``max_sink_rate``, below ``min_altitude``, or not recovered within ``recovery_timeout``
  (thesis step 3: "if z_d is not reached quickly the safe landing is activated").
* LANDING is also entered from SAFE when the measured position leaves the ``geofence`` of
  (4.40) by more than ``geofence_margin``: without a fault, yaw is kept (no spin).
* LANDED: on the ground (altitude below ``landed_altitude`` with a vertical speed below
  ``landed_speed`` for ``landed_hold``); compensation is no longer allowed (it would integrate
  the ground's reaction), the controller should stop the motors.

In the emergency modes the allocator is told to assume the faulty rotor's effectiveness
1 - LoE (Assumption 8: one faulty rotor, the others at 1): the largest LoE estimate of that
rotor seen within ``effectiveness_settle`` seconds of the entry (the estimate is still rising
when it crosses epsilon_m), then frozen, so that the emergency manoeuvre (spin, saturated
motors) cannot drive it. The emergency modes are latched: a LoE estimate that falls back does
not return to SAFE (a rotor that lost half its thrust is not trusted again in the same flight).

Default epsilon_m (:func:`default_loe_threshold`): with yaw, thrust, roll and pitch all held,
rotor i must deliver the hover share m g / 4 (the X frame's roll/pitch/yaw balance forces equal
thrusts), i.e. (1 - LoE) f_max >= m g / 4: LoE <= 1 - 1/(T/W), 0.50 for T/W = 2, minus a margin
(0.05). The thesis uses epsilon_m = 0.4 on its (5.15) signal: ``fault_rule`` thesis_5_15
compares that with the normalized signal instead of the LoE estimate (ERRATA (5.15): the signal
reads 0.75 LoE / (1 - LoE), so 0.4 is crossed at LoE 0.35). Why giving up yaw helps: roll and
pitch alone only need f1 = f3 and f2 = f4 (delivered), so thrust, roll and pitch can be held
for any LoE < 1 when T/W >= 2, at the price of a yaw torque 2 c_tf (f2 - f1) that spins the
vehicle (ardrone2 at LoE 0.6: 0.014 N m, 2.9 rad/s^2). The aerodynamic yaw damping settles
the spin (qt_sim.dynamics: the vehicle's ``rotational_drag``, about 5 rad/s for the ardrone2).
"""
from collections import namedtuple
from dataclasses import dataclass
import math

from qt_common.conventions import MOTOR_COUNT

MODE_SAFE = 0
MODE_EMERGENCY = 1
MODE_SAFE_ZONE = 2
MODE_LANDING = 3
MODE_LANDED = 4
MODE_NAMES = {MODE_SAFE: 'SAFE', MODE_EMERGENCY: 'EMERGENCY', MODE_SAFE_ZONE: 'SAFE_ZONE',
              MODE_LANDING: 'LANDING', MODE_LANDED: 'LANDED'}


FAULT_RULES = ('loe_fit', 'thesis_5_15')
THESIS_EPSILON_M = 0.4   # the thesis's epsilon_m (sections 5.3.1-5.3.2), on the (5.15) signal


def default_loe_threshold(vehicle, margin=0.05):
    """epsilon_m = 1 - 1/(T/W) - ``margin``: the four-axis hover limit of one rotor's LoE."""
    return 1.0 - 1.0 / vehicle.thrust_to_weight - margin


@dataclass(frozen=True)
class SupervisorParams:
    """Thresholds and the reconfiguration set-points (SI units: s, m, m/s, rad/s)."""

    fault_rule: str = 'loe_fit'       # what epsilon_m is compared with (FAULT_RULES): the LoE
                                      # estimate, or the thesis's (5.15) signal in hover-thrust
                                      # fractions (ERRATA (5.15): 0.75 LoE / (1 - LoE))
    loe_threshold: float = None       # epsilon_m [1]; None: default_loe_threshold(vehicle,
                                      # margin) for loe_fit, THESIS_EPSILON_M for thesis_5_15
    loe_margin: float = 0.05          # margin below the hover limit when loe_threshold is None
    persistence: float = 0.1          # time the LoE must stay above epsilon_m [s]
    yaw_rate: float = 10.0            # psi_dot_d in the emergency modes [rad/s]
    recovery_tolerance: float = 0.15  # |z - z_d| that counts as recovered [m]
    recovery_speed: float = 0.3       # |vz| below which the altitude counts as held [m/s]
    recovery_hold: float = 0.5        # time recovered before leaving EMERGENCY [s]
    recovery_timeout: float = 3.0     # EMERGENCY longer than this without recovery: land [s]
    max_sink_rate: float = 1.0        # falling faster than this: altitude cannot be held [m/s]
    min_altitude: float = 0.5         # below this in EMERGENCY/SAFE_ZONE: land at once [m]
    safe_zone: tuple = None           # (x, y, z) [m] in map, or None: land where recovered
    safe_zone_radius: float = 0.2     # horizontal distance that counts as arrived [m]
    safe_zone_hold: float = 0.5       # time within the radius before landing [s]
    descent_rate: float = 0.5         # landing descent rate [m/s]
    landed_altitude: float = 0.05     # altitude that counts as on the ground [m]
    landed_speed: float = 0.2         # |vz| that counts as resting [m/s]
    landed_hold: float = 0.3          # time on the ground before LANDED [s]
    airborne_altitude: float = 0.1    # SAFE below this: on the ground, no compensation [m]
    effectiveness_settle: float = 1.0  # window after the entry in which eff still follows [s]
    geofence: object = None           # qt_common.geofence.Geofence of (4.40), or None
    geofence_margin: float = 0.3      # outside the geofence by more than this: land [m]

    def check(self):
        for name, value in self.__dict__.items():
            if name in ('fault_rule', 'loe_threshold', 'safe_zone', 'geofence'):
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'supervisor {name} must be finite and >= 0, got {value!r}')
        for name in ('descent_rate', 'recovery_tolerance', 'safe_zone_radius'):
            if not getattr(self, name) > 0:
                raise ValueError(f'supervisor {name} must be > 0')
        if self.fault_rule not in FAULT_RULES:
            raise ValueError(f'supervisor fault_rule must be one of {", ".join(FAULT_RULES)}, '
                             f'got {self.fault_rule!r}')
        if self.loe_threshold is not None and not (
                math.isfinite(self.loe_threshold) and 0 < self.loe_threshold < 1):
            raise ValueError(f'supervisor loe_threshold must be in (0, 1), '
                             f'got {self.loe_threshold!r}')
        if self.safe_zone is not None:
            zone = tuple(self.safe_zone)
            if len(zone) != 3 or not all(math.isfinite(v) for v in zone):
                raise ValueError(f'supervisor safe_zone needs three finite values [m], '
                                 f'got {self.safe_zone!r}')


ReferenceOverride = namedtuple('ReferenceOverride', [
    'yaw_rate_mode',  # True: yaw is given up, track yaw_rate instead of a heading
    'yaw_rate',       # [rad/s] psi_dot_d
    'position',       # [m] (x, y, z) set-point in map (landing: the descending set-point)
    'velocity',       # [m/s] feed-forward (landing: (0, 0, -descent_rate))
    'descent_rate',   # [m/s] > 0 while landing, else 0
])

SupervisorDecision = namedtuple('SupervisorDecision', [
    'mode',                  # a MODE_* constant (qt_msgs/SupervisorState)
    'reason',                # why the mode was entered
    'compensation_enabled',  # the UDE feedback may be added (the node ANDs its `enabled`)
    'rotor_effectiveness',   # 1 - LoE per rotor the allocator should assume
    'reference',             # ReferenceOverride, or None (SAFE: the nominal reference)
    'changed',               # the mode changed at this update
])

_ONES = (1.0,) * MOTOR_COUNT


class Supervisor:
    """The S_M / E_M state machine; :meth:`update` is a pure function of its inputs and state."""

    def __init__(self, vehicle=None, params=SupervisorParams()):
        params.check()
        if params.loe_threshold is None and params.fault_rule == 'thesis_5_15':
            threshold = THESIS_EPSILON_M
        elif params.loe_threshold is None:
            if vehicle is None:
                raise ValueError('supervisor needs the vehicle (or an explicit loe_threshold)')
            threshold = default_loe_threshold(vehicle, params.loe_margin)
        else:
            threshold = params.loe_threshold
        if not 0 < threshold < 1:
            raise ValueError(f'supervisor epsilon_m = {threshold:.3f} is not in (0, 1)')
        self.params = params
        self.loe_threshold = float(threshold)
        self.reset()

    def reset(self):
        """Back to SAFE, all timers and latched values cleared."""
        self.mode = MODE_SAFE
        self.reason = 'start'
        self._entered = None
        self._above_since = None
        self._timer = None          # start of the condition being timed in the current mode
        self._effectiveness = _ONES
        self._faulty = None         # (rotor index, entry time) once in the emergency modes
        self._target = None         # recovery / safe-zone set-point
        self._landing = None        # (x, y, z0, t0, spin) of the landing ramp

    # ------------------------------------------------------------------ public
    def update(self, t, estimate, state, reference=None):
        """One decision at time ``t`` [s].

        ``estimate``: the rotor-fault estimate (anything with ``loss_of_effectiveness``, and
        ``fault_signal`` for ``fault_rule`` thesis_5_15, e.g.
        :class:`qt_observer.rotor_faults.RotorFaultEstimate`); ``state``: the vehicle state
        (``position``, ``velocity`` [m, m/s] in map, e.g. qt_common.state.VehicleState);
        ``reference``: the nominal reference now (anything with ``position``), whose position
        at the emergency entry is the one recovered; None: the position at entry.
        At most one transition per call. Returns a :class:`SupervisorDecision`.
        """
        t = float(t)
        z, vz = float(state.position[2]), float(state.velocity[2])
        previous = self.mode
        if self._faulty is not None:
            self._settle_effectiveness(t, estimate)
        if previous == MODE_SAFE:
            if z > self.params.airborne_altitude:
                self._check_fault(t, estimate, state, reference)
                if self.mode == MODE_SAFE:
                    self._check_geofence(t, state)
            else:
                self._above_since = None
        elif previous in (MODE_EMERGENCY, MODE_SAFE_ZONE):
            if not self._altitude_lost(t, z, vz, state):
                if previous == MODE_EMERGENCY:
                    self._check_recovered(t, z, vz, state)
                else:
                    self._check_safe_zone(t, state)
        elif previous == MODE_LANDING:
            self._check_landed(t, z, vz)
        return self._decision(t, z, self.mode != previous)

    # ------------------------------------------------------------------ transitions
    def _enter(self, mode, t, reason):
        self.mode, self.reason, self._entered, self._timer = mode, reason, t, None

    def _timed(self, condition, t, hold):
        """True once ``condition`` has held for ``hold`` seconds (one timer per mode)."""
        if not condition:
            self._timer = None
            return False
        if self._timer is None:
            self._timer = t
        return t - self._timer >= hold - 1e-9

    def _check_fault(self, t, estimate, state, reference):
        loe = tuple(float(x) for x in estimate.loss_of_effectiveness)
        thesis = self.params.fault_rule == 'thesis_5_15'
        signal = tuple(float(x) for x in estimate.fault_signal) if thesis else loe
        worst = max(range(MOTOR_COUNT), key=signal.__getitem__)
        if not signal[worst] > self.loe_threshold:
            self._above_since = None
            return
        if self._above_since is None:
            self._above_since = t
        if t - self._above_since < self.params.persistence - 1e-9:
            return
        # Assumption 8 (one fault at a time): assume the loss of the worst rotor only.
        eff = [1.0] * MOTOR_COUNT
        eff[worst] = 1.0 - loe[worst]
        self._effectiveness = tuple(eff)
        self._faulty = (worst, t)
        target = reference.position if reference is not None else state.position
        self._target = tuple(float(v) for v in target)
        name = f'(5.15) signal of M{worst + 1}' if thesis else f'LoE of M{worst + 1}'
        self._enter(MODE_EMERGENCY, t,
                    f'{name} {signal[worst]:.2f} > epsilon_m {self.loe_threshold:.2f} '
                    f'for {t - self._above_since:.2f} s: yaw given up, recovering altitude '
                    f'{self._target[2]:.2f} m')

    def _settle_effectiveness(self, t, estimate):
        rotor, entered = self._faulty
        if t - entered > self.params.effectiveness_settle:
            return
        loe = float(estimate.loss_of_effectiveness[rotor])
        if math.isfinite(loe) and 1.0 - loe < self._effectiveness[rotor]:
            eff = list(self._effectiveness)
            eff[rotor] = max(0.0, 1.0 - loe)
            self._effectiveness = tuple(eff)

    def _altitude_lost(self, t, z, vz, state):
        p = self.params
        if vz < -p.max_sink_rate:
            why = f'falling at {-vz:.2f} m/s > {p.max_sink_rate:.2f} m/s'
        elif z < p.min_altitude:
            why = f'altitude {z:.2f} m below the minimum {p.min_altitude:.2f} m'
        elif self.mode == MODE_EMERGENCY and t - self._entered > p.recovery_timeout:
            why = f'altitude not recovered within {p.recovery_timeout:.1f} s'
        else:
            return False
        self._start_landing(t, state, f'altitude cannot be held ({why}): landing at once')
        return True

    def _check_recovered(self, t, z, vz, state):
        p = self.params
        held = abs(z - self._target[2]) <= p.recovery_tolerance and abs(vz) <= p.recovery_speed
        if not self._timed(held, t, p.recovery_hold):
            return
        if p.safe_zone is None:
            self._start_landing(t, state, 'altitude recovered, no safe zone: landing here')
        else:
            self._target = tuple(float(v) for v in p.safe_zone)
            self._enter(MODE_SAFE_ZONE, t, 'altitude recovered: flying to the safe zone '
                        '(%.2f, %.2f, %.2f)' % self._target)

    def _check_safe_zone(self, t, state):
        p = self.params
        dx = state.position[0] - self._target[0]
        dy = state.position[1] - self._target[1]
        if self._timed(math.hypot(dx, dy) <= p.safe_zone_radius, t, p.safe_zone_hold):
            self._start_landing(t, state, 'safe zone reached: landing', at=self._target)

    def _check_geofence(self, t, state):
        fence = self.params.geofence
        if fence is None:
            return
        outside = fence.distance_outside(state.position)
        if outside > self.params.geofence_margin:
            self._start_landing(t, state, f'{outside:.2f} m outside the geofence (4.40): '
                                f'landing', spin=False)

    def _check_landed(self, t, z, vz):
        p = self.params
        if self._timed(z <= p.landed_altitude and abs(vz) <= p.landed_speed, t, p.landed_hold):
            self._enter(MODE_LANDED, t, 'touched down')

    def _start_landing(self, t, state, reason, at=None, spin=True):
        """Land from here (or over ``at``); ``spin``: yaw stays given up (a faulty rotor)."""
        x, y = (at[0], at[1]) if at is not None else (state.position[0], state.position[1])
        self._landing = (float(x), float(y), max(0.0, float(state.position[2])), t, spin)
        self._enter(MODE_LANDING, t, reason)

    # ------------------------------------------------------------------ output
    def _decision(self, t, z, changed):
        p = self.params
        mode = self.mode
        if mode == MODE_SAFE:
            return SupervisorDecision(mode, self.reason, z > p.airborne_altitude, _ONES, None,
                                      changed)
        if mode in (MODE_EMERGENCY, MODE_SAFE_ZONE):
            override = ReferenceOverride(True, p.yaw_rate, self._target, (0.0, 0.0, 0.0), 0.0)
            return SupervisorDecision(mode, self.reason, True, self._effectiveness, override,
                                      changed)
        x, y, z0, t0, spin = self._landing
        if mode == MODE_LANDING:
            z = max(0.0, z0 - p.descent_rate * (t - t0))
            override = ReferenceOverride(spin, p.yaw_rate if spin else 0.0, (x, y, z),
                                         (0.0, 0.0, -p.descent_rate), p.descent_rate)
            return SupervisorDecision(mode, self.reason, True, self._effectiveness, override,
                                      changed)
        override = ReferenceOverride(spin, 0.0, (x, y, 0.0), (0.0, 0.0, 0.0), 0.0)
        return SupervisorDecision(mode, self.reason, False, self._effectiveness, override,
                                  changed)

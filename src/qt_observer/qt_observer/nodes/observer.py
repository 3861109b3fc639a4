"""The ``observer`` node: UDE (5.11), rotor-fault observer (5.13)-(5.15) and the supervisor.

Step k is triggered by ``odom`` stamped t_k. In lockstep it waits for ``motors/command``,
``control/nominal`` and ``reference`` of the step before (stamped t_{k-1},
``StampedInput(1, lag=1)``; the reference every ``reference_period_steps``): the motor command
applied over [t_{k-1}, t_k], the attitude references the controller asked for when it computed
it, and the nominal set-point, whose altitude the emergency mode recovers. At step 0 nothing is
waited for (the UDE only initializes its filters).

Applied inputs of the UDE (qt_observer.ude's axis units): the wrench the allocator assumed,
``effectiveness_matrix(vehicle, eff) @ (command * max_rotor_thrust)`` with ``eff`` the rotor
effectiveness this node's supervisor published at step k-1 (the one the allocator obeyed); the
vertical share cos phi cos theta of the attitude measured at t_{k-1} for z; for x/y the roll and
pitch measured at t_{k-1} (``tilt_input`` measured, the default) or, with ``tilt_input``
reference, the references actually passed to the attitude loop: the nominal effort's
``desired_attitude`` plus the x/y compensation this node added at step k-1 (when it was fed
back); both mapped to world tilts at the yaw measured at t_{k-1} (qt_observer.ude).

Outputs, every step, stamped t_k (all on the LOCKSTEP QoS):

* ``control/compensation`` (qt_msgs/ControlEffort): u_zeta as a wrench to add to u_n, thrust
  [N] = u_zeta_z and torque [N m] = (u_zeta_roll + J_xx k_a d_roll, u_zeta_pitch + J_yy k_a
  d_pitch, u_zeta_yaw), where (d_roll, d_pitch) = tilt_to_attitude(u_zeta_x, u_zeta_y, yaw)
  are the x/y estimates as attitude-reference offsets [rad] and k_a = ``attitude_gain`` the
  attitude loop's proportional gain [1/s^2] (linear_feedback roll_pitch[0] = 64): the torque
  the attitude loop would add for that reference offset. Zeros when ``enabled`` is false or the
  supervisor does not allow compensation (estimation goes on); zeros with ``valid`` false and
  the reason in ``status`` when the step's inputs are missing or not finite. ``desired_attitude``
  carries the attitude-reference offset (d_roll, d_pitch, 0) that was fed back (identity when
  none). Never NaN. In the supervisor's yaw-rate mode (the emergency modes: yaw given up, the
  vehicle spins) only the thrust part is fed back, the other axes' models being taken in the
  spinning heading and body frames.
* ``observer/disturbance`` (qt_msgs/DisturbanceEstimate): -b u_zeta, the lumped disturbance
  [m/s^2] on x, y, z (map) and [rad/s^2] on roll, pitch, yaw, whether fed back or not;
  ``enabled``: it is fed back at this step.
* ``observer/rotor_faults`` (qt_msgs/RotorFaultEstimate): (5.15) signal, LoE per rotor, the
  faulty rotor (0: none) and the supervisor mode.
* ``supervisor/state`` (qt_msgs/SupervisorState): the supervisor's mode and reason, the rotor
  effectiveness the allocator should assume, ``compensation_enabled`` = ``enabled`` and
  the supervisor allows it (the allocator adds control/compensation only then), and in the
  emergency modes the reference override the controller flies (``override``, set-point,
  velocity, yaw-rate mode, ``motors_off`` once LANDED). With ``supervise`` false the supervisor
  is given no fault and stays SAFE (the plain controller's behaviour; estimation goes on).

A step whose inputs are not finite (or missing after the first step) is skipped: no filter
moves, the last estimates and supervisor decision are published again, the compensation is
zero; an error is logged (throttled) and counted.

Parameters: ``vehicle``, ``control_rate`` [Hz], ``lockstep``, ``input_timeout`` [s],
``enabled`` (bool, may be changed at run time: read at every step), ``attitude_gain``
[1/s^2], ``tilt_input`` (measured or reference, above), ``ude.<axis>`` = [b, T] per axis
of qt_observer.ude.AXES (defaults table_5_1 of the vehicle), the supervisor's thresholds by
their SupervisorParams names (``loe_threshold`` 0: the default 1 - 1/(T/W) - ``loe_margin``
for ``fault_rule`` loe_fit, 0.4 for thesis_5_15; ``safe_zone`` [] or [x, y, z] [m]), and the
rotor fault observer's ``rotor_faults.<field>``.
"""
from collections import namedtuple
import dataclasses
import math

from nav_msgs.msg import Odometry
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.conventions import MOTOR_COUNT, euler_from_quaternion, ns_to_stamp
from qt_common.conventions import quaternion_from_ros
from qt_common.geofence import Geofence
from qt_common.lockstep import LockstepNode, LockstepSync, StampedInput, step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_vehicle
from qt_common.state import is_finite_state, state_from_odometry
from qt_common.vehicle import effectiveness_matrix
from qt_msgs.msg import (ControlEffort, DisturbanceEstimate, MotorCommand, RotorFaultEstimate,
                         SupervisorState, TrajectorySetpoint)
from qt_observer import rotor_faults
from qt_observer.rotor_faults import RotorFaultObserver, RotorFaultParams
from qt_observer.supervisor import FAULT_RULES, Supervisor, SupervisorParams
from qt_observer.ude import (AXES, TILT_INPUTS, AxisParams, UdeObserver, applied_axis_inputs,
                             axis_velocities, table_5_1, tilt_to_attitude, wrench_part)

# Supervisor fields and their units, declared as parameters of the same name.
_SUPERVISOR_UNITS = {
    'loe_threshold': '1', 'loe_margin': '1', 'persistence': 's', 'yaw_rate': 'rad/s',
    'recovery_tolerance': 'm', 'recovery_speed': 'm/s', 'recovery_hold': 's',
    'recovery_timeout': 's', 'max_sink_rate': 'm/s', 'min_altitude': 'm',
    'safe_zone_radius': 'm', 'safe_zone_hold': 's', 'descent_rate': 'm/s',
    'landed_altitude': 'm', 'landed_speed': 'm/s', 'landed_hold': 's',
    'airborne_altitude': 'm', 'effectiveness_settle': 's', 'geofence_margin': 'm',
}

NominalSetpoint = namedtuple('NominalSetpoint', ['position'])  # [m] the altitude E_M recovers
_ZEROS = (0.0,) * MOTOR_COUNT
NO_FAULT = rotor_faults.RotorFaultEstimate(_ZEROS, 0.0, _ZEROS, 0, _ZEROS)


def _finite(values):
    return all(math.isfinite(v) for v in values)


def declare_ude(node, vehicle):
    """The six AxisParams from the ``ude.<axis>`` = [b, T] parameters."""
    params = []
    for axis, default in zip(AXES, table_5_1(vehicle)):
        value = declare(node, f'ude.{axis}', [float(default.b), float(default.T)],
                        f'UDE {axis} axis [b, T]: model gain (see qt_observer.ude) and filter '
                        'time constant [s]', '', -1e9, 1e9)
        if len(value) != 2:
            raise ParameterError(f"{node.get_name()}: parameter 'ude.{axis}' needs 2 values "
                                 f'[b, T], got {list(value)}')
        p = AxisParams(float(value[0]), float(value[1]))
        try:
            p.check(axis)
        except ValueError as error:
            raise ParameterError(f"{node.get_name()}: parameter 'ude.{axis}': {error}")
        params.append(p)
    return tuple(params)


def declare_supervisor(node):
    defaults = SupervisorParams()
    values = {}
    for field in dataclasses.fields(SupervisorParams):
        if field.name == 'safe_zone':
            zone = declare(node, 'safe_zone', [],
                           'safe-zone set-point (x, y, z) in map, [] for none: land where '
                           'recovered', 'm')
            zone = [float(v) for v in zone]
            if zone and (len(zone) != 3 or not _finite(zone)):
                raise ParameterError(f"{node.get_name()}: parameter 'safe_zone' needs 3 "
                                     f'finite values [m] or none, got {zone}')
            values['safe_zone'] = tuple(zone) if zone else None
        elif field.name == 'geofence':
            box = declare(node, 'geofence', [], 'box x1, y1, z1, x2, y2, z2 of (4.40): leaving '
                          'it by more than geofence_margin lands the vehicle; [] for none', 'm')
            try:
                values['geofence'] = Geofence.from_flat([float(v) for v in box])
            except (TypeError, ValueError) as error:
                raise ParameterError(f"{node.get_name()}: parameter 'geofence': {error}")
        elif field.name == 'fault_rule':
            values['fault_rule'] = declare(
                node, 'fault_rule', defaults.fault_rule, 'what epsilon_m is compared with: '
                'loe_fit (the LoE estimate) or thesis_5_15 (the (5.15) signal)',
                choices=FAULT_RULES)
        elif field.name == 'loe_threshold':
            value = declare(node, 'loe_threshold', 0.0,
                            'supervisor epsilon_m; 0: the default, 1 - 1/(T/W) - loe_margin '
                            'for loe_fit, 0.4 for thesis_5_15', '1', 0.0, 0.999)
            values['loe_threshold'] = value if value > 0 else None
        else:
            values[field.name] = declare(node, field.name, float(getattr(defaults, field.name)),
                                         f'supervisor {field.name}',
                                         _SUPERVISOR_UNITS.get(field.name, ''), 0.0, 1e6)
    params = SupervisorParams(**values)
    try:
        params.check()
    except ValueError as error:
        raise ParameterError(f'{node.get_name()}: {error}')
    return params


def declare_rotor_faults(node):
    defaults = RotorFaultParams()
    values = {}
    for field in dataclasses.fields(RotorFaultParams):
        default = getattr(defaults, field.name)
        if isinstance(default, float):
            values[field.name] = declare(node, f'rotor_faults.{field.name}', default,
                                         f'rotor fault observer {field.name}', '', 0.0, 1e6)
    params = RotorFaultParams(**values)
    try:
        params.check()
    except ValueError as error:
        raise ParameterError(f'{node.get_name()}: {error}')
    return params


class Observer(LockstepNode, Node):
    """Thin shell around UdeObserver, RotorFaultObserver and Supervisor."""

    def __init__(self):
        super().__init__('observer')
        vehicle = declare_vehicle(self)
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        lockstep = declare(self, 'lockstep', True, 'wait for the inputs of the step before')
        self.declare_input_timeout()
        declare(self, 'enabled', True, 'feed the UDE estimate back on control/compensation '
                '(estimation goes on when false; may be changed at run time)', live=True)
        self.attitude_gain = declare(self, 'attitude_gain', 64.0,
                                     'attitude loop proportional gain k_a converting the x/y '
                                     'tilt estimates to torque J k_a d_angle (linear_feedback '
                                     'roll_pitch[0])', '1/s^2', 0.0, 1e6)
        self.tilt_input = declare(self, 'tilt_input', 'measured',
                                  'what the UDE x/y models take as applied: the measured tilt '
                                  '(measured) or the attitude loop\'s references (reference: '
                                  'its lag then counts as disturbance)', choices=TILT_INPUTS)
        self.supervise = declare(self, 'supervise', True,
                                 'run the safe/emergency supervisor; false: always SAFE (no '
                                 'emergency reconfiguration, as with the plain controller)')
        reference_period = declare(self, 'reference_period_steps', 1,
                                   'the reference comes every this many control steps',
                                   'steps', 1, 10000)
        ude_params = declare_ude(self, vehicle)
        supervisor_params = declare_supervisor(self)
        fault_params = declare_rotor_faults(self)
        self.step_ns = step_period_ns(control_rate)
        dt = self.step_ns * 1e-9
        try:
            self.ude = UdeObserver(ude_params, dt)
            self.faults = RotorFaultObserver(vehicle, dt, fault_params, ude_params)
            self.supervisor = Supervisor(vehicle, supervisor_params)
        except ValueError as error:
            raise ParameterError(f'{self.get_name()}: {error}')
        self.vehicle = vehicle
        self.f_max = vehicle.max_rotor_thrust
        self.inertia = vehicle.inertia
        self.sync = LockstepSync(self.step_ns, {'command': StampedInput(1, lag=1),
                                                'nominal': StampedInput(1, lag=1),
                                                'reference': StampedInput(reference_period,
                                                                          lag=1)}, lockstep)
        # What was applied at the step before: the effectiveness the allocator assumed, the
        # attitude-reference offset fed back and the yaw it was computed at.
        self.assumed_effectiveness = (1.0,) * MOTOR_COUNT
        self.applied_offset = (0.0, 0.0)
        self.previous_attitude = (0.0, 0.0, 0.0)  # roll, pitch, yaw measured at t_{k-1}
        self.decision = None
        self.fault = self.faults.estimate
        self.invalid_steps = 0
        self.started = False  # the UDE has seen its first state
        self.comp_pub = wire.Publisher(self, ControlEffort, 'control/compensation', qos.LIVELY)
        self.dist_pub = wire.Publisher(self, DisturbanceEstimate, 'observer/disturbance',
                                       qos.LOCKSTEP)
        self.fault_pub = wire.Publisher(self, RotorFaultEstimate, 'observer/rotor_faults',
                                        qos.LOCKSTEP)
        self.state_pub = wire.Publisher(self, SupervisorState, 'supervisor/state', qos.LIVELY)
        self.subscribe_trigger(Odometry, 'odom', qos.LOCKSTEP)
        self.subscribe_input('command', MotorCommand, 'motors/command', qos.LOCKSTEP)
        self.subscribe_input('nominal', ControlEffort, 'control/nominal', qos.LIVELY)
        self.subscribe_input('reference', TrajectorySetpoint, 'reference', qos.LOCKSTEP)
        self.declare_parameter_schedule()
        self.get_logger().info(f'UDE + rotor faults + supervisor for {vehicle.name}, '
                               f'epsilon_m {self.supervisor.loe_threshold:.2f}, '
                               f'{"lockstep" if lockstep else "real time"}')

    # ------------------------------------------------------------------ inputs
    def on_step(self, stamp, odom, inputs):
        self.step(stamp, odom, inputs['command'], inputs['nominal'], inputs['reference'])

    # ------------------------------------------------------------------ one step
    def step(self, stamp, odom, command, nominal, reference=None):
        enabled = bool(self.get_parameter('enabled').value)
        try:
            feedback, offset = self.estimate(stamp, odom, command, nominal, enabled, reference)
            problem = ''
        except ValueError as error:
            problem = str(error)
            feedback, offset = None, (0.0, 0.0)
            self.invalid_steps += 1
            self.get_logger().error(f'{problem}: step skipped, zero compensation '
                                    f'({self.invalid_steps} skipped steps)',
                                    throttle_duration_sec=1.0)
        self.applied_offset = offset
        self.publish(stamp, feedback, offset, problem, enabled)

    def decide(self, stamp, state, reference):
        """The supervisor's decision at this step (always SAFE when ``supervise`` is false)."""
        if not self.supervise:
            return self.supervisor.update(stamp * 1e-9, NO_FAULT, state)
        nominal = None
        if reference is not None:
            position = (reference.position.x, reference.position.y, reference.position.z)
            if _finite(position):
                nominal = NominalSetpoint(position)
        return self.supervisor.update(stamp * 1e-9, self.fault, state, nominal)

    def estimate(self, stamp, odom, command, nominal, enabled, reference=None):
        """Update the three cores; returns (wrench to add or None, attitude offset fed back)."""
        state = state_from_odometry(odom)
        if not is_finite_state(state):
            raise ValueError('odom has non-finite values')
        attitude = euler_from_quaternion(state.quaternion)
        yaw = attitude[2]
        v = axis_velocities(state)
        if command is None or nominal is None:
            missing = [n for n, m in (('motors/command', command), ('control/nominal', nominal))
                       if m is None]
            if not self.started:
                # First step: the UDE only initializes its filters from v (no input used).
                self.ude.update(v, (0.0,) * len(AXES))
                self.started = True
                self.previous_attitude = attitude
                self.decision = self.decide(stamp, state, reference)
                return None, (0.0, 0.0)
            raise ValueError(f'no {" and ".join(missing)} of the step before')
        c = [float(x) for x in command.command]
        if len(c) != MOTOR_COUNT or not _finite(c):
            raise ValueError(f'motors/command is not {MOTOR_COUNT} finite values: {c}')
        q = quaternion_from_ros(nominal.desired_attitude)
        if not _finite(q) or not sum(x * x for x in q) > 0:
            raise ValueError('control/nominal desired_attitude is not a finite rotation')
        roll_ref, pitch_ref, _ = euler_from_quaternion(
            tuple(x / math.sqrt(sum(y * y for y in q)) for x in q))
        matrix = effectiveness_matrix(self.vehicle, self.assumed_effectiveness)
        wrench = matrix @ [x * self.f_max for x in c]
        roll, pitch, previous_yaw = self.previous_attitude
        if self.tilt_input == 'reference':
            roll, pitch = roll_ref + self.applied_offset[0], pitch_ref + self.applied_offset[1]
        vertical = math.cos(self.previous_attitude[0]) * math.cos(self.previous_attitude[1])
        applied = applied_axis_inputs([float(w) for w in wrench], roll, pitch, previous_yaw,
                                      self.vehicle.mass, vertical)
        estimate = self.ude.update(v, applied)  # raises ValueError on non-finite input
        self.started = True
        self.fault = self.faults.update(wrench_part(estimate.u_zeta), c,
                                        self.assumed_effectiveness)
        self.decision = self.decide(stamp, state, reference)
        self.assumed_effectiveness = tuple(float(e) for e in self.decision.rotor_effectiveness)
        self.previous_attitude = attitude
        if not (enabled and self.decision.compensation_enabled):
            return None, (0.0, 0.0)
        u = estimate.u_zeta
        override = self.decision.reference
        if override is not None and override.yaw_rate_mode:
            # Spinning (yaw given up): the x/y and attitude models are taken in the heading
            # and body frames, where a disturbance fixed in the world turns at -r; their
            # filtered estimates lag it by tens of degrees at r = 9 rad/s and would push the
            # wrong way. Only the thrust (z, map frame) compensation is fed back.
            d_roll = d_pitch = 0.0
            out = (u[2], 0.0, 0.0, 0.0)
        else:
            d_roll, d_pitch = tilt_to_attitude(u[0], u[1], yaw)
            jx, jy, _ = self.inertia
            ka = self.attitude_gain
            out = (u[2], u[3] + jx * ka * d_roll, u[4] + jy * ka * d_pitch, u[5])
        if not _finite(out):
            raise ValueError(f'the compensation is not finite: {out}')
        return out, (d_roll, d_pitch)

    # ------------------------------------------------------------------ outputs
    def publish(self, stamp, feedback, offset, problem, enabled):
        decision = self.decision
        allowed = bool(enabled and decision is not None and decision.compensation_enabled)
        comp = self.comp_pub.new()
        ns_to_stamp(stamp, comp.header.stamp)
        comp.header.frame_id = 'base_link'
        comp.law = 'ude'
        thrust, tx, ty, tz = feedback if feedback is not None else (0.0,) * 4
        comp.thrust = thrust
        comp.torque.x, comp.torque.y, comp.torque.z = tx, ty, tz
        d_roll, d_pitch = offset
        # Quaternion of the small roll/pitch offset fed back (ZYX, yaw 0).
        cr, sr = math.cos(d_roll / 2), math.sin(d_roll / 2)
        cp, sp = math.cos(d_pitch / 2), math.sin(d_pitch / 2)
        comp.desired_attitude.w, comp.desired_attitude.x = cr * cp, sr * cp
        comp.desired_attitude.y, comp.desired_attitude.z = cr * sp, -sr * sp
        comp.valid = not problem
        comp.status = problem
        self.comp_pub.publish(comp)

        est = self.ude.estimate
        dist = self.dist_pub.new()
        ns_to_stamp(stamp, dist.header.stamp)
        dist.header.frame_id = 'map'
        d = [v if math.isfinite(v) else 0.0 for v in est.disturbance]
        dist.position_axes.x, dist.position_axes.y, dist.position_axes.z = d[0], d[1], d[2]
        dist.attitude_axes.x, dist.attitude_axes.y, dist.attitude_axes.z = d[3], d[4], d[5]
        dist.enabled = allowed
        self.dist_pub.publish(dist)

        mode = decision.mode if decision is not None else SupervisorState.MODE_SAFE
        fault = self.fault_pub.new()
        ns_to_stamp(stamp, fault.header.stamp)
        fault.header.frame_id = 'base_link'
        fault.fault_signal = [float(x) for x in self.fault.fault_signal]
        fault.thrust_disturbance = float(self.fault.thrust_disturbance)
        fault.loss_of_effectiveness = [float(x) for x in self.fault.loss_of_effectiveness]
        fault.faulty_rotor = int(self.fault.faulty_rotor)
        fault.mode = int(mode)
        self.fault_pub.publish(fault)

        sup = self.state_pub.new()
        ns_to_stamp(stamp, sup.header.stamp)
        sup.mode = int(mode)
        sup.compensation_enabled = allowed
        sup.rotor_effectiveness = [float(e) for e in (
            decision.rotor_effectiveness if decision is not None else (1.0,) * MOTOR_COUNT)]
        sup.reason = decision.reason if decision is not None else 'start'
        override = decision.reference if decision is not None else None
        if override is not None:
            sup.override = True
            sup.position.x, sup.position.y, sup.position.z = override.position
            sup.velocity.x, sup.velocity.y, sup.velocity.z = override.velocity
            sup.yaw_rate_mode = override.yaw_rate_mode
            sup.yaw_rate = float(override.yaw_rate)
            sup.motors_off = mode == SupervisorState.MODE_LANDED
        self.state_pub.publish(sup)


main = main_for(Observer)

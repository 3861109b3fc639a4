"""The ``allocator`` node: turns ``control/nominal`` into ``motors/command`` under the motor bounds.

Modes (``mode``): ``inverse`` (exact inverse of (5.2), unbounded: what it wants beyond the
bounds is cut by the motors themselves and flagged), ``clip``, ``thesis_qp`` ((5.16)-(5.22))
and ``wrench_qp`` (see qt_control/allocation.py). Every command it publishes is finite and
within [0, 1]. A non-finite effort or a solver failure is replaced by the safe command: the
last good motor command for ``hold_steps`` steps, then all rotors at ``descent_fraction`` of
the hover command (a slow level descent), with an error log and a count.

Controller death: the node also subscribes ``odom``, and ``control/nominal`` with the
liveliness lease of qos.LIVELY. Once a first ``control/nominal`` has come (before it, a slow
start is waited for, as lockstep wants), the controller counts as dead when the middleware
reports its publisher lost and it stays lost for LOSS_CONFIRM (a killed process: within 0.5 s
plus that, whatever the load; a process starved for a moment comes back, see
qt_common.lockstep.LostPublishers) or, for a controller that is
alive but hung, when none has come for ``controller_timeout`` wall seconds while a state stamped
t_k waits for its command. It then logs an error once, counts it, and answers each state
stamped t_k itself with a command stamped t_k from the controlled descent of
qt_control/descent.py (level, sink at ``descent_speed``, motors stopped once on the ground),
allocated in its mode under the motor bounds, flagged ``safe_fallback`` with the reason in
``status``. A ``control/nominal`` arriving again ends the descent; steps already answered are
not answered twice. A slow controller on a loaded machine is waited for, as lockstep wants.
"""
import collections
import math
import time

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.conventions import MOTOR_COUNT
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_vehicle
from qt_common.lockstep import LOCKSTEP_TIMEOUT, LOSS_CONFIRM, LockstepNode, LockstepSync
from qt_common.lockstep import LostPublishers
from qt_common.lockstep import StampedInput, step_period_ns
from qt_common.conventions import quaternion_from_ros, stamp_to_ns
from qt_common.state import state_from_odometry
from qt_control.allocation import DEFAULT_THESIS_WEIGHTS, DEFAULT_WRENCH_WEIGHTS, MODES
from qt_control.allocation import QP_MODES, AllocationError, MotorAllocator, qp_solver
from qt_control.descent import DescentGains, ImuDescent, descent_wrench
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from qt_msgs.msg import ControlEffort, MotorCommand, SupervisorState


class Allocator(LockstepNode, Node):
    """Thin shell around :class:`qt_control.allocation.MotorAllocator`."""

    def __init__(self):
        super().__init__('allocator')
        vehicle = declare_vehicle(self)
        self.mode = declare(self, 'mode', 'clip', 'allocation mode', choices=MODES)
        if self.mode in QP_MODES:
            qp_solver()  # imported now, not at the first saturated step
        weights = {name: declare(self, name, list(default), description, '1', 0.0, 1e6)
                   for name, default, description in (
                       ('thesis_weights', DEFAULT_THESIS_WEIGHTS,
                        "thesis_qp: Q_i of (5.19) for thrust deviation, roll, pitch, yaw"),
                       ('wrench_weights', DEFAULT_WRENCH_WEIGHTS,
                        'wrench_qp: weights W of the thrust, roll, pitch, yaw residuals'))}
        self.hold_steps = declare(self, 'hold_steps', 50,
                                  'steps the last good command is held after a bad effort',
                                  'steps', 0, 100000)
        descent = declare(self, 'descent_fraction', 0.95,
                          'safe descent command as a fraction of the hover command', '1',
                          0.0, 1.0)
        self.use_observer = declare(self, 'use_observer', False,
                                    'wait every step for control/compensation and '
                                    'supervisor/state (an observer runs in the graph)')
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        lockstep = declare(self, 'lockstep', True, 'wait for the inputs stamped t_k')
        self.declare_input_timeout()
        # As long as the lockstep waits: a live controller may be waiting that long itself, for
        # an input whose publisher died (seen: 3.9 s to confirm a death with two graphs at once)
        self.controller_timeout = declare(
            self, 'controller_timeout', LOCKSTEP_TIMEOUT, 'wall time without control/nominal '
            'from a live (hung) controller, while a state waits for its command, before the '
            'controlled descent takes over (a lost controller is detected by liveliness)', 's',
            0.05, 600.0)
        descent_speed = declare(self, 'descent_speed', 0.5,
                                'sink rate of the controlled descent', 'm/s', 0.1, 2.0)
        self.descent_gains = DescentGains(speed=descent_speed,
                                          touchdown_speed=min(0.2, descent_speed))
        self.odom_timeout = declare(self, 'odom_timeout', 0.3, 'real time: odom silent this '
                                    'long (wall) starts the descent on the IMU', 's', 0.01, 60.0)
        self.blind_speed = declare(self, 'blind_descent_speed', 0.3,
                                   'sink rate of the descent on the IMU', 'm/s', 0.05, 2.0)
        self.lockstep = lockstep
        self.last_odom = None    # wall time of the last odom (real time)
        self.blind = None        # the ImuDescent while odom is lost
        self.last_imu = None     # [ns] stamp of the last imu taken
        self.vehicle = vehicle
        try:
            self.nominal_allocator = MotorAllocator(vehicle, **weights)
        except ValueError as error:
            raise ParameterError(f'allocator: {error}') from None
        self.allocator = self.nominal_allocator
        self.effectiveness = (1.0,) * MOTOR_COUNT
        inputs = {}
        if self.use_observer:
            inputs = {'compensation': StampedInput(1), 'supervisor': StampedInput(1)}
        self.sync = LockstepSync(step_period_ns(control_rate), inputs, lockstep)
        self.descent_command = (descent * vehicle.hover_command,) * MOTOR_COUNT
        self.last_good = None
        self.bad_streak = 0
        self.bad_inputs = 0
        # controller-death descent
        self.last_answered = -1           # [ns] stamp of the last motors/command published
        self.last_nominal = None          # wall time the last control/nominal came (None: none
                                          # yet: the watchdog is armed by the first one, so a
                                          # slow first step of the controller is waited for)
        self.pending = collections.OrderedDict()  # stamp -> (odom, wall time it came)
        self.descending = False
        self.landed = False
        self.lost_controller = LostPublishers(LOSS_CONFIRM)  # control/nominal's liveliness
        self.silences = 0
        self.publisher = wire.Publisher(self, MotorCommand, 'motors/command', qos.LOCKSTEP)
        self.subscribe_trigger(
            ControlEffort, 'control/nominal', qos.LIVELY,
            event_callbacks=SubscriptionEventCallbacks(
                liveliness=lambda info: self.lost_controller.update('controller', info)))
        self.odom_subscription = wire.create_subscription(self, Odometry, 'odom', self.on_odom,
                                                          qos.LOCKSTEP)
        if not lockstep:  # best effort: matches a vehicle driver's IMU as well as the plant's
            wire.create_subscription(self, Imu, 'imu', self.on_imu, qos.SENSOR)
        if self.use_observer:
            self.subscribe_input('compensation', ControlEffort, 'control/compensation',
                                 qos.LIVELY)
            self.subscribe_input('supervisor', SupervisorState, 'supervisor/state', qos.LIVELY)
        self.declare_parameter_schedule()
        self.get_logger().info(f'mode {self.mode} for {vehicle.name}'
                               f'{", with the observer" if self.use_observer else ""}')

    def on_trigger(self, msg):
        self.last_nominal = time.monotonic()
        if self.descending:
            self.descending = False
            self.get_logger().warn('control/nominal again: controlled descent ended, '
                                   'allocating the controller\'s effort')
        if stamp_to_ns(msg.header.stamp) <= self.last_answered:
            return  # that step was answered by the descent already
        super().on_trigger(msg)

    def on_step(self, stamp, nominal, inputs):
        if stamp <= self.last_answered:
            return
        self.publish(stamp, self.command(nominal, inputs.get('compensation'),
                                         inputs.get('supervisor')))

    def publish(self, stamp, msg):
        self.publisher.publish(msg)
        self.last_answered = stamp
        pending = self.pending
        while pending and next(iter(pending)) <= stamp:
            pending.popitem(last=False)

    def input_lost(self, name):
        """The observer is gone: allocate u_n alone, with every rotor taken as sound."""
        for gone in ('compensation', 'supervisor'):
            if gone in self.sync.inputs:
                super().input_lost(gone)
        if self.effectiveness != (1.0,) * MOTOR_COUNT:
            self.effectiveness = (1.0,) * MOTOR_COUNT
            self.allocator = self.nominal_allocator
            self.get_logger().error('observer lost: allocating with every rotor sound')

    # -- controller death ------------------------------------------------------------------
    def wanted_subscriptions(self):
        """``odom`` wakes the node only during the descent; else it is taken as it comes."""
        if self.descending:
            return [self.odom_subscription]
        return super().wanted_subscriptions()


    def on_odom(self, msg):
        self.last_odom = time.monotonic()
        if self.blind is not None:
            self.blind = None
            self.get_logger().warn('odom again: the descent on the IMU ended')
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp <= self.last_answered:
            return
        self.pending[stamp] = (msg, time.monotonic())
        while len(self.pending) > 1000:
            self.pending.popitem(last=False)
        if self.descending:
            self.answer_pending()

    def on_imu(self, msg):
        """Real time: while odom is lost, answer each IMU sample with the descent on the IMU."""
        stamp = stamp_to_ns(msg.header.stamp)
        dt = 0.0 if self.last_imu is None else max(0.0, (stamp - self.last_imu) * 1e-9)
        self.last_imu = stamp
        lost = (self.last_odom is not None
                and time.monotonic() - self.last_odom > self.odom_timeout)
        if not lost:
            return
        if self.blind is None:
            self.blind = ImuDescent(self.vehicle, self.blind_speed, self.descent_gains)
            self.blind_landed_logged = False
            self.get_logger().error(f'no odom for {self.odom_timeout:g} s: level descent at '
                                    f'{self.blind_speed:g} m/s on the IMU')
            dt = 0.0
        a, w = msg.linear_acceleration, msg.angular_velocity
        wrench = self.blind.update(dt, quaternion_from_ros(msg.orientation), (a.x, a.y, a.z),
                                   (w.x, w.y, w.z))
        cmd = self.publisher.new()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'base_link'
        cmd.mode, cmd.safe_fallback = self.mode, True
        cmd.scale = [1.0] * MOTOR_COUNT
        if self.blind.landed:
            if not self.blind_landed_logged:
                self.blind_landed_logged = True
                self.get_logger().error('descent on the IMU: on the ground, motors stopped')
            cmd.command, cmd.status = [0.0] * MOTOR_COUNT, 'odom lost: landed on the IMU'
        else:
            try:
                allocation = self.allocator.allocate(list(wrench), self.mode)
                cmd.command = [min(1.0, max(0.0, c)) if math.isfinite(c) else 0.0
                               for c in allocation.command]
            except AllocationError:
                cmd.command = list(self.descent_command)
            cmd.status = f'odom lost: level descent at {self.blind_speed:g} m/s on the IMU'
        self.publisher.publish(cmd)

    def on_idle(self):
        super().on_idle()
        if self.descending or not self.pending or self.last_nominal is None:
            return
        now = time.monotonic()
        waited = now - max(self.last_nominal, next(iter(self.pending.values()))[1])
        if self.lost_controller.confirmed('controller') or waited > self.controller_timeout:
            self.descending = True
            self.landed = False
            self.silences += 1
            silent = now - self.last_nominal
            self.get_logger().error(f'controller silent for {silent:.2f} s: controlled descent '
                                    f'from the step after {self.last_answered / 1e9:.3f} s '
                                    f'({self.silences} time{"s" if self.silences > 1 else ""}; '
                                    f'{self.lost_controller.describe("controller")})')
            self.answer_pending()

    def answer_pending(self):
        while self.pending:
            stamp, (odom, _) = next(iter(self.pending.items()))
            self.publish(stamp, self.descent_command_for(odom))

    def descent_command_for(self, odom):
        """The motors/command of the controlled descent for the state ``odom``."""
        msg = self.publisher.new()
        msg.header.stamp = odom.header.stamp
        msg.header.frame_id = 'base_link'
        msg.mode = self.mode
        msg.scale = [1.0] * MOTOR_COUNT
        msg.safe_fallback = True
        try:
            state = state_from_odometry(odom)
        except ValueError:
            state = None
        if state is not None and not self.landed:
            descent = descent_wrench(state, self.vehicle, self.descent_gains)
            if descent.landed:
                self.landed = True
                self.get_logger().error('controlled descent: on the ground, motors stopped')
        if self.landed:
            msg.command = [0.0] * MOTOR_COUNT
            msg.status = 'controller silent: controlled descent landed, motors stopped'
            return msg
        if state is None:
            msg.command = list(self.descent_command)
            msg.status = 'controller silent, unusable odometry: level descent'
            return msg
        try:
            allocation = self.allocator.allocate(list(descent.wrench), self.mode)
        except AllocationError as error:
            msg.command = list(self.descent_command)
            msg.status = f'controller silent, {error}: level descent'
            return msg
        command = [min(1.0, max(0.0, c)) if math.isfinite(c) else 0.0
                   for c in allocation.command]
        msg.command = command
        msg.saturated = list(allocation.saturated)
        msg.scale = [float(v) for v in allocation.scale]
        msg.status = (f'controller silent: controlled descent at '
                      f'{-descent.speed_wanted:.2f} m/s')
        return msg

    def follow_supervisor(self, supervisor):
        """Allocate with the rotor effectiveness the supervisor assumes; give up yaw then."""
        effectiveness = tuple(supervisor.rotor_effectiveness)
        if effectiveness != self.effectiveness and all(0.0 < e <= 1.0 for e in effectiveness):
            self.effectiveness = effectiveness
            self.allocator = self.allocator.degraded(
                effectiveness, give_up_yaw=supervisor.mode != SupervisorState.MODE_SAFE)
            self.get_logger().warn(f'{supervisor.reason or "supervisor"}: allocating with rotor '
                                   f'effectiveness {effectiveness}')

    def command(self, nominal, compensation, supervisor):
        """u_R = u_n (+ u_zeta when the supervisor allows it), allocated to the motors."""
        wrench = [nominal.thrust, nominal.torque.x, nominal.torque.y, nominal.torque.z]
        if supervisor is not None:
            self.follow_supervisor(supervisor)
            if compensation is not None and supervisor.compensation_enabled:
                extra = (compensation.thrust, compensation.torque.x, compensation.torque.y,
                         compensation.torque.z)
                wrench = [a + b for a, b in zip(wrench, extra)]
        msg = self.publisher.new()
        msg.header = nominal.header
        msg.mode = self.mode
        msg.scale = [1.0] * MOTOR_COUNT
        try:
            allocation = self.allocator.allocate(wrench, self.mode)
        except AllocationError as error:
            self.bad_streak += 1
            self.bad_inputs += 1
            hold = self.last_good is not None and self.bad_streak <= self.hold_steps
            msg.command = list(self.last_good if hold else self.descent_command)
            msg.safe_fallback = True
            msg.status = f'{error}: {"holding the last command" if hold else "level descent"}'
            self.get_logger().error(f'{msg.status} ({self.bad_inputs} bad inputs)',
                                    throttle_duration_sec=1.0)
        else:
            # inverse is unbounded by design; the motors cannot do more than [0, 1]
            command = [min(1.0, max(0.0, c)) for c in allocation.command]
            msg.command = command
            msg.saturated = list(allocation.saturated)
            msg.scale = [float(v) for v in allocation.scale]
            self.last_good = tuple(command)
            self.bad_streak = 0
        return msg


main = main_for(Allocator)

"""The ``controller`` node: runs the selected control law and publishes u_n on ``control/nominal``.

``law`` may change during a flight (``./qt param set controller law LAW``, or a scenario's
set_parameter event, made at the step stamped t): the node builds the new law from its
``<law>.*`` gains when the change is asked (a refused gain refuses the change), and from the
next step flies it, started from the vehicle's state and the last desired attitude
(:mod:`qt_control.law`). A change to or from ``ibvs`` is refused: only a node started with it
subscribes ``target/track``.

Each control step is triggered by ``odom`` stamped t_k; in lockstep it waits for the
``reference`` of that step (every ``reference_period_steps`` steps). Inputs that are not
finite, or a reference that does not come within ``input_timeout``, give the safe hold output
(the last valid effort, marked not valid, with the reason), an error log and a count; the node
never publishes NaN.

With ``law`` = ``ibvs`` (image-based visual servoing, section 4.2) the node also subscribes
``target/track`` (qt_msgs/TargetTrack from the tracker, stamped with the image's stamp) and,
in lockstep, waits for the track stamped t_k every ``track_period_steps`` steps (17: the
plant's camera at round(500/30)); the latest track stamped at or before t_k is handed to the
law (``set_track``) before each update. The camera is given by the ``camera.*`` parameters,
whose defaults are the plant's camera (qt_sim.camera). The IBVS gains are ``ibvs.<field>``
parameters, except the nested ``attitude`` gains, which keep the defaults of
QuaternionBacksteppingGains. The other laws have no track input and do not wait for it.

With ``use_supervisor`` (an observer runs in the graph) the node also subscribes
``supervisor/state`` and, in lockstep, waits at step k for the one of step k-1 (the observer
computes step k in parallel). When it carries an override (the emergency modes of section
5.3), the supervisor's set-point, velocity and yaw-rate mode replace the nominal reference
(:func:`qt_control.law.supervised_reference`); ``motors_off`` (LANDED) gives zero thrust and
torque. In yaw-rate mode (yaw given up, the vehicle spins) ``emergency_law`` =
``thrust_direction`` flies the override with :class:`qt_control.thrust_direction.
ThrustDirectionFeedback` ((5.3)'s gains on the thrust direction: the Euler-angle laws lose
a spinning vehicle), with the ``linear_feedback.*`` gains when the node starts with that law,
else the linear_feedback preset (controller.yaml), whatever law it switches to later;
``nominal`` keeps the law flying.
"""
import dataclasses
import math

from nav_msgs.msg import Odometry
from rclpy.node import Node

from qt_common import qos, wire
from qt_common.camera import image_track
from qt_common.conventions import euler_from_quaternion, ns_to_stamp, quaternion_to_ros
from qt_common.lockstep import LockstepNode, LockstepSync, StampedInput, step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_camera, declare_vector
from qt_common.params import declare_vehicle
from qt_common.state import is_finite_state, reference_from_setpoint, state_from_odometry
from qt_control.descent import DescentGains, landing_override
from qt_control.law import (ControlOutput, Override, Reference, hover_reference,
                            supervised_reference)
from qt_control.laws import LAWS
from qt_control.linear_feedback import LinearFeedbackGains
from qt_control.thrust_direction import ThrustDirectionFeedback
from qt_msgs.msg import ControlEffort, SupervisorState, TargetTrack, TrajectorySetpoint

AIRBORNE = 0.1   # [m] above this, a vehicle without a reference yet holds its position

def declare_gains(node, name):
    """Declare the gains of the law called ``name`` as ``<name>.<field>`` parameters; return
    {field: value}. A gains field that is itself a dataclass (ibvs ``attitude``) keeps its
    default. Every law's gains are declared, so that each preset is checked and a misspelt
    gain is refused whichever law flies."""
    _, gains_class = LAWS[name]
    defaults = gains_class()
    gains = {}
    for field in dataclasses.fields(gains_class):
        default = getattr(defaults, field.name)
        if dataclasses.is_dataclass(default):
            continue
        if isinstance(default, tuple):
            gains[field.name] = declare_vector(node, f'{name}.{field.name}', default,
                                               f'{name} gains {field.name}')
        else:
            gains[field.name] = declare(node, f'{name}.{field.name}', default,
                                        f'{name} gain {field.name}')
    return gains


def build_law(name, vehicle, gains, **extra):
    """The law called ``name`` with ``gains`` ({field: value}); ``extra`` goes to its
    constructor (the camera, for ibvs). ValueError when the law refuses its gains."""
    law_class, gains_class = LAWS[name]
    return law_class(vehicle, gains=gains_class(**gains), **extra)


def supervisor_override(msg):
    """The :class:`Override` a qt_msgs/SupervisorState carries, or None (none, or no message).

    ValueError when its numbers are not finite.
    """
    if msg is None or not msg.override:
        return None
    position = (msg.position.x, msg.position.y, msg.position.z)
    velocity = (msg.velocity.x, msg.velocity.y, msg.velocity.z)
    if not all(math.isfinite(v) for v in (*position, *velocity, msg.yaw_rate)):
        raise ValueError(f'supervisor override is not finite: {position}, {velocity}, '
                         f'{msg.yaw_rate}')
    return Override(position, velocity, bool(msg.yaw_rate_mode), float(msg.yaw_rate),
                    bool(msg.motors_off))


class Controller(LockstepNode, Node):
    """Thin shell around a control law: messages in, law, ControlEffort out."""

    def __init__(self):
        super().__init__('controller')
        vehicle = declare_vehicle(self)
        law_name = declare(self, 'law', 'linear_feedback', 'control law (may be changed at run '
                           'time, except to or from ibvs)', choices=tuple(LAWS), live=True,
                           refuse=self.refuse_law)
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        lockstep = declare(self, 'lockstep', True, 'wait for the inputs stamped t_k')
        period = declare(self, 'reference_period_steps', 1,
                         'the reference comes every this many control steps', 'steps', 1, 10000)
        self.declare_input_timeout()
        self.use_supervisor = declare(self, 'use_supervisor', False,
                                      'obey supervisor/state (an observer runs in the graph)')
        inputs = {'reference': StampedInput(period)}
        if self.use_supervisor:
            inputs['supervisor'] = StampedInput(1, lag=1)
        self.uses_track = law_name == 'ibvs'
        extra = {}
        if self.uses_track:
            track_period = declare(self, 'track_period_steps', 17,
                                   'target/track comes every this many control steps (the '
                                   "plant's camera frames)", 'steps', 1, 10000)
            extra['camera'] = declare_camera(self)
            inputs['track'] = StampedInput(track_period)
        self.vehicle = vehicle
        self.gains = {name: declare_gains(self, name) for name in LAWS}
        try:
            self.law = build_law(law_name, vehicle, self.gains[law_name], **extra)
        except ValueError as error:
            raise ParameterError(f'{self.get_name()}: {law_name} gains refused: {error}')
        self.laws = {law_name: self.law}  # built so far, by name: a switch back reuses one
        emergency = declare(self, 'emergency_law', 'thrust_direction',
                            'law for the supervisor\'s yaw-rate mode (a spinning vehicle)',
                            choices=('thrust_direction', 'nominal'))
        if emergency == 'nominal':
            self.emergency_law = None  # the law flying at the time
        else:
            gains = self.law.gains if law_name == 'linear_feedback' else LinearFeedbackGains()
            self.emergency_law = ThrustDirectionFeedback(vehicle, gains)
        self.land_after = declare(self, 'reference_loss_land_after', 5.0,
                                  'once the reference publisher is lost: how long its last '
                                  'reference is flown before landing', 's', 0.0, 3600.0)
        speed = declare(self, 'landing_speed', 0.5, 'sink rate of that landing (slowed to at '
                        'most 0.2 m/s in its last 0.4 m)', 'm/s', 0.05, 3.0)
        self.landing = DescentGains(speed=speed, touchdown_speed=min(0.2, speed))
        self.reference_lost_at = None  # [ns] the first step flown without a new reference
        self.landing_start = None      # [m] where that landing began
        self.sync = LockstepSync(step_period_ns(control_rate), inputs, lockstep)
        self.last_output = ControlOutput(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
        self.invalid_steps = 0
        self.hold = None               # the reference flown before the first one came
        self.publisher = wire.Publisher(self, ControlEffort, 'control/nominal', qos.LIVELY)
        self.subscribe_trigger(Odometry, 'odom', qos.LOCKSTEP)
        # lockstep: the reference or replanner node, whose death is told by its lease; real
        # time: any publisher (a tool's, a latched set-point) matches, and its last is held
        self.subscribe_input('reference', TrajectorySetpoint, 'reference',
                             qos.LIVELY if lockstep else qos.LOCKSTEP, hold_when_lost=True)
        if self.use_supervisor:
            self.subscribe_input('supervisor', SupervisorState, 'supervisor/state', qos.LIVELY)
        if self.uses_track:
            # a dead tracker: its last track is held, grows old, and the law holds position
            self.subscribe_input('track', TargetTrack, 'target/track',
                                 qos.LIVELY if lockstep else qos.LOCKSTEP, hold_when_lost=True)
        self.declare_parameter_schedule()
        self.get_logger().info(f'law {law_name} for {vehicle.name} (yaw-rate mode: {emergency}), '
                               f'{"lockstep" if lockstep else "real time"}')

    def refuse_law(self, name):
        """Why the node cannot switch to the law ``name`` now, or None (it is then built)."""
        if name != self.law.name and 'ibvs' in (name, self.law.name):
            return ('ibvs reads target/track, which the node subscribes only when it starts '
                    'with ibvs: choose it at start')
        if name not in self.laws:
            try:
                self.laws[name] = build_law(name, self.vehicle, self.gains[name])
            except ValueError as error:
                return f'its gains are refused: {error}'
        return None

    def switch_law(self, stamp, state):
        """From this step on, fly the law the ``law`` parameter names (a run-time change),
        started from ``state`` and the last desired attitude (:mod:`qt_control.law`)."""
        name = self.get_parameter('law').value
        if name == self.law.name:
            return
        previous, self.law = self.law.name, self.laws[name]
        self.law.start(state, self.last_output.desired_quaternion)
        self.get_logger().info(f'law {previous} -> {name} from the step at {stamp / 1e9:.3f} s')

    def on_step(self, stamp, odom, inputs):
        if self.uses_track:
            track = inputs['track']
            self.law.set_track(None if track is None else image_track(track))
        self.publisher.publish(self.effort(stamp, odom, inputs['reference'],
                                           inputs.get('supervisor')))

    def reference_loss_override(self, stamp, state):
        """Once the reference's publisher is lost, its last reference is flown for
        ``reference_loss_land_after`` s (None), then a straight landing at ``landing_speed``."""
        if 'reference' not in self.held_inputs:
            return None
        if self.reference_lost_at is None:
            self.reference_lost_at = stamp
        elapsed = (stamp - self.reference_lost_at) / 1e9 - self.land_after
        if elapsed < 0.0:
            return None
        if self.landing_start is None:
            self.landing_start = tuple(state.position)
            self.get_logger().error(f'no reference for {self.land_after:g} s: landing at '
                                    f'{self.landing.speed:g} m/s from {self.landing_start}')
        return landing_override(self.landing_start, state.position, state.velocity,
                                self.landing)

    def hold_before_reference(self, state):
        """Before the first reference (real time: the reference node came up late), hold the
        first measured position in the air; resting on the ground (below AIRBORNE), stay
        there with the motors off."""
        if self.hold is None:
            if state.position[2] < AIRBORNE:
                raise ValueError('no reference received yet')
            yaw = euler_from_quaternion(state.quaternion)[2]
            self.hold = hover_reference(state.position, yaw)
            self.get_logger().warning(f'no reference yet: holding {tuple(state.position)} '
                                      f'until one comes')
        return self.hold

    def effort(self, stamp, odom, setpoint, supervisor=None):
        """The law's output for one step, or the safe hold output with the reason."""
        problem = ''
        law = self.law
        try:
            state = state_from_odometry(odom)
            if not is_finite_state(state):
                raise ValueError('odom has non-finite values')
            self.switch_law(stamp, state)
            law = self.law
            if setpoint is None:
                reference = self.hold_before_reference(state)
            else:
                reference = Reference(*reference_from_setpoint(setpoint))
            override = self.reference_loss_override(stamp, state) or \
                supervisor_override(supervisor)
            if override is not None and override.motors_off:
                output = ControlOutput(0.0, (0.0, 0.0, 0.0), state.quaternion)
            else:
                if override is not None:
                    yaw = euler_from_quaternion(state.quaternion)[2]
                    reference = supervised_reference(override, yaw, reference.yaw)
                    if override.yaw_rate_mode:
                        law = self.emergency_law or law
                output = law.update(state, reference)
            if not all(math.isfinite(v) for v in (output.thrust, *output.torque)):
                raise ValueError(f'law {law.name} produced a non-finite output')
        except ValueError as error:
            problem = str(error)
            output = self.last_output
            self.invalid_steps += 1
            self.get_logger().error(f'{problem}: holding the last valid effort '
                                    f'({self.invalid_steps} invalid steps)',
                                    throttle_duration_sec=1.0)
        else:
            self.last_output = output
        msg = self.publisher.new()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = 'base_link'
        msg.law = law.name
        msg.thrust = output.thrust
        msg.torque.x, msg.torque.y, msg.torque.z = output.torque
        quaternion_to_ros(output.desired_quaternion, msg.desired_attitude)
        msg.valid = not problem
        msg.status = problem
        return msg


main = main_for(Controller)

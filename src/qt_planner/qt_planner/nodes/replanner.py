"""The ``replanner`` node: the MPC trajectory replanner of section 4.1 on ``reference``.

Triggered by ``odom`` stamped t_k, it publishes a ``reference`` stamped t_k at every control
step (the controller waits for it every step). Every ``replan_period_steps`` steps (default:
the MPC's sample time, 0.1 s = 50 steps at 500 Hz) it replans with :class:`MpcPlanner` from the
odometry of that step and publishes the predicted positions on ``plan``; in between it
publishes the plan's references at the current time, linearly interpolated between the plan's
samples (held after the last one).

The goal is ``initial_goal`` until one arrives on ``goal`` (the latest wins, taken at the next
replan); a goal that is not finite or lies outside the geofence is refused with an error log
and the last valid plan is kept. With ``follow_target`` the MPC plans toward ``target/odom``
(plus ``target_offset``), predicted at constant velocity from its stamp to t_k; in lockstep the
target is waited for every ``target_period_steps`` steps (the plant publishes it at 100 Hz),
and if it does not come within ``input_timeout`` the node goes on without it.

With ``target_source`` = ``track`` the target is the ground robot seen by the downward camera:
the node subscribes ``target/track`` (the tracker's qt_msgs/TargetTrack, waited for every
``target_period_steps`` steps, the camera's frame period) instead of ``target/odom``, and
:class:`qt_planner.target_estimate.TargetEstimator` puts each detection on the target's plane
(the ``camera.*`` parameters, as the controller's) and predicts it as a coordinated turn, which
the MPC chases like a path; ``target_offset`` is then from the target's top. The heading
reference is the target's estimated heading (the thesis tracks (x, y, z, psi) of the car), and
until the first detection the MPC flies to ``initial_goal`` (where the robot is expected: the
search prior) at ``yaw``.

With ``path`` (a scenario's ``path:`` as YAML text, qt_planner.paths; the bring-up passes it)
the MPC follows the path instead (section 4.1.1's helix): its desired trajectory over the
horizon is the path sampled at the prediction times, chased like a moving target's prediction
(the line toward it at ``speed`` while the vehicle is off it). Before the path's start that is
the path's first point, held. The heading reference is then the path's (``yaw`` is unused).
``path`` excludes ``follow_target``; goals arriving on ``goal`` are then refused.
"""
import dataclasses
import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
import yaml

from qt_common import qos, wire
from qt_common.camera import image_track
from qt_common.conventions import WORLD_FRAME, ns_to_stamp, quaternion_from_euler
from qt_common.geofence import ClampedSetpoints, Geofence, excursion_message
from qt_common.conventions import quaternion_to_ros
from qt_common.lockstep import LockstepNode, LockstepSync, StampedInput, step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_camera, declare_vector
from qt_common.state import is_finite_state, state_from_odometry
from qt_msgs.msg import TargetTrack, TrajectorySetpoint
from qt_planner.mpc import PRESETS, MpcPlanner, Target
from qt_planner.paths import path_from_config
from qt_planner.target_estimate import TargetEstimateParams, TargetEstimator

DEFAULT_GEOFENCE = [-20.0, -20.0, 0.0, 20.0, 20.0, 10.0]


def _declare_estimate(node):
    """The target estimate's noise model from the ``target_estimate.<field>`` parameters."""
    defaults = TargetEstimateParams()
    values = {field.name: declare(node, f'target_estimate.{field.name}',
                                  getattr(defaults, field.name),
                                  f'target estimate {field.name} (qt_planner.target_estimate)',
                                  low=1e-9, high=1e6)
              for field in dataclasses.fields(TargetEstimateParams)}
    return TargetEstimateParams(**values)


class Replanner(LockstepNode, Node):
    """Thin shell around :class:`MpcPlanner`: odom (and goal, target) in, references out."""

    def __init__(self):
        super().__init__('replanner')
        preset = declare(self, 'preset', 'flight', 'MPC weights preset', choices=tuple(PRESETS))
        control_rate = declare(self, 'control_rate', 500.0, 'control rate', 'Hz', 10.0, 2000.0)
        lockstep = declare(self, 'lockstep', True, 'wait for the inputs stamped t_k')
        goal = declare_vector(self, 'initial_goal', [0.0, 0.0, 1.0],
                              'goal (x, y, z) used until one arrives on goal', 'm')
        self.yaw = declare(self, 'yaw', 0.0, 'yaw reference', 'rad', -math.pi, math.pi)
        constrained = declare(self, 'constrained', False,
                              'solve the constrained QP (velocity, acceleration, geofence)')
        max_velocity = declare(self, 'max_velocity', 0.0,
                               'bound on |predicted velocity| per axis (constrained); 0: none',
                               'm/s', 0.0, 100.0)
        max_acceleration = declare(self, 'max_acceleration', 0.0,
                                   'bound on |acceleration| per axis (constrained); 0: none',
                                   'm/s^2', 0.0, 100.0)
        fence = declare_vector(self, 'geofence', DEFAULT_GEOFENCE,
                               'box x1, y1, z1, x2, y2, z2 of (4.40): goals outside are refused, '
                               'published set-points clamped into it; constrained, also a bound '
                               'on the predicted positions', 'm')
        self.follow_target = declare(self, 'follow_target', False,
                                     'plan toward the target instead of the goal')
        source = declare(self, 'target_source', 'odom',
                         "the followed target: its odometry (target/odom) or the camera's "
                         'track (target/track)', choices=('odom', 'track'))
        offset = declare_vector(self, 'target_offset', [0.0, 0.0, 0.0],
                                "added to the target's position (e.g. a height above it)", 'm')
        target_period = declare(self, 'target_period_steps', 17 if source == 'track' else 5,
                                'the target comes every this many control steps (defaults: '
                                "target/odom at 100 Hz, the camera's 30 Hz, at 500 Hz)",
                                'steps', 1, 10000)
        self.offset = tuple(offset)
        self.estimator = None
        if source == 'track':
            if not self.follow_target:
                raise ParameterError("replanner: parameter 'target_source' = 'track' needs "
                                     "'follow_target' = true")
            self.estimator = TargetEstimator(declare_camera(self), _declare_estimate(self),
                                             heading=self.yaw)
        self.track_stamp = None  # the stamp of the last track folded into the estimate
        self.predicted = None    # the target's prediction the last plan chased (track source)
        path_text = declare(self, 'path', '',
                            'path to follow, YAML {kind: circle|helix|vertical_helix, ...} '
                            '(qt_planner.paths); empty: none')
        base = PRESETS[preset]
        speed = declare(self, 'speed', base.speed,
                        'speed of the line toward the goal, target or path (above the '
                        "target's or path's speed for the line to catch up)", 'm/s', 0.01, 20.0)
        default_period = max(1, round(base.dt * control_rate))
        self.replan_period = declare(self, 'replan_period_steps', default_period,
                                     'replan every this many control steps (default: the '
                                     "MPC's sample time)", 'steps', 1, 10000)
        self.declare_input_timeout('a missing target')
        try:
            params = dataclasses.replace(
                base, constrained=constrained,
                max_velocity=max_velocity if max_velocity > 0 else None,
                max_acceleration=max_acceleration if max_acceleration > 0 else None,
                geofence=(tuple(fence[:3]), tuple(fence[3:])), target_offset=tuple(offset),
                speed=speed)
            self.clamped = ClampedSetpoints(Geofence.from_flat(fence))
        except ValueError as error:
            raise ParameterError(f"replanner: parameters 'constrained', 'max_velocity', "
                                 f"'max_acceleration', 'geofence' refused: {error}")
        self.planner = MpcPlanner(params)
        self.followed = None
        if path_text.strip():
            try:
                self.followed = path_from_config(yaml.safe_load(path_text))
                self.planner._check_path(self.followed.start, self.followed)
            except (ValueError, yaml.YAMLError) as error:
                raise ParameterError(f"replanner: parameter 'path' refused: {error} (a YAML "
                                     '{kind: circle|helix|vertical_helix, ...}, inside the '
                                     'geofence)')
            if self.follow_target:
                raise ParameterError("replanner: parameters 'path' and 'follow_target' "
                                     'exclude each other')
        try:
            self.planner._check_goal(goal)
        except ValueError as error:
            raise ParameterError(f"replanner: parameter 'initial_goal' = {goal} refused: {error}")
        self.goal = tuple(goal)  # the goal the next replan aims at
        self.step_ns = step_period_ns(control_rate)
        if self.replan_period * self.step_ns != round(params.dt * 1e9):
            self.get_logger().warn(f'replanning every {self.replan_period} steps '
                                   f'({self.replan_period * self.step_ns / 1e9:g} s), not at '
                                   f"the MPC's sample time {params.dt:g} s")
        inputs = {'target': StampedInput(target_period)} if self.follow_target else {}
        self.sync = LockstepSync(self.step_ns, inputs, lockstep)
        self.last_stamp = None
        self.plan = None
        self.failed_steps = 0
        self.publisher = wire.Publisher(self, TrajectorySetpoint, 'reference', qos.LIVELY)
        self.plan_pub = self.create_publisher(Path, 'plan', qos.LATCHED)
        self.subscribe_trigger(Odometry, 'odom', qos.LOCKSTEP)
        # best effort: matches any publisher (a tool's volatile one, a latched one)
        self.create_subscription(PoseStamped, 'goal', self.on_goal, qos.SENSOR)
        if self.estimator is not None:  # a dead tracker: no track, the estimate coasts
            self.subscribe_input('target', TargetTrack, 'target/track',
                                 qos.LIVELY if lockstep else qos.LOCKSTEP)
        elif self.follow_target:
            self.subscribe_input('target', Odometry, 'target/odom', qos.LOCKSTEP)
        self.declare_parameter_schedule()
        self.get_logger().info(
            f'MPC preset {preset}{" constrained" if constrained else ""}, replanning every '
            f'{self.replan_period} steps, '
            + ('following target/track' if self.estimator is not None
               else 'following target/odom' if self.follow_target
               else f'following the path from t = {self.followed.start:g} s' if self.followed
               else f'goal {self.goal}')
            + f', {"lockstep" if lockstep else "real time"}')

    # -- inputs --------------------------------------------------------------------------

    def on_goal(self, msg):
        p = msg.pose.position
        goal = (p.x, p.y, p.z)
        if self.followed is not None:
            self.get_logger().error(f'goal {goal} refused: following the path')
            return
        try:
            self.planner._check_goal(goal)
        except ValueError as error:
            self.get_logger().error(f'goal refused: {error}')
            return
        self.goal = goal
        self.get_logger().info(f'new goal {goal}')

    # -- steps ---------------------------------------------------------------------------

    def on_step(self, stamp, odom, inputs):
        if stamp != self.last_stamp:
            self.last_stamp = stamp
            self.step(stamp, odom, inputs.get('target'))

    def step(self, stamp, odom, target):
        if self.estimator is not None and target is not None:
            self.fold_in(odom, target)
        step = round(stamp / self.step_ns)
        if self.plan is None or step % self.replan_period == 0:
            self.replan(stamp, odom, target)
        if self.plan is None:
            self.get_logger().error('no valid plan yet: no reference published',
                                    throttle_duration_sec=1.0)
            return
        self.publisher.publish(self.setpoint(stamp))

    def replan(self, stamp, odom, target):
        t = stamp / 1e9
        try:
            state = state_from_odometry(odom)
            if not is_finite_state(state):
                raise ValueError('odom has non-finite values')
            if self.estimator is not None:
                prediction = self.estimator.prediction(stamp, self.offset)
            elif self.follow_target:
                prediction = self.target_now(stamp, target)
            else:
                prediction = None
            if self.followed is not None:
                plan = self.planner.plan(t, state, target=self.followed)
            elif prediction is not None:
                plan = self.planner.plan(t, state, target=prediction)
            else:
                plan = self.planner.plan(t, state, self.goal)  # checked when it arrived
            if not (np.isfinite(plan.positions).all() and np.isfinite(plan.velocities).all()):
                raise ValueError('the plan is not finite (a state or target too far off)')
        except ValueError as error:
            self.failed_steps += 1
            self.get_logger().error(f'replan at t = {t:.3f} s failed: {error}; keeping the last '
                                    f'plan ({self.failed_steps} failed replans)',
                                    throttle_duration_sec=1.0)
            return
        self.plan = plan
        self.predicted = prediction if self.estimator is not None else None
        if not plan.feasible:
            self.get_logger().warn(f'MPC QP infeasible at t = {t:.3f} s: state bounds softened',
                                   throttle_duration_sec=1.0)
        self.plan_pub.publish(self.path(stamp, plan))

    def fold_in(self, odom, msg):
        """Fold a new target/track into the estimate, seen from the vehicle's ``odom`` of this
        step (in lockstep, the image's own time; in real time, the latest odom)."""
        track = image_track(msg)
        if track.stamp == self.track_stamp:
            return
        self.track_stamp = track.stamp
        state = state_from_odometry(odom)
        if not is_finite_state(state):
            return  # not a measurement (replan logs a non-finite odom when it meets one)
        first = not self.estimator.acquired
        if self.estimator.update(state, track) and first:
            self.get_logger().info(f'target acquired at t = {track.stamp / 1e9:.3f} s')

    def target_now(self, stamp, msg):
        """The target at t_k, predicted at constant velocity from its stamp, or None (none yet);
        ValueError when it is not finite."""
        if msg is None:
            self.get_logger().warn('no target/odom yet: planning toward the goal',
                                   throttle_duration_sec=1.0)
            return None
        target = state_from_odometry(msg)  # its velocity in map
        dt = (stamp - target.stamp) / 1e9
        position = np.asarray(target.position) + dt * np.asarray(target.velocity)
        if not (np.isfinite(position).all() and np.isfinite(target.velocity).all()):
            raise ValueError(f'target/odom is not finite: {target.position}, '
                             f'{target.velocity}')
        return Target(tuple(position), tuple(target.velocity))

    # -- outputs -------------------------------------------------------------------------

    def setpoint(self, stamp):
        """The plan's reference at t_k, linearly interpolated between its samples."""
        plan = self.plan
        t = stamp / 1e9
        times = plan.times
        wanted = [float(np.interp(t, times, plan.positions[:, i])) for i in range(3)]
        velocity = [float(np.interp(t, times, plan.velocities[:, i])) for i in range(3)]
        position, change = self.clamped.clamp(wanted)
        message = excursion_message(change, stamp, wanted, position)
        if message:
            self.get_logger().warn(message)
        msg = self.publisher.new()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = WORLD_FRAME
        msg.position.x, msg.position.y, msg.position.z = position
        msg.velocity.x, msg.velocity.y, msg.velocity.z = velocity
        # the MPC's model has no acceleration feed-forward: none is given (zero)
        heading = self.followed if self.followed is not None else self.predicted
        if heading is not None:  # the heading is not planned: the path's or the target's
            point = heading.at(t)
            msg.yaw, msg.yaw_rate = float(point.yaw), float(point.yaw_rate)
        else:
            msg.yaw = self.yaw
        return msg

    def path(self, stamp, plan):
        msg = Path()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = WORLD_FRAME
        q = quaternion_from_euler(0.0, 0.0, self.yaw)
        for t, position in zip(plan.predicted_times, plan.predicted_positions):
            pose = PoseStamped()
            ns_to_stamp(round(t * 1e9), pose.header.stamp)
            pose.header.frame_id = WORLD_FRAME
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = \
                (float(v) for v in position)
            quaternion_to_ros(q, pose.pose.orientation)
            msg.poses.append(pose)
        return msg


main = main_for(Replanner)

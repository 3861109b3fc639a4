"""The ``plant`` node: the simulated quadrotor and the owner of simulated time.

Lockstep (default): it publishes ``odom``, ``imu`` stamped t_k, then waits for the
``motors/command`` stamped t_k before it integrates to t_{k+1}; if none comes within
``command_timeout`` wall seconds it says so, holds the last command and goes on. Real-time
mode steps on the wall clock and uses the latest command. ``/clock`` goes out at
``clock_rate`` (tens of Hz), not at the control rate: in lockstep, time travels in the stamps.
"""
import math
import time

import yaml

from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, Imu

from qt_common import qos, wire
from qt_common.conventions import BODY_FRAME, MOTOR_COUNT, ns_to_stamp, quaternion_to_ros
from qt_common.lockstep import LOCKSTEP_TIMEOUT, is_due, step_period_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare, declare_vehicle
from qt_common.state import VehicleState, fill_odometry
from qt_msgs.msg import MotorCommand, SimEvent, SimStatus
from qt_sim.camera import OPTICAL_FRAME, AgvModel, CameraModel, Renderer
from qt_sim.dynamics import Quadrotor, commanded_rotor_speeds
from qt_sim.events import EventApplier, EventError, parse_schedule
from qt_sim.sensors import sensors_from_config
from qt_sim.targets import GroundRobot, target_from_config
from qt_sim.wind import wind_from_config


class Plant(Node):
    """Simulated vehicle: integrates the dynamics, publishes state, sensors, status, clock."""

    def __init__(self):
        super().__init__('plant')
        self.vehicle = declare_vehicle(self)
        self.control_rate = declare(self, 'control_rate', 500.0,
                                    'rate of state publication and motor commands', 'Hz',
                                    10.0, 2000.0)
        self.physics_rate = declare(self, 'physics_rate', 1000.0,
                                    'RK4 integration rate; an integer multiple of control_rate',
                                    'Hz', 10.0, 20000.0)
        substeps = self.physics_rate / self.control_rate
        if abs(substeps - round(substeps)) > 1e-9:
            raise ParameterError(
                f"plant: parameter 'physics_rate' = {self.physics_rate} must be an integer "
                f'multiple of control_rate = {self.control_rate} Hz')
        self.substeps = round(substeps)
        self.clock_rate = declare(self, 'clock_rate', 50.0,
                                  '/clock and sim/status publication rate', 'Hz', 1.0, 1000.0)
        self.lockstep = declare(self, 'lockstep', True,
                                'wait for motors/command stamped t_k before each step')
        self.command_timeout = declare(self, 'command_timeout', LOCKSTEP_TIMEOUT,
                                       'lockstep wait for a motor command before holding the last',
                                       's', 0.01, 600.0)
        self.duration = declare(self, 'duration', 0.0,
                                'simulated time at which the plant stops (0: never)', 's',
                                0.0, 1e6)
        self.autostart = declare(self, 'autostart', True,
                                 'start at once (false: wait for a START sim/event)')
        position = declare(self, 'initial_position', [0.0, 0.0, 0.0],
                           'initial position in map', 'm', -1e4, 1e4)
        if len(position) != 3:
            raise ParameterError("plant: parameter 'initial_position' needs 3 values [m]")
        yaw = declare(self, 'initial_yaw', 0.0, 'initial heading', 'rad', -math.pi, math.pi)
        crash_speed = declare(self, 'crash_speed', 1.5,
                              'ground impact speed above which the vehicle is crashed', 'm/s',
                              0.1, 100.0)

        schedule = declare(self, 'schedule', '[]',
                           'scheduled events, a YAML list of {t, kind, rotor, value, vector, '
                           'ramp_duration} (kinds: rotor_loss, wind, mass_change, push, '
                           'odom_dropout)')
        try:
            self.schedule = parse_schedule(yaml.safe_load(schedule) or [])
        except (EventError, yaml.YAMLError, TypeError, ValueError) as error:
            raise ParameterError(f"plant: parameter 'schedule' is invalid: {error}")

        target = declare(self, 'target', '',
                         'the target, as YAML (see qt_sim/targets.py): an agv on circles or '
                         'turning in place, or a flying target; empty for none')
        try:
            self.target = target_from_config(yaml.safe_load(target)) if target.strip() else None
        except (ValueError, yaml.YAMLError) as error:
            raise ParameterError(f"plant: parameter 'target' is invalid: {error}")
        self.seed = declare(self, 'seed', 0, 'seed of every random process of the world', '',
                            0, 2 ** 31 - 1)
        wind = declare(self, 'wind', '[]', 'wind models, as a YAML list (see qt_sim/wind.py): '
                       'constant, gust, blower, turbulence')
        sensors = declare(self, 'sensors', '{}', 'sensor models, as YAML (see '
                          'qt_sim/sensors.py): mocap and imu noise, bias and delay')
        try:
            self.wind_field = wind_from_config(yaml.safe_load(wind), self.seed)
            self.sensors = sensors_from_config(yaml.safe_load(sensors) or {}, self.seed)
        except (ValueError, yaml.YAMLError) as error:
            raise ParameterError(f'plant: parameter wind or sensors is invalid: {error}')
        target_rate = declare(self, 'target_rate', 100.0, 'target/odom publication rate', 'Hz',
                              1.0, 2000.0)

        self.camera = self.declare_camera()

        self.model = Quadrotor(self.vehicle, position=tuple(position), yaw=yaw,
                               crash_speed=crash_speed)
        self.command = [0.0] * MOTOR_COUNT
        if position[2] > 0:  # starting in the air: rotors already at hover, as in a flight
            self.command = [self.vehicle.hover_command] * MOTOR_COUNT
            self.model.set_state(rotor_speeds=commanded_rotor_speeds(self.vehicle, self.command))
        self.events = EventApplier(self.model)
        self.step_ns = step_period_ns(self.control_rate)
        self.dt = 1.0 / self.physics_rate
        self.steps_per_clock = max(1, round(self.control_rate / self.clock_rate))
        self.steps_per_target = max(1, round(self.control_rate / target_rate))
        self.final_step = round(self.duration * self.control_rate) if self.duration > 0 else None
        self.step = 0
        self.running = False
        self.finished = False
        self.waiting_since = None
        self.wall_start = None
        self.command_timeouts = 0
        self.rejected_commands = 0
        self.rejected_events = 0
        self.stale_commands = 0
        self.command_stamp = None  # [ns] stamp of the command held
        self.crash_logged = False

        self.odom_pub = wire.Publisher(self, Odometry, 'odom', qos.LOCKSTEP)
        if self.sensors.mocap is not None:
            self.truth_pub = wire.Publisher(self, Odometry, 'sim/ground_truth', qos.LOCKSTEP)
            self.truth_msg = self.truth_pub.new()
        self.imu_pub = wire.Publisher(self, Imu, 'imu', qos.LOCKSTEP)
        self.status_pub = wire.Publisher(self, SimStatus, 'sim/status', qos.LATCHED)
        self.clock_pub = wire.Publisher(self, Clock, '/clock', qos.CLOCK)
        if self.target is not None:
            self.target_pub = wire.Publisher(self, Odometry, 'target/odom', qos.LOCKSTEP)
        if self.camera is not None:
            image_qos = qos.LOCKSTEP if self.lockstep else qos.SENSOR
            self.image_pub = self.create_publisher(Image, 'camera/image_raw', image_qos)
            self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', image_qos)
            self.camera_info = camera_info_message(self.camera.camera)
        wire.create_subscription(self, MotorCommand, 'motors/command', self.on_command,
                                 qos.LOCKSTEP)
        self.create_subscription(SimEvent, 'sim/events', self.on_event, qos.LATCHED)
        self.odom_msg, self.imu_msg = self.odom_pub.new(), self.imu_pub.new()
        self.imu_msg.header.frame_id = BODY_FRAME
        self.wait_timeout = 0.01 if self.lockstep else 0.0005
        self.get_logger().info(
            f'{self.vehicle.name} at {tuple(position)}, {self.control_rate:g} Hz control, '
            f'{self.physics_rate:g} Hz physics, {"lockstep" if self.lockstep else "real time"}'
            f'{", waiting for START" if not self.autostart else ""}')
        if self.autostart:
            self.start()

    # -- time --------------------------------------------------------------------------

    @property
    def stamp_ns(self):
        return self.step * self.step_ns

    def start(self):
        if self.running or self.finished:
            return
        self.running = True
        self.wall_start = time.monotonic()
        self.publish_state()

    def advance(self):
        """Integrate one control step with the held command, then publish the new state (the
        IMU's specific force averaged over the step, pushes and touchdowns included)."""
        if not self.lockstep and self.command_stamp != self.stamp_ns:
            self.stale_commands += 1
        self.model.start_interval()
        for _ in range(self.substeps):
            self.model.step(self.dt, self.command)
        self.step += 1
        t = self.stamp_ns / 1e9
        if self.target is not None:
            self.target.step(1.0 / self.control_rate, t)
        while self.schedule and is_due(self.schedule[0][0], self.stamp_ns):
            _, kwargs = self.schedule.pop(0)
            self.get_logger().info(f't = {t:.3f} s: {self.events.apply(t, **kwargs)}')
        self.events.update(t)
        self.model.wind = tuple(a + b for a, b in zip(
            self.events.wind, self.wind_field.velocity(t, self.model.position)))
        if self.model.crashed and not self.crash_logged:
            self.crash_logged = True
            self.get_logger().error(f'crash at t = {self.stamp_ns / 1e9:.3f} s: '
                                    f'{self.model.crash_reason}')
        if self.final_step is not None and self.step >= self.final_step:
            self.running = False
            self.finished = True
            self.publish_state()
            self.get_logger().info(f'duration {self.duration:g} s reached after {self.step} '
                                   f'steps; the plant stops')
            return
        self.publish_state()

    def publish_state(self):
        stamp = self.stamp_ns
        model = self.model
        state = VehicleState(stamp, model.position, model.velocity, model.quaternion,
                             model.angular_velocity)
        if not self.finished:
            if self.sensors.mocap is not None:
                self.truth_pub.publish(fill_odometry(self.truth_msg, state))
                state = VehicleState(stamp, *self.sensors.mocap.measure(*state[1:]))
            if not self.events.odom_lost(stamp / 1e9):
                self.odom_pub.publish(fill_odometry(self.odom_msg, state))
            self.imu_pub.publish(self.fill_imu(stamp))
            if self.target is not None and self.step % self.steps_per_target == 0:
                self.target_pub.publish(self.target_odometry(stamp))
            if self.camera is not None and self.step % self.steps_per_frame == 0:
                self.publish_frame(stamp)
        if self.step % self.steps_per_clock == 0 or self.finished or self.step == 0:
            clock = self.clock_pub.new()
            ns_to_stamp(stamp, clock.clock)
            self.clock_pub.publish(clock)
            self.status_pub.publish(self.status(stamp))
        self.waiting_since = time.monotonic()

    def declare_camera(self):
        """The downward camera's parameters; a Renderer, or None when it is off."""
        if not declare(self, 'camera.enabled', False, 'render the downward camera'):
            return None
        rate = declare(self, 'camera.rate', 30.0, 'frame rate (rounded to whole control '
                       'steps)', 'Hz', 1.0, 500.0)
        width = declare(self, 'camera.width', 320, 'image width', 'px', 16, 4096)
        height = declare(self, 'camera.height', 240, 'image height', 'px', 16, 4096)
        fov = declare(self, 'camera.horizontal_fov', 64.0, 'horizontal field of view', 'deg',
                      5.0, 170.0)
        self.image_noise = declare(self, 'camera.noise_std', 2.0, 'Gaussian image noise',
                                   'gray levels', 0.0, 100.0)
        self.steps_per_frame = max(1, round(self.control_rate / rate))
        camera = CameraModel(width, height, math.radians(fov))
        return Renderer(camera, self.seed, agv=AgvModel())

    def publish_frame(self, stamp):
        """Render camera/image_raw (mono8) from the true pose, and camera/camera_info."""
        agv = None
        if isinstance(self.target, GroundRobot):
            target = self.target.state()
            agv = (target.position[0], target.position[1], target.heading)
        image = self.camera.render(self.model.position, self.model.quaternion, agv_pose=agv,
                                   noise_std=self.image_noise)
        msg = Image()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = OPTICAL_FRAME
        msg.height, msg.width = image.shape
        msg.encoding = 'mono8'
        msg.step = msg.width
        msg.data = image.tobytes()
        self.camera_info.header = msg.header
        self.image_pub.publish(msg)
        self.info_pub.publish(self.camera_info)

    def target_odometry(self, stamp):
        """target/odom: the target's pose in map, its twist in its own frame ``target``."""
        target = self.target.state(stamp / 1e9)
        state = VehicleState(stamp, target.position, target.velocity, target.orientation,
                             (0.0, 0.0, target.yaw_rate))
        return fill_odometry(self.target_pub.new(), state, child_frame='target')

    def fill_imu(self, stamp):
        msg = self.imu_msg
        ns_to_stamp(stamp, msg.header.stamp)
        quaternion_to_ros(self.model.quaternion, msg.orientation)
        rates, force = self.model.angular_velocity, self.model.mean_specific_force()
        if self.sensors.imu is not None:
            rates, force = self.sensors.imu.measure(rates, force)
        g, a = msg.angular_velocity, msg.linear_acceleration
        g.x, g.y, g.z = rates
        a.x, a.y, a.z = force
        return msg

    def status(self, stamp):
        msg = self.status_pub.new()
        ns_to_stamp(stamp, msg.header.stamp)
        msg.header.frame_id = 'map'
        msg.step = self.step
        msg.period_steps = self.steps_per_clock
        msg.running = self.running
        msg.finished = self.finished
        msg.on_ground = self.model.on_ground
        msg.crashed = self.model.crashed
        msg.crash_reason = self.model.crash_reason
        msg.impact_speed = float(self.model.impact_speed)
        msg.command_timeouts = self.command_timeouts
        msg.rejected_events = self.rejected_events
        msg.rejected_commands = self.rejected_commands
        msg.stale_commands = self.stale_commands
        msg.rotor_loss_of_effectiveness = [float(v) for v in self.model.rotor_loss_of_effectiveness]
        msg.added_mass = float(self.model.payload[0])
        msg.wind.x, msg.wind.y, msg.wind.z = (float(v) for v in self.model.wind)
        return msg

    # -- inputs ------------------------------------------------------------------------

    def on_command(self, msg):
        command = list(msg.command)
        if not all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in command):
            self.rejected_commands += 1
            self.get_logger().error(f'rejected motors/command {command}: every value must be '
                                    f'finite and in [0, 1]; holding the last command',
                                    throttle_duration_sec=1.0)
            self.status_pub.publish(self.status(self.stamp_ns))
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not self.lockstep:
            self.command, self.command_stamp = command, stamp
            return
        if not self.running:
            return
        if stamp != self.stamp_ns:
            return  # a duplicate or a late answer to an earlier step
        self.command = command
        self.advance()

    def on_event(self, msg):
        if msg.kind == SimEvent.START:
            self.start()
            return
        try:
            description = self.events.apply_message(self.stamp_ns / 1e9, msg)
        except EventError as error:
            self.rejected_events += 1
            self.get_logger().error(f'rejected sim/event: {error}')
            self.status_pub.publish(self.status(self.stamp_ns))
            return
        self.get_logger().info(f't = {self.stamp_ns / 1e9:.3f} s: {description}')

    def on_idle(self):
        """Wall-clock duties: the lockstep timeout, or stepping in real-time mode."""
        if not self.running:
            return
        now = time.monotonic()
        if self.lockstep:
            if now - self.waiting_since > self.command_timeout:
                self.command_timeouts += 1
                self.get_logger().error(
                    f'no motors/command stamped t = {self.stamp_ns / 1e9:.3f} s within '
                    f'{self.command_timeout:g} s: holding the last command '
                    f'({self.command_timeouts} timeouts so far)')
                self.advance()
            return
        due = int((now - self.wall_start) * self.control_rate)
        while self.running and self.step < due:
            self.advance()


def camera_info_message(camera):
    """sensor_msgs/CameraInfo of a :class:`CameraModel` (the header is set per frame)."""
    info = camera.camera_info()
    msg = CameraInfo(width=info['width'], height=info['height'],
                     distortion_model=info['distortion_model'])
    msg.d, msg.k, msg.r, msg.p = (list(map(float, info[key])) for key in 'dkrp')
    return msg


main = main_for(Plant)

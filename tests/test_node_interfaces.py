"""Nodes as users meet them: installed executables, remapping, bad parameters, bad inputs."""
import math

import pytest
from nav_msgs.msg import Odometry

from conftest import spin_until
from qt_common import qos
from qt_msgs.msg import (ControlEffort, MotorCommand, SimEvent, SimStatus, SupervisorState,
                         TrajectorySetpoint)


def odometry(stamp_ns, z=1.0, orientation=(0.0, 0.0, 0.0, 1.0)):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.pose.pose.position.z = z
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = orientation
    return msg


def setpoint(stamp_ns, z=1.0):
    msg = TrajectorySetpoint()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.position.z = z
    return msg


def test_controller_under_a_namespace_with_remapped_odom(ros_node, start_node):
    """Given the controller started as a user would on a real vehicle (namespace /uav1, odom
    from /mocap/odom), when odom and a reference arrive there, then it answers on
    /uav1/control/nominal with the same stamp."""
    node, executor = ros_node
    answers = []
    node.create_subscription(ControlEffort, '/uav1/control/nominal', answers.append, qos.LOCKSTEP)
    odom_pub = node.create_publisher(Odometry, '/mocap/odom', qos.LOCKSTEP)
    ref_pub = node.create_publisher(TrajectorySetpoint, '/uav1/reference', qos.LIVELY)
    start_node('qt_control', 'controller', '-r', '__ns:=/uav1', '-r', 'odom:=/mocap/odom')
    assert spin_until(executor, lambda: odom_pub.get_subscription_count() and
                      ref_pub.get_subscription_count()), 'controller never subscribed'
    odom_pub.publish(odometry(2_000_000, z=0.9))
    ref_pub.publish(setpoint(2_000_000))
    assert spin_until(executor, lambda: answers), 'no answer on /uav1/control/nominal'
    assert answers[0].header.stamp.nanosec == 2_000_000 and answers[0].valid
    assert answers[0].thrust > 0.42 * 9.8  # below the set-point: more than hover thrust
    assert spin_until(executor, lambda: ('controller', '/uav1') in
                      node.get_node_names_and_namespaces(), 5.0)  # names are discovered late


def test_a_stopped_node_exits_and_leaves_the_graph_at_once(ros_node, start_node):
    """Given a controller in the graph, when it gets SIGINT, then it exits 0 saying it
    delivered everything and destroyed its node, and its name leaves the graph at once (not
    when its participant's lease runs out)."""
    import signal

    from qt_common.node_main import DELIVERED
    node, executor = ros_node

    def listed():
        return ('controller', '/') in node.get_node_names_and_namespaces()
    process = start_node('qt_control', 'controller')
    assert spin_until(executor, listed), 'controller never listed'
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=10)
    assert process.returncode == 0 and 'node destroyed' in output, output[-2000:]
    assert DELIVERED in output
    assert spin_until(executor, lambda: not listed(), 5.0), 'the stopped controller is still listed'


def test_controller_holds_a_finite_output_on_nan_odometry(ros_node, start_node):
    """Given odom with NaN position, the controller publishes a finite effort marked not valid."""
    node, executor = ros_node
    answers = []
    node.create_subscription(ControlEffort, 'control/nominal', answers.append, qos.LOCKSTEP)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.LOCKSTEP)
    ref_pub = node.create_publisher(TrajectorySetpoint, 'reference', qos.LIVELY)
    start_node('qt_control', 'controller')
    assert spin_until(executor, lambda: odom_pub.get_subscription_count() and
                      ref_pub.get_subscription_count())
    for k, z in enumerate((0.9, math.nan)):
        odom_pub.publish(odometry(k * 2_000_000, z=z))
        ref_pub.publish(setpoint(k * 2_000_000))
    assert spin_until(executor, lambda: len(answers) == 2)
    good, bad = answers
    assert good.valid and not bad.valid and 'non-finite' in bad.status
    assert all(math.isfinite(v) for v in (bad.thrust, bad.torque.x, bad.torque.y, bad.torque.z))
    assert bad.thrust == good.thrust  # the last valid effort is held


@pytest.mark.parametrize('z', [1.0, 0.0])
def test_controller_without_a_reference_yet_holds_in_the_air_and_idles_on_the_ground(
        ros_node, start_node, z):
    """Given a real-time controller (lockstep off) whose reference has not come yet (a fresh
    clone's suite saw a real-time run fall from 1 m this way: 1.4 s of zero thrust), when odom
    at 1 m arrives, then it answers a valid hover effort holding that position; resting on the
    ground (z = 0), it answers zero thrust, marked not valid."""
    node, executor = ros_node
    answers = []
    node.create_subscription(ControlEffort, 'control/nominal', answers.append, qos.LOCKSTEP)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.LOCKSTEP)
    start_node('qt_control', 'controller', '-p', 'lockstep:=false')
    assert spin_until(executor, lambda: odom_pub.get_subscription_count())
    odom_pub.publish(odometry(2_000_000, z=z))
    assert spin_until(executor, lambda: answers), 'no answer without a reference'
    if z > 0:
        assert answers[0].valid and answers[0].thrust == pytest.approx(0.42 * 9.80665, rel=1e-6)
    else:
        assert not answers[0].valid and answers[0].thrust == 0.0
        assert answers[0].status == 'no reference received yet'


def supervisor_state(stamp_ns, z, motors_off=False):
    msg = SupervisorState(mode=SupervisorState.MODE_EMERGENCY, override=True, yaw_rate_mode=True,
                          yaw_rate=10.0, motors_off=motors_off)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.position.z = z
    return msg


@pytest.mark.parametrize('override, check', [
    (dict(z=1.0), lambda m: m.valid and m.thrust < 0.42 * 9.8 and m.torque.z > 0
     and m.law == 'thrust_direction'),
    (dict(z=1.0, motors_off=True), lambda m: m.valid and m.thrust == 0.0),
    (dict(z=math.nan), lambda m: not m.valid and 'supervisor' in m.status
     and math.isfinite(m.thrust)),
])
def test_controller_obeys_the_supervisor_override_of_the_step_before(
        ros_node, start_node, override, check):
    """Given use_supervisor, the vehicle hovering at its nominal set-point (2 m) and at step 1
    the supervisor/state of step 0 with an emergency override: the controller flies the
    override (set-point 1 m below: less than hover thrust; psi_dot_d = 10 rad/s: a positive yaw
    torque) with the spinning vehicle's law (yaw-rate mode: thrust_direction), stops the motors
    when told (LANDED), and holds a finite output on a non-finite override."""
    node, executor = ros_node
    answers = []
    node.create_subscription(ControlEffort, 'control/nominal', answers.append, qos.LOCKSTEP)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.LOCKSTEP)
    ref_pub = node.create_publisher(TrajectorySetpoint, 'reference', qos.LIVELY)
    sup_pub = node.create_publisher(SupervisorState, 'supervisor/state', qos.LIVELY)
    start_node('qt_control', 'controller', '-p', 'use_supervisor:=true')
    assert spin_until(executor, lambda: odom_pub.get_subscription_count() and
                      ref_pub.get_subscription_count() and sup_pub.get_subscription_count())
    odom_pub.publish(odometry(0, z=2.0))
    ref_pub.publish(setpoint(0, z=2.0))
    assert spin_until(executor, lambda: answers)
    assert answers[0].valid and answers[0].thrust == pytest.approx(0.42 * 9.80665)
    sup_pub.publish(supervisor_state(0, **override))
    odom_pub.publish(odometry(2_000_000, z=2.0))
    ref_pub.publish(setpoint(2_000_000, z=2.0))
    assert spin_until(executor, lambda: len(answers) == 2)
    assert check(answers[1]), answers[1]


def test_plant_rejects_a_nan_motor_command_and_counts_it(ros_node, start_node):
    """Given the plant at step 0, a NaN motor command is refused (counted on sim/status) and
    does not advance the simulation; a valid one does."""
    node, executor = ros_node
    statuses, odoms = [], []
    node.create_subscription(SimStatus, 'sim/status', statuses.append, qos.LATCHED)
    node.create_subscription(Odometry, 'odom', odoms.append, qos.LOCKSTEP)
    command_pub = node.create_publisher(MotorCommand, 'motors/command', qos.LOCKSTEP)
    start_node('qt_sim', 'plant', '-p', 'command_timeout:=60.0')
    assert spin_until(executor, lambda: odoms and command_pub.get_subscription_count())
    bad = MotorCommand(command=[math.nan, 0.5, 0.5, 0.5])
    command_pub.publish(bad)
    assert spin_until(executor, lambda: statuses and statuses[-1].rejected_commands == 1, 5.0)
    assert len(odoms) == 1
    command_pub.publish(MotorCommand(command=[0.5] * 4))
    assert spin_until(executor, lambda: len(odoms) == 2)


@pytest.mark.parametrize('event', [
    SimEvent(kind=SimEvent.ROTOR_LOSS, rotor=7, value=0.4),
    SimEvent(kind=SimEvent.ROTOR_LOSS, rotor=1, value=1.5),
    SimEvent(kind=SimEvent.ROTOR_LOSS, rotor=1, value=math.nan),
])
def test_plant_rejects_an_invalid_event_and_counts_it(ros_node, start_node, event):
    """Given an event with a bad rotor index, a fraction outside [0, 1] or NaN, the plant
    refuses it, counts it on sim/status and leaves every rotor healthy."""
    node, executor = ros_node
    statuses = []
    node.create_subscription(SimStatus, 'sim/status', statuses.append, qos.LATCHED)
    event_pub = node.create_publisher(SimEvent, 'sim/events', qos.LATCHED)
    start_node('qt_sim', 'plant', '-p', 'command_timeout:=60.0')
    assert spin_until(executor, lambda: statuses and event_pub.get_subscription_count())
    event_pub.publish(event)
    assert spin_until(executor, lambda: statuses[-1].rejected_events == 1, 5.0)
    assert list(statuses[-1].rotor_loss_of_effectiveness) == [0.0] * 4


@pytest.mark.parametrize('package, executable, parameter, value, accepted', [
    ('qt_sim', 'plant', 'control_rate', '.nan', '[10.0, 2000.0] Hz'),
    ('qt_sim', 'plant', 'physics_rate', '-5.0', '[10.0, 20000.0] Hz'),
    ('qt_control', 'controller', 'law', 'pid', "'linear_feedback'"),
    ('qt_control', 'allocator', 'descent_fraction', '1.5', '[0.0, 1.0]'),
    ('qt_planner', 'reference', 'period_steps', '0', '[1, 10000] steps'),
    ('qt_control', 'allocator', 'moed', 'clip', "unknown parameter 'moed' (did you mean 'mode'?)"),
    ('qt_observer', 'observer', 'vehicle', 'ardrone3', 'known vehicles: ardrone2'),
])
def test_bad_parameter_exits_at_once_naming_it_and_its_range(start_node, package, executable,
                                                            parameter, value, accepted):
    process = start_node(package, executable, '-p', f'{parameter}:={value}')
    output, _ = process.communicate(timeout=20)
    assert process.returncode == 2
    assert f"'{parameter}'" in output and accepted in output, output


def test_run_time_parameter_changes_are_checked(ros_node, start_node):
    """Given a running allocator, a change to an out-of-range value is refused with the range,
    and a valid one too, saying that the allocator reads it at start only (none of its
    parameters is read at run time: accepted, the change would be without effect); the
    parameter services work under the lean loop."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    node, executor = ros_node
    start_node('qt_control', 'allocator')
    client = node.create_client(SetParameters, '/allocator/set_parameters')
    assert client.wait_for_service(timeout_sec=20.0)

    def set_value(value):
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter('descent_fraction', value=value).to_parameter_msg()]))
        assert spin_until(executor, future.done)
        return future.result().results[0]

    refused = set_value(1.5)
    assert not refused.successful and '[0.0, 1.0]' in refused.reason
    start_only = set_value(0.5)
    assert not start_only.successful and 'read at start only' in start_only.reason
    assert 'changed at run time: none' in start_only.reason


def effort(stamp_ns, thrust):
    msg = ControlEffort(thrust=thrust, valid=True)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


@pytest.mark.parametrize('mode', ['clip', 'thesis_qp', 'wrench_qp', 'inverse'])
def test_allocator_never_sends_nan_or_out_of_range(ros_node, start_node, mode):
    """Given a good effort, then a NaN one, then an impossible one (10x hover thrust), the
    allocator answers each with finite commands in [0, 1]: the NaN one by holding the last
    good command (flagged as a safe fallback)."""
    node, executor = ros_node
    commands = []
    node.create_subscription(MotorCommand, 'motors/command', commands.append, qos.LOCKSTEP)
    effort_pub = node.create_publisher(ControlEffort, 'control/nominal', qos.LIVELY)
    start_node('qt_control', 'allocator', '-p', f'mode:={mode}')
    assert spin_until(executor, lambda: effort_pub.get_subscription_count())
    hover = 0.42 * 9.80665
    for k, thrust in enumerate((hover, math.nan, 10 * hover)):
        effort_pub.publish(effort(k * 2_000_000, thrust))
    assert spin_until(executor, lambda: len(commands) == 3)
    for msg in commands:
        assert all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in msg.command)
    good, bad, impossible = commands
    assert not good.safe_fallback and bad.safe_fallback and list(bad.command) == list(good.command)
    assert all(impossible.saturated)

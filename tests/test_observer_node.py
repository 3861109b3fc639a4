"""The ``observer`` node as the graph meets it: the installed executable fed odom, motor commands
and the nominal effort of the step before by a probe node (own rclpy Context)."""
import math

import pytest
from nav_msgs.msg import Odometry

from conftest import spin_until
from qt_common import qos
from qt_common.vehicle import effectiveness_matrix, load_vehicle
from qt_msgs.msg import (ControlEffort, DisturbanceEstimate, MotorCommand, RotorFaultEstimate,
                         SupervisorState, TrajectorySetpoint)
from qt_observer.ude import UdeObserver, applied_axis_inputs, table_5_1

VEHICLE = load_vehicle('ardrone2')
STEP_NS = 2_000_000  # 500 Hz
DECEL = 1.0  # [m/s^2] the hover's constant downward acceleration: a thrust deficit m * DECEL


def stamp(msg, k):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * STEP_NS, 1_000_000_000)
    return msg


def vz(k):
    return -DECEL * k * STEP_NS * 1e-9


def odometry(k, z=1.0, vertical=None):
    msg = stamp(Odometry(), k)
    msg.pose.pose.position.z = z
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.z = vz(k) if vertical is None else vertical
    return msg


def hover_command(k):
    return stamp(MotorCommand(command=[VEHICLE.hover_command] * 4), k)


def nominal(k):
    msg = stamp(ControlEffort(), k)
    msg.thrust = VEHICLE.mass * 9.80665
    msg.desired_attitude.w = 1.0
    msg.valid = True
    return msg


class Probe:
    """Publishers of the observer's inputs and the answers it gave, by topic."""

    def __init__(self, node, executor):
        self.node, self.executor = node, executor
        self.answers = {name: [] for name in ('comp', 'dist', 'faults', 'state')}
        for name, kind, topic in (('comp', ControlEffort, 'control/compensation'),
                                  ('dist', DisturbanceEstimate, 'observer/disturbance'),
                                  ('faults', RotorFaultEstimate, 'observer/rotor_faults'),
                                  ('state', SupervisorState, 'supervisor/state')):
            node.create_subscription(kind, topic, self.answers[name].append, qos.LOCKSTEP)
        self.odom = node.create_publisher(Odometry, 'odom', qos.LOCKSTEP)
        self.command = node.create_publisher(MotorCommand, 'motors/command', qos.LOCKSTEP)
        self.nominal = node.create_publisher(ControlEffort, 'control/nominal', qos.LIVELY)
        self.reference = node.create_publisher(TrajectorySetpoint, 'reference', qos.LOCKSTEP)

    def connected(self):
        return spin_until(self.executor, lambda: all(
            p.get_subscription_count()
            for p in (self.odom, self.command, self.nominal, self.reference)))

    def steps(self, ks, odom=odometry):
        for k in ks:
            self.odom.publish(odom(k))
            self.command.publish(hover_command(k))
            self.nominal.publish(nominal(k))
            setpoint = stamp(TrajectorySetpoint(), k)
            setpoint.position.z = 1.0
            self.reference.publish(setpoint)
        total = ks[-1] + 1
        assert spin_until(self.executor, lambda: all(
            len(a) >= total for a in self.answers.values())), \
            {name: len(a) for name, a in self.answers.items()}


def expected_u_zeta_z(steps):
    """u_zeta on z computed by the core with the same inputs (hover command, v = -DECEL t)."""
    ude = UdeObserver(table_5_1(VEHICLE), STEP_NS * 1e-9)
    wrench = effectiveness_matrix(VEHICLE) @ ([VEHICLE.hover_command * VEHICLE.max_rotor_thrust] * 4)
    applied = applied_axis_inputs([float(w) for w in wrench], 0.0, 0.0, 0.0, VEHICLE.mass)
    out = [ude.update((0.0, 0.0, vz(0), 0.0, 0.0, 0.0), (0.0,) * 6).u_zeta[2]]
    for k in range(1, steps):
        out.append(ude.update((0.0, 0.0, vz(k), 0.0, 0.0, 0.0), applied).u_zeta[2])
    return out


def stamps(messages):
    return [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in messages]


def test_thrust_deficit_gives_one_positive_compensation_per_odom_stamp(ros_node, start_node):
    """Given a hover at 1 m commanded at the hover thrust that sinks at a constant 1 m/s^2 (a
    thrust deficit of m * 1 N), when 40 steps are fed, then one compensation per odom stamp
    comes back with that stamp, its thrust is positive, grows and equals the core's u_zeta_z,
    the disturbance reads a downward acceleration and the supervisor stays SAFE with the
    compensation allowed and all rotors at effectiveness 1."""
    probe = Probe(*ros_node)
    start_node('qt_observer', 'observer')
    assert probe.connected(), 'observer never subscribed'
    n = 40
    probe.steps(list(range(n)))
    comp = probe.answers['comp']
    assert len(comp) == n and stamps(comp) == [k * STEP_NS for k in range(n)]
    assert all(c.valid and not c.status for c in comp)
    thrust = [c.thrust for c in comp]
    assert thrust[0] == 0.0 and all(t > 0 for t in thrust[1:])
    assert all(b > a for a, b in zip(thrust[1:], thrust[2:]))
    assert thrust == pytest.approx(expected_u_zeta_z(n), abs=1e-9)
    # Nothing but z is disturbed: no torque is asked for.
    assert max(abs(v) for c in comp for v in (c.torque.x, c.torque.y, c.torque.z)) < 1e-9
    dist = probe.answers['dist'][-1]
    assert dist.position_axes.z < 0 and dist.enabled
    assert dist.position_axes.z == pytest.approx(-thrust[-1] / VEHICLE.mass)
    state = probe.answers['state']
    assert stamps(state) == stamps(comp)
    assert all(s.mode == SupervisorState.MODE_SAFE and s.compensation_enabled for s in state)
    assert list(state[-1].rotor_effectiveness) == [1.0] * 4
    faults = probe.answers['faults'][-1]
    assert faults.faulty_rotor == 0 and faults.mode == SupervisorState.MODE_SAFE


def test_disabling_at_run_time_zeroes_the_compensation_but_keeps_estimating(ros_node,
                                                                          start_node):
    """Given the observer compensating the deficit, when ``enabled`` is set false through the
    SetParameters service, then the following compensations are zero while
    observer/disturbance keeps growing (open-loop estimation) and supervisor/state says the
    compensation is off; set true again, the compensation comes back where the estimate is."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    node, executor = ros_node
    probe = Probe(node, executor)
    start_node('qt_observer', 'observer')
    assert probe.connected()
    client = node.create_client(SetParameters, '/observer/set_parameters')
    assert client.wait_for_service(timeout_sec=20.0)

    def set_enabled(value):
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter('enabled', value=value).to_parameter_msg()]))
        assert spin_until(executor, future.done)
        assert future.result().results[0].successful

    probe.steps(list(range(10)))
    comp, dist, state = probe.answers['comp'], probe.answers['dist'], probe.answers['state']
    assert comp[-1].thrust > 0 and state[-1].compensation_enabled
    set_enabled(False)
    probe.steps(list(range(10, 20)))
    off = comp[10:20]
    assert all(c.thrust == 0.0 and (c.torque.x, c.torque.y, c.torque.z) == (0.0, 0.0, 0.0)
               for c in off)
    assert all(c.valid for c in off)
    z = [d.position_axes.z for d in dist[9:20]]
    assert all(b < a < 0 for a, b in zip(z, z[1:]))  # still estimating, still growing
    assert not any(d.enabled for d in dist[10:20])
    assert not any(s.compensation_enabled for s in state[10:20])
    assert all(s.mode == SupervisorState.MODE_SAFE for s in state)
    set_enabled(True)
    probe.steps(list(range(20, 25)))
    expected = expected_u_zeta_z(25)
    assert [c.thrust for c in comp[20:25]] == pytest.approx(expected[20:25], abs=1e-9)
    assert state[-1].compensation_enabled


def test_nan_odometry_gives_a_finite_zero_compensation_with_a_status(ros_node, start_node):
    """Given the observer running, when one odom has a NaN velocity, then that step's
    compensation is zero, finite, not valid and says why; the step is skipped (no filter
    moves) and the next good step carries on with finite outputs."""
    probe = Probe(*ros_node)
    start_node('qt_observer', 'observer')
    assert probe.connected()

    def odom(k):
        return odometry(k, vertical=math.nan) if k == 5 else odometry(k)
    probe.steps(list(range(10)), odom=odom)
    comp, dist = probe.answers['comp'], probe.answers['dist']
    bad = comp[5]
    assert not bad.valid and 'non-finite' in bad.status
    assert (bad.thrust, bad.torque.x, bad.torque.y, bad.torque.z) == (0.0, 0.0, 0.0, 0.0)
    assert all(c.valid for i, c in enumerate(comp) if i != 5)
    for message in comp:
        assert all(math.isfinite(v) for v in (message.thrust, message.torque.x,
                                              message.torque.y, message.torque.z))
    assert all(math.isfinite(d.position_axes.z) for d in dist)
    assert dist[5].position_axes.z == dist[4].position_axes.z  # the skipped step held it
    assert comp[9].thrust > comp[4].thrust > 0

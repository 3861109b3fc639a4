"""Random messages on every input topic of the chain's nodes (hypothesis: any field value, NaN,
+-inf, huge, negative, wrong, out-of-order and duplicate stamps; images of any size and
encoding, empty ones): no node dies, and what it publishes stays finite (the allocator's motor
commands within [0, 1])."""
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import spin_until
from message_strategies import message_strategy
from qt_common import qos
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image
from qt_msgs.msg import (ControlEffort, MotorCommand, SimEvent, SimStatus, SupervisorState,
                         TargetTrack, TrajectorySetpoint)

EXAMPLES = 60  # per node, each a message on every input topic

# node: (package, executable, ros arguments, {input topic: type}, {output topic: type})
NODES = {
    'controller': ('qt_control', 'controller', ['-p', 'lockstep:=false', '-p',
                                                'use_supervisor:=true'],
                   {'odom': Odometry, 'reference': TrajectorySetpoint,
                    'supervisor/state': SupervisorState},
                   {'control/nominal': ControlEffort}),
    'allocator': ('qt_control', 'allocator', ['-p', 'lockstep:=false', '-p',
                                              'use_observer:=true'],
                  {'control/nominal': ControlEffort, 'odom': Odometry,
                   'control/compensation': ControlEffort, 'supervisor/state': SupervisorState},
                  {'motors/command': MotorCommand}),
    'observer': ('qt_observer', 'observer', ['-p', 'lockstep:=false'],
                 {'odom': Odometry, 'motors/command': MotorCommand,
                  'control/nominal': ControlEffort, 'reference': TrajectorySetpoint},
                 {'control/compensation': ControlEffort, 'supervisor/state': SupervisorState}),
    'reference': ('qt_planner', 'reference', [], {'sim/status': SimStatus},
                  {'reference': TrajectorySetpoint}),
    'replanner': ('qt_planner', 'replanner', ['-p', 'lockstep:=false', '-p',
                                              'follow_target:=true'],
                  {'odom': Odometry, 'goal': PoseStamped, 'target/odom': Odometry},
                  {'reference': TrajectorySetpoint}),
    'tracker': ('qt_vision', 'tracker', ['-p', 'lockstep:=false'],
                {'camera/image_raw': Image, 'camera/camera_info': CameraInfo},
                {'target/track': TargetTrack}),
    'teleop': ('qt_planner', 'teleop', [], {'operator/pose': PoseStamped, 'odom': Odometry},
               {'reference': TrajectorySetpoint, 'operator/phantom': PoseStamped}),
    'operator': ('qt_planner', 'operator', [], {'odom': Odometry},
                 {'operator/pose': PoseStamped}),
    'plant': ('qt_sim', 'plant', ['-p', 'command_timeout:=600.0'],
              {'motors/command': MotorCommand, 'sim/events': SimEvent},
              {'odom': Odometry, 'sim/status': SimStatus}),
}


def finite_numbers(msg):
    """Every float of a message (nested), for the outputs' check."""
    if isinstance(msg, float):
        yield msg
    elif hasattr(msg, 'get_fields_and_field_types'):
        for name in msg.get_fields_and_field_types():
            yield from finite_numbers(getattr(msg, name))
    elif isinstance(msg, (list, tuple)) or type(msg).__name__ == 'ndarray':
        for item in msg:
            yield from finite_numbers(float(item) if hasattr(item, 'dtype') else item)


@pytest.mark.parametrize('name', sorted(NODES))
def test_random_inputs_never_kill_a_node_nor_make_it_publish_garbage(ros_node, start_node,
                                                                     name):
    """Given the node running (real time: it answers each trigger with the latest inputs),
    when random messages come on every input topic, then it is alive at the end, answered,
    and every number it published is finite (motor commands within [0, 1])."""
    package, executable, arguments, inputs, outputs = NODES[name]
    node, executor = ros_node
    published = {topic: [] for topic in outputs}
    for topic, msg_class in outputs.items():
        profile = qos.LATCHED if msg_class is SimStatus else qos.LOCKSTEP
        node.create_subscription(msg_class, topic, published[topic].append, profile)
    publishers = {topic: node.create_publisher(
        msg_class, topic, qos.LATCHED if msg_class in (SimEvent, SimStatus) else qos.LIVELY)
        for topic, msg_class in inputs.items()}
    process = start_node(package, executable, *arguments)
    assert spin_until(executor, lambda: all(p.get_subscription_count()
                                            for p in publishers.values())), process.poll()
    strategies = st.tuples(*(message_strategy(c) for c in inputs.values()))

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(strategies)
    def feed(messages):
        for publisher, msg in zip(publishers.values(), messages):
            publisher.publish(msg)
        executor.spin_once(timeout_sec=0.002)
    feed()
    time.sleep(1.0)
    spin_until(executor, lambda: False, 1.0)
    assert process.poll() is None, process.communicate()[0][-3000:]
    for topic, messages in published.items():
        # the replanner publishes nothing until it has a valid plan, which random states need
        # not give; teleop nothing for a pose or odom without a unit quaternion (nearly all)
        assert messages or name in ('replanner', 'teleop'), \
            f'{name} published nothing on {topic}'
        for msg in messages:
            assert all(math.isfinite(v) for v in finite_numbers(msg)), (topic, msg)
    for command in published.get('motors/command', []):
        assert all(0.0 <= c <= 1.0 for c in command.command), command

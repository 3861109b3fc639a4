"""The CDR codecs of qt_common.wire against Fast DDS's own serialization of typed messages.

Random messages of every type the nodes send through the codecs (hypothesis: any float
including NaN, +-inf and huge ones, integers over their whole range, any Unicode text, long
frame ids) are published typed and taken raw in this process; the codec's bytes must equal
those bytes padded to a multiple of 4 with zeros, which is what a subscriber in another
process receives (RTPS pads every payload so). A fresh publisher's payloads are zeroed, so
the padding inside a message is zero on both sides.
"""
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings

from message_strategies import message_strategy
from qt_common import qos
from qt_common.wire import Codec, WireError, codec_for, light_class, message_path

from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from qt_msgs.msg import (ControlEffort, DisturbanceEstimate, MotorCommand, RotorFaultEstimate,
                         SimStatus, SupervisorState, TargetTrack, TrajectorySetpoint)

CODEC_TYPES = (Odometry, Imu, Clock, TrajectorySetpoint, ControlEffort, MotorCommand,
               DisturbanceEstimate, RotorFaultEstimate, SupervisorState, SimStatus, TargetTrack)
EXAMPLES = 40  # per type; a publisher's payloads stay fresh (zeroed) below its depth of 1000

def padded(data):
    return data + bytes(-len(data) % 4)


@pytest.fixture(scope='module')
def loopback():
    """publish_and_take(msg) -> the bytes a raw subscriber of this process takes."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('wire_probe', context=context)
    ends = {}

    def publish_and_take(msg):
        msg_class = type(msg)
        if msg_class not in ends:
            topic = f'wire_{msg_class.__name__}'
            ends[msg_class] = (node.create_publisher(msg_class, topic, qos.LOCKSTEP),
                               node.create_subscription(msg_class, topic, lambda _: None,
                                                        qos.LOCKSTEP, raw=True))
            deadline = time.monotonic() + 10
            while not ends[msg_class][0].get_subscription_count():
                assert time.monotonic() < deadline, 'no match'
                time.sleep(0.01)
        publisher, subscription = ends[msg_class]
        publisher.publish(msg)
        deadline = time.monotonic() + 5
        while True:
            taken = subscription.handle.take_message(msg_class, True)
            if taken is not None:
                return taken[0]
            assert time.monotonic() < deadline, 'the message did not come back'
            time.sleep(0.0005)
    yield publish_and_take
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def same_value(a, b):
    """Field-wise equality of a light and a typed message (NaN equal to NaN)."""
    if isinstance(a, float) or isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if hasattr(b, 'get_fields_and_field_types'):
        return all(same_value(getattr(a, n), getattr(b, n)) for n in b.get_fields_and_field_types())
    if isinstance(a, tuple):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.parametrize('msg_class', CODEC_TYPES, ids=lambda c: c.__name__)
def test_codec_bytes_equal_fast_dds_bytes(loopback, msg_class):
    """Given random typed messages of every codec type, when each is published typed and
    taken raw, then the codec encodes it to exactly those bytes (zero-padded to 4), decodes
    them to a light message with the same values, and encodes that light message again to
    the same bytes."""
    codec = codec_for(msg_class)

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(message_strategy(msg_class))
    def check(msg):
        wire_bytes = padded(loopback(msg))
        assert codec.encode(msg) == wire_bytes
        light = codec.decode(wire_bytes)
        assert type(light) is light_class(msg_class)
        assert same_value(light, msg)
        assert codec.encode(light) == wire_bytes
    check()


def test_light_messages_have_the_typed_defaults_and_fields():
    """Given the light class of each codec type, a new light message has the typed one's
    fields with its defaults (Quaternion w = 1), nested messages are fresh objects, and it
    encodes to the bytes of a default typed message."""
    for msg_class in CODEC_TYPES:
        light, typed = codec_for(msg_class).new(), msg_class()
        assert same_value(light, typed), msg_class
        assert codec_for(msg_class).encode(light) == codec_for(msg_class).encode(typed)
    a, b = codec_for(Odometry).new(), codec_for(Odometry).new()
    assert a.pose.pose.orientation.w == 1.0 and a.pose is not b.pose
    a.pose.pose.position.x = 2.0
    assert b.pose.pose.position.x == 0.0 and a != b


def test_codecs_refuse_what_they_do_not_handle(monkeypatch):
    """A message with a sequence of messages (nav_msgs/Path) has no codec: a WireError names
    the field; an unknown QT_MESSAGE_PATH is refused with the accepted values."""
    with pytest.raises(WireError, match='Path.poses'):
        Codec(Path)
    monkeypatch.setenv('QT_MESSAGE_PATH', 'fast')
    with pytest.raises(WireError, match='codec, typed'):
        message_path()

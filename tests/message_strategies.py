"""Hypothesis strategies for typed ROS messages of any type: every field drawn at random (any
float including NaN, +-inf and huge ones, integers over their whole range, any text rclpy
takes, long strings), shared by the codec and the node fuzz tests."""
import math

from hypothesis import strategies as st
from rosidl_parser import definition

_INTEGERS = {'int8': 8, 'int16': 16, 'int32': 32, 'int64': 64}
_FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1e308, -1e308, 5e-324, math.nan, math.inf, -math.inf])
# any text rclpy takes: no NUL (C strings end there), no lone surrogate (not UTF-8)
_TEXT = st.text(st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)),
                max_size=40) | st.sampled_from(
    ['', 'map', 'base_link', 'x' * 300])


def _value_strategy(rosidl_type):
    """A strategy for one field's value."""
    if isinstance(rosidl_type, definition.NamespacedType):
        module = __import__('.'.join(rosidl_type.namespaces), fromlist=[rosidl_type.name])
        return message_strategy(getattr(module, rosidl_type.name))
    if isinstance(rosidl_type, definition.AbstractString):
        return _TEXT
    if isinstance(rosidl_type, definition.Array):
        return st.lists(_value_strategy(rosidl_type.value_type), min_size=rosidl_type.size,
                        max_size=rosidl_type.size)
    if isinstance(rosidl_type, definition.AbstractSequence):
        return st.lists(_value_strategy(rosidl_type.value_type), max_size=5)
    name = rosidl_type.typename
    if name == 'boolean':
        return st.booleans()
    if name == 'double':
        return _FLOATS
    if name in _INTEGERS:
        bits = _INTEGERS[name]
        return st.integers(-2 ** (bits - 1), 2 ** (bits - 1) - 1)
    bits = int(name[4:])  # uint8 ... uint64
    return st.integers(0, 2 ** bits - 1)


def message_strategy(msg_class):
    """A strategy for typed messages of ``msg_class`` with every field drawn at random."""
    fields = list(zip(msg_class.get_fields_and_field_types(), msg_class.SLOT_TYPES))

    def build(values):
        msg = msg_class()
        for (name, _), value in zip(fields, values):
            setattr(msg, name, value)
        return msg
    return st.tuples(*(_value_strategy(t) for _, t in fields)).map(build)

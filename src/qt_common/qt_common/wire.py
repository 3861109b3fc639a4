"""CDR codecs for the topics a node publishes or takes every step, and the switch between them
and rclpy's typed messages.

rclpy's typed path converts every message between CDR, a C struct and Python objects: 70-140 µs
to take a nav_msgs/Odometry, 14-34 µs to publish one (../shared/PERF.md). A :class:`Codec`
packs and unpacks the CDR bytes itself with ``struct`` layouts compiled once per type, and
hands the node a *light message*: a plain Python object with the same field names, defaults
and nesting as the typed one (``msg.header.stamp.sec``, ``msg.pose.pose.position.x``), so node
code reads and fills either kind alike. Fixed arrays and sequences decode to tuples.

The encoding is the one Fast DDS gives a typed message on the wire, byte for byte (so bags,
replay fixtures and determinism do not change): little-endian CDR after the 4-byte
encapsulation header ``00 01 00 00``; every primitive aligned to its size (at most 8) relative
to the end of that header, padding bytes zero; a string is a uint32 length that counts its NUL,
the UTF-8 bytes and the NUL; a sequence a uint32 count and its elements; the whole payload
padded with zeros to a multiple of 4. Alignment after a string depends on its length, so each
run of fixed-size fields has one compiled layout per start offset modulo 8.

``QT_MESSAGE_PATH`` selects the path of every node of a process: ``codec`` (default) or
``typed`` (rclpy's own conversion, for comparison: both give the same bytes).
"""
import functools
import importlib
import os
import struct

from rosidl_parser import definition

MESSAGE_PATHS = ('codec', 'typed')
ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR, little endian
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: sec, nanosec
_ZEROS = bytes(8)
# rosidl basic type -> struct format character (size = alignment)
_PRIMITIVES = {
    'boolean': '?', 'int8': 'b', 'uint8': 'B', 'int16': 'h', 'uint16': 'H', 'int32': 'i',
    'uint32': 'I', 'int64': 'q', 'uint64': 'Q', 'float': 'f', 'double': 'd',
}


class WireError(ValueError):
    """A message type the codecs do not handle, or an unknown ``QT_MESSAGE_PATH``."""


def message_path():
    """``codec`` or ``typed``, from ``QT_MESSAGE_PATH`` (WireError for anything else)."""
    path = os.environ.get('QT_MESSAGE_PATH', 'codec') or 'codec'
    if path not in MESSAGE_PATHS:
        raise WireError(f'QT_MESSAGE_PATH={path!r}: expected one of {", ".join(MESSAGE_PATHS)}')
    return path


def header_stamp_ns(data):
    """The header stamp [ns] of the CDR bytes of a message whose first field is a
    std_msgs/Header, read without decoding the rest."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def _message_class(namespaced):
    """The rclpy class of a rosidl NamespacedType."""
    module = importlib.import_module('.'.join(namespaced.namespaces))
    return getattr(module, namespaced.name)


def _fields(msg_class):
    """[(name, rosidl type)] of a message class, in wire order."""
    return list(zip(msg_class.get_fields_and_field_types(), msg_class.SLOT_TYPES))


def _primitive(rosidl_type, where):
    if isinstance(rosidl_type, definition.BasicType) and rosidl_type.typename in _PRIMITIVES:
        return _PRIMITIVES[rosidl_type.typename]
    raise WireError(f'{where}: type {rosidl_type!r} is not handled by the codecs '
                    f'(primitives, strings, arrays and sequences of primitives, nested messages)')


# -- light messages -------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def light_class(msg_class):
    """The light message class of an rclpy message class (cached): same fields and defaults."""
    typed = msg_class()
    names, defaults, nested = [], {}, {}
    for name, rosidl_type in _fields(msg_class):
        names.append(name)
        if isinstance(rosidl_type, definition.NamespacedType):
            nested[name] = light_class(_message_class(rosidl_type))
        elif isinstance(rosidl_type, (definition.Array, definition.AbstractSequence)):
            defaults[name] = tuple(getattr(typed, name))
        else:
            defaults[name] = getattr(typed, name)
    arguments = ', '.join(f'{n}=None' if n in nested else f'{n}=_d_{n}' for n in names)
    body = ''.join(f'    self.{n} = {n} if {n} is not None else _n_{n}()\n' if n in nested
                   else f'    self.{n} = {n}\n' for n in names) or '    pass\n'
    namespace = {f'_d_{n}': v for n, v in defaults.items()}
    namespace.update({f'_n_{n}': c for n, c in nested.items()})
    exec(f'def __init__(self, {arguments}):\n{body}', namespace)  # noqa: S102 - generated
    return type(msg_class.__name__, (_Light,), {
        '__slots__': tuple(names), '__init__': namespace['__init__'],
        '__module__': __name__, 'typed_class': msg_class})


class _Light:
    """Base of the light message classes: repr and field-wise equality."""

    __slots__ = ()

    def __repr__(self):
        fields = ', '.join(f'{n}={getattr(self, n)!r}' for n in self.__slots__)
        return f'{type(self).__name__}({fields})'

    def __eq__(self, other):
        return type(other) is type(self) and all(
            getattr(self, n) == getattr(other, n) for n in self.__slots__)


# -- the layout --------------------------------------------------------------------------

def _flatten(msg_class, expression, where):
    """The wire items of a message: ('fixed', char, expression, count or None),
    ('string', expression) and ('sequence', char, expression), in wire order."""
    items = []
    for name, rosidl_type in _fields(msg_class):
        field = f'{expression}.{name}'
        here = f'{where}.{name}'
        if isinstance(rosidl_type, definition.NamespacedType):
            items += _flatten(_message_class(rosidl_type), field, here)
        elif isinstance(rosidl_type, definition.AbstractString):
            items.append(('string', field))
        elif isinstance(rosidl_type, definition.Array):
            items.append(('fixed', _primitive(rosidl_type.value_type, here), field,
                          rosidl_type.size))
        elif isinstance(rosidl_type, definition.AbstractSequence):
            items.append(('sequence', _primitive(rosidl_type.value_type, here), field))
        else:
            items.append(('fixed', _primitive(rosidl_type, here), field, None))
    return items


def _runs(items):
    """Consecutive fixed items grouped: [('run', [items]) | item]."""
    grouped = []
    for item in items:
        if item[0] == 'fixed':
            if grouped and grouped[-1][0] == 'run':
                grouped[-1][1].append(item)
            else:
                grouped.append(('run', [item]))
        else:
            grouped.append(item)
    return grouped


def _run_layouts(run):
    """Eight Structs for a run of fixed items, one per start offset modulo 8."""
    layouts = []
    for start in range(8):
        position, form = start, '<'
        for _, char, _, count in run:
            size = struct.calcsize(char)
            pad = -position % size
            form += 'x' * pad + (f'{count}{char}' if count is not None else char)
            position += pad + size * (count or 1)
        layouts.append(struct.Struct(form))
    return tuple(layouts)


@functools.lru_cache(maxsize=1024)
def _sequence_struct(count, char):
    return struct.Struct(f'<{count}{char}')


class Codec:
    """Encoder and decoder of one message type; build with :func:`codec_for`."""

    def __init__(self, msg_class):
        self.msg_class = msg_class
        self.light = light_class(msg_class)
        grouped = _runs(_flatten(msg_class, 'm', msg_class.__name__))
        self._namespace = {'_U32': _U32, '_ZEROS': _ZEROS, '_seq': _sequence_struct}
        self.encode = self._compile_encoder(grouped)
        self.decode = self._compile_decoder(grouped, msg_class)

    def new(self):
        """A light message with the type's defaults."""
        return self.light()

    def _compile_encoder(self, grouped):
        lines = ['def encode(m):', '    parts = [_ENCAPSULATION]', '    o = 0']
        self._namespace['_ENCAPSULATION'] = ENCAPSULATION
        for index, entry in enumerate(grouped):
            if entry[0] == 'run':
                self._namespace[f'_R{index}'] = _run_layouts(entry[1])
                values = ', '.join(f'*{e}' if count is not None else e
                                   for _, _, e, count in entry[1])
                lines += [f'    s = _R{index}[o & 7]', f'    parts.append(s.pack({values}))',
                          '    o += s.size']
            elif entry[0] == 'string':
                lines += [f'    b = {entry[1]}.encode()', '    p = -o & 3',
                          '    parts.append(_ZEROS[:p] + _U32.pack(len(b) + 1) + b + b"\\0")',
                          '    o += p + 5 + len(b)']
            else:  # sequence of primitives
                _, char, expression = entry
                size = struct.calcsize(char)
                lines += [f'    v = {expression}', '    p = -o & 3', '    n = len(v)',
                          '    parts.append(_ZEROS[:p] + _U32.pack(n))', '    o += p + 4',
                          '    if n:', f'        q = -o % {size}',
                          f'        parts.append(_ZEROS[:q] + _seq(n, "{char}").pack(*v))',
                          f'        o += q + n * {size}']
        lines += ['    parts.append(_ZEROS[:-o & 3])', '    return b"".join(parts)']
        exec('\n'.join(lines), self._namespace)  # noqa: S102 - generated
        return self._namespace['encode']

    def _compile_decoder(self, grouped, msg_class):
        lines = ['def decode(d):', '    o = 0']
        values = {}  # expression of a field -> its value expression in the decoder
        for index, entry in enumerate(grouped):
            if entry[0] == 'run':
                lines += [f'    s = _R{index}[o & 7]', f'    v{index} = s.unpack_from(d, 4 + o)',
                          '    o += s.size']
                position = 0
                for _, _, expression, count in entry[1]:
                    if count is None:
                        values[expression] = f'v{index}[{position}]'
                        position += 1
                    else:
                        values[expression] = f'v{index}[{position}:{position + count}]'
                        position += count
            elif entry[0] == 'string':
                lines += ['    o += -o & 3', '    n = _U32.unpack_from(d, 4 + o)[0]',
                          f'    t{index} = d[8 + o:7 + o + n].decode()', '    o += 4 + n']
                values[entry[1]] = f't{index}'
            else:
                _, char, expression = entry
                size = struct.calcsize(char)
                lines += ['    o += -o & 3', '    n = _U32.unpack_from(d, 4 + o)[0]',
                          '    o += 4', f'    o += -o % {size} if n else 0',
                          f'    t{index} = _seq(n, "{char}").unpack_from(d, 4 + o)',
                          f'    o += n * {size}']
                values[expression] = f't{index}'
        lines.append(f'    return {self._construct(msg_class, "m", values)}')
        exec('\n'.join(lines), self._namespace)  # noqa: S102 - generated
        return self._namespace['decode']

    def _construct(self, msg_class, expression, values):
        """The constructor call of the light message at ``expression`` from decoded values."""
        name = f'_L_{expression.replace(".", "_")}'
        self._namespace[name] = light_class(msg_class)
        arguments = []
        for field, rosidl_type in _fields(msg_class):
            inner = f'{expression}.{field}'
            if isinstance(rosidl_type, definition.NamespacedType):
                arguments.append(self._construct(_message_class(rosidl_type), inner, values))
            else:
                arguments.append(values[inner])
        return f'{name}({", ".join(arguments)})'


@functools.lru_cache(maxsize=None)
def codec_for(msg_class):
    """The :class:`Codec` of an rclpy message class (built once per process)."""
    return Codec(msg_class)


class Publisher:
    """A publisher of light messages (codec path) or typed ones (typed path).

    ``new()`` gives an empty message of the path's kind; ``publish`` takes either kind on the
    codec path. ``path`` defaults to :func:`message_path`. The rclpy publisher is
    ``rclpy_publisher`` (it is also in ``node.publishers``).
    """

    def __init__(self, node, msg_class, topic, qos, path=None, **kwargs):
        self.rclpy_publisher = node.create_publisher(msg_class, topic, qos, **kwargs)
        if (path or message_path()) == 'typed':
            self.new = msg_class
            self.publish = self.rclpy_publisher.publish
        else:
            codec = codec_for(msg_class)
            self.new = codec.new
            encode, publish = codec.encode, self.rclpy_publisher.publish
            self.publish = lambda msg: publish(encode(msg))


def create_subscription(node, msg_class, topic, callback, qos, path=None, **kwargs):
    """A subscription that hands ``callback`` a light message (codec path: taken raw and
    decoded) or a typed one (typed path); ``path`` defaults to :func:`message_path`."""
    if (path or message_path()) == 'typed':
        return node.create_subscription(msg_class, topic, callback, qos, **kwargs)
    decode = codec_for(msg_class).decode
    return node.create_subscription(msg_class, topic, lambda data: callback(decode(data)),
                                    qos, raw=True, **kwargs)

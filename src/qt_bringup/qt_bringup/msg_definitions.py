"""Message definitions and type hashes for bags, read from the ament index (no rclpy).

`message_definition` builds the ``ros2msg`` schema text exactly as rosbag2 Jazzy's
``LocalMessageDefinitionSource`` does: the root type's ``.msg`` file verbatim, then, depth
first, for each not yet seen dependency (each file's dependencies in sorted order) a newline,
a line of 80 ``=``, a line ``MSG: <name as written in the field>`` and that type's ``.msg``
text. Comments, constants, default values and bounds are kept because the files are copied
byte for byte.
"""

import functools
import importlib
import json
import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

DELIMITER = '=' * 80 + '\n'

# The same patterns rosbag2 uses: a field type at the start of a line, optionally followed by
# an array suffix, then whitespace; and a type name 'pkg/Type' or 'pkg/msg/Type'.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_NAME})/(?:({_NAME})/)?({_NAME})$')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'))


def _split(type_name):
    """Return (package, namespace, type) of 'pkg/Type' or 'pkg/msg/Type'."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(f'message type name not understood: {type_name!r}')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


def message_class(type_name):
    """The Python message class of 'pkg/msg/Type' (or 'pkg/Type'); ImportError or
    AttributeError when it is not installed, ValueError for a malformed name."""
    package, namespace, name = _split(type_name)
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def _interface_file(type_name, suffix):
    """Path of the type's interface file with that suffix, or a ValueError naming the type."""
    package, namespace, name = _split(type_name)
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError):
        raise ValueError(
            f'no definition of message type {type_name!r}: package {package!r} is not in '
            'AMENT_PREFIX_PATH') from None
    path = Path(share, namespace, name + suffix)
    if not path.is_file():
        raise ValueError(f'no definition of message type {type_name!r}: {path} does not exist')
    return path


@functools.lru_cache(maxsize=None)
def _msg_file(type_name):
    """The .msg text of a type (verbatim) and its dependencies, in rosbag2's sorted order."""
    text = _interface_file(type_name, '.msg').read_bytes().decode('utf-8')
    package = _split(type_name)[0]
    dependencies = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type not in _PRIMITIVES:
            dependencies.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return text, tuple(sorted(dependencies))


@functools.lru_cache(maxsize=None)
def message_definition(type_name):
    """Full ros2msg definition text of 'pkg/msg/Type', as rosbag2 Jazzy writes it."""
    seen = set()

    def append(name):
        text, dependencies = _msg_file(name)
        parts = [text]
        for dependency in dependencies:
            if dependency not in seen:
                seen.add(dependency)
                parts += ['\n', DELIMITER, f'MSG: {dependency}\n', append(dependency)]
        return ''.join(parts)

    return append(type_name)


@functools.lru_cache(maxsize=None)
def type_hash(type_name):
    """RIHS01 type hash string of 'pkg/msg/Type', from its .json type description."""
    package, namespace, name = _split(type_name)
    full_name = f'{package}/{namespace}/{name}'
    description = json.loads(_interface_file(type_name, '.json').read_text(encoding='utf-8'))
    for entry in description.get('type_hashes', ()):
        if entry.get('type_name') == full_name:
            return entry['hash_string']
    raise ValueError(f'no type hash for message type {type_name!r} in its .json description')

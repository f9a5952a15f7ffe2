r"""Message definitions and type hashes: the ``ros2msg`` schemas rosbag2 Jazzy writes into MCAP.

The same text is the schema of a Foxglove WebSocket channel (``kin_ros.live``); no rclpy.

``message_definition('nav_msgs/msg/Odometry')`` returns the same text rosbag2's
``LocalMessageDefinitionSource`` stores as the schema data: the type's ``.msg`` file verbatim
(comments, blank lines and the final newline kept), then every dependency once, depth-first in
sorted order per message, each as ``'\n' + '=' * 80 + '\nMSG: pkg/Type\n' + text``. A
dependency is named as the field writes it (``std_msgs/Header``), or ``<package>/<Type>`` for a
field type without a package. The ``.msg`` files are found in ``<prefix>/share/<pkg>/msg/`` for
every prefix on ``AMENT_PREFIX_PATH`` (then ``sys.prefix``).

``type_hash('nav_msgs/msg/Odometry')`` returns the ``RIHS01_<sha256>`` string from the
``<Type>.json`` type description beside the ``.msg`` file (computed the way rosidl does for the
few built-in definitions below; for TFMessage that gives Jazzy's published hash). Cached.

A few types that are not installed here but that we write (``tf2_msgs/msg/TFMessage``) carry their
definition text and type description in this module.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import hashlib
import json
import os
from pathlib import Path
import re
import sys

from kin_ros.interfaces.errors import DefinitionError
from kin_ros.interfaces.types import canonical_type_name as _canonical
from kin_ros.interfaces.types import split_type_name, type_name_of

__all__ = ['SCHEMA_ENCODING', 'MESSAGE_ENCODING', 'PROFILE', 'DELIMITER', 'Schema', 'msg_text',
           'msg_dependencies', 'message_definition', 'compute_type_hash', 'type_hash',
           'schema_for', 'split_type_name', 'type_name_of']

SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
#: The MCAP header profile of ROS 2 data.
PROFILE = 'ros2'
DELIMITER = '=' * 80 + '\n'

# rosbag2's field-type pattern: a word at the start of a line, optional [..], then whitespace.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'))

# tf2_msgs is not installed in this environment; its one message is written by export-tf2.
# The text is tf2_msgs/msg/TFMessage.msg of ROS 2 Jazzy.
_BUILTIN_MSG = {
    'tf2_msgs/msg/TFMessage': 'geometry_msgs/TransformStamped[] transforms\n',
}
_FIELD_TYPE_NESTED_UNBOUNDED_SEQUENCE = 145
_BUILTIN_DESCRIPTIONS = {
    'tf2_msgs/msg/TFMessage': [
        ('transforms', _FIELD_TYPE_NESTED_UNBOUNDED_SEQUENCE,
         'geometry_msgs/msg/TransformStamped'),
    ],
}


@dataclass(frozen=True)
class Schema:
    """One MCAP schema record: ``name`` ``pkg/msg/Type``, ``encoding``, ``data`` (UTF-8)."""

    name: str
    encoding: str
    data: bytes
    type_hash: str


def _prefixes() -> list[Path]:
    """Install prefixes to search, AMENT_PREFIX_PATH first, then this interpreter's prefix."""
    paths = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for extra in (Path(sys.prefix),):
        if extra not in paths:
            paths.append(extra)
    return paths


def _interface_file(type_name: str, suffix: str) -> Path | None:
    package, namespace, name = split_type_name(type_name)
    for prefix in _prefixes():
        path = prefix / 'share' / package / namespace / f'{name}{suffix}'
        if path.is_file():
            return path
    return None


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """Return the ``.msg`` file text of one type, verbatim."""
    path = _interface_file(type_name, '.msg')
    if path is not None:
        return path.read_text(encoding='utf-8')
    package, namespace, name = split_type_name(type_name)
    builtin = _BUILTIN_MSG.get(f'{package}/{namespace}/{name}')
    if builtin is not None:
        return builtin
    raise DefinitionError(f'no definition for {type_name}: {package}/{namespace}/{name}.msg is '
                          f'not in share/ of any prefix on AMENT_PREFIX_PATH; install the '
                          f'package or source its setup file')


def msg_dependencies(text: str, package: str) -> list[str]:
    """Return the non-primitive field types of a ``.msg`` text, sorted, as rosbag2 names them."""
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(deps)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Return the full ``ros2msg`` definition of ``type_name`` (``pkg/msg/Type``) as rosbag2 does.

    Raises ``DefinitionError`` when a definition file (of the type or of a dependency) is
    missing, ``UnknownTypeError`` for an invalid name.
    """
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionError(f'definition of {type_name} nests too deeply (cycle?)')
        text = msg_text(name)
        out = [text]
        for dep in msg_dependencies(text, split_type_name(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out.append('\n' + DELIMITER + f'MSG: {dep}\n' + append(dep, depth - 1))
        return ''.join(out)

    return append(type_name, 50)


@functools.lru_cache(maxsize=None)
def _type_description(type_name: str) -> dict:
    """Return the ``type_description_msg`` dict (with default values) of one type."""
    name = _canonical(type_name)
    path = _interface_file(name, '.json')
    if path is not None:
        return json.loads(path.read_text(encoding='utf-8'))['type_description_msg']
    fields = _BUILTIN_DESCRIPTIONS.get(name)
    if fields is None:
        raise DefinitionError(f'no type description for {name}: {name}.json is not in share/ of '
                              f'any prefix on AMENT_PREFIX_PATH; install the package')
    own = {'type_name': name, 'fields': [
        {'name': field, 'type': {'type_id': type_id, 'capacity': 0, 'string_capacity': 0,
                                 'nested_type_name': nested}, 'default_value': ''}
        for field, type_id, nested in fields]}
    referenced: dict[str, dict] = {}
    for _, _, nested in fields:
        if nested:
            sub = _type_description(nested)
            referenced[nested] = sub['type_description']
            for ref in sub['referenced_type_descriptions']:
                referenced[ref['type_name']] = ref
    return {'type_description': own,
            'referenced_type_descriptions': [referenced[k] for k in sorted(referenced)]}


def compute_type_hash(type_description_msg: dict) -> str:
    """Return the RIHS01 hash of a type description, as rosidl_generator_type_description does."""
    def strip(td: dict) -> dict:
        return {'type_name': td['type_name'],
                'fields': [{'name': f['name'], 'type': f['type']} for f in td['fields']]}

    hashable = {
        'type_description': strip(type_description_msg['type_description']),
        'referenced_type_descriptions': [
            strip(r) for r in type_description_msg['referenced_type_descriptions']],
    }
    text = json.dumps(hashable, ensure_ascii=True, separators=(', ', ': '), sort_keys=False)
    return 'RIHS01_' + hashlib.sha256(text.encode('utf-8')).hexdigest()


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """Return the ``RIHS01_...`` type hash string of ``type_name`` (``pkg/msg/Type``)."""
    name = _canonical(type_name)
    path = _interface_file(name, '.json')
    if path is not None:
        data = json.loads(path.read_text(encoding='utf-8'))
        for entry in data.get('type_hashes', []):
            if entry.get('type_name') == name:
                return entry['hash_string']
    return compute_type_hash(_type_description(name))


@functools.lru_cache(maxsize=None)
def _schema(type_name: str) -> Schema:
    return Schema(name=type_name, encoding=SCHEMA_ENCODING,
                  data=message_definition(type_name).encode('utf-8'),
                  type_hash=type_hash(type_name))


def schema_for(msg_type_or_name) -> Schema:
    """Return the MCAP schema (name, ``ros2msg``, definition bytes, type hash) of a type."""
    return _schema(type_name_of(msg_type_or_name))

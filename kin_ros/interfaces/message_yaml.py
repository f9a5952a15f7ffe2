"""Message <-> YAML for any installed ROS 2 message type, as ``ros2 topic echo/pub`` do.

Written on rosidl's Python introspection (``get_fields_and_field_types()`` and ``SLOT_TYPES`` of
the generated classes), with no rclpy import: it works on any generated message class, found by
name with ``get_message_class('pkg/msg/Type')``. This module gathers the names of four:

- ``yaml_emitter``: ``message_to_yaml`` prints exactly what ``ros2 topic echo`` prints,
  ``message_to_csv`` is ``--csv``;
- ``message_fill``: ``set_message_fields`` / ``message_from_yaml`` fill a message from YAML as
  ``ros2 topic pub`` takes it, with one-line errors that name the field (``MessageValueError``);
- ``yaml_bounded``: ``load_yaml_bounded``, YAML from a command line within budgets;
- ``message_fields``: the fields of message classes, ``select_field`` (``--field``),
  ``walk_types``.

Times are ``builtin_interfaces/msg/Time`` sub-messages (``sec``, ``nanosec``), as on the wire.
"""

from kin_ros.interfaces.errors import InterfaceError, MessageValueError, UnknownTypeError
from kin_ros.interfaces.message_fields import message_fields, select_field, walk_types
from kin_ros.interfaces.message_fill import message_from_yaml, set_message_fields
from kin_ros.interfaces.types import message_class, type_name_of
from kin_ros.interfaces.yaml_bounded import (
    YAML_MAX_BYTES,
    YAML_MAX_DEPTH,
    YAML_MAX_VALUES,
    YamlError,
    load_yaml_bounded,
)
from kin_ros.interfaces.yaml_emitter import (
    DEFAULT_TRUNCATE_LENGTH,
    dump_ordered,
    message_to_csv,
    message_to_ordereddict,
    message_to_yaml,
    reference_yaml,
)

__all__ = ['InterfaceError', 'UnknownTypeError', 'MessageValueError', 'get_message_class',
           'type_name_of', 'message_to_ordereddict', 'message_to_yaml', 'message_to_csv',
           'set_message_fields', 'message_from_yaml', 'select_field', 'message_fields',
           'reference_yaml', 'dump_ordered', 'walk_types', 'DEFAULT_TRUNCATE_LENGTH',
           'YAML_MAX_BYTES', 'YAML_MAX_DEPTH', 'YAML_MAX_VALUES', 'YamlError',
           'load_yaml_bounded']

#: ros2cli's name (rosidl_runtime_py's ``get_message``) of the one ``message_class``.
get_message_class = message_class

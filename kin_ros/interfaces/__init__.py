"""ROS 2 interfaces without rclpy: the layer beneath ``kin_ros.bag``, ``kin_ros.ros``, ``live``.

- ``types``: type names and ``message_class`` (the one way from ``pkg/msg/Type`` to a class);
- ``definitions``: ``.msg`` definitions as rosbag2 stores them, type hashes, MCAP schemas;
- ``topics``: the transform topics' names and depths (``/tf``, ``/tf_static``);
- ``qos``: a subscription QoS adapted to the publishers' offers;
- ``discovery``: polling a node's graph for topics with publishers;
- ``fields``: message fields read into the core's types, duck-typed;
- ``message_yaml``: message <-> YAML, as ``ros2 topic echo/pub``, gathered from
  ``yaml_emitter`` (message -> YAML, CSV), ``message_fill`` (YAML -> message),
  ``yaml_bounded`` (command-line YAML within budgets) and ``message_fields`` (the fields of
  message classes, ``--field`` selection).

Importing this package never imports rclpy (the generated message classes are imported by name
when asked for; ``qos`` imports rclpy when it builds a profile). See docs/architecture.md.
"""

from kin_ros.interfaces.errors import (
    DefinitionError,
    InterfaceError,
    MessageValueError,
    UnknownTypeError,
)
from kin_ros.interfaces.message_yaml import (
    DEFAULT_TRUNCATE_LENGTH,
    get_message_class,
    message_from_yaml,
    message_to_csv,
    message_to_ordereddict,
    message_to_yaml,
    select_field,
    set_message_fields,
)
from kin_ros.interfaces.types import message_class, split_type_name, type_name_of

__all__ = ['DEFAULT_TRUNCATE_LENGTH', 'DefinitionError', 'InterfaceError', 'MessageValueError',
           'UnknownTypeError', 'get_message_class', 'message_class', 'message_from_yaml',
           'message_to_csv', 'message_to_ordereddict', 'message_to_yaml', 'select_field',
           'set_message_fields', 'split_type_name', 'type_name_of']

"""Message interfaces without rclpy: message classes by name, message <-> YAML.

Importing this package never imports rclpy (the generated message classes are imported by name
when asked for); ``kin_ros.bag``, ``kin_ros.live`` and the ``kin_ros`` commands build on it.
"""

from kin_ros.interfaces.message_yaml import (
    DEFAULT_TRUNCATE_LENGTH,
    InterfaceError,
    MessageValueError,
    UnknownTypeError,
    get_message_class,
    message_from_yaml,
    message_to_csv,
    message_to_ordereddict,
    message_to_yaml,
    select_field,
    set_message_fields,
    type_name_of,
)

__all__ = ['DEFAULT_TRUNCATE_LENGTH', 'InterfaceError', 'MessageValueError', 'UnknownTypeError',
           'get_message_class', 'message_from_yaml', 'message_to_csv', 'message_to_ordereddict',
           'message_to_yaml', 'select_field', 'set_message_fields', 'type_name_of']

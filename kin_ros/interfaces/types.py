"""Type names and message classes: ``pkg/msg/Type`` <-> the installed generated Python class.

``message_class`` is the one way kin_ros turns a type name (from the graph, a recording or the
command line) into a class; it imports the generated package by name (never rclpy) and raises
``UnknownTypeError`` with a one-line reason: an invalid name, a package that is not installed,
or a package without that message (naming the close ones it has). Service event types
``pkg/srv/Name_Event`` (and ``_Request``, ``_Response``) are the nested classes of
``pkg.srv.Name``. A name read from a file never imports a standard-library module.
"""

from __future__ import annotations

import difflib
import importlib
import re
import sys
from typing import Any

from kin_ros.interfaces.errors import UnknownTypeError

__all__ = ['split_type_name', 'canonical_type_name', 'type_name_of', 'message_class']

_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_NAME})/(?:({_NAME})/)?({_NAME})$')
_NAMESPACES = ('msg', 'srv', 'action')
_SERVICE_SUFFIXES = ('_Event', '_Request', '_Response')


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` (or ``pkg/Type``, meaning ``msg``) into (package, namespace, type).

    Raises ``UnknownTypeError`` for anything else.
    """
    match = _TYPE_NAME.match(type_name.strip()) if isinstance(type_name, str) else None
    if not match:
        raise UnknownTypeError(f'invalid message type {type_name!r}: not a ROS 2 type name, '
                               'expected pkg/msg/Type, e.g. geometry_msgs/msg/Twist')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


def canonical_type_name(type_name: str) -> str:
    """Return ``pkg/namespace/Type`` of ``pkg/Type`` or ``pkg/namespace/Type``."""
    return '/'.join(split_type_name(type_name))


def type_name_of(msg_type_or_name: Any) -> str:
    """Return ``pkg/msg/Type`` (``pkg/srv/Name_Event``, ...) of a class, instance or name."""
    if isinstance(msg_type_or_name, str):
        return canonical_type_name(msg_type_or_name)
    cls = msg_type_or_name if isinstance(msg_type_or_name, type) else type(msg_type_or_name)
    module = cls.__module__.split('.')
    if len(module) < 2 or module[1] not in _NAMESPACES:
        raise UnknownTypeError(f'{cls!r} is not a generated ROS 2 message class')
    return f'{module[0]}/{module[1]}/{cls.__name__}'


def _is_message(cls: Any) -> bool:
    return isinstance(cls, type) and hasattr(cls, 'get_fields_and_field_types')


def message_class(type_name: str) -> type:
    """Return the installed Python class of ``pkg/msg/Type`` (or ``pkg/srv/Name_Event``, ...).

    Raises ``UnknownTypeError`` (a ``ValueError``) saying what is missing.
    """
    package, namespace, name = split_type_name(type_name)
    if package in sys.stdlib_module_names or namespace not in _NAMESPACES:
        raise UnknownTypeError(f"invalid message type '{type_name}': {package}/{namespace} is "
                               'not a ROS 2 interface package (expected pkg/msg/Type)')
    try:
        module = importlib.import_module(f'{package}.{namespace}')
    except ImportError:
        raise UnknownTypeError(
            f"message type '{type_name}' is not installed: no Python package '{package}' "
            f"(pip install ros-jazzy-{package.replace('_', '-')}, or source its workspace)"
        ) from None
    except Exception as err:  # noqa: BLE001 - a broken package raises anything on import
        raise UnknownTypeError(f"message type '{type_name}': the Python package '{package}' "
                               f'does not import ({type(err).__name__}: {err})') from None
    cls = getattr(module, name, None)
    if cls is None and namespace == 'srv':
        for suffix in _SERVICE_SUFFIXES:
            if name.endswith(suffix):
                service = getattr(module, name[:-len(suffix)], None)
                cls = getattr(service, suffix[1:], None) if service is not None else None
                break
    if not _is_message(cls):
        names = sorted(n for n in dir(module) if not n.startswith('_')
                       and _is_message(getattr(module, n, None)))
        close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
        hint = (f" (did you mean {', '.join(f'{package}/{namespace}/{c}' for c in close)}?)"
                if close else '')
        raise UnknownTypeError(f"message type '{type_name}' is not installed: {package} has "
                               f"no message '{name}'{hint}")
    return cls

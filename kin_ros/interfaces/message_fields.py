"""The fields of generated message classes, read through rosidl's Python introspection.

``message_fields`` gives ``(field name, rosidl type)`` in ``.msg`` order from
``get_fields_and_field_types()`` and ``SLOT_TYPES``; ``walk_types`` the nested message classes;
``select_field`` a sub-field ``a.b.c`` of a message (``ros2 topic echo --field``). No rclpy
import: a nested class is imported by its package name. (``fields.py`` reads message fields into
the core's types; this module reads the message classes themselves.)
"""

from __future__ import annotations

import importlib
from typing import Any, Iterable

from rosidl_parser import definition as idl

from kin_ros.interfaces.errors import MessageValueError
from kin_ros.interfaces.types import type_name_of

__all__ = ['message_fields', 'class_of', 'type_label', 'abbreviate', 'select_field',
           'walk_types']

_FIELDS: dict[type, list[tuple[str, Any]]] = {}


def message_fields(msg_or_cls: Any) -> list[tuple[str, Any]]:
    """Return ``(field name, rosidl type)`` in ``.msg`` order."""
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    fields = _FIELDS.get(cls)
    if fields is None:
        fields = _FIELDS[cls] = list(zip(cls.get_fields_and_field_types().keys(),
                                         cls.SLOT_TYPES))
    return fields


def class_of(t: idl.NamespacedType) -> type:
    """Return the generated class of a nested message type (imported by package name)."""
    module = importlib.import_module('.'.join(t.namespaces))
    return getattr(module, t.name)


def type_label(t: Any) -> str:
    """Return the name of a rosidl type: ``double``, ``string``, ``pkg/msg/Type``."""
    if isinstance(t, idl.BasicType):
        return t.typename
    if isinstance(t, idl.AbstractString):
        return 'string'
    if isinstance(t, idl.AbstractWString):
        return 'wstring'
    if isinstance(t, idl.NamespacedType):
        return '/'.join(t.namespaced_name())
    if isinstance(t, idl.NamedType):
        return t.name
    return 'unknown'


def abbreviate(value: Any, t: Any) -> str:
    """Return ``--no-arr``'s ``<array type: ...>`` / ``<sequence type: ...>`` of ``value``."""
    label = type_label(t.value_type)
    if isinstance(t, idl.Array):
        return f'<array type: {label}[{t.size}]>'
    if isinstance(t, idl.BoundedSequence):
        return f'<sequence type: {label}[{t.maximum_size}], length: {len(value)}>'
    if isinstance(t, idl.UnboundedSequence):
        return f'<sequence type: {label}, length: {len(value)}>'
    return 'unknown'


def select_field(msg: Any, path: str) -> Any:
    """Return the (sub-)field ``a.b.c`` of ``msg`` (``--field``); one-line error if missing."""
    parts = [p for p in path.split('.') if p]
    if not parts:
        raise MessageValueError(path, 'empty field name')
    value = msg
    for i, part in enumerate(parts):
        if not hasattr(value, 'get_fields_and_field_types'):
            raise MessageValueError(path, f"'{'.'.join(parts[:i])}' is not a message, it has no "
                                          f"field '{part}'")
        fields = list(value.get_fields_and_field_types())
        if part not in fields:
            where = '.'.join(parts[:i]) or type_name_of(msg)
            raise MessageValueError(path, f"{where} has no field '{part}' (fields: "
                                          f"{', '.join(fields)})")
        value = getattr(value, part)
    return value


def walk_types(cls: type) -> Iterable[type]:
    """Yield ``cls`` and every message class nested in it (each once)."""
    seen: set[type] = set()
    todo = [cls]
    while todo:
        c = todo.pop()
        if c in seen:
            continue
        seen.add(c)
        yield c
        for _, t in message_fields(c):
            inner = t.value_type if isinstance(t, idl.AbstractNestedType) else t
            if isinstance(inner, idl.NamespacedType):
                todo.append(class_of(inner))

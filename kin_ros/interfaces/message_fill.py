"""YAML -> message: fill a message's fields from YAML, as ``ros2 topic pub`` takes it.

``message_from_yaml`` parses ``"{linear: {x: 0.2}}"`` (within ``load_yaml_bounded``'s budgets)
into a new message; ``set_message_fields`` sets the fields of a message from a parsed mapping.
Numbers are checked against their field's type and range, sizes against fixed arrays and bounded
sequences; ``header: auto`` and ``stamp: now`` are left to setters called at each publication.
Errors are one-line ``MessageValueError``s that name the field.
"""

from __future__ import annotations

import difflib
from functools import partial
import math
from typing import Any, Callable

import numpy as np
from rosidl_parser import definition as idl

from kin_ros.interfaces.errors import MessageValueError
from kin_ros.interfaces.message_fields import class_of, message_fields, type_label
from kin_ros.interfaces.types import message_class, type_name_of
from kin_ros.interfaces.yaml_bounded import YamlError, load_yaml_bounded

__all__ = ['message_from_yaml', 'set_message_fields']

_INT_RANGES = {f'int{b}': (-(2 ** (b - 1)), 2 ** (b - 1) - 1) for b in (8, 16, 32, 64)}
_INT_RANGES.update({f'uint{b}': (0, 2 ** b - 1) for b in (8, 16, 32, 64)})
_FLOAT32_MAX = 3.4028234663852886e38


def message_from_yaml(msg_type: type | str, text: str, **flags: bool
                      ) -> tuple[Any, list[Callable[[Any], None]]]:
    """Parse ``text`` (a YAML mapping) into a new message of ``msg_type``.

    Returns the message and the time setters of ``set_message_fields`` (``header: auto``,
    ``stamp: now`` with ``expand_header_auto`` / ``expand_time_now``). An empty text gives the
    default message.
    """
    cls = message_class(msg_type) if isinstance(msg_type, str) else msg_type
    try:
        values = load_yaml_bounded(text) if text.strip() else {}
    except YamlError as err:
        raise MessageValueError('', f'the values are not valid YAML{err.where}: '
                                    f'{err.problem}') from None
    if values is None:
        values = {}
    msg = cls()
    setters = set_message_fields(msg, values, **flags)
    return msg, setters


def set_message_fields(msg: Any, values: Any, *, expand_header_auto: bool = False,
                       expand_time_now: bool = False) -> list[Callable[[Any], None]]:
    """Set the fields of ``msg`` from a mapping (``ros2 topic pub``'s YAML, parsed).

    Numbers are checked against the field's type and range (ints are accepted for floats), and
    sizes against fixed arrays and bounded sequences. With ``expand_header_auto`` a
    ``std_msgs/Header`` given as ``auto`` and with ``expand_time_now`` a
    ``builtin_interfaces/Time`` given as ``now`` are left to the returned setters, to be called
    with the current time message at each publication. Raises ``MessageValueError`` naming the
    field.
    """
    setters: list[Callable[[Any], None]] = []
    _fill(msg, values, '', setters, expand_header_auto, expand_time_now)
    return setters


def _fill(msg: Any, values: Any, path: str, setters: list, auto: bool, now: bool) -> None:
    if not isinstance(values, dict):
        raise MessageValueError(path, f'expected a mapping of the fields of '
                                      f'{type_name_of(msg)}, got {values!r}')
    slots = dict(message_fields(msg))
    for name, value in values.items():
        where = f'{path}.{name}' if path else str(name)
        t = slots.get(name) if isinstance(name, str) else None
        if t is None:
            close = difflib.get_close_matches(str(name), list(slots), n=1, cutoff=0.6)
            hint = f"did you mean '{close[0]}'? " if close else ''
            raise MessageValueError(where, f"{type_name_of(msg)} has no such field ({hint}"
                                           f"fields: {', '.join(slots)})")
        if isinstance(t, idl.NamespacedType):
            label = '/'.join(t.namespaced_name())
            if auto and value == 'auto' and label == 'std_msgs/msg/Header':
                header = class_of(t)()
                setters.append(partial(setattr, header, 'stamp'))
                _set(msg, name, header, where)
                continue
            if now and value == 'now' and label == 'builtin_interfaces/msg/Time':
                setters.append(partial(setattr, msg, name))
                continue
        _set(msg, name, _value_for(t, value, where, setters, auto, now), where)


def _set(msg: Any, name: str, value: Any, where: str) -> None:
    try:
        setattr(msg, name, value)
    except (AssertionError, TypeError, ValueError) as err:
        raise MessageValueError(where, str(err) or 'does not fit the field') from None


def _value_for(t: Any, value: Any, where: str, setters: list, auto: bool, now: bool) -> Any:
    if isinstance(t, idl.AbstractNestedType):
        if isinstance(value, (str, bytes)) and isinstance(t.value_type, idl.BasicType) \
                and t.value_type.typename in ('octet', 'uint8', 'char'):
            value = list(value.encode('latin-1') if isinstance(value, str) else value)
        if not isinstance(value, (list, tuple)):
            raise MessageValueError(where, f'expected a list ({_nested_label(t)}), got '
                                           f'{value!r}')
        if isinstance(t, idl.Array) and len(value) != t.size:
            raise MessageValueError(where, f'expected exactly {t.size} values, got {len(value)}')
        if isinstance(t, idl.BoundedSequence) and len(value) > t.maximum_size:
            raise MessageValueError(where, f'expected at most {t.maximum_size} values, got '
                                           f'{len(value)}')
        return [_value_for(t.value_type, v, f'{where}[{i}]', setters, auto, now)
                for i, v in enumerate(value)]
    if isinstance(t, idl.NamespacedType):
        cls = class_of(t)
        if isinstance(value, cls):
            return value
        sub = cls()
        _fill(sub, value, where, setters, auto, now)
        return sub
    if isinstance(t, (idl.AbstractString, idl.AbstractWString)):
        if not isinstance(value, str):
            raise MessageValueError(where, f'expected a string, got {value!r} '
                                           f'({type(value).__name__}): quote it')
        if t.has_maximum_size() and len(value) > t.maximum_size:
            raise MessageValueError(where, f'expected at most {t.maximum_size} characters, '
                                           f'got {len(value)}')
        return value
    if isinstance(t, idl.BasicType):
        return _basic(t.typename, value, where)
    raise MessageValueError(where, f'unsupported field type {type_label(t)}')


def _nested_label(t: Any) -> str:
    label = type_label(t.value_type)
    if isinstance(t, idl.Array):
        return f'{label}[{t.size}]'
    if isinstance(t, idl.BoundedSequence):
        return f'{label}[<={t.maximum_size}]'
    return f'{label}[]'


def _basic(typename: str, value: Any, where: str) -> Any:
    if typename == 'boolean':
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        raise MessageValueError(where, f'expected true or false, got {value!r}')
    if typename in _INT_RANGES:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise MessageValueError(where, f'expected an integer ({typename}), got {value!r}')
        low, high = _INT_RANGES[typename]
        if not low <= int(value) <= high:
            raise MessageValueError(where, f'{value} is out of the range of {typename} '
                                           f'[{low}, {high}]')
        return int(value)
    if typename in ('float', 'double', 'long double'):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                             np.floating)):
            raise MessageValueError(where, f'expected a number ({typename}), got {value!r}')
        number = float(value)
        if typename == 'float' and math.isfinite(number) and abs(number) > _FLOAT32_MAX:
            raise MessageValueError(where, f'{value} is out of the range of float32')
        return number
    if typename == 'octet':
        if isinstance(value, bytes) and len(value) == 1:
            return value
        if isinstance(value, str) and len(value) == 1 and ord(value) < 256:
            return value.encode('latin-1')
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 256:
            return bytes([value])
        raise MessageValueError(where, f'expected one byte (0..255 or a 1-character string), '
                                       f'got {value!r}')
    if typename in ('char', 'wchar'):
        if isinstance(value, str) and len(value) == 1:
            return value
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 256:
            return chr(value)
        raise MessageValueError(where, f'expected one character, got {value!r}')
    raise MessageValueError(where, f'unsupported type {typename}')

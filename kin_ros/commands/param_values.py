"""``rcl_interfaces/msg/ParameterValue`` <-> Python values, typed as rclpy and ros2cli do.

A ``param set`` value is YAML (``2`` an integer, ``[1.0, 2.0]`` a double array, text that is not
YAML the string itself); a ``ParameterValue`` read back is its Python value (arrays as lists).
Type codes are ``rcl_interfaces/msg/ParameterType``'s (1 boolean ... 9 string array, 0 not set).
"""

from __future__ import annotations

from typing import Any

from kin_ros.commands.common import CommandError

__all__ = ['TYPE_NAMES', 'parameter_value_to_python', 'python_to_parameter_value',
           'parameter_value_from_text', 'coerce_to_declared']

#: ros2cli's names of the parameter types (``param list --param-type``, ``describe``).
TYPE_NAMES = {1: 'boolean', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte array',
              6: 'boolean array', 7: 'integer array', 8: 'double array', 9: 'string array',
              0: 'not set'}


def parameter_value_to_python(value: Any) -> Any:
    """Return the Python value of an ``rcl_interfaces/msg/ParameterValue`` (arrays as lists)."""
    fields = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
              5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
              8: 'double_array_value', 9: 'string_array_value'}
    field = fields.get(value.type)
    if field is None:
        return None
    v = getattr(value, field)
    if value.type == 5:
        return [b[0] if isinstance(b, bytes) else int(b) for b in v]
    return list(v) if value.type > 5 else v


def python_to_parameter_value(value: Any, text: str | None = None) -> Any:
    """Return the ``rcl_interfaces/msg/ParameterValue`` of a YAML value, as rclpy types it.

    bool, int (int64), float, a list of one of those or of strings; anything else is the
    string ``text`` (or ``str(value)``). An integer outside int64 is a ``CommandError``.
    """
    from rcl_interfaces.msg import ParameterValue
    v = ParameterValue()

    def check(i: int) -> int:
        if not -(1 << 63) <= i < (1 << 63):
            raise CommandError(f'integer {i} is out of range for a parameter (int64)')
        return i
    if isinstance(value, bool):
        v.type, v.bool_value = 1, value
    elif isinstance(value, int):
        v.type, v.integer_value = 2, check(value)
    elif isinstance(value, float):
        v.type, v.double_value = 3, value
    elif isinstance(value, list) and value and all(isinstance(x, bool) for x in value):
        v.type, v.bool_array_value = 6, value
    elif isinstance(value, list) and value and all(isinstance(x, int) and
                                                   not isinstance(x, bool) for x in value):
        v.type, v.integer_array_value = 7, [check(x) for x in value]
    elif isinstance(value, list) and value and all(isinstance(x, float) for x in value):
        v.type, v.double_array_value = 8, value
    elif isinstance(value, list) and value and all(isinstance(x, str) for x in value):
        v.type, v.string_array_value = 9, value
    else:
        v.type, v.string_value = 4, text if text is not None else str(value)
    return v


def parameter_value_from_text(text: str) -> Any:
    """Return the ``ParameterValue`` of a ``param set`` value: YAML typed as rclpy does.

    Text that is not YAML (``'unterminated``) is the string itself, as rclpy's
    ``get_parameter_value`` treats a parse error; YAML over the budgets of
    ``load_yaml_bounded`` is a ``CommandError``.
    """
    from kin_ros.interfaces.yaml_bounded import YamlError, load_yaml_bounded
    try:
        value = load_yaml_bounded(text)
    except YamlError as err:
        if 'allowed' in err.problem or 'nested' in err.problem:
            raise CommandError(f'value {text[:40]!r}: {err}') from None
        value = text
    return python_to_parameter_value(value, text)


def coerce_to_declared(value: Any, declared: int) -> Any:
    """Make an integer (array) a double (array) when the parameter is declared double."""
    if declared == 3 and value.type == 2:
        value.type, value.double_value = 3, float(value.integer_value)
    elif declared == 8 and value.type == 7:
        value.type, value.double_array_value = 8, [float(v) for v in value.integer_array_value]
    return value

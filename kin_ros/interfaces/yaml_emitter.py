"""Message -> YAML and CSV text, exactly as ``ros2 topic echo`` prints them.

``message_to_yaml`` prints what rosidl_runtime_py's ``message_to_yaml`` prints: fields in
``.msg`` order, block style, arrays and strings truncated after ``truncate_length`` with
``'...'``, ``bytes`` as strings of ``chr`` codes. Block style goes through a one-pass emitter on
a per-class plan of the fields (a test holds it equal to PyYAML's dump of
``message_to_ordereddict``, ``reference_yaml``); flow style, ``no_arr`` and ``no_str`` through
PyYAML. ``message_to_csv`` is ``--csv``.
"""

from __future__ import annotations

import array
from collections import OrderedDict
import math
import sys
from typing import Any

import numpy as np
from rosidl_parser import definition as idl
import yaml

from kin_ros.interfaces.message_fields import abbreviate, message_fields

__all__ = ['DEFAULT_TRUNCATE_LENGTH', 'message_to_ordereddict', 'message_to_yaml',
           'message_to_csv', 'reference_yaml', 'dump_ordered']

#: ``ros2 topic echo``'s default ``--truncate-length``.
DEFAULT_TRUNCATE_LENGTH = 128


# --- Message -> Python values -> YAML ----------------------------------------------------------

def message_to_ordereddict(msg: Any, *, truncate_length: int | None = None,
                           no_arr: bool = False, no_str: bool = False) -> OrderedDict:
    """Return the fields of ``msg`` (nested messages as OrderedDicts), as ``ros2 topic echo``."""
    d: OrderedDict = OrderedDict()
    for name, t in message_fields(msg):
        d[name] = _convert(getattr(msg, name, None), t, truncate_length, no_arr, no_str)
    return d


def _convert(value: Any, t: Any, limit: int | None, no_arr: bool, no_str: bool) -> Any:
    if isinstance(value, bytes):
        text = ''.join(chr(c) for c in value[:limit])
        return text + '...' if limit is not None and len(value) > limit else text
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if limit is not None and len(value) > limit:
            return value[:limit] + '...'
        return value
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        if no_arr and t is not None:
            return abbreviate(value, t)
        items = value[:limit] if limit is not None and len(value) > limit else value
        out = [_convert(v, None, limit, no_arr, no_str) for v in items]
        if len(items) < len(value):
            out.append('...')
        return out
    if isinstance(value, dict):
        return {_convert(k, None, None, False, False): _convert(v, None, limit, no_arr, no_str)
                for k, v in value.items()}
    if isinstance(value, np.number):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (bool, float, int)) or value is None:
        return value
    return message_to_ordereddict(value, truncate_length=limit, no_arr=no_arr, no_str=no_str)


class _OrderedDumper(yaml.SafeDumper):
    """PyYAML's dumper with OrderedDicts as plain mappings in insertion order."""


def _represent_ordereddict(dumper: yaml.SafeDumper, data: OrderedDict) -> yaml.Node:
    items = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.nodes.MappingNode('tag:yaml.org,2002:map', items)


_OrderedDumper.add_representer(OrderedDict, _represent_ordereddict)


def reference_yaml(data: Any, flow_style: bool = False) -> str:
    """Dump ``data`` with PyYAML as rosidl_runtime_py's ``message_to_yaml`` does."""
    return yaml.dump(data, Dumper=_OrderedDumper, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style)


class _Fallback(Exception):
    """The fast emitter meets something it leaves to PyYAML."""


_STRING_CACHE: dict[str, str] = {}


def _scalar(v: Any) -> str:
    if type(v) is float and v == 0.0:
        return '-0.0' if math.copysign(1.0, v) < 0 else '0.0'
    if v is True:
        return 'true'
    if v is False:
        return 'false'
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v != v:
            return '.nan'
        if math.isinf(v):
            return '.inf' if v > 0 else '-.inf'
        text = repr(v).lower()
        if '.' not in text and 'e' in text:
            text = text.replace('e', '.0e', 1)
        return text
    if v is None:
        return 'null'
    if isinstance(v, str):
        text = _STRING_CACHE.get(v)
        if text is None:
            dumped = reference_yaml({'k': v})
            if dumped.count('\n') != 1:
                raise _Fallback
            text = dumped[3:-1]
            if len(_STRING_CACHE) < 4096:
                _STRING_CACHE[v] = text
        return text
    raise _Fallback


def _emit_mapping(d: dict, indent: int, out: list[str], first_lead: str | None = None) -> None:
    pad = ' ' * indent
    lead = pad if first_lead is None else first_lead
    for k, v in d.items():
        if isinstance(v, dict):
            if v:
                out.append(f'{lead}{k}:\n')
                _emit_mapping(v, indent + 2, out)
            else:
                out.append(f'{lead}{k}: {{}}\n')
        elif isinstance(v, list):
            if v:
                out.append(f'{lead}{k}:\n')
                _emit_sequence(v, indent, out)
            else:
                out.append(f'{lead}{k}: []\n')
        else:
            out.append(f'{lead}{k}: {_scalar(v)}\n')
        lead = pad


def _emit_sequence(items: list, indent: int, out: list[str]) -> None:
    pad = ' ' * indent
    for v in items:
        if isinstance(v, dict):
            if v:
                _emit_mapping(v, indent + 2, out, first_lead=pad + '- ')
            else:
                out.append(f'{pad}- {{}}\n')
        elif isinstance(v, list):
            raise _Fallback
        else:
            out.append(f'{pad}- {_scalar(v)}\n')


def dump_ordered(data: OrderedDict, flow_style: bool = False) -> str:
    """Return PyYAML's block-style dump of message data, fast (falls back to PyYAML)."""
    if flow_style or not data:
        return reference_yaml(data, flow_style)
    out: list[str] = []
    try:
        _emit_mapping(data, 0, out)
    except _Fallback:
        return reference_yaml(data, flow_style)
    return ''.join(out)


# The direct emitter: message -> YAML text in one pass, on a per-class plan of the fields.
_MSG, _TEXT, _SCALAR, _SEQ_MSG, _SEQ = range(5)
_PLANS: dict[type, list[tuple[str, int]]] = {}


def _plan(cls: type) -> list[tuple[str, int]]:
    plan = _PLANS.get(cls)
    if plan is None:
        plan = []
        for name, t in message_fields(cls):
            if isinstance(t, idl.AbstractNestedType):
                kind = _SEQ_MSG if isinstance(t.value_type, idl.NamespacedType) else _SEQ
            elif isinstance(t, idl.NamespacedType):
                kind = _MSG
            elif isinstance(t, (idl.AbstractString, idl.AbstractWString)) or (
                    isinstance(t, idl.BasicType) and t.typename in ('octet', 'char', 'wchar')):
                kind = _TEXT
            else:
                kind = _SCALAR
            plan.append((name, kind))
        _PLANS[cls] = plan
    return plan


def _text_value(v: Any, limit: int | None) -> str:
    if isinstance(v, bytes):
        text = ''.join(chr(c) for c in v[:limit])
        return text + '...' if limit is not None and len(v) > limit else text
    if limit is not None and len(v) > limit:
        return v[:limit] + '...'
    return v


def _emit_message(msg: Any, indent: int, out: list[str], limit: int | None,
                  first_lead: str | None = None) -> None:
    pad = ' ' * indent
    lead = pad if first_lead is None else first_lead
    for name, kind in _plan(type(msg)):
        v = getattr(msg, name)
        if kind == _SCALAR:
            out.append(f'{lead}{name}: {_scalar(v)}\n')
        elif kind == _TEXT:
            out.append(f'{lead}{name}: {_scalar(_text_value(v, limit))}\n')
        elif kind == _MSG:
            if _plan(type(v)):
                out.append(f'{lead}{name}:\n')
                _emit_message(v, indent + 2, out, limit)
            else:
                out.append(f'{lead}{name}: {{}}\n')
        elif len(v) == 0:
            out.append(f'{lead}{name}: []\n')
        else:
            out.append(f'{lead}{name}:\n')
            cut = limit is not None and len(v) > limit
            items = v[:limit] if cut else v
            if kind == _SEQ_MSG:
                for item in items:
                    if _plan(type(item)):
                        _emit_message(item, indent + 2, out, limit, first_lead=pad + '- ')
                    else:
                        out.append(f'{pad}- {{}}\n')
            else:
                if isinstance(items, (np.ndarray, array.array)):
                    items = items.tolist()
                for item in items:
                    if isinstance(item, (bytes, str)):
                        item = _text_value(item, limit)
                    elif isinstance(item, (np.number, np.bool_)):
                        item = item.item()
                    out.append(f'{pad}- {_scalar(item)}\n')
            if cut:
                out.append(f"{pad}- '...'\n")
        lead = pad


def message_to_yaml(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """Return ``msg`` as the YAML ``ros2 topic echo`` prints (without the ``---`` line).

    Block style goes through a one-pass emitter (a test holds it equal to PyYAML's dump of
    ``message_to_ordereddict``, which is what ros2cli prints); the other styles and options
    through PyYAML.
    """
    if not (flow_style or no_arr or no_str) and _plan(type(msg)):
        out: list[str] = []
        try:
            _emit_message(msg, 0, out, truncate_length)
            return ''.join(out)
        except _Fallback:
            pass
    return dump_ordered(message_to_ordereddict(msg, truncate_length=truncate_length,
                                               no_arr=no_arr, no_str=no_str), flow_style)


def message_to_csv(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """Return every field of ``msg``, recursively, comma-separated (``ros2 topic echo --csv``)."""
    def text(val: Any, t: Any = None) -> str:
        if isinstance(val, (list, tuple, array.array, np.ndarray)):
            if no_arr and t is not None:
                return abbreviate(val, t)
            parts = []
            for i, v in enumerate(val):
                if truncate_length is not None and i >= truncate_length:
                    parts.append('...')
                    break
                parts.append(text(v))
            return ','.join(parts)
        if isinstance(val, (bool, bytes, float, int, str, np.number, np.bool_)):
            if no_str and isinstance(val, str):
                val = f'<string length: <{len(val)}>>'
            elif isinstance(val, (bytes, str)) and truncate_length is not None \
                    and len(val) > truncate_length:
                val = val[:truncate_length] + (b'...' if isinstance(val, bytes) else '...')
            return str(val)
        return message_to_csv(val, truncate_length=truncate_length, no_arr=no_arr,
                              no_str=no_str)
    return ','.join(text(getattr(msg, name), t) for name, t in message_fields(msg))

"""``kin_ros param dump|load``: a node's parameters as a ``--params-file`` YAML and back.

``dump`` prints YAML that ``--ros-args --params-file`` accepts (``/ns/node: ros__parameters:
...``, dotted names nested); ``load`` sets the parameters such a file gives the node (``/**``
first unless ``--no-use-wildcard``, then the node's own entry).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from kin_ros.commands.common import CommandError
from kin_ros.commands.param_client import DirectParams, find_node
from kin_ros.commands.param_values import parameter_value_to_python, python_to_parameter_value

__all__ = ['nest_parameters', 'read_parameter_file', 'cmd_dump', 'cmd_load']


def nest_parameters(values: dict[str, Any]) -> dict[str, Any]:
    """Nest dotted parameter names (``a.b.c``) as ``ros2 param dump`` writes them.

    A name that would clash with another one's group (both ``a`` and ``a.b``) stays flat.
    """
    out: dict[str, Any] = {}
    for name in sorted(values):
        *groups, leaf = name.split('.')
        d: Any = out
        for part in groups:
            d = d.setdefault(part, {}) if isinstance(d, dict) else None
            if not isinstance(d, dict):
                break
        if isinstance(d, dict) and leaf not in d:
            d[leaf] = values[name]
        else:
            out[name] = values[name]
    return out


def _flatten(prefix: str, values: Any, out: dict[str, Any]) -> None:
    for key, value in values.items():
        name = f'{prefix}.{key}' if prefix else str(key)
        if isinstance(value, dict):
            _flatten(name, value, out)
        else:
            out[name] = value


def read_parameter_file(path: str, node: str, use_wildcard: bool) -> dict[str, Any]:
    """Return the parameters a ``--params-file`` YAML gives ``node`` (dotted name -> value).

    ``/**`` first (with ``use_wildcard``), then the node's own entry (``/ns/node`` or
    ``ns/node``), which overrides it. One-line ``CommandError`` for an unreadable, oversized or
    malformed file.
    """
    from kin_ros.interfaces.yaml_bounded import YamlError, load_yaml_bounded
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read(64 << 20)
    except (OSError, UnicodeDecodeError) as err:
        raise CommandError(f"cannot read '{path}': {getattr(err, 'strerror', None) or err}") \
            from None
    try:
        doc = load_yaml_bounded(text)
    except YamlError as err:
        raise CommandError(f"'{path}' is not valid YAML: {err}") from None
    if not isinstance(doc, dict):
        raise CommandError(f"'{path}' is not a parameter file (a mapping of node names)")
    keys = (['/**'] if use_wildcard and '/**' in doc else []) + \
        [k for k in (node, node.lstrip('/')) if k in doc]
    if not keys:
        raise CommandError('Param file does not contain selected parameters'
                           f" (for {node}; it has: {', '.join(map(str, doc)) or 'none'})")
    out: dict[str, Any] = {}
    for key in keys:
        entry = doc[key]
        if not isinstance(entry, dict) or not isinstance(entry.get('ros__parameters'), dict):
            raise CommandError(f"'{path}': '{key}' has no 'ros__parameters' mapping (not a "
                               'ROS parameter file)')
        _flatten('', entry['ros__parameters'], out)
    return out


def cmd_load(ns: argparse.Namespace) -> int:
    """Set the parameters a ``--params-file`` YAML gives the node (status 0 with failures)."""
    from rcl_interfaces.msg import Parameter
    full = find_node(ns)
    values = read_parameter_file(ns.parameter_file, full, not ns.no_use_wildcard)
    pairs = sorted(values.items())
    with DirectParams(ns) as direct:
        params = direct.params(full)
        results = params.set([Parameter(name=n, value=python_to_parameter_value(v))
                              for n, v in pairs])
    for (name, _), result in zip(pairs, results):
        reason = f': {result.reason}' if result.reason else ''
        if result.successful:
            print(f'Set parameter {name} successful{reason}')
        else:
            print(f'Set parameter {name} failed{reason}', file=sys.stderr)
    # Status 0 with failures, as ros2cli: every dump holds read-only parameters
    # (start_type_description_service) that a load of it cannot set.
    return 0


def cmd_dump(ns: argparse.Namespace) -> int:
    """Print the node's parameters as a ``--params-file`` YAML."""
    import yaml
    full = find_node(ns)
    with DirectParams(ns) as direct:
        params = direct.params(full)
        names = params.list()
        values = params.get(names) if names else []
    flat = {n: parameter_value_to_python(v) for n, v in zip(names, values) if v.type != 0}
    doc = {full: {'ros__parameters': nest_parameters(flat)}}
    print(yaml.safe_dump(doc, default_flow_style=False))   # ros2cli: the YAML, then a newline
    return 0

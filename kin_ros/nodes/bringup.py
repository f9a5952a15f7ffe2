"""Start several nodes in one process: ``bringup CONFIG.yaml`` (``ros2 launch`` is absent).

``CONFIG.yaml`` (a path, or a file name in the package's ``config/``)::

    threads: 4                      # optional: executor threads (default: 2 + one per sim)
    nodes:
      - type: diff_drive_sim        # diff_drive_sim | ackermann_sim | drive_pattern |
                                    # static_transform_publisher
        name: sim                   # optional node name (default: the type's)
        namespace: robot1           # optional
        parameters:                 # optional; nested mappings join with '.'
          wheel_radius: 0.05
          linear: {x: {max_velocity: 0.5}}
        remappings: {cmd_vel: cmd}  # optional: from -> to
      - type: static_transform_publisher
        transforms:                 # T_parent_child each
          - {parent: world, child: robot1/odom, translation: [1.0, 0.0, 0.0],
             rotation_rpy: [0.0, 0.0, 0.0]}    # or rotation_xyzw: [x, y, z, w]

All nodes share one ``MultiThreadedExecutor``; Ctrl-C stops them together.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Callable, Sequence

from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
import yaml

from kin_ros.geometry import Quaternion, Transform
from kin_ros.nodes.ackermann_sim import AckermannSim
from kin_ros.nodes.diff_drive_sim import DiffDriveSim
from kin_ros.nodes.drive_pattern import DrivePattern
from kin_ros.paths import config_path
from kin_ros.ros.runtime import ArgumentParser, Spin, UsageError, run

__all__ = ['BringupConfig', 'NodeEntry', 'NODE_TYPES', 'load_config', 'create_nodes', 'main']

STATIC = 'static_transform_publisher'
NODE_TYPES = ('diff_drive_sim', 'ackermann_sim', 'drive_pattern', STATIC)
_DRIVE_FLOATS = ('speed', 'size', 'turn_rate', 'rate', 'start_delay')
_ENTRY_KEYS = {'type', 'name', 'namespace', 'parameters', 'remappings', 'transforms'}


@dataclass(frozen=True)
class NodeEntry:
    """One node of a bringup file, validated."""

    type: str
    name: str | None = None
    namespace: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    remappings: dict[str, str] = field(default_factory=dict)
    transforms: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True)
class BringupConfig:
    """A validated bringup file: its nodes and the executor's thread count (None = auto)."""

    nodes: tuple[NodeEntry, ...]
    threads: int | None = None


def _flatten(params: dict[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def load_config(source: str | Path | dict) -> BringupConfig:
    """Read and validate a bringup file (path, name in ``config/``, or a parsed mapping)."""
    if isinstance(source, dict):
        data, where = source, 'bringup config'
    else:
        path = Path(source)
        if not path.exists() and not path.is_absolute():
            path = config_path(str(source))
        if not path.exists():
            raise ValueError(f'bringup: no such file {source!r} (nor {path})')
        where = str(path)
        data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), list):
        raise ValueError(f'{where}: expected a mapping with a list under "nodes"')
    entries = []
    for i, item in enumerate(data['nodes']):
        at = f'{where}: nodes[{i}]'
        if not isinstance(item, dict):
            raise ValueError(f'{at}: expected a mapping')
        unknown = set(item) - _ENTRY_KEYS
        if unknown:
            raise ValueError(f'{at}: unknown keys {sorted(unknown)} (allowed: '
                             f'{sorted(_ENTRY_KEYS)})')
        kind = item.get('type')
        if kind not in NODE_TYPES:
            raise ValueError(f'{at}: type must be one of {NODE_TYPES}, not {kind!r}')
        transforms = tuple(item.get('transforms') or ())
        if transforms and kind != STATIC:
            raise ValueError(f'{at}: only {STATIC} takes "transforms"')
        for t in transforms:
            if not isinstance(t, dict) or not t.get('parent') or not t.get('child'):
                raise ValueError(f'{at}: each transform needs parent and child, got {t!r}')
        params = item.get('parameters') or {}
        remaps = item.get('remappings') or {}
        if not isinstance(params, dict) or not isinstance(remaps, dict):
            raise ValueError(f'{at}: parameters and remappings must be mappings')
        entries.append(NodeEntry(kind, item.get('name'), item.get('namespace'),
                                 _flatten(params), {str(k): str(v) for k, v in remaps.items()},
                                 transforms))
    threads = data.get('threads')
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise ValueError(f'{where}: threads must be a positive integer, not {threads!r}')
    return BringupConfig(tuple(entries), threads)


def _coerce(entry: NodeEntry) -> dict[str, Any]:
    """Match YAML values to the declared parameter types (ints to floats, lists to text)."""
    values = dict(entry.parameters)
    if entry.type in ('diff_drive_sim', 'ackermann_sim'):
        cls = DiffDriveSim if entry.type == 'diff_drive_sim' else AckermannSim
        specs = {s.name: s for s in cls.parameter_specs()}
        for name, value in values.items():
            if name in specs:
                values[name] = specs[name].coerce(value)
    elif entry.type == 'drive_pattern':
        for name in _DRIVE_FLOATS:
            if isinstance(values.get(name), int) and not isinstance(values[name], bool):
                values[name] = float(values[name])
        if isinstance(values.get('segments'), list):
            values['segments'] = yaml.safe_dump(values['segments'], default_flow_style=True)
    return values


def _static_specs(entry: NodeEntry) -> list:
    from kin_ros.nodes.static_transform_publisher import StaticTransformSpec
    specs = []
    for t in entry.transforms:
        translation = [float(v) for v in t.get('translation', (0.0, 0.0, 0.0))]
        if 'rotation_rpy' in t and 'rotation_xyzw' in t:
            raise ValueError(f'transform {t["parent"]} -> {t["child"]}: give rotation_rpy or '
                             'rotation_xyzw, not both')
        if 'rotation_xyzw' in t:
            q = Quaternion.from_xyzw(*(float(v) for v in t['rotation_xyzw'])).normalized()
        else:
            q = Quaternion.from_rpy(*(float(v) for v in t.get('rotation_rpy', (0, 0, 0))))
        if len(translation) != 3 or not all(math.isfinite(v) for v in translation):
            raise ValueError(f'transform {t["parent"]} -> {t["child"]}: translation needs 3 '
                             f'finite numbers, got {translation}')
        specs.append(StaticTransformSpec(str(t['parent']), str(t['child']),
                                         Transform(q, translation)))
    return specs


def _factory(entry: NodeEntry) -> Callable[..., Node]:
    if entry.type == 'diff_drive_sim':
        return DiffDriveSim
    if entry.type == 'ackermann_sim':
        return AckermannSim
    if entry.type == 'drive_pattern':
        return DrivePattern
    from kin_ros.nodes.static_transform_publisher import StaticTransformPublisher
    specs = _static_specs(entry)
    return lambda node_name=None, **kw: StaticTransformPublisher(
        specs, node_name=node_name or STATIC, **kw)


def create_nodes(entries: Sequence[NodeEntry], context=None) -> list[Node]:
    """Create every node of a bringup config (raises ValueError naming the bad entry)."""
    nodes: list[Node] = []
    try:
        for i, entry in enumerate(entries):
            values = _coerce(entry)
            kwargs: dict[str, Any] = {
                'parameter_overrides': [Parameter(k, value=v) for k, v in values.items()],
                'context': context}
            if entry.namespace:
                kwargs['namespace'] = entry.namespace
            if entry.remappings:
                kwargs['cli_args'] = ['--ros-args'] + [
                    a for k, v in entry.remappings.items() for a in ('-r', f'{k}:={v}')]
            label = f'nodes[{i}] ({entry.type} {entry.namespace or ""}/{entry.name or ""})'
            try:
                node = _factory(entry)(entry.name, **kwargs)
            except (ValueError, TypeError, ParameterException) as err:
                raise ValueError(f'{label}: {err}') from None
            nodes.append(node)
            unknown = [k for k in values if not node.has_parameter(k)]
            if unknown:
                raise ValueError(f'{label}: unknown parameters {unknown}')
    except Exception:
        for node in nodes:
            node.destroy_node()
        raise
    return nodes


def main(args: Sequence[str] | None = None) -> int:
    """Run ``bringup CONFIG.yaml``: all nodes in one multithreaded executor."""
    return run('bringup', args, _start, parse=_parse)


def _parse(argv: list[str]) -> tuple[BringupConfig, int | None]:
    """Return the validated config file and the ``--threads`` option."""
    parser = ArgumentParser(prog='bringup', description=__doc__.split('\n')[0])
    parser.add_argument('config', help='bringup YAML (path or a name in config/)')
    parser.add_argument('--threads', type=int, default=None, help='executor threads')
    opts = parser.parse_args(argv)
    if opts.threads is not None and opts.threads < 1:
        parser.error('--threads must be >= 1')
    try:
        return load_config(opts.config), opts.threads
    except yaml.YAMLError as err:
        raise UsageError(' '.join(str(err).split())) from None


def _start(options: tuple[BringupConfig, int | None]) -> Spin:
    config, threads = options
    nodes = create_nodes(config.nodes)
    sims = sum(isinstance(n, (DiffDriveSim, AckermannSim)) for n in nodes)
    threads = threads or config.threads or 2 + sims
    print(f'bringup: {len(nodes)} nodes, {threads} threads', flush=True)
    return Spin(nodes, threads=threads)


if __name__ == '__main__':
    raise SystemExit(main())

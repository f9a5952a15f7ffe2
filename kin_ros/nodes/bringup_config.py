"""A bringup file read and validated: its nodes, fleets and threads (no rclpy).

The file's layout is ``kin_ros.nodes.bringup``'s; ``load_config`` turns it into a frozen
``BringupConfig`` (a ``ValueError`` names the bad entry), ``shard_config`` cuts one shard of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from kin_ros.paths import config_path

__all__ = ['BringupConfig', 'FleetEntry', 'NodeEntry', 'NODE_TYPES', 'RobotEntry', 'SIM_TYPES',
           'STATIC', 'flatten', 'load_config', 'shard_config']

STATIC = 'static_transform_publisher'
NODE_TYPES = ('diff_drive_sim', 'ackermann_sim', 'drive_pattern', STATIC)
_ENTRY_KEYS = {'type', 'name', 'namespace', 'parameters', 'remappings', 'transforms'}
_FLEET_KEYS = {'name', 'use_sim_time', 'parameter_services', 'world_frame', 'parameters',
               'robots'}
_GROUP_KEYS = {'type', 'count', 'prefix', 'start', 'namespaces', 'parameters', 'poses', 'drive'}
SIM_TYPES = ('diff_drive_sim', 'ackermann_sim')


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
class RobotEntry:
    """One robot of a fleet: its type, namespace and parameters (fleet's, group's, pose)."""

    type: str
    namespace: str
    parameters: dict[str, Any]
    drive: dict[str, Any] | None = None


@dataclass(frozen=True)
class FleetEntry:
    """A validated fleet: its node name, clock, services, world frame and robots."""

    name: str
    robots: tuple[RobotEntry, ...]
    use_sim_time: bool = False
    parameter_services: bool = True
    world_frame: str | None = None


@dataclass(frozen=True)
class BringupConfig:
    """A validated bringup file: nodes, fleets and the executor's thread count (None = auto)."""

    nodes: tuple[NodeEntry, ...]
    threads: int | None = None
    fleets: tuple[FleetEntry, ...] = ()


def flatten(params: dict[str, Any], prefix: str = '') -> dict[str, Any]:
    """Return nested parameter mappings as one, their keys joined with '.'."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(flatten(value, name + '.'))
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
    if not isinstance(data, dict) or not (isinstance(data.get('nodes'), list)
                                          or isinstance(data.get('fleets'), list)):
        raise ValueError(f'{where}: expected a mapping with a list under "nodes" or "fleets"')
    entries = []
    for i, item in enumerate(data.get('nodes') or []):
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
                                 flatten(params), {str(k): str(v) for k, v in remaps.items()},
                                 transforms))
    threads = data.get('threads')
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise ValueError(f'{where}: threads must be a positive integer, not {threads!r}')
    fleets = tuple(_load_fleet(item, f'{where}: fleets[{i}]')
                   for i, item in enumerate(data.get('fleets') or []))
    names = [r.namespace for f in fleets for r in f.robots]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f'{where}: robot namespaces used twice: {twice[:5]}')
    return BringupConfig(tuple(entries), threads, fleets)


def _poses(poses: Any, n: int, at: str) -> list[list[float]] | None:
    """Return n initial poses from a list or a grid spec (None: the parameters' own)."""
    if poses is None:
        return None
    if isinstance(poses, dict) and set(poses) == {'grid'} and isinstance(poses['grid'], dict):
        grid = poses['grid']
        unknown = set(grid) - {'columns', 'spacing', 'origin'}
        if unknown:
            raise ValueError(f'{at}: poses.grid takes columns, spacing, origin, not '
                             f'{sorted(unknown)}')
        columns = grid.get('columns', 10)
        spacing = float(grid.get('spacing', 1.0))
        x0, y0, yaw0 = (float(v) for v in grid.get('origin', (0.0, 0.0, 0.0)))
        if not isinstance(columns, int) or columns < 1:
            raise ValueError(f'{at}: poses.grid.columns must be a positive integer')
        return [[x0 + spacing * (k % columns), y0 + spacing * (k // columns), yaw0]
                for k in range(n)]
    if isinstance(poses, list) and len(poses) == n and all(
            isinstance(p, list) and len(p) == 3 for p in poses):
        return [[float(v) for v in p] for p in poses]
    raise ValueError(f'{at}: poses must be a list of {n} [x, y, yaw] or {{grid: {{columns, '
                     'spacing, origin}}}}')


def _load_fleet(item: Any, at: str) -> FleetEntry:
    if not isinstance(item, dict):
        raise ValueError(f'{at}: expected a mapping')
    unknown = set(item) - _FLEET_KEYS
    if unknown:
        raise ValueError(f'{at}: unknown keys {sorted(unknown)} (allowed: {sorted(_FLEET_KEYS)})')
    shared = item.get('parameters') or {}
    if not isinstance(shared, dict) or not isinstance(item.get('robots'), list):
        raise ValueError(f'{at}: needs a list under "robots" (and parameters as a mapping)')
    robots: list[RobotEntry] = []
    for g, group in enumerate(item['robots']):
        gat = f'{at}.robots[{g}]'
        if not isinstance(group, dict) or set(group) - _GROUP_KEYS:
            raise ValueError(f'{gat}: expected a mapping with keys from {sorted(_GROUP_KEYS)}')
        kind = group.get('type', 'diff_drive_sim')
        if kind not in SIM_TYPES:
            raise ValueError(f'{gat}: type must be one of {SIM_TYPES}, not {kind!r}')
        if 'namespaces' in group:
            spaces = group['namespaces']
            if not isinstance(spaces, list) or not spaces or 'count' in group:
                raise ValueError(f'{gat}: namespaces must be a non-empty list (without count)')
            spaces = [str(n).strip('/') for n in spaces]
        else:
            count, start = group.get('count'), group.get('start', 0)
            if not isinstance(count, int) or count < 1 or not isinstance(start, int):
                raise ValueError(f'{gat}: count must be a positive integer (or give '
                                 'namespaces)')
            prefix = str(group.get('prefix', 'r'))
            spaces = [f'{prefix}{start + k}' for k in range(count)]
        params = group.get('parameters') or {}
        drive = group.get('drive')
        if not isinstance(params, dict) or (drive is not None and not isinstance(drive, dict)):
            raise ValueError(f'{gat}: parameters and drive must be mappings')
        poses = _poses(group.get('poses'), len(spaces), gat)
        for k, ns in enumerate(spaces):
            values = {**flatten(shared), **flatten(params)}
            if poses is not None:
                values['initial_pose'] = poses[k]
            robots.append(RobotEntry(kind, ns, values, drive))
    world = item.get('world_frame')
    return FleetEntry(str(item.get('name', 'fleet_sim')), tuple(robots),
                      bool(item.get('use_sim_time', False)),
                      bool(item.get('parameter_services', True)),
                      str(world) if world else None)


def shard_config(config: BringupConfig, shard: int, shards: int) -> BringupConfig:
    """Return shard ``shard`` (1-based) of ``shards``: its block of every fleet's robots.

    The plain nodes run in shard 1 only. With ``publish_clock``, shard 1 publishes
    ``/clock`` and every other shard steps on it (``use_sim_time``).
    """
    if not 1 <= shard <= shards:
        raise ValueError(f'--shard {shard}/{shards}: need 1 <= K <= N')
    if shards == 1:
        return config
    fleets = []
    for f in config.fleets:
        n = len(f.robots)
        mine = tuple(r for j, r in enumerate(f.robots) if j * shards // n == shard - 1)
        if not mine:
            continue
        owns_clock = bool(mine[0].parameters.get('publish_clock', False))
        if owns_clock and shard > 1:
            mine = tuple(RobotEntry(r.type, r.namespace, {**r.parameters,
                                                          'publish_clock': False}, r.drive)
                         for r in mine)
        fleets.append(FleetEntry(f'{f.name}_{shard}', mine,
                                 f.use_sim_time or (owns_clock and shard > 1),
                                 f.parameter_services, f.world_frame))
    return BringupConfig(config.nodes if shard == 1 else (), config.threads, tuple(fleets))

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

A fleet (``fleets:``) is many robots stepped together by one loop (``kin_ros.nodes.fleet_sim``);
each robot is still a node of its own with the single simulator's parameters and topics::

    fleets:
      - name: fleet_sim             # optional: the fleet's node (/tf, /clock)
        use_sim_time: false         # optional: step on /clock
        parameter_services: true    # optional: false = no per-robot parameter services
        world_frame: world          # optional: static world -> <robot>/odom for every robot
        parameters: {publish_rate: 50}   # every robot's (nested mappings join with '.')
        robots:                     # groups of robots
          - type: diff_drive_sim    # diff_drive_sim | ackermann_sim
            count: 10               # namespaces r0 .. r9 (prefix, start) ...
            prefix: r
            start: 0
            # namespaces: [a, b]    # ... or a list of namespaces
            parameters: {wheel_separation_multiplier: 1.5}   # on top of the fleet's
            poses: {grid: {columns: 5, spacing: 1.0, origin: [0.0, 0.0, 0.0]}}
            # poses: [[x, y, yaw], ...]    # or one initial_pose per robot
            drive: {pattern: circle, speed: 0.3, size: 1.0, repeat: 0}  # optional driver

``bringup CONFIG --shard K/N`` runs the K-th of N shards: the K-th block of every fleet's
robots (in config order); the other nodes run in shard 1 only. With ``publish_clock`` shard 1
owns time and publishes ``/clock``; the other shards step on it (``use_sim_time``).

All other nodes share one executor; Ctrl-C stops them together. The file is read and
validated by ``kin_ros.nodes.bringup_config`` (no rclpy).
"""

from __future__ import annotations

import argparse
from functools import partial
import json
import math
from pathlib import Path
import threading
from typing import Any, Callable, Sequence

from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
import yaml

from kin_ros.geometry import Quaternion, Transform
from kin_ros.nodes.ackermann_sim import AckermannSim
from kin_ros.nodes.bringup_config import (
    NODE_TYPES,
    STATIC,
    BringupConfig,
    FleetEntry,
    NodeEntry,
    RobotEntry,
    flatten,
    load_config,
    shard_config,
)
from kin_ros.nodes.diff_drive_sim import DiffDriveSim
from kin_ros.nodes.drive_pattern import DrivePattern
from kin_ros.nodes.runtime import ArgumentParser, Spin, UsageError, run

__all__ = ['BringupConfig', 'FleetEntry', 'NodeEntry', 'NODE_TYPES', 'RobotEntry', 'create_fleet',
           'create_nodes', 'load_config', 'main', 'shard_config']

#: drive_pattern's float parameters (YAML may give them as integers).
_DRIVE_FLOATS = ('speed', 'size', 'turn_rate', 'rate', 'start_delay')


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


def create_fleet(fleet: FleetEntry, context=None) -> tuple[Any, list[Node]]:
    """Create a fleet's robot nodes, its node and its ``FleetSim``; return it and the nodes.

    The nodes an executor must spin come first: robots without parameter services (nothing
    for an executor) are last, from ``len(nodes) - sim.unspun`` on. Raises ValueError naming
    the bad robot.
    """
    from kin_ros.nodes.fleet_sim import ROBOT_TYPES, FleetSim
    lock = threading.Lock()
    nodes: list[Node] = []
    robots = []
    try:
        for r in fleet.robots:
            cls = ROBOT_TYPES[r.type]
            specs = {s.name: s for s in cls.parameter_specs()}
            unknown = sorted(k for k in r.parameters if k not in specs)
            if unknown:
                raise ValueError(f'{r.namespace}: unknown parameters {unknown}')
            overrides = [Parameter(k, value=specs[k].coerce(v)) for k, v in r.parameters.items()]
            overrides.append(Parameter('use_sim_time', value=fleet.use_sim_time))
            try:
                robot = cls('sim', lock=lock, parameter_services=fleet.parameter_services,
                            namespace=r.namespace, parameter_overrides=overrides,
                            context=context)
            except (ValueError, TypeError, ParameterException) as err:
                raise ValueError(f'{fleet.name} robot {r.namespace}: {err}') from None
            robots.append(robot)
            nodes.append(robot)
        node = Node(fleet.name, context=context, parameter_overrides=[
            Parameter('use_sim_time', value=fleet.use_sim_time)])
        nodes.append(node)
        from kin_ros.ros.rclpy_internals import detach_time_source
        detach_time_source(node)
        sim = FleetSim(robots, node, lock, use_sim_time=fleet.use_sim_time)
        if not fleet.parameter_services:
            sim.expose_parameters()
        if fleet.world_frame:
            from kin_ros.nodes.static_transform_publisher import (
                StaticTransformPublisher,
                StaticTransformSpec,
            )
            specs = [StaticTransformSpec(fleet.world_frame, r.config.odom_frame,
                                         Transform.identity()) for r in robots]
            nodes.append(StaticTransformPublisher(specs, node_name=f'{fleet.name}_world',
                                                  context=context))
        for r in fleet.robots:
            if r.drive:
                nodes.extend(create_nodes([NodeEntry('drive_pattern', 'driver', r.namespace,
                                                     flatten(r.drive))], context))
    except Exception:
        for n in nodes:
            n.destroy_node()
        raise
    spun = [n for n in nodes if not getattr(n, 'has_services', True)]
    sim.unspun = len(spun)
    return sim, [n for n in nodes if getattr(n, 'has_services', True)] + spun


def main(args: Sequence[str] | None = None) -> int:
    """Run ``bringup CONFIG.yaml``: the nodes in one executor, each fleet in its loop."""
    return run('bringup', args, _start, parse=_parse)


def _shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(v) for v in text.split('/'))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected K/N (e.g. 2/4), not {text!r}') from None
    if not 1 <= k <= n:
        raise argparse.ArgumentTypeError(f'{text}: need 1 <= K <= N')
    return k, n


def _parse(argv: list[str]) -> tuple[BringupConfig, int | None, str | None]:
    """Return the validated config (this shard's), ``--threads`` and ``--counts``."""
    parser = ArgumentParser(prog='bringup', description=__doc__.split('\n')[0])
    parser.add_argument('config', help='bringup YAML (path or a name in config/)')
    parser.add_argument('--threads', type=int, default=None, help='executor threads')
    parser.add_argument('--shard', type=_shard, default=(1, 1), metavar='K/N',
                        help="run the K-th of N shards of the config's fleets")
    parser.add_argument('--counts', default=None, metavar='FILE',
                        help='at exit, write the messages published per topic (JSON)')
    opts = parser.parse_args(argv)
    if opts.threads is not None and opts.threads < 1:
        parser.error('--threads must be >= 1')
    try:
        return shard_config(load_config(opts.config), *opts.shard), opts.threads, opts.counts
    except yaml.YAMLError as err:
        raise UsageError(' '.join(str(err).split())) from None


def _start(options: tuple[BringupConfig, int | None, str | None]) -> Spin:
    config, threads, counts = options
    nodes = create_nodes(config.nodes)
    quiet: list[Node] = []   # robots without services: nothing for the executor
    fleets = []
    try:
        for f in config.fleets:
            sim, fleet_nodes = create_fleet(f)
            fleets.append(sim)
            cut = len(fleet_nodes) - sim.unspun
            nodes.extend(fleet_nodes[:cut])
            quiet.extend(fleet_nodes[cut:])
    except Exception:
        for node in nodes + quiet:
            node.destroy_node()
        raise
    sims = sum(isinstance(n, (DiffDriveSim, AckermannSim)) for n in nodes)
    robots = sum(len(f.robots) for f in fleets)
    if fleets:
        threads = threads or config.threads or 1
        print(f'bringup: {len(nodes) + len(quiet)} nodes ({robots} robots in {len(fleets)} '
              f'fleets), {threads} threads', flush=True)
        return Spin(nodes, threads=threads, wake=1.0, foreground=partial(_run_fleets, fleets),
                    on_exit=partial(_finish_fleets, fleets, quiet, counts))
    threads = threads or config.threads or 2 + sims
    print(f'bringup: {len(nodes)} nodes, {threads} threads', flush=True)
    return Spin(nodes, threads=threads)


def _run_fleets(fleets: list, stop: threading.Event) -> None:
    """Run every fleet's loop (the first in this thread) until ``stop`` (also Ctrl-C's).

    ``run`` defers Ctrl-C in this foreground: a step is never cut between a robot's publish
    and its count (the ``--counts`` a recording is checked against).
    """
    others = [threading.Thread(target=f.run, args=(stop,), name=f'fleet{i}', daemon=True)
              for i, f in enumerate(fleets[1:], 1)]
    for t in others:
        t.start()
    try:
        fleets[0].run(stop)
    finally:
        stop.set()
        for t in others:
            t.join(timeout=5.0)


def _finish_fleets(fleets: list, quiet: list[Node], path: str | None, ending: Any) -> None:
    """Write ``--counts``; destroy the robot nodes that were not spun."""
    try:
        _write_counts(fleets, path)
    finally:
        for node in quiet:
            node.destroy_node()


def _write_counts(fleets: list, path: str | None) -> None:
    if path is None:
        return
    counts: dict[str, int] = {}
    for f in fleets:
        for topic, n in f.count_published().items():
            counts[topic] = counts.get(topic, 0) + n
    Path(path).write_text(json.dumps(counts, indent=0, sort_keys=True))


if __name__ == '__main__':
    raise SystemExit(main())

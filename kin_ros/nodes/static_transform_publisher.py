"""Publish static transforms on ``/tf_static``: Jazzy's flags, or many from a params file.

Command line (as tf2_ros's ``static_transform_publisher`` in Jazzy)::

    static_transform_publisher --x 0.1 --z 0.2 --yaw 1.57 --frame-id base_link \
        --child-frame-id laser

Many transforms (``config/static_transforms.yaml``, layout in ``docs/transforms.md``)::

    static_transform_publisher --ros-args --params-file config/static_transforms.yaml
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import sys
from typing import Iterable, Sequence

from geometry_msgs.msg import TransformStamped
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from kin_ros.geometry import Quaternion, Transform
from kin_ros.nodes.runtime import ArgumentParser, run
from kin_ros.ros.broadcasters import StaticTransformBroadcaster
from kin_ros.ros.conversions import to_transform_stamped

__all__ = ['StaticTransformSpec', 'StaticTransformPublisher', 'parse_command_line',
           'specs_from_parameters', 'main']


@dataclass(frozen=True)
class StaticTransformSpec:
    """One static transform ``T_parent_child`` (metres, unit quaternion)."""

    parent: str
    child: str
    transform: Transform

    def __post_init__(self):
        if not self.parent or not self.child:
            raise ValueError(f'static transform {self.parent!r} -> {self.child!r}: frame ids '
                             'must not be empty')
        if self.parent.lstrip('/') == self.child.lstrip('/'):
            raise ValueError(f'static transform {self.parent!r} -> {self.child!r}: parent and '
                             'child must differ')


def _rotation(rpy: Sequence[float] | None, xyzw: Sequence[float] | None,
              where: str) -> Quaternion:
    """Build the rotation from roll-pitch-yaw (radians) or a quaternion (x, y, z, w)."""
    if rpy is not None and xyzw is not None:
        raise ValueError(f'{where}: give a quaternion or roll/pitch/yaw, not both')
    if xyzw is not None:
        q = np.asarray(xyzw, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)):
            raise ValueError(f'{where}: a quaternion needs 4 finite values x y z w, got {xyzw}')
        norm = float(np.linalg.norm(q))
        if norm < 1e-9:
            raise ValueError(f'{where}: the quaternion {list(xyzw)} has zero length')
        return Quaternion.from_xyzw(*(q / norm))
    if rpy is not None:
        r = np.asarray(rpy, dtype=float)
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise ValueError(f'{where}: roll pitch yaw needs 3 finite values, got {rpy}')
        return Quaternion.from_rpy(float(r[0]), float(r[1]), float(r[2]))
    return Quaternion(1.0, 0.0, 0.0, 0.0)


def _translation(values: Sequence[float], where: str) -> np.ndarray:
    t = np.asarray(values, dtype=float)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f'{where}: translation needs 3 finite values x y z, got {values}')
    return t


def parse_command_line(argv: Sequence[str]) -> StaticTransformSpec | None:
    """Parse Jazzy's flags (ROS arguments removed); return None when no frames are given.

    Also accepts the deprecated positional forms ``x y z yaw pitch roll parent child`` and
    ``x y z qx qy qz qw parent child``.
    """
    parser = ArgumentParser(
        prog='static_transform_publisher',
        description='Publish a static transform T_parent_child on /tf_static '
                    '(translation in metres, angles in radians).')
    for name in ('x', 'y', 'z'):
        parser.add_argument(f'--{name}', type=float, default=None,
                            help=f'translation along {name} (m)')
    for name in ('qx', 'qy', 'qz', 'qw'):
        parser.add_argument(f'--{name}', type=float, default=None, help='quaternion component')
    for name in ('roll', 'pitch', 'yaw'):
        parser.add_argument(f'--{name}', type=float, default=None, help=f'{name} (rad)')
    parser.add_argument('--frame-id', help='parent frame (header.frame_id)')
    parser.add_argument('--child-frame-id', help='child frame (child_frame_id)')
    parser.add_argument('positional', nargs='*', help=argparse.SUPPRESS)
    a = parser.parse_args(list(argv))
    if a.positional:
        return _parse_positional(a.positional, parser)
    if a.frame_id is None and a.child_frame_id is None:
        return None
    if not a.frame_id or not a.child_frame_id:
        parser.error('both --frame-id and --child-frame-id are required')
    quat = [a.qx, a.qy, a.qz, a.qw]
    rpy = [a.roll, a.pitch, a.yaw]
    has_quat = any(v is not None for v in quat)
    has_rpy = any(v is not None for v in rpy)
    if has_quat and has_rpy:
        parser.error('cannot specify both a quaternion (--qx --qy --qz --qw) and Euler angles '
                     '(--roll --pitch --yaw)')
    xyzw = [0.0 if v is None else v for v in quat[:3]] + [1.0 if a.qw is None else a.qw]
    rpy_values = [0.0 if v is None else v for v in rpy]
    translation = [0.0 if v is None else v for v in (a.x, a.y, a.z)]
    where = f'{a.frame_id} -> {a.child_frame_id}'
    try:
        rotation = _rotation(rpy_values if has_rpy else None, xyzw if has_quat else None, where)
        return StaticTransformSpec(a.frame_id, a.child_frame_id,
                                   Transform(rotation, _translation(translation, where)))
    except ValueError as err:
        parser.error(str(err))


def _parse_positional(values: list[str], parser: argparse.ArgumentParser) -> StaticTransformSpec:
    if len(values) not in (8, 9):
        parser.error('positional form: x y z yaw pitch roll parent child, or '
                     'x y z qx qy qz qw parent child')
    try:
        numbers = [float(v) for v in values[:-2]]
    except ValueError:
        parser.error(f'positional form: expected numbers before the frame ids, got {values}')
    print('[WARN] positional arguments are deprecated; use --x --y --z --roll --pitch --yaw '
          '(or --qx --qy --qz --qw) --frame-id --child-frame-id', file=sys.stderr)
    parent, child = values[-2:]
    if len(numbers) == 6:
        yaw, pitch, roll = numbers[3:6]
        rotation = _rotation([roll, pitch, yaw], None, f'{parent} -> {child}')
    else:
        rotation = _rotation(None, numbers[3:7], f'{parent} -> {child}')
    return StaticTransformSpec(parent, child, Transform(rotation, np.array(numbers[:3])))


_DYNAMIC = ParameterDescriptor(dynamic_typing=True)


def specs_from_parameters(node: Node) -> list[StaticTransformSpec]:
    """Read ``transforms.names`` and ``transforms.<name>.{parent,child,translation,...}``.

    Per name: ``parent`` and ``child`` (strings), ``translation`` ([x, y, z] m, default zero),
    and at most one of ``rotation_rpy`` ([roll, pitch, yaw] rad) or ``rotation_xyzw``
    ([x, y, z, w]); identity rotation when neither is given.
    """
    names = node.declare_parameter(
        'transforms.names', Parameter.Type.STRING_ARRAY,
        ParameterDescriptor(description='names of the static transforms to publish')).value
    specs = []
    for name in names or []:
        prefix = f'transforms.{name}.'
        values = {}
        for key in ('parent', 'child', 'translation', 'rotation_rpy', 'rotation_xyzw'):
            param = node.declare_parameter(prefix + key, None, _DYNAMIC)
            values[key] = param.value
        where = f'parameter transforms.{name}'
        if not values['parent'] or not values['child']:
            raise ValueError(f'{where}: needs parent and child frame ids')
        translation = _translation(
            values['translation'] if values['translation'] is not None else [0.0, 0.0, 0.0],
            where)
        rotation = _rotation(
            None if values['rotation_rpy'] is None else list(values['rotation_rpy']),
            None if values['rotation_xyzw'] is None else list(values['rotation_xyzw']), where)
        specs.append(StaticTransformSpec(str(values['parent']), str(values['child']),
                                         Transform(rotation, translation)))
    return specs


class StaticTransformPublisher(Node):
    """A node that publishes static transforms once, transient-local, and keeps them.

    ``specs`` come from code or the command line; the node adds those of its ``transforms.*``
    parameters. Usable in-process (``bringup``): construct, add to an executor.
    """

    def __init__(self, specs: Iterable[StaticTransformSpec] = (), *,
                 node_name: str = 'static_transform_publisher', **node_kwargs):
        """Create the node and publish every transform."""
        super().__init__(node_name, **node_kwargs)
        self.specs = list(specs) + specs_from_parameters(self)
        self.broadcaster = StaticTransformBroadcaster(self)
        stamp_ns = self.get_clock().now().nanoseconds
        self.broadcaster.send_transform(self.messages(stamp_ns))
        for spec in self.specs:
            t, q = spec.transform.translation, spec.transform.rotation
            self.get_logger().info(
                f'{spec.parent} -> {spec.child}: translation [{t[0]:g}, {t[1]:g}, {t[2]:g}] m, '
                f'rotation xyzw [{q.x:g}, {q.y:g}, {q.z:g}, {q.w:g}]')
        if not self.specs:
            self.get_logger().warning('no static transforms given (flags or transforms.names)')

    def messages(self, stamp_ns: int) -> list[TransformStamped]:
        """Return the held transforms as messages stamped ``stamp_ns``."""
        return [to_transform_stamped(s.transform, s.parent, s.child, stamp_ns)
                for s in self.specs]

    def add(self, spec: StaticTransformSpec) -> None:
        """Add or replace (same child) one static transform and publish it."""
        self.specs = [s for s in self.specs if s.child != spec.child] + [spec]
        stamp_ns = self.get_clock().now().nanoseconds
        self.broadcaster.send_transform(
            to_transform_stamped(spec.transform, spec.parent, spec.child, stamp_ns))


def main(args: Sequence[str] | None = None) -> int:
    """Run ``static_transform_publisher``; exit status 2 on bad arguments or parameters."""
    return run('static_transform_publisher', args, _start, parse=parse_command_line)


def _start(spec: StaticTransformSpec | None) -> StaticTransformPublisher:
    return StaticTransformPublisher([spec] if spec else [], node_name=_default_name(spec))


def _default_name(spec: StaticTransformSpec | None) -> str:
    """Name the node after its transform, as tf2_ros makes each one unique."""
    if spec is None:
        return 'static_transform_publisher'
    safe = ''.join(c if c.isalnum() else '_' for c in f'{spec.parent}_{spec.child}')
    return f'static_transform_publisher_{safe}'[:200]


if __name__ == '__main__':
    raise SystemExit(main())

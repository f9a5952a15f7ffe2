"""Drive a pattern on ``cmd_vel``: ``ros2 run kin_ros drive_pattern --ros-args -p pattern:=...``.

Patterns (``size`` in metres, ``speed`` in m/s): ``circle`` (radius ``size``), ``square``
(side ``size``, turning in place at ``turn_rate``: differential drive only),
``figure_eight`` (two loops of radius ``size``), ``lane_change`` (a lateral offset of
``size``), or ``segments``: a list of ``[v, w, duration]`` triples (m/s, rad/s, s) given as
YAML text (``"[[0.2, 0.0, 2.0], [0.2, 0.5, 3.1]]"``) or a flat number list. The pattern runs
``repeat`` times (0 = forever), then the node publishes zero and stays idle.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile
import yaml

from kin_ros.nodes.runtime import run_node
from kin_ros.ros.conversions import twist_msg

__all__ = ['Segment', 'PATTERNS', 'pattern_segments', 'parse_segments', 'PatternPlayer',
           'DrivePattern', 'main']

PATTERNS = ('circle', 'square', 'figure_eight', 'lane_change', 'segments')
#: Heading change (rad) of each of the two arcs of a lane change.
LANE_CHANGE_ANGLE = 0.4
#: Seconds of zero commands published after the pattern ends.
STOP_PERIOD = 0.5


@dataclass(frozen=True)
class Segment:
    """Hold ``v`` (m/s) and ``w`` (rad/s) for ``duration`` seconds."""

    v: float
    w: float
    duration: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.v) and math.isfinite(self.w)):
            raise ValueError(f'segment {self}: v and w must be finite')
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f'segment {self}: duration must be > 0 s')


def pattern_segments(pattern: str, speed: float = 0.2, size: float = 1.0,
                     turn_rate: float = 0.5) -> list[Segment]:
    """Return the segments of a named pattern (one lap), starting from the robot's pose."""
    if not (speed > 0.0 and size > 0.0 and turn_rate > 0.0):
        raise ValueError(f'speed {speed}, size {size} and turn_rate {turn_rate} must be > 0')
    if pattern == 'circle':
        return [Segment(speed, speed / size, 2 * math.pi * size / speed)]
    if pattern == 'figure_eight':
        lap = 2 * math.pi * size / speed
        return [Segment(speed, speed / size, lap), Segment(speed, -speed / size, lap)]
    if pattern == 'square':
        side = Segment(speed, 0.0, size / speed)
        corner = Segment(0.0, turn_rate, 0.5 * math.pi / turn_rate)
        return [side, corner] * 4
    if pattern == 'lane_change':
        # Two arcs of radius r turning by +-theta shift the robot sideways by 2 r (1 - cos).
        theta = LANE_CHANGE_ANGLE
        radius = size / (2.0 * (1.0 - math.cos(theta)))
        w = speed / radius
        straight = Segment(speed, 0.0, 2.0 * size / speed)
        return [straight, Segment(speed, w, theta / w), Segment(speed, -w, theta / w),
                straight]
    raise ValueError(f'unknown pattern {pattern!r}: use one of {PATTERNS}')


def parse_segments(value: Any) -> list[Segment]:
    """Parse segments from YAML text, a list of triples, or a flat list of numbers."""
    if isinstance(value, str):
        value = yaml.safe_load(value) if value.strip() else []
    items = list(value or [])
    if items and all(isinstance(v, (int, float)) for v in items):
        if len(items) % 3:
            raise ValueError(f'a flat segment list needs v, w, duration triples; got '
                             f'{len(items)} numbers')
        items = [items[i:i + 3] for i in range(0, len(items), 3)]
    segments = []
    for item in items:
        if isinstance(item, dict):
            segments.append(Segment(float(item['v']), float(item['w']),
                                    float(item['duration'])))
        elif isinstance(item, Sequence) and len(item) == 3:
            segments.append(Segment(*(float(x) for x in item)))
        else:
            raise ValueError(f'segment {item!r}: expected [v, w, duration]')
    if not segments:
        raise ValueError('pattern segments needs at least one [v, w, duration] segment')
    return segments


class PatternPlayer:
    """Look up the command of a segment list at time ``t`` (s) after the start."""

    def __init__(self, segments: Sequence[Segment], repeat: int = 1) -> None:
        self.segments = list(segments)
        self.repeat = int(repeat)
        self.lap = sum(s.duration for s in self.segments)

    @property
    def duration(self) -> float:
        """Return the total duration (s); inf when repeating forever."""
        return math.inf if self.repeat <= 0 else self.lap * self.repeat

    def command_at(self, t: float) -> tuple[float, float] | None:
        """Return (v, w) at ``t`` seconds, (0, 0) before the start, None once finished."""
        if t < 0.0:
            return (0.0, 0.0)
        if t >= self.duration:
            return None
        t = math.fmod(t, self.lap)
        for seg in self.segments:
            if t < seg.duration:
                return (seg.v, seg.w)
            t -= seg.duration
        return (self.segments[-1].v, self.segments[-1].w)


def _desc(text: str, low: float | None = None, high: float | None = None,
          read_only: bool = True, integer: bool = False) -> ParameterDescriptor:
    d = ParameterDescriptor(description=text, read_only=read_only)
    if low is not None and integer:
        d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    elif low is not None:
        d.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    return d


class DrivePattern(Node):
    """Publish a pattern's commands on ``cmd_vel`` at ``rate`` Hz (node clock time)."""

    def __init__(self, node_name: str | None = None, **node_kwargs: Any) -> None:
        """Declare the parameters, build the pattern and start the timer."""
        super().__init__(node_name or 'drive_pattern', **node_kwargs)
        p = {
            'pattern': self.declare_parameter(
                'pattern', 'circle', _desc('one of: ' + ', '.join(PATTERNS))).value,
            'speed': self.declare_parameter(
                'speed', 0.2, _desc('forward speed [m/s]', 0.001, 100.0)).value,
            'size': self.declare_parameter(
                'size', 1.0, _desc('circle/loop radius, square side, lane offset [m]',
                                   0.001, 1000.0)).value,
            'turn_rate': self.declare_parameter(
                'turn_rate', 0.5, _desc('turning rate at square corners [rad/s]', 0.001,
                                        100.0)).value,
            'segments': self.declare_parameter(
                'segments', '', ParameterDescriptor(
                    description='[[v, w, duration], ...] as YAML text, or a flat list',
                    dynamic_typing=True, read_only=True)).value,
            'repeat': self.declare_parameter(
                'repeat', 1, _desc('laps to drive; 0 = forever', 0, 1000000,
                                   integer=True)).value,
            'rate': self.declare_parameter(
                'rate', 20.0, _desc('command rate [Hz]', 0.1, 1000.0)).value,
            'start_delay': self.declare_parameter(
                'start_delay', 0.0, _desc('wait before the first command [s]', 0.0,
                                          3600.0)).value,
            'wait_for_subscriber': self.declare_parameter(
                'wait_for_subscriber', True, _desc('start once cmd_vel has a subscriber')).value,
            'use_stamped': self.declare_parameter(
                'use_stamped', False, _desc('publish TwistStamped instead of Twist')).value,
            'frame_id': self.declare_parameter(
                'frame_id', 'base_link', _desc('header.frame_id of TwistStamped')).value,
        }
        if p['pattern'] == 'segments':
            segments = parse_segments(p['segments'])
        else:
            segments = pattern_segments(p['pattern'], p['speed'], p['size'], p['turn_rate'])
        self.player = PatternPlayer(segments, p['repeat'])
        self.params = p
        self.stamped = bool(p['use_stamped'])
        self.pub = self.create_publisher(TwistStamped if self.stamped else Twist, 'cmd_vel',
                                         QoSProfile(depth=10))
        self._start_ns: int | None = None
        self._done_ns: int | None = None
        self.timer = self.create_timer(1.0 / p['rate'], self._tick)
        self.get_logger().info(
            f"pattern {p['pattern']}: {len(segments)} segments, lap {self.player.lap:.2f} s, "
            f"repeat {p['repeat'] or 'forever'}")

    def _publish(self, v: float, w: float, now_ns: int) -> None:
        self.pub.publish(twist_msg(v, w, stamped=self.stamped, stamp_ns=now_ns,
                                   frame_id=self.params['frame_id']))

    def _tick(self) -> None:
        try:
            self._tick_once()
        except Exception:
            if self.context.ok():
                raise

    def _tick_once(self) -> None:
        now = self.get_clock().now().nanoseconds
        if now <= 0:
            return  # use_sim_time and no /clock yet
        if self._start_ns is None:
            if self.params['wait_for_subscriber'] and self.pub.get_subscription_count() == 0:
                return
            self._start_ns = now + int(self.params['start_delay'] * 1e9)
        if self._done_ns is not None:
            if (now - self._done_ns) * 1e-9 < STOP_PERIOD:
                self._publish(0.0, 0.0, now)
            else:
                self.timer.cancel()
            return
        cmd = self.player.command_at((now - self._start_ns) * 1e-9)
        if cmd is None:
            self._done_ns = now
            self.get_logger().info('pattern done: stopping')
            cmd = (0.0, 0.0)
        self._publish(*cmd, now)


def main(args: Sequence[str] | None = None) -> int:
    """Run ``drive_pattern`` (exit status 2 on invalid parameters)."""
    return run_node(DrivePattern, args, 'drive_pattern')


if __name__ == '__main__':
    raise SystemExit(main())

"""Play a recording back with its timing and QoS: ``mcap_replay PATH [--rate R] [--loop] ...``.

Every topic is published with the QoS its publishers offered when it was recorded
(``offered_qos_profiles``, adapted as ``ros2 bag play`` does); transient-local topics keep every
recorded message in their history, so a node that starts later still receives all static
transforms. Messages go out raw (the recorded CDR bytes), at ``log_time`` spacing divided by
``rate``. A thread reads ahead into a bounded queue so that playback does not starve.

Controls: the space key pauses and resumes (when stdin is a terminal); the service ``~/pause``
(``std_srvs/srv/SetBool``: true pauses, false resumes); the parameter ``rate`` (float > 0, or 0 for
as fast as possible) can be changed while playing. ``--clock [HZ]`` publishes ``/clock``
(``rosgraph_msgs/msg/Clock``) from the recording's time.

``--topics`` and ``--remap`` take recorded names exactly (as rosbag2 matches them), or the same
name with a leading ``/`` added or left out; a name that matches nothing is an error (exit 2).
``--wait-for-subscribers N`` waits only for the topics that will publish, at most
``--wait-timeout`` seconds. A topic whose type is not installed cannot be published by rclpy
(docs/mcap.md says why): it is skipped with a warning, and when nothing is playable the node
exits 1 naming the packages to install.

Topic selection, read-ahead, pacing, loop, rate, start offset and the progress line are
``kin_ros.bag.replay`` (no rclpy); this node creates the publishers, the service, the parameter
and ``/clock`` around them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import sys
import threading
import time
from typing import Iterable, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

from kin_ros.bag.errors import BagError
from kin_ros.bag.qos_yaml import profile_to_qos, replay_profile
from kin_ros.bag.reader import summary
from kin_ros.bag.replay import (
    PlaybackClock,
    Player,
    ReplayProgress,
    SelectionError,
    SpaceKey,
    TopicSelection,
    match_topic,
    select_topics,
    topics_that_publish,
)
from kin_ros.interfaces.errors import InterfaceError
from kin_ros.interfaces.types import message_class
from kin_ros.nodes.runtime import ArgumentParser, Ending, Spin, UsageError, run

__all__ = ['REPLAY_FAILURES', 'McapReplay', 'ReplayConfig', 'ReplayError', 'main',
           'match_topic', 'parse_command_line', 'resolve_topics', 'start_replay']


@dataclass(frozen=True)
class ReplayConfig:
    """Playback options; times in seconds."""

    path: str
    rate: float = 1.0
    loop: bool = False
    start_offset: float = 0.0
    delay: float = 0.0
    topics: tuple[str, ...] = ()
    remap: dict[str, str] = field(default_factory=dict)
    clock_hz: float = 0.0
    start_paused: bool = False
    progress: bool = True
    wait_for_subscribers: int = 0
    wait_timeout: float = 30.0
    #: Also play the topics this regular expression finds (re.search), as ``ros2 bag play -e``.
    regex: str | None = None
    #: Never play the topics this regular expression finds.
    exclude_regex: str | None = None
    #: Never play these (recorded names; a name that matches nothing is ignored).
    exclude_topics: tuple[str, ...] = ()
    #: Pause and resume with the space key when stdin is a terminal.
    keyboard: bool = True
    #: Recorded topic -> the publisher QoS to use instead of one adapted from the offers.
    qos_overrides: dict[str, QoSProfile] = field(default_factory=dict)


class ReplayError(UsageError):
    """The command line asks for something the recording cannot give (one line, exit 2)."""


def parse_command_line(argv: Sequence[str]) -> ReplayConfig:
    """Parse the non-ROS arguments of ``mcap_replay``."""
    parser = ArgumentParser(
        prog='mcap_replay', description='Play an MCAP recording back with its timing and QoS.')
    parser.add_argument('path', help='a .mcap file or a rosbag2 bag directory')
    parser.add_argument('-r', '--rate', type=float, default=1.0,
                        help='speed factor (default 1.0; 0 plays as fast as possible)')
    parser.add_argument('-l', '--loop', action='store_true', help='start over at the end')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds of the recording')
    parser.add_argument('-d', '--delay', type=float, default=0.0, metavar='S',
                        help='wait S seconds after creating the publishers')
    parser.add_argument('--topics', nargs='+', default=[],
                        help='play only these topics (recorded names, as `kin_ros bag info` '
                        'prints them; a leading / may be added or left out)')
    parser.add_argument('--remap', nargs='+', default=[], metavar='FROM:=TO',
                        help='publish recorded topic FROM as TO')
    parser.add_argument('--clock', nargs='?', type=float, const=40.0, default=0.0,
                        metavar='HZ', help='publish /clock at HZ (default 40)')
    parser.add_argument('-p', '--start-paused', action='store_true',
                        help='start paused (space or ~/pause resumes)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='before playing, wait until every topic that will publish has N '
                        'matched subscribers')
    parser.add_argument('--wait-timeout', type=float, default=30.0, metavar='S',
                        help='give up waiting for subscribers after S seconds and play '
                        '(default 30)')
    parser.add_argument('--no-progress', action='store_true', help='do not draw the progress bar')
    ns = parser.parse_args(list(argv))
    if not 0 <= ns.rate < float('inf'):
        parser.error('--rate must be a number >= 0')
    if not min(ns.start_offset, ns.delay, ns.clock, ns.wait_timeout) >= 0:
        parser.error('--start-offset, --delay, --clock and --wait-timeout must be >= 0')
    remap = {}
    for rule in ns.remap:
        src, sep, dst = rule.partition(':=')
        if not sep or not src or not dst:
            parser.error(f'--remap {rule!r}: write FROM:=TO')
        remap[src] = dst
    return ReplayConfig(path=ns.path, rate=ns.rate, loop=ns.loop, start_offset=ns.start_offset,
                        delay=ns.delay, topics=tuple(ns.topics),
                        remap=remap, clock_hz=ns.clock, start_paused=ns.start_paused,
                        progress=not ns.no_progress,
                        wait_for_subscribers=max(0, ns.wait_for_subscribers),
                        wait_timeout=ns.wait_timeout)


def resolve_topics(config: ReplayConfig, recorded: Iterable[str]
                   ) -> tuple[set[str] | None, dict[str, str]]:
    """Return (recorded topics to play or None for all, recorded name -> output name).

    ``ReplayError`` names every ``--topics`` or ``--remap`` name that matches nothing
    (``kin_ros.bag.replay.select_topics``).
    """
    selection = TopicSelection(topics=config.topics, regex=config.regex,
                               exclude_regex=config.exclude_regex,
                               exclude_topics=config.exclude_topics, remap=config.remap)
    try:
        return select_topics(selection, recorded, config.path)
    except SelectionError as err:
        raise ReplayError(str(err)) from None


class McapReplay(Node):
    """Publishers, the ``~/pause`` service and the ``rate`` parameter over a ``PlaybackClock``."""

    def __init__(self, config: ReplayConfig):
        super().__init__('mcap_replay')
        self.config = config
        self.info = summary(config.path)
        wanted, remap = resolve_topics(config, self.info.topics)
        self.publishers_by_topic = {}
        self.latched: set[str] = set()
        self.missing_types: dict[str, list[str]] = {}   # type -> topics not playable
        for name, topic in sorted(self.info.topics.items()):
            if wanted is not None and name not in wanted:
                continue
            try:
                cls = message_class(topic.type)
            except InterfaceError:
                self.missing_types.setdefault(topic.type, []).append(name)
                self.get_logger().warning(
                    f'not playing {name}: type {topic.type} is not installed (rclpy can only '
                    f'publish a type whose Python package is installed; see docs/mcap.md)')
                continue
            qos = config.qos_overrides.get(match_topic(name, config.qos_overrides) or '')
            if qos is None:
                qos = profile_to_qos(replay_profile(topic.qos_profiles, topic.count))
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                self.latched.add(name)
            out = remap.get(name, name)
            self.publishers_by_topic[name] = self.create_publisher(cls, out, qos)
        if not self.publishers_by_topic and self.missing_types:
            packages = sorted({t.split('/')[0] for t in self.missing_types})
            types = ', '.join(sorted(self.missing_types))
            raise BagError(f'nothing to play: no recorded type is installed; install '
                           f'{", ".join(packages)} (types {types})', config.path)
        self.clock = PlaybackClock(self.info.start_ns, start_offset_s=config.start_offset,
                                   rate=config.rate, paused=config.start_paused)
        self.declare_parameter('rate', config.rate, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE,
            description='playback speed factor; 0 plays as fast as possible',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)]))
        self.add_on_set_parameters_callback(self._on_parameters)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self._clock_pub = None
        if config.clock_hz > 0:
            self._clock_pub = self.create_publisher(Clock, '/clock', QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE))
            self.create_timer(1.0 / config.clock_hz, self._publish_clock)

    def topics_that_publish(self) -> list[str]:
        """Return the topics that will publish at least one message (after the start offset)."""
        return topics_that_publish(self.info.topics, self.publishers_by_topic, self.latched,
                                   self.clock.start_ns)

    def wait_for_subscribers(self, n: int, stop: threading.Event, timeout: float = 30.0
                             ) -> list[str]:
        """Wait until each topic that will publish has ``n`` matched subscriptions.

        Logs what it waits for; returns the topics still short of ``n`` when ``timeout``
        (seconds) ran out or playback is stopping ([] when all are matched).
        """
        topics = self.topics_that_publish()
        if not topics:
            return []
        self.get_logger().info(f'waiting up to {timeout:g} s for {n} subscriber(s) on each of: '
                               f'{", ".join(topics)}')
        deadline = time.monotonic() + timeout
        while True:
            waiting = [t for t in topics
                       if self.publishers_by_topic[t].get_subscription_count() < n]
            if not waiting:
                return []
            if stop.is_set() or time.monotonic() >= deadline:
                if not stop.is_set():
                    self.get_logger().warning(
                        f'gave up waiting after {timeout:g} s: fewer than {n} subscriber(s) on '
                        f'{", ".join(waiting)}; playing anyway')
                return waiting
            stop.wait(0.05)

    # -- controls -----------------------------------------------------------------------------
    def _on_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == 'rate':
                value = float(p.value)
                if value < 0:
                    return SetParametersResult(successful=False, reason='rate must be >= 0')
                self.set_rate(value)
        return SetParametersResult(successful=True)

    def _on_pause(self, request, response):
        self.set_paused(bool(request.data))
        response.success = True
        response.message = 'paused' if self.paused else 'playing'
        return response

    @property
    def paused(self) -> bool:
        """Whether playback is paused."""
        return self.clock.paused

    @property
    def rate(self) -> float:
        """Return the current speed factor (0: as fast as possible)."""
        return self.clock.rate

    def set_paused(self, paused: bool) -> None:
        """Pause or resume; timing continues from the recording time reached."""
        self.clock.set_paused(paused)

    def toggle_pause(self) -> None:
        """Flip between paused and playing."""
        self.clock.toggle_pause()

    def set_rate(self, rate: float) -> None:
        """Change the speed factor from the recording time reached on."""
        self.clock.set_rate(rate)

    def _publish_clock(self) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(self.clock.now_ns(), 1_000_000_000)
        self._clock_pub.publish(msg)


def play(node: McapReplay, stop: threading.Event) -> int:
    """Publish the recording (``kin_ros.bag.replay.Player``); return the messages published."""
    config = node.config
    publishers = node.publishers_by_topic
    progress = (ReplayProgress(node.clock, node.info.start_ns, node.info.duration_ns)
                if config.progress else None)
    player = Player(config.path, {topic: pub.publish for topic, pub in publishers.items()},
                    node.clock, latched=node.latched, loop=config.loop, progress=progress)
    count = player.run(stop)
    # Reliable readers may not have taken the last samples yet: let them, briefly.
    deadline = time.monotonic() + 2.0
    for pub in publishers.values():
        remaining = deadline - time.monotonic()
        if remaining <= 0 or stop.is_set():
            break
        pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))
    return count


def main(args: Sequence[str] | None = None) -> int:
    """Run ``mcap_replay``: exit 0 played or interrupted, 1 unreadable, 2 bad arguments."""
    return run('mcap_replay', args, start_replay, parse=parse_command_line,
               failures=REPLAY_FAILURES)


#: What ends a player with one line and exit status 1.
REPLAY_FAILURES = (BagError,)


def start_replay(config: ReplayConfig) -> Spin:
    """Create the node; play in the main thread while a thread spins (services, /clock)."""
    node = McapReplay(config)
    keyboard = SpaceKey(node.toggle_pause) if config.keyboard and SpaceKey.available() else None
    if keyboard is not None:
        keyboard.start()

    def foreground(stop: threading.Event) -> int:
        if config.wait_for_subscribers:
            node.wait_for_subscribers(config.wait_for_subscribers, stop, config.wait_timeout)
        if config.delay > 0:
            stop.wait(config.delay)
        began = time.monotonic()
        count = play(node, stop)
        print(f'mcap_replay: published {count} messages from {config.path} in '
              f'{time.monotonic() - began:.3f} s', file=sys.stderr)
        return 0

    def finish(ending: Ending) -> None:
        if keyboard is not None:
            keyboard.restore()
    return Spin([node], threads=2, foreground=foreground, on_exit=finish)


if __name__ == '__main__':
    raise SystemExit(main())

"""Record topics to MCAP in rosbag2 Jazzy's layout: ``mcap_record -o PATH [TOPIC ... | -a]``.

Subscriptions are raw (the CDR bytes are written as received, never deserialized). Each message's
``log_time`` is its receive time and ``publish_time`` its source timestamp, both from the message
info rclpy passes to a two-argument callback (``received_timestamp``, ``source_timestamp``).
Topics are found by polling the graph every 0.5 s, so with ``-a`` topics that appear later are
recorded too. Each subscription asks for what every publisher offers (reliable only if all are,
transient-local only if all are, as rosbag2 does), so latched messages (``/tf_static``) are
recorded even when they were published before the recorder started.

Where the recorder falls behind, DDS drops the oldest queued messages (keep-last) without
telling it; for every topic with one publisher the recorder sees the gaps in the publication
sequence numbers and says so while recording (a warning with the topics and counts, at most
once per status period) and at the end.

SIGINT or SIGTERM finish the file(s) and ``metadata.yaml``; chunks are flushed every 0.5 s, so a
SIGKILL loses at most about that much (``kin_ros bag recover`` makes the file valid again).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import re
import sys
import time
from typing import Sequence

from rclpy.node import Node
from rclpy.qos import QoSProfile

from kin_ros.bag.errors import BagError
from kin_ros.bag.progress import StatusLine, record_line
from kin_ros.bag.qos_yaml import qos_to_dict
from kin_ros.bag.writer import BagWriter
from kin_ros.interfaces.definitions import message_definition
from kin_ros.interfaces.discovery import TopicDiscovery
from kin_ros.interfaces.errors import InterfaceError
from kin_ros.interfaces.qos import adapt_to_offers
from kin_ros.interfaces.types import message_class
from kin_ros.nodes.runtime import ArgumentParser, Ending, Spin, run
from kin_ros.ros.rclpy_internals import drain

__all__ = ['RECORD_FAILURES', 'RecordConfig', 'McapRecorder', 'parse_command_line', 'main',
           'start_recording']

DISCOVERY_PERIOD = 0.5
FLUSH_PERIOD = 0.25
SUBSCRIPTION_DEPTH = 1000


@dataclass(frozen=True)
class RecordConfig:
    """What to record and where; sizes in bytes, durations in seconds."""

    output: str
    topics: tuple[str, ...] = ()
    all_topics: bool = False
    exclude: str | None = None
    compression: str = 'zstd'
    max_bag_size: int = 0
    max_bag_duration: float = 0.0
    include_hidden: bool = False
    status_period: float = 1.0
    #: Also record the topics this regular expression finds (re.search), as ``ros2 bag -e``.
    regex: str | None = None
    #: Never record these (absolute names).
    exclude_topics: tuple[str, ...] = ()
    #: Topic -> the subscription QoS to use instead of one matching the offers.
    qos_overrides: dict[str, QoSProfile] = field(default_factory=dict)


def parse_command_line(argv: Sequence[str]) -> RecordConfig:
    """Parse the non-ROS arguments of ``mcap_record``."""
    parser = ArgumentParser(
        prog='mcap_record', description='Record ROS 2 topics to MCAP (rosbag2 Jazzy layout).')
    parser.add_argument('topics', nargs='*', help='topics to record')
    parser.add_argument('-a', '--all', action='store_true', dest='all_topics',
                        help='record every topic, including ones that appear later')
    parser.add_argument('-o', '--output', default=None,
                        help='bag directory, or a file name ending in .mcap '
                             '(default rosbag2_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('-e', '--exclude', default=None, metavar='REGEX',
                        help='skip topics matching this regular expression')
    parser.add_argument('--compression', choices=('zstd', 'none'), default='zstd',
                        help='chunk compression (default zstd)')
    parser.add_argument('--max-bag-size', type=int, default=0, metavar='BYTES',
                        help='start a new file after this many bytes (0: never)')
    parser.add_argument('--max-bag-duration', type=float, default=0.0, metavar='SECONDS',
                        help='start a new file after this many seconds (0: never)')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='with -a, also record hidden topics (a name part starting with _)')
    ns = parser.parse_args(list(argv))
    if not ns.topics and not ns.all_topics:
        parser.error('name topics to record, or -a for all')
    if ns.topics and ns.all_topics:
        parser.error('give topics or -a, not both')
    if ns.max_bag_size < 0 or ns.max_bag_duration < 0:
        parser.error('--max-bag-size and --max-bag-duration must be >= 0')
    if ns.exclude:
        try:
            re.compile(ns.exclude)
        except re.error as err:
            parser.error(f'--exclude {ns.exclude!r} is not a regular expression: {err}')
    output = ns.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    topics = tuple(t if t.startswith('/') else '/' + t for t in ns.topics)
    return RecordConfig(output=output, topics=topics, all_topics=ns.all_topics,
                        exclude=ns.exclude, compression=ns.compression,
                        max_bag_size=ns.max_bag_size, max_bag_duration=ns.max_bag_duration,
                        include_hidden=ns.include_hidden_topics)


def request_qos(offers: list[QoSProfile]) -> QoSProfile | None:
    """Return the subscription QoS that matches every offer (rosbag2's adapt_request_to_offers).

    Keep-last ``SUBSCRIPTION_DEPTH``; None without an offer.
    """
    return adapt_to_offers(offers, depth=SUBSCRIPTION_DEPTH)


def _hidden(topic: str) -> bool:
    return any(part.startswith('_') for part in topic.split('/') if part)


class McapRecorder(Node):
    """Subscribe raw to the selected topics and write what arrives to a ``BagWriter``."""

    def __init__(self, config: RecordConfig, writer: BagWriter):
        super().__init__('mcap_record')
        self.config = config
        self.writer = writer
        self._exclude = re.compile(config.exclude) if config.exclude else None
        self._regex = re.compile(config.regex) if config.regex else None
        self._recorded: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._started = time.monotonic()
        self.status = StatusLine(sys.stderr)
        self._last_seq: dict[str, int] = {}
        self._lost: dict[str, int] = {}      # messages missing per single-publisher topic
        self._told: dict[str, int] = {}      # ... as last reported
        self._single: set[str] = set()       # recorded topics with exactly one publisher
        self._graph = TopicDiscovery(self, self._wanted)
        self._discovery = self.create_timer(DISCOVERY_PERIOD, self.discover)
        self.create_timer(FLUSH_PERIOD, self.writer.maybe_flush)
        if config.status_period > 0:
            self.create_timer(config.status_period, self.print_status)
        self.discover()

    def _wanted(self, topic: str) -> bool:
        if self._exclude is not None and self._exclude.search(topic):
            return False
        if topic in self.config.exclude_topics:
            return False
        if self.config.all_topics or (self._regex is not None and self._regex.search(topic)):
            return self.config.include_hidden or not _hidden(topic)
        return topic in self.config.topics

    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher and is not recorded yet."""
        # A topic with only subscribers so far is not offered: it waits for a publisher's offer.
        for offer in self._graph.poll(self._recorded.keys() | self._skipped).offers:
            topic, types = offer.name, offer.types
            type_name = types[0]
            if len(types) > 1:
                self.get_logger().warning(f'{topic} has several types {list(types)}; '
                                          f'recording {type_name}')
            try:
                cls = message_class(type_name)
                message_definition(type_name)
            except InterfaceError as err:
                self._skip(topic, str(err))
                continue
            offers = offer.offers
            self.writer.add_topic(topic, type_name, [qos_to_dict(o) for o in offers],
                                  offer.type_hash)
            qos = self.config.qos_overrides.get(topic) or request_qos(offers)
            self._recorded[topic] = self.create_subscription(
                cls, topic, self._callback(topic), qos, raw=True)
            if len(offers) == 1:
                self._single.add(topic)
            self.get_logger().info(f'subscribed {topic} [{type_name}]')
        if not self.config.all_topics and self._regex is None and set(self.config.topics) <= (
                set(self._recorded) | self._skipped):
            # Every named topic is recorded: stop polling the graph (it costs the hot path).
            self._discovery.cancel()

    def _skip(self, topic: str, why: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f'not recording {topic}: {why}')

    def drain(self, limit: int = 2000) -> int:
        """Take what is waiting on every subscription without the executor; return the count.

        The executor takes one message per subscription per wait; under load that wait costs
        more than the message, so the spin loop calls this after each executor step.
        """
        taken = 0
        for sub in list(self._recorded.values()):
            if taken >= limit:
                break
            taken += drain(sub, sub.callback, limit - taken, context=self.context)
        return taken

    def _callback(self, topic: str):
        """Return the raw two-argument callback (message bytes, message info) of one topic."""
        write = self.writer.write
        now = time.time_ns

        last, lost, single = self._last_seq, self._lost, self._single

        def on_message(data: bytes, info: dict) -> None:
            received = info['received_timestamp'] or now()
            seq = info['publication_sequence_number'] or 0
            if topic in single:
                before = last.get(topic)
                if before is not None and seq > before + 1:
                    lost[topic] = lost.get(topic, 0) + seq - before - 1
                elif before is not None and seq <= before:
                    # Another publisher's numbers (or a restart): not one sequence to check.
                    single.discard(topic)
                    lost.pop(topic, None)
                    last.pop(topic, None)
                    return write(topic, data, received, info['source_timestamp'] or received,
                                 seq & 0xFFFFFFFF)
                last[topic] = seq
            write(topic, data, received, info['source_timestamp'] or received,
                  seq & 0xFFFFFFFF)
        return on_message

    def losses(self) -> dict[str, int]:
        """Return the messages missing so far per topic (gaps in the sequence numbers)."""
        return dict(self._lost)

    def check_losses(self) -> None:
        """Warn about messages lost since the last check; re-count each topic's publishers."""
        for topic in self._recorded:
            if self.count_publishers(topic) == 1:
                if topic not in self._single:
                    self._last_seq.pop(topic, None)   # start afresh: no gap across the change
                self._single.add(topic)
            else:
                self._single.discard(topic)
                self._last_seq.pop(topic, None)
        new = {t: n - self._told.get(t, 0) for t, n in self._lost.items()
               if n > self._told.get(t, 0)}
        if not new:
            return
        self._told = dict(self._lost)
        worst = sorted(new.items(), key=lambda item: -item[1])
        listed = ', '.join(f'{t} {n}' for t, n in worst[:10])
        more = f' and {len(worst) - 10} more topics' if len(worst) > 10 else ''
        self.get_logger().warning(
            f'falling behind: {sum(new.values())} messages lost on {len(new)} topics since '
            f'the last report ({listed}{more}); {sum(self._lost.values())} lost in all')

    def status_line(self) -> str:
        """Return the live line: elapsed time, then messages and bytes per topic."""
        return record_line(time.monotonic() - self._started, {
            name: (stats.messages, stats.bytes) for name, stats in self.writer.topics.items()})

    def print_status(self) -> None:
        """Print the status line (rewritten in place on a terminal), and any losses."""
        self.check_losses()
        self.status.show(self.status_line(), force=True)


class RecordError(Exception):
    """The recording cannot start (the output cannot be created): one line, exit status 1."""


#: What ends a recorder with one line and exit status 1.
RECORD_FAILURES = (BagError, RecordError)


def main(args: Sequence[str] | None = None) -> int:
    """Run ``mcap_record``; finish the recording on SIGINT or SIGTERM (exit 0)."""
    return run('mcap_record', args, start_recording, parse=parse_command_line,
               failures=RECORD_FAILURES)


def start_recording(config: RecordConfig) -> Spin:
    """Open the output, subscribe; the file is finished whichever way spinning ends."""
    try:
        writer = BagWriter(config.output, compression=config.compression,
                           max_bag_size=config.max_bag_size,
                           max_bag_duration_ns=int(config.max_bag_duration * 1e9))
    except OSError as err:
        raise RecordError(f'cannot create {config.output}: {err.strerror or err}') from None
    try:
        node = McapRecorder(config, writer)
    except BaseException:
        writer.close()
        raise

    def finish(ending: Ending) -> int:
        failure = ending.error  # a full disk, a file size limit, the medium gone
        try:
            writer.close()
        except OSError as err:
            failure = failure or err
        node.status.end()
        print(f'mcap_record: wrote {", ".join(str(p) for p in writer.files)}: '
              + node.status_line(), file=sys.stderr, flush=True)
        lost = node.losses()
        if lost:
            print(f'mcap_record: {sum(lost.values())} messages lost (the recorder fell '
                  'behind): ' + ', '.join(f'{t} {n}' for t, n in sorted(lost.items())),
                  file=sys.stderr, flush=True)
        if failure is None and not writer.damaged:
            return 0
        reason = getattr(failure, 'strerror', None) or failure or 'interrupted inside a write'
        print(f'mcap_record: cannot write {writer.files[-1]}: {reason}: recording stopped; '
              'the file holds every message up to its last complete chunk (`kin_ros bag '
              'recover` makes it a complete recording)', file=sys.stderr, flush=True)
        return 1
    return Spin([node], threads=1, after_step=node.drain, on_exit=finish, catch=(OSError,))


if __name__ == '__main__':
    raise SystemExit(main())

"""``kin_ros bag record`` and ``kin_ros bag play``: ``ros2 bag``'s Jazzy flags, kin_ros's nodes.

The flags are spelled as rosbag2 Jazzy's ``ros2 bag record`` / ``ros2 bag play`` spell them
(``ros2bag/verb/record.py``, ``play.py``); the work is done by ``mcap_record``'s and
``mcap_replay``'s nodes (``McapRecorder``, ``McapReplay``) under ``kin_ros.nodes.runtime.run``, so
Ctrl-C, the finished file and the exit status are the executables'. Storage is MCAP only
(``-s mcap``). ``--qos-profile-overrides-path`` takes rosbag2's YAML: topic -> ``history``,
``depth``, ``reliability``, ``durability``, ``liveliness``, ``deadline``, ``lifespan``,
``liveliness_lease_duration`` (``{sec, nsec}``), ``avoid_ros_namespace_conventions``.
"""

from __future__ import annotations

import argparse
import os
import re
import time
from typing import Any

import yaml

from kin_ros.arguments import UsageError

__all__ = ['add_play_arguments', 'add_record_arguments', 'load_qos_overrides', 'play', 'record']

# rclpy is imported where it is used: `kin_ros` builds its parser from this module.
_POLICIES = {'history': 'QoSHistoryPolicy', 'reliability': 'QoSReliabilityPolicy',
             'durability': 'QoSDurabilityPolicy', 'liveliness': 'QoSLivelinessPolicy'}
_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
_VALUES = ('depth', 'avoid_ros_namespace_conventions')


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


def _profile(topic: str, entry: Any):
    from rclpy import qos
    from rclpy.duration import Duration
    if not isinstance(entry, dict):
        raise UsageError(f'QoS override of {topic}: not a mapping of policies')
    kwargs: dict[str, Any] = {}
    for key, value in entry.items():
        if key in _POLICIES:
            try:
                kwargs[key] = getattr(qos, _POLICIES[key]).get_from_short_key(str(value))
            except KeyError:
                raise UsageError(f'QoS override of {topic}: {key} {value!r} is not one of its '
                                 'short names') from None
        elif key in _DURATIONS:
            if not isinstance(value, dict) or not {'sec', 'nsec'} <= value.keys():
                raise UsageError(f'QoS override of {topic}: {key} needs sec and nsec')
            duration = Duration(seconds=int(value['sec']), nanoseconds=int(value['nsec']))
            if duration.nanoseconds < 0:
                raise UsageError(f'QoS override of {topic}: {key} is negative')
            kwargs[key] = duration
        elif key in _VALUES:
            if not isinstance(value, (int, bool)) or value < 0:
                raise UsageError(f'QoS override of {topic}: {key} must be an integer >= 0')
            kwargs[key] = value
        else:
            raise UsageError(f'QoS override of {topic}: unexpected key {key!r}')
    try:
        return qos.QoSProfile(**kwargs)
    except (TypeError, ValueError) as err:   # keep_last without a depth, and the like
        raise UsageError(f'QoS override of {topic}: {err}') from None


def load_qos_overrides(path: str | None) -> dict[str, Any]:
    """Return topic (absolute name) -> ``QoSProfile`` of a rosbag2 QoS overrides file."""
    if not path:
        return {}
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as err:
        raise UsageError(f'--qos-profile-overrides-path {path}: '
                         f'{getattr(err, "strerror", None) or err}') from None
    if not isinstance(data, dict):
        raise UsageError(f'--qos-profile-overrides-path {path}: not a mapping of topics')
    return {_absolute(str(topic)): _profile(str(topic), entry) for topic, entry in data.items()}


def _regex(flag: str, text: str) -> str | None:
    if not text:
        return None
    try:
        re.compile(text)
    except re.error as err:
        raise UsageError(f'{flag} {text!r} is not a regular expression: {err}') from None
    return text


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'{text} is not in the valid range (> 0.0)')
    return value


def _not_negative(text: str) -> float:
    value = float(text)
    if not value >= 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'{text} must be >= 0')
    return value


# -- record -----------------------------------------------------------------------------------
def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``ros2 bag record``'s flags (the ones an MCAP recorder of topics has)."""
    parser.add_argument('-o', '--output', help='bag directory to create (default '
                        'rosbag2_YYYY_MM_DD-HH_MM_SS in the current directory)')
    parser.add_argument('-s', '--storage', choices=('mcap',), default='mcap',
                        help='storage (mcap only)')
    which = parser.add_mutually_exclusive_group()
    which.add_argument('topics_positional', nargs='*', default=[], metavar='TOPIC',
                       help='topics to record')
    which.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                       help='topics to record')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic')
    parser.add_argument('--all-topics', action='store_true', help='record every topic')
    parser.add_argument('-e', '--regex', default='',
                        help='record the topics this regular expression finds (re.search)')
    parser.add_argument('--exclude-regex', default='',
                        help='skip the topics this regular expression finds')
    parser.add_argument('--exclude-topics', nargs='+', default=[], metavar='TOPIC',
                        help='skip these topics')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='also record hidden topics (a name part starting with _)')
    parser.add_argument('--qos-profile-overrides-path', metavar='FILE',
                        help='YAML of the subscription QoS per topic')
    parser.add_argument('-b', '--max-bag-size', type=int, default=0, metavar='BYTES',
                        help='start a new file after this many bytes (0: never)')
    parser.add_argument('-d', '--max-bag-duration', type=int, default=0, metavar='SECONDS',
                        help='start a new file after this many seconds (0: never)')
    parser.add_argument('--compression', choices=('zstd', 'none'), default='zstd',
                        help='MCAP chunk compression (default zstd)')


def _record_config(ns: argparse.Namespace):
    from kin_ros.nodes.mcap_record import RecordConfig
    topics = ns.topics or ns.topics_positional
    all_topics = ns.all or ns.all_topics
    regex = _regex('--regex', ns.regex)
    if not (all_topics or topics or regex):
        raise UsageError('name topics to record, or -a, --all-topics or --regex')
    if (ns.exclude_regex or ns.exclude_topics) and not (all_topics or regex):
        raise UsageError('--exclude-regex and --exclude-topics need --all, --all-topics or '
                         '--regex')
    if ns.max_bag_size < 0 or ns.max_bag_duration < 0:
        raise UsageError('--max-bag-size and --max-bag-duration must be >= 0')
    output = ns.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    if os.path.isdir(output):
        raise UsageError(f"output folder '{output}' already exists")
    return RecordConfig(
        output=output, topics=tuple(_absolute(t) for t in topics), all_topics=all_topics,
        regex=regex, exclude=_regex('--exclude-regex', ns.exclude_regex),
        exclude_topics=tuple(_absolute(t) for t in ns.exclude_topics),
        compression=ns.compression, max_bag_size=ns.max_bag_size,
        max_bag_duration=float(ns.max_bag_duration), include_hidden=ns.include_hidden_topics,
        qos_overrides=load_qos_overrides(ns.qos_profile_overrides_path))


def record(ns: argparse.Namespace, exiting: bool) -> int:
    """Run ``kin_ros bag record`` (parsed by ``add_record_arguments``); return the status."""
    from kin_ros.nodes.mcap_record import RECORD_FAILURES, start_recording
    from kin_ros.nodes.runtime import run
    return run('kin_ros bag record', [], start_recording, parse=lambda _own: _record_config(ns),
               failures=RECORD_FAILURES, exiting=exiting)


# -- play -------------------------------------------------------------------------------------
def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``ros2 bag play``'s flags (the ones a player of topics has)."""
    parser.add_argument('bag_path', help='bag directory or .mcap file to play')
    parser.add_argument('-s', '--storage', choices=('mcap',), default='mcap',
                        help='storage (mcap only)')
    parser.add_argument('-r', '--rate', type=_positive, default=1.0,
                        help='speed factor (> 0, default 1.0)')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='play only these topics')
    parser.add_argument('-e', '--regex', default='',
                        help='play only the topics this regular expression finds')
    parser.add_argument('-x', '--exclude-regex', default='',
                        help='skip the topics this regular expression finds')
    parser.add_argument('--exclude-topics', nargs='+', default=[], metavar='TOPIC',
                        help='skip these topics')
    parser.add_argument('--qos-profile-overrides-path', metavar='FILE',
                        help='YAML of the publisher QoS per topic')
    parser.add_argument('-l', '--loop', action='store_true', help='start over at the end')
    parser.add_argument('--remap', '-m', nargs='+', default=[], metavar='FROM:=TO',
                        help='publish recorded topic FROM as TO')
    parser.add_argument('--clock', type=_positive, nargs='?', const=40.0, default=0.0,
                        metavar='HZ', help='publish /clock at HZ (default 40); the recorded '
                        '/clock is then not played')
    parser.add_argument('-d', '--delay', type=_not_negative, default=0.0, metavar='S',
                        help='wait S seconds before playing')
    parser.add_argument('-p', '--start-paused', action='store_true',
                        help='start paused (space or the ~/pause service resumes)')
    parser.add_argument('--start-offset', type=_not_negative, default=0.0, metavar='S',
                        help='start S seconds into the recording')
    parser.add_argument('--disable-keyboard-controls', action='store_true',
                        help='do not read the space key')


def _play_config(ns: argparse.Namespace):
    from kin_ros.nodes.mcap_replay import ReplayConfig
    if not os.path.exists(ns.bag_path):
        raise UsageError(f"bag file '{ns.bag_path}' does not exist")
    remap = {}
    for rule in ns.remap:
        src, sep, dst = rule.partition(':=')
        if not sep or not src or not dst:
            raise UsageError(f'--remap {rule!r}: write FROM:=TO')
        remap[src] = dst
    excluded = list(ns.exclude_topics) + (['/clock'] if ns.clock > 0 else [])
    return ReplayConfig(
        path=ns.bag_path, rate=ns.rate, loop=ns.loop, start_offset=ns.start_offset,
        delay=ns.delay, topics=tuple(ns.topics), remap=remap, clock_hz=ns.clock,
        start_paused=ns.start_paused, progress=False,
        regex=_regex('--regex', ns.regex), exclude_regex=_regex('--exclude-regex',
                                                                ns.exclude_regex),
        exclude_topics=tuple(excluded), keyboard=not ns.disable_keyboard_controls,
        qos_overrides=load_qos_overrides(ns.qos_profile_overrides_path))


def play(ns: argparse.Namespace, exiting: bool) -> int:
    """Run ``kin_ros bag play`` (parsed by ``add_play_arguments``); return the status."""
    from kin_ros.nodes.mcap_replay import REPLAY_FAILURES, start_replay
    from kin_ros.nodes.runtime import run
    return run('kin_ros bag play', [], start_replay, parse=lambda _own: _play_config(ns),
               failures=REPLAY_FAILURES, exiting=exiting)

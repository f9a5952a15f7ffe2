"""The ``kin_ros`` command: ``kin_ros bag ...``, ``kin_ros topic|node|param|service|...``.

``kin_ros bag record`` and ``kin_ros bag play`` take ``ros2 bag``'s flags and run the recorder and
the player of ``mcap_record`` and ``mcap_replay`` (``kin_ros.nodes.bag_verbs``).

Each command group registers itself in ``COMMANDS`` with a function that adds its argparse
sub-parser; a handler returns the exit status. Errors about files (``BagError``) and commands
(``CommandError``, ``InterfaceError``) print one line and exit with status 1. Run through a link
named ``ros2``, the messages name the program ``ros2``.
"""

from __future__ import annotations

import argparse
from datetime import datetime, timezone
import os
import signal
import sys
from typing import Callable, Sequence

from kin_ros.arguments import ArgumentParser
from kin_ros.commands import ROS2_COMMANDS
from kin_ros.commands.common import CommandError
from kin_ros.nodes import bag_verbs
from kin_ros.units import format_bytes


def _stamp(ns: int) -> str:
    when = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc)
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return f'{when:%b %d %Y %H:%M:%S}.{nsec:09d} ({sec}.{nsec:09d})'


def format_info(path: str, verify: bool = False, max_chunk_mb: float | None = None) -> str:
    """Return ``ros2 bag info``'s report of a recording (plus compression and rates).

    ``verify`` reads every chunk, so damage inside a file with an intact index is reported;
    chunks over ``max_chunk_mb`` MiB decompressed (default 256) are not read.
    """
    from kin_ros.bag.reader import ReadLimits, summary
    s = summary(path, verify=verify, limits=ReadLimits.with_chunk_mb(max_chunk_mb))
    meta = s.metadata or {}
    label = 'Files:'
    lines = []
    for i, f in enumerate(s.files):
        lines.append(f'{label if i == 0 else "":<19}{f.name}')
    lines += [
        f'{"Bag size:":<19}{format_bytes(s.size_bytes)}',
        f'{"Storage id:":<19}mcap',
        f'{"ROS Distro:":<19}{meta.get("ros_distro") or s.ros_distro or "unknown"}',
        f'{"Duration:":<19}{s.duration_ns / 1e9:.9f}s',
        f'{"Start:":<19}{_stamp(s.start_ns)}',
        f'{"End:":<19}{_stamp(s.end_ns)}',
        f'{"Messages:":<19}{s.message_count}',
        f'{"Compression:":<19}{", ".join(s.compression)} ({s.chunk_count} chunks)',
    ]
    if not s.complete or s.problems:
        lines.append(f'{"State:":<19}' + ('; '.join(s.problems) or 'incomplete')
                     + ('' if s.complete else ' -- run `kin_ros bag recover`'))
    topics = sorted(s.topics.values(), key=lambda t: t.name)
    for i, t in enumerate(topics):
        lead = 'Topic information:' if i == 0 else ''
        lines.append(f'{lead:<19}Topic: {t.name} | Type: {t.type} | Count: {t.count} | '
                     f'Rate: {t.rate_hz:.2f} Hz | Serialization Format: '
                     f'{t.serialization_format}')
    if not topics:
        lines.append(f'{"Topic information:":<19}(none)')
    return '\n'.join(lines)


def _cmd_info(ns: argparse.Namespace) -> int:
    print(format_info(ns.path, verify=ns.verify, max_chunk_mb=ns.max_chunk_mb))
    return 0


def _cmd_plot(ns: argparse.Namespace) -> int:
    from kin_ros.bag.plot import plot_trajectories
    out = plot_trajectories(ns.path, ns.output, ns.topics or None)
    print(f'wrote {out}')
    return 0


def _cmd_recover(ns: argparse.Namespace) -> int:
    from kin_ros.bag.reader import ReadLimits
    from kin_ros.bag.recover import recover
    report = recover(ns.input, ns.output, compression=ns.compression,
                     limits=ReadLimits.with_chunk_mb(ns.max_chunk_mb))
    for name, state in report.files.items():
        print(f'{name}: {state}')
    print(f'wrote {report.output}: {report.total} messages '
          + ', '.join(f'{t} {n}' for t, n in sorted(report.messages.items())))
    return 0


def _cmd_export_tf2(ns: argparse.Namespace) -> int:
    from kin_ros.bag.export_tf2 import export_tf2
    report = export_tf2(ns.input, ns.output, keep_source_topics=ns.keep_kin_tf,
                        compression=ns.compression)
    print(f'wrote {report.output}: '
          + ', '.join(f'{t} {n}' for t, n in sorted(report.messages.items())))
    return 0


def _max_chunk_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--max-chunk-mb', type=float, default=None, metavar='MIB',
                        help='read chunks up to this decompressed size (default 256 MiB; '
                        'larger ones are reported and skipped)')


def add_bag_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kin_ros bag ...``."""
    bag = sub.add_parser('bag', help='inspect, plot, recover and convert MCAP recordings')
    verbs = bag.add_subparsers(dest='verb', required=True, metavar='VERB')
    info = verbs.add_parser('info', help='duration, times, size, compression, topics')
    info.add_argument('path', help='a .mcap file or a bag directory')
    info.add_argument('--verify', action='store_true',
                      help='read every chunk (CRCs, decompression) and report any damage; '
                      'counts are then what can be read')
    _max_chunk_option(info)
    info.set_defaults(handler=_cmd_info)
    plot = verbs.add_parser('plot', help='draw every odometry path to an image')
    plot.add_argument('path')
    plot.add_argument('-o', '--output', default='trajectories.png',
                      help='image file (default trajectories.png)')
    plot.add_argument('--topics', nargs='+', default=[], help='odometry topics (default all)')
    plot.set_defaults(handler=_cmd_plot)
    rec = verbs.add_parser('recover', help='rewrite a truncated recording as a valid one')
    rec.add_argument('input')
    rec.add_argument('output', help='new bag directory, or a file name ending in .mcap')
    rec.add_argument('--compression', choices=('zstd', 'none'), default='zstd')
    _max_chunk_option(rec)
    rec.set_defaults(handler=_cmd_recover)
    exp = verbs.add_parser('export-tf2', help='convert a recording made before kin_ros moved '
                           'to /tf: /kin/tf* as tf2_msgs/TFMessage on /tf*')
    exp.add_argument('input')
    exp.add_argument('output', help='new bag directory, or a file name ending in .mcap')
    exp.add_argument('--keep-kin-tf', action='store_true',
                     help='also keep the /kin/tf and /kin/tf_static topics')
    exp.add_argument('--compression', choices=('zstd', 'none'), default='zstd')
    exp.set_defaults(handler=_cmd_export_tf2)
    record = verbs.add_parser('record', help="record topics to MCAP (ros2 bag record's flags)")
    bag_verbs.add_record_arguments(record)
    record.set_defaults(handler=lambda ns: bag_verbs.record(ns, ns.exiting))
    play = verbs.add_parser('play', help="play a recording back (ros2 bag play's flags)")
    bag_verbs.add_play_arguments(play)
    play.set_defaults(handler=lambda ns: bag_verbs.play(ns, ns.exiting))


#: Command groups of ``kin_ros``: name -> function adding its sub-parser.
COMMANDS: dict[str, Callable[[argparse._SubParsersAction], None]] = {
    'bag': add_bag_parser,
    **ROS2_COMMANDS,
}


def _prog() -> str:
    """``ros2`` when run through a link of that name, else ``kin_ros``."""
    return 'ros2' if os.path.basename(sys.argv[0] or '') == 'ros2' else 'kin_ros'


def _one_line_error(err: BaseException) -> bool:
    """Whether ``err`` is reported in one line (exit 1) instead of a traceback.

    The error classes are looked up where loaded: a ``BagError`` needs ``kin_ros.bag`` imported
    first, and a verb that answers from the daemon imports neither that nor the interfaces.
    """
    kinds: list[type] = [CommandError]
    for module, name in (('kin_ros.bag.errors', 'BagError'),
                         ('kin_ros.interfaces.errors', 'InterfaceError')):
        cls = getattr(sys.modules.get(module), name, None)
        if cls is not None:
            kinds.append(cls)
    return isinstance(err, tuple(kinds))


def build_parser() -> argparse.ArgumentParser:
    """Return the ``kin_ros`` argument parser with every registered command group."""
    parser = ArgumentParser(prog=_prog(), description='kin_ros tools')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for add in COMMANDS.values():
        add(sub)
    return parser


def _one_line_warnings(command: str) -> None:
    """Print warnings (a damaged file read in part) as one line each on stderr."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        print(f'kin_ros {command}: warning: {message}', file=sys.stderr)
    warnings.showwarning = show


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _interrupt_on_ctrl_c_and_sigterm() -> None:
    """Make SIGINT and SIGTERM end a command cleanly (status 2), as rclpy's handlers do.

    Python leaves SIGINT ignored in a process started with it ignored (a background job of a
    script, some launchers), and SIGTERM kills at once: either way the command's DDS
    participant would vanish without saying goodbye and other nodes would count its
    endpoints until its lease expires.
    """
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)


def main(args: Sequence[str] | None = None) -> int:
    """Run ``kin_ros``; return (and exit with) the status."""
    ns = build_parser().parse_args(sys.argv[1:] if args is None else list(args))
    ns.exiting = args is None   # the process ends with this command
    if args is None:
        _one_line_warnings(ns.command)
        _interrupt_on_ctrl_c_and_sigterm()
    try:
        status = ns.handler(ns)
    except BrokenPipeError:
        status = 0
    except Exception as err:
        if not _one_line_error(err):
            raise
        print(f'{_prog()} {ns.command}: {err}', file=sys.stderr)
        status = 1
    except KeyboardInterrupt:
        status = 2   # signal.SIGINT, as ros2cli ends on Ctrl-C
    if args is None:
        sys.exit(status)
    return status


if __name__ == '__main__':
    main()

"""The argparse types and the repeated arguments of the ``kin_ros`` commands, as ros2cli's.

The types raise ``argparse.ArgumentTypeError`` with ros2cli's messages (``value must be a
positive integer``), so a bad flag is argparse's one-line usage error (exit status 2). No rclpy.
"""

from __future__ import annotations

import argparse
from typing import Callable

from kin_ros.commands.common import finite_positive

__all__ = ['positive_float', 'unsigned_int', 'positive_int', 'bounded_positive',
           'add_spin_time_argument', 'add_window_argument']


def positive_float(text: str) -> float:
    """Return ``text`` as a number ``0 < x < inf`` (``--timeout``, ``--keep-alive``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not value > 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'{text} must be a positive number')
    return value


def unsigned_int(text: str) -> int:
    """Return ``text`` as an integer >= 0 (ros2cli's ``unsigned_int``)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError('value must be non-negative integer')
    return value


def positive_int(text: str) -> int:
    """Return ``text`` as an integer > 0 (ros2cli's ``positive_int``)."""
    value = unsigned_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def bounded_positive(what: str, minimum: float = 0.0,
                     maximum: float = float('inf')) -> Callable[[str], float]:
    """Return the argparse type of ``finite_positive(text, what, minimum, maximum)``."""
    def parse(text: str) -> float:
        try:
            return finite_positive(text, what, minimum, maximum)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from None
    return parse


def add_spin_time_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--spin-time S``: how long a command's own node waits for discovery (s)."""
    parser.add_argument('--spin-time', type=float, default=0.5, metavar='S',
                        help='Spin time in seconds to wait for discovery (default: 0.5)')


def add_window_argument(parser: argparse.ArgumentParser, default: int, dest: str = 'window',
                        maximum: bool = False) -> None:
    """Add ``--window/-w WINDOW`` (a number of messages) of ``topic hz``, ``bw`` and ``delay``."""
    size = 'maximum window size' if maximum else 'window size'
    parser.add_argument('--window', '-w', dest=dest, type=positive_int, default=default,
                        metavar='WINDOW',
                        help=f'{size}, in # of messages, for calculating rate '
                             f'(default: {default})')

"""Command lines of kin_ros's executables: one-line errors, exit statuses, ROS arguments.

Pure (argparse only, no rclpy), so that every console script, also ``demo`` and ``kin_ros``,
reports a bad argument the same way: one line ``PROG: error: ...`` on stderr, exit status 2.
``kin_ros.nodes.runtime`` builds on it.
"""

from __future__ import annotations

import argparse
from typing import NoReturn, Sequence

__all__ = ['EXIT_OK', 'EXIT_FAILURE', 'EXIT_USAGE', 'ArgumentParser', 'UsageError',
           'split_ros_args']

EXIT_OK = 0
#: A failure the program names (port taken, unreadable file): one line, exit status 1.
EXIT_FAILURE = 1
#: A bad argument or parameter: one line, exit status 2 (as argparse and ros2cli use it).
EXIT_USAGE = 2


class UsageError(ValueError):
    """A bad argument or parameter: ``run`` prints ``NAME: <message>`` and exits 2."""


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line on stderr, exit status 2.

    ``PROG: error: MESSAGE (see PROG --help)`` instead of the usage text and the message.
    Sub-parsers are of the same class.
    """

    def error(self, message: str) -> NoReturn:
        """Print ``message`` in one line and exit 2."""
        self.exit(EXIT_USAGE, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def split_ros_args(args: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split a command line (without the program name) into (own arguments, ROS arguments).

    The ROS arguments are the ``--ros-args ... [--]`` blocks, markers included, as rcl reads
    them; everything else belongs to the program.
    """
    own: list[str] = []
    ros: list[str] = []
    in_ros = False
    for arg in args:
        if arg == '--ros-args':
            in_ros = True
            ros.append(arg)
        elif in_ros and arg == '--':
            in_ros = False
            ros.append(arg)
        elif in_ros:
            ros.append(arg)
        else:
            own.append(arg)
    return own, ros

"""``kin_ros topic hz|bw|delay``: ros2cli's rate, bandwidth and delay of a topic.

Each subscribes with the sensor-data QoS and prints ros2cli's statistics of its window about
once a second: ``hz`` of the receive times (ROS time unless ``--wall-time``), ``bw`` of the
serialized sizes, ``delay`` of receive time minus ``header.stamp``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Callable

from kin_ros.commands.common import BwWindow, CommandError, DelayWindow, HzWindow, write_out
from kin_ros.commands.topic_echo import message_filter

__all__ = ['cmd_hz', 'cmd_bw', 'cmd_delay']


def _receive_clock(cli: Any, wall: bool):
    from rclpy.clock import Clock, ClockType
    clock = Clock(clock_type=ClockType.SYSTEM_TIME) if wall else cli.node.get_clock()
    return lambda: clock.now().nanoseconds


def _topic_class(cli: Any, topic: str) -> tuple[str, str, type]:
    """Return the absolute name, the type and the message class of ``topic`` on the graph."""
    from kin_ros.interfaces import get_message_class
    name, types = cli.require_topic(topic)
    return name, types[0], get_message_class(types[0])


def _print_each_second(cli: Any, report: Callable[[], str | None]) -> None:
    """Spin ``cli`` until it is shut down, printing ``report()`` (when not None) each second."""
    next_print = time.monotonic() + 1.0
    while cli.context.ok():
        cli.spin_once(max(0.0, min(0.1, next_print - time.monotonic())))
        if time.monotonic() >= next_print:
            next_print += 1.0
            text = report()
            if text is not None:
                write_out(text + '\n')


def cmd_hz(ns: argparse.Namespace) -> int:
    """Print the average rate of a topic about once a second, until Ctrl-C."""
    from rclpy.qos import qos_profile_sensor_data

    from kin_ros.commands.graph import CliNode, Drain, received_ns
    window = HzWindow(ns.window_size)
    with CliNode(ns) as cli:
        name, _, cls = _topic_class(cli, ns.topic_name)
        now = _receive_clock(cli, ns.use_wtime)
        # ROS time unless --wall-time; the same clock as the middleware's receive stamps
        # unless the node uses sim time, and those stay exact when a backlog is drained.
        stamp = (lambda info: now()) if ns.use_wtime else (lambda info: received_ns(info, now))
        keep = message_filter(ns.filter_expr)

        def on_msg(msg: Any, info: Any) -> None:
            if keep is None or keep(msg):
                window.add(stamp(info))
        Drain(on_msg).subscribe(cli.node, cls, name, qos_profile_sensor_data,
                                raw=keep is None)
        while cli.context.ok():
            cli.spin_once(0.1)
            text = window.report()
            if text is not None:
                write_out(text + '\n')
    return 0


def cmd_bw(ns: argparse.Namespace) -> int:
    """Print the bandwidth of a topic once a second, until Ctrl-C."""
    from rclpy.qos import qos_profile_sensor_data

    from kin_ros.commands.graph import CliNode, Drain, received_ns
    window = BwWindow(ns.window)
    with CliNode(ns) as cli:
        name, _, cls = _topic_class(cli, ns.topic)
        now = _receive_clock(cli, False)
        Drain(lambda data, info: window.add(received_ns(info, now), len(data))).subscribe(
            cli.node, cls, name, qos_profile_sensor_data, raw=True)
        write_out(f'Subscribed to [{name}]\n')
        _print_each_second(cli, lambda: window.report(now()))
    return 0


def cmd_delay(ns: argparse.Namespace) -> int:
    """Print the delay of a topic (receive time - ``header.stamp``) once a second."""
    from rclpy.qos import qos_profile_sensor_data

    from kin_ros.commands.graph import CliNode, Drain
    window = DelayWindow(ns.window)
    with CliNode(ns) as cli:
        name, type_name, cls = _topic_class(cli, ns.topic)
        stamp_field = getattr(cls(), 'header', None)
        if stamp_field is None or not hasattr(stamp_field, 'stamp'):
            raise CommandError(f"'{name}' ({type_name}) has no header: delay needs "
                               'header.stamp')
        clock = cli.node.get_clock()

        def on_msg(msg: Any, info: Any) -> None:
            s = msg.header.stamp
            window.add(clock.now().nanoseconds, s.sec * 1_000_000_000 + s.nanosec)
        Drain(on_msg).subscribe(cli.node, cls, name, qos_profile_sensor_data)
        _print_each_second(cli, window.report)
    return 0

"""``kin_ros topic echo``: print each message of a topic as ros2cli's ``ros2 topic echo``.

Each message is printed as YAML followed by ``---`` (``--csv``, ``--field a.b``, ``--filter``,
``--once``, ``--raw``, ``--qos-*``); the type comes from the graph unless given, and the QoS
adapts to the publishers' offers (a latched topic needs transient local).
"""

from __future__ import annotations

import argparse
from typing import Any

from kin_ros.commands.common import CommandError, absolute_node_name, close_names, write_out

__all__ = ['cmd_echo', 'check_field', 'message_filter']

#: How long echo waits for a topic's type to be discovered without a daemon (s).
TYPE_WAIT = 1.0
#: Own discovery after the daemon did not know a topic: a publisher that appeared this second
#: reaches the daemon and this command at different times (seen 0.5 s late on a loaded host).
TYPE_WAIT_AFTER_DAEMON = 1.5
#: How long echo waits for a publisher to be discovered before it chooses its QoS (s).
PUBLISHER_WAIT = 2.0


def _message_class_for(cli: Any, ns: argparse.Namespace, topic_arg: str,
                       type_arg: str | None) -> tuple[str, type]:
    """Return the absolute topic and the message class (given, or the topic's on the graph)."""
    from kin_ros.interfaces import get_message_class
    if type_arg:
        cls = get_message_class(type_arg)
        name = cli.expand_topic(topic_arg)
    else:
        name, types = _graph_types(cli, ns, topic_arg)
        if len(types) > 1:
            raise CommandError(f"Cannot echo topic '{name}', as it contains more than one "
                               f"type: [{', '.join(types)}]; give the type")
        cls = get_message_class(types[0])
    # The QoS adapts to the publishers (a latched topic needs transient local): give their
    # discovery a moment if none is known yet (the topic may be there by a subscriber).
    cli.wait_for(lambda: cli.node.count_publishers(name) > 0,
                 min(PUBLISHER_WAIT, ns.timeout or PUBLISHER_WAIT))
    return name, cls


def _graph_types(cli: Any, ns: argparse.Namespace, topic_arg: str) -> tuple[str, list[str]]:
    """Return the absolute topic and its types on the graph (the daemon's, else discovered).

    Waits at most ``TYPE_WAIT`` (``TYPE_WAIT_AFTER_DAEMON`` when the daemon does not know the
    topic yet), so that a topic nobody publishes is an error within ros2cli's two seconds.
    """
    from kin_ros.commands.graph_view import from_daemon
    name = cli.expand_topic(topic_arg)
    snap = from_daemon(ns)
    if snap is not None and name in snap.topic_types():
        return name, snap.topic_types()[name]
    wait = TYPE_WAIT_AFTER_DAEMON if snap is not None else max(TYPE_WAIT, ns.spin_time)
    if not cli.wait_for(lambda: name in cli.topic_types(), wait):
        raise _no_type(name, list(cli.topic_types(include_hidden=False))
                       + list((snap.topic_types(False) if snap else {})))
    return name, cli.topic_types()[name]


def _no_type(name: str, topics: Any) -> CommandError:
    close = close_names(name, topics)
    return CommandError(f"Could not determine the type for the passed topic '{name}'"
                        + (f" (did you mean {', '.join(close)}?)" if close else ''))


def check_field(cls: type, field: str | None) -> None:
    """Raise ros2cli's ``Invalid field ...`` error for a ``--field`` ``cls`` does not have.

    The fields are looked up on a default message as ros2cli does on each message received
    (so before any is), followed by the names that are there.
    """
    if field is None:
        return
    parts = [p for p in field.split('.') if p]
    if not parts:
        raise CommandError(f"Invalid field value '{field}'")
    value: Any = cls()
    for part in parts:
        try:
            value = getattr(value, part)
        except AttributeError as err:
            names = list(getattr(value, 'get_fields_and_field_types', dict)())
            close = close_names(part, names)
            said = ([f"did you mean {', '.join(close)}?"] if close else []) + \
                ([f"fields: {', '.join(names)}"] if names else ['not a message'])
            hint = f" ({' '.join(said)})"
            raise CommandError(f"Invalid field '{'.'.join(parts)}': {err}{hint}") from None


def message_filter(expr: str | None):
    """Return ros2cli's ``--filter``: a Python expression of ``m`` (the message), or None."""
    if not expr:
        return None
    try:
        code = compile(expr, '--filter', 'eval')
    except SyntaxError as err:
        raise CommandError(f'--filter {expr!r} is not a Python expression: {err.msg}') from None

    def keep(m: Any) -> bool:
        try:
            return bool(eval(code, {}, {'m': m}))  # noqa: S307 - ros2cli's --filter
        except Exception as err:  # noqa: BLE001 - the user's expression
            raise CommandError(f'--filter {expr!r} failed: {type(err).__name__}: '
                               f'{err}') from None
    return keep


class _Echo:
    """The subscription callback of ``echo``: select, filter, format and print a message."""

    def __init__(self, ns: argparse.Namespace):
        from kin_ros.interfaces.message_fields import select_field
        from kin_ros.interfaces.yaml_emitter import (
            DEFAULT_TRUNCATE_LENGTH,
            message_to_csv,
            message_to_yaml,
            reference_yaml,
        )
        self.ns = ns
        self.to_yaml, self.to_csv, self.dump = message_to_yaml, message_to_csv, reference_yaml
        self.select = select_field
        self.field = ns.field
        if self.field is not None and not [p for p in self.field.split('.') if p]:
            raise CommandError(f"Invalid field value '{self.field}'")
        self.limit = None if ns.full_length else (ns.truncate_length
                                                  if ns.truncate_length is not None
                                                  else DEFAULT_TRUNCATE_LENGTH)
        self.filter = message_filter(ns.filter_expr)
        self.count = 0
        self.error: Exception | None = None

    def __call__(self, msg: Any, info: Any) -> None:
        if self.error is not None or (self.ns.once and self.count):
            return
        try:
            self._print(msg, info)
        except Exception as err:  # noqa: BLE001 - reported once, ends the command
            self.error = err

    def _print(self, msg: Any, info: Any) -> None:
        ns = self.ns
        sub = msg if self.field is None or ns.raw else self.select(msg, self.field)
        if self.filter is not None and not self.filter(sub):
            return
        self.count += 1
        if not hasattr(sub, '__slots__'):   # a raw buffer or a selected scalar / array
            if ns.include_message_info:
                write_out(f'---Got new message, message info:---\n{info}\n---Message data:---\n')
            write_out(f'{sub}\n---\n')
            return
        if ns.csv:
            text = self.to_csv(sub, truncate_length=self.limit, no_arr=ns.no_arr,
                               no_str=ns.no_str)
            if ns.include_message_info and info is not None:
                text = ','.join(str(v) for v in info.values()) + ',' + text
            write_out(text + '\n')
            return
        if ns.include_message_info and info is not None:
            write_out(self.dump(dict(info)) + '---\n')
        write_out(self.to_yaml(sub, truncate_length=self.limit, no_arr=ns.no_arr, no_str=ns.no_str,
                          flow_style=ns.flow_style) + '---\n')


def _lost(status: Any) -> None:
    write_out(f'A message was lost!!!\n\ttotal count change:{status.total_count_change}'
         f'\n\ttotal count: {status.total_count}---\n')


def cmd_echo(ns: argparse.Namespace) -> int:
    """Print each message of a topic and ``---`` until ``--once``, ``--timeout`` or Ctrl-C."""
    from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError

    from kin_ros.commands.graph import CliNode, Drain, adapt_qos
    from kin_ros.commands.graph_view import from_daemon
    echo = _Echo(ns)
    if not ns.message_type:   # the daemon knows at once when nothing has the topic
        snap = from_daemon(ns)
        name = absolute_node_name(ns.topic_name.rstrip('/') or '/')
        if snap is not None and name not in snap.topic_types():
            raise _no_type(name, snap.topic_types(include_hidden=False))
    with CliNode(ns) as cli:
        name, cls = _message_class_for(cli, ns, ns.topic_name, ns.message_type)
        if not ns.raw:
            check_field(cls, ns.field)
        qos = adapt_qos(cli, name, ns)
        events = None if ns.no_lost_messages else SubscriptionEventCallbacks(message_lost=_lost)
        drain = Drain(echo)
        try:
            drain.subscribe(cli.node, cls, name, qos, event_callbacks=events, raw=ns.raw)
        except UnsupportedEventTypeError:
            drain.subscribe(cli.node, cls, name, qos, raw=ns.raw)
        done = (lambda: echo.count > 0 or echo.error is not None) if ns.once \
            else (lambda: echo.error is not None)
        cli.spin_until(done, ns.timeout)
    if echo.error is not None:
        raise echo.error
    return 0   # ros2cli: --timeout without a message ends silently, status 0

"""``kin_ros topic pub``: publish a message given as YAML, as ros2cli's ``ros2 topic pub``.

The message is filled from YAML (``"{linear: {x: 0.2}}"``; ``header: auto`` and ``stamp: now``
stamped at each publication) and published at ``-r`` Hz, ``--once`` or ``-t`` times, after
waiting for ``-w`` matching subscriptions (1 by default with ``--once`` or ``--times``).
"""

from __future__ import annotations

import argparse

from kin_ros.commands.arguments import (
    add_spin_time_argument,
    bounded_positive,
    positive_float,
    unsigned_int,
)
from kin_ros.commands.common import CommandError, add_qos_arguments, write_out

__all__ = ['add_pub_parser', 'MIN_RATE', 'MAX_RATE']

#: The rates ``pub -r`` accepts (Hz): a period of at most about 17 minutes, at least 1 us.
MIN_RATE = 1e-3
MAX_RATE = 1e6


def _cmd_pub(ns: argparse.Namespace) -> int:
    from kin_ros.commands.graph import CliNode, qos_from_args
    from kin_ros.interfaces import get_message_class, message_from_yaml
    cls = get_message_class(ns.message_type)
    msg, stamp_setters = message_from_yaml(cls, ns.values, expand_header_auto=True,
                                           expand_time_now=True)
    times = 1 if ns.once else ns.times
    wait_subs = ns.wait_matching_subscriptions
    if wait_subs is None:
        wait_subs = int(times != 0)
    if wait_subs == 0 and ns.max_wait_time_secs is not None:
        raise CommandError('--max-wait-time-secs option is only effective with '
                           '--wait-matching-subscriptions, --once or --times')
    with CliNode(ns, name=ns.node_name) as cli:
        name = cli.expand_topic(ns.topic_name)
        cli.spin_for(ns.spin_time)
        pub = cli.node.create_publisher(cls, name, qos_from_args(ns))
        steps = 0   # of 0.1 s, as ros2cli counts its wait: a note each second
        while pub.get_subscription_count() < wait_subs and cli.context.ok():
            if steps % 10 == 0:
                write_out(f'Waiting for at least {wait_subs} matching subscription(s)...\n')
            if ns.max_wait_time_secs is not None and ns.max_wait_time_secs <= steps / 10:
                raise CommandError(f'Timed out waiting for subscribers: Expected {wait_subs} '
                                   f'subcribers but only got {pub.get_subscription_count()} '
                                   'subscribers')
            cli.spin_for(0.1)
            steps += 1
        write_out('publisher: beginning loop\n')
        count = 0

        def publish() -> None:
            nonlocal count
            if stamp_setters:
                stamp = cli.node.get_clock().now().to_msg()
                for setter in stamp_setters:
                    setter(stamp)
            count += 1
            if ns.print and count % ns.print == 0:
                write_out('publishing #%d: %r\n\n' % (count, msg))
            pub.publish(msg)

        publish()
        if times != 1:
            timer = cli.node.create_timer(1.0 / ns.rate, publish)
            cli.spin_until(lambda: times != 0 and count >= times, None)
            cli.node.destroy_timer(timer)
        # Give the last messages time to reach the wire (and reliable readers) before exiting.
        cli.spin_for(ns.keep_alive)
    return 0


def add_pub_parser(verbs: argparse._SubParsersAction) -> None:
    """Add ``kin_ros topic pub``."""
    p = verbs.add_parser('pub', help='Publish a message to a topic')
    p.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument('values', nargs='?', default='{}',
                   help="Values to fill the message with in YAML format (e.g. 'data: Hello "
                        "World'), otherwise the message is published with default values")
    p.add_argument('-r', '--rate', metavar='N', type=bounded_positive('rate', MIN_RATE, MAX_RATE),
                   default=1.0,
                   help=f'Publishing rate in Hz (default: 1; {MIN_RATE:g} to {MAX_RATE:g})')
    p.add_argument('-p', '--print', metavar='N', type=int, default=1,
                   help='Only print every N-th published message (default: 1)')
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument('-t', '--times', type=unsigned_int, default=0,
                       help='Publish this number of times and then exit')
    p.add_argument('-w', '--wait-matching-subscriptions', type=unsigned_int, default=None,
                   help='Wait until finding the specified number of matching subscriptions. '
                        'Defaults to 1 when using "-1"/"--once"/"--times", otherwise to 0.')
    p.add_argument('--keep-alive', metavar='N', type=positive_float, default=0.1,
                   help='Keep publishing node alive for N seconds after the last msg '
                        '(default: 0.1)')
    p.add_argument('--max-wait-time-secs', metavar='S', type=positive_float, default=None,
                   help='Maximum wait time in seconds for --wait-matching-subscriptions; '
                        'by default, wait forever')
    p.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(p, 'publish', 'default')
    add_spin_time_argument(p)
    p.set_defaults(handler=_cmd_pub)

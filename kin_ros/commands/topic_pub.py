"""``kin_ros topic pub``: publish a message given as YAML, as ros2cli's ``ros2 topic pub``.

The message is filled from YAML (``"{linear: {x: 0.2}}"``; ``header: auto`` and ``stamp: now``
stamped at each publication) and published at ``-r`` Hz, ``--once`` or ``-t`` times, after
waiting for ``-w`` matching subscriptions (1 by default with ``--once`` or ``--times``).
"""

from __future__ import annotations

import argparse

from kin_ros.commands.common import CommandError, write_out

__all__ = ['cmd_pub']


def cmd_pub(ns: argparse.Namespace) -> int:
    """Publish the message once, ``-t`` times or at ``-r`` Hz until Ctrl-C."""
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

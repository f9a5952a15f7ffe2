"""Serve the ROS graph to Foxglove over a WebSocket: ``ros2 run kin_ros foxglove_bridge``.

Every selected topic is forwarded as it arrives, raw CDR with its ``ros2msg`` schema; topics
are discovered while the bridge runs. Open ``ws://127.0.0.1:8765`` in Foxglove (Open
connection -> Foxglove WebSocket) and import ``config/foxglove_layout.json``. See
``docs/live_view.md``.

Example::

    foxglove_bridge --ros-args -p port:=8765 -p topics:="[/tf, /tf_static, /robot1/odom]"
    foxglove_bridge --ros-args --params-file config/foxglove_bridge.yaml
"""

from __future__ import annotations

import ipaddress
from typing import Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from kin_ros.live.front import DEFAULT_ALLOWED_ORIGINS
from kin_ros.live.server import FrontOptions, LiveServer, LiveServerError, tls_context
from kin_ros.nodes.runtime import Spin, run
from kin_ros.ros.foxglove_bridge_core import BridgeConfig, FoxgloveBridgeCore, TopicFilter

__all__ = ['FoxgloveBridge', 'read_config', 'main']

NODE_NAME = 'foxglove_bridge'


#: name -> (default or type, descriptor) of every parameter; all are read once at start.
_PARAMETERS = {
    'host': ('127.0.0.1', ParameterDescriptor(
        description='address to listen on; 127.0.0.1 (default) serves this machine only, '
                    '0.0.0.0 every interface', read_only=True)),
    'port': (8765, ParameterDescriptor(
        description='TCP port of the WebSocket (0: any free port, printed at start)',
        integer_range=[IntegerRange(from_value=0, to_value=65535, step=1)], read_only=True)),
    'topics': (Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description='topics to forward (absolute names); empty or unset: every topic',
        read_only=True)),
    'exclude': ('', ParameterDescriptor(
        description='regular expression (re.search); matching topics are not forwarded',
        read_only=True)),
    'discovery_period': (1.0, ParameterDescriptor(
        description='seconds between polls of the graph for new or vanished topics',
        floating_point_range=[FloatingPointRange(from_value=0.05, to_value=60.0)],
        read_only=True)),
    'allowed_origins': (list(DEFAULT_ALLOWED_ORIGINS), ParameterDescriptor(
        description='web pages that may connect: a host (any scheme and port) or an origin '
                    '(scheme://host[:port]); * admits every page. Clients without an Origin '
                    'header (desktop apps) always connect; others get HTTP 403',
        read_only=True)),
    'max_clients': (16, ParameterDescriptor(
        description='clients connected at once; one more gets HTTP 503',
        integer_range=[IntegerRange(from_value=1, to_value=10_000, step=1)], read_only=True)),
    'send_buffer_limit': (10_000_000, ParameterDescriptor(
        description='bytes queued to one client before it is dropped as too slow',
        integer_range=[IntegerRange(from_value=1, to_value=2**31 - 1, step=1)],
        read_only=True)),
    'tls': (False, ParameterDescriptor(
        description='serve wss:// with certfile and keyfile (PEM)', read_only=True)),
    'certfile': ('', ParameterDescriptor(
        description='TLS certificate (chain), PEM; used when tls is true', read_only=True)),
    'keyfile': ('', ParameterDescriptor(
        description='TLS private key, PEM; used when tls is true', read_only=True)),
}


def read_config(node: Node) -> BridgeConfig:
    """Declare the parameters on ``node`` and read them once into a ``BridgeConfig``."""
    values = {name: node.declare_parameter(name, default, descriptor).value
              for name, (default, descriptor) in _PARAMETERS.items()}
    return BridgeConfig(
        host=values['host'], port=values['port'], topics=tuple(values['topics'] or ()),
        exclude=values['exclude'], discovery_period_s=values['discovery_period'],
        allowed_origins=tuple(values['allowed_origins'] or ()),
        max_clients=values['max_clients'], send_buffer_limit=values['send_buffer_limit'],
        tls=values['tls'], certfile=values['certfile'], keyfile=values['keyfile'])


def _is_loopback(host: str) -> bool:
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class FoxgloveBridge(Node):
    """The bridge node: a ``LiveServer`` fed by a ``FoxgloveBridgeCore`` on a discovery timer.

    Raises ``LiveServerError`` when the WebSocket cannot be served (port taken), ValueError
    for a bad parameter.
    """

    def __init__(self, **kwargs):
        """Read the parameters, start the server, discover at once and then periodically."""
        super().__init__(NODE_NAME, **kwargs)
        self.config = read_config(self)
        if not _is_loopback(self.config.host):
            self.get_logger().warning(
                f'host {self.config.host} is not loopback: other machines can connect')
        config = self.config
        options = FrontOptions(
            allowed_origins=config.allowed_origins, max_clients=config.max_clients,
            send_buffer_limit=config.send_buffer_limit,
            ssl=tls_context(config.certfile, config.keyfile) if config.tls else None)
        self.server = LiveServer(config.host, config.port, warn=self.get_logger().warning,
                                 info=self.get_logger().info, options=options)
        self.core = FoxgloveBridgeCore(
            self, self.server, TopicFilter(self.config.topics, self.config.exclude))
        self.get_logger().info(
            f'Foxglove WebSocket on {self.server.url}: in Foxglove, Open connection -> '
            'Foxglove WebSocket, then import config/foxglove_layout.json '
            f'(or open {self.server.app_url})')
        self.core.discover()
        self.timer = self.create_timer(self.config.discovery_period_s, self.core.discover)

    def destroy_node(self) -> None:
        """Stop the WebSocket server, then destroy the node."""
        self.core.close()
        self.server.stop()
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """Run the bridge until Ctrl-C; exit 2 on a bad parameter, 1 when the port is taken."""
    return run(NODE_NAME, args, lambda _options: Spin([FoxgloveBridge()], threads=1),
               failures=(LiveServerError,))


if __name__ == '__main__':
    raise SystemExit(main())

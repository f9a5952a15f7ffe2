"""The daemon process of ``kin_ros daemon`` (``python -m kin_ros.commands.daemon_server``).

A hidden rclpy node that keeps discovering, spun by a thread of its own, and a threaded
XML-RPC server on ``127.0.0.1:daemon_port()`` with the methods ``identity``, ``snapshot``,
``list_parameters`` and ``shutdown``. Binding the port is the lock: a second daemon of the same
key finds it taken and exits at once. Under Fast DDS its participant announces itself every
``ANNOUNCE_S`` (``announce_profile``), so that a participant that starts learns of it at once.
"""

from __future__ import annotations

import os
import socketserver
import sys
import tempfile
import threading
import time
from typing import Any
from xmlrpc.server import SimpleXMLRPCRequestHandler, SimpleXMLRPCServer

from kin_ros.commands.daemon import (
    ENDPOINT_WAIT,
    IDLE_TIMEOUT,
    NODE_NAME_PREFIX,
    WARM_UP,
    claim_released,
    daemon_key,
    daemon_port,
)

#: How often the daemon looks at the graph for changes (s).
POLL_S = 0.05
#: A snapshot waits until the graph has been still this long (s), and this long after a
#: (not hidden) node came or went: nodes started together are discovered up to a few tenths of
#: a second apart.
SETTLE_S = 0.2
NODE_SETTLE_S = 0.5
#: The daemon's participant announces itself this often (s; Fast DDS's default is 3 s). A new
#: participant on this host may take that long to learn of an older one (then neither knows the
#: other's endpoints): measured on this machine, a participant started 20 times was discovered
#: by a default observer 0.8 to 3.2 s late in 7 of 40 cases and within 0.55 s by one that
#: announces every 0.1 s in 20 of 20.
ANNOUNCE_S = 0.1
#: Fast DDS 2.x's default participant profile: announce every ``ANNOUNCE_S``.
_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="kin_ros_daemon" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <leaseAnnouncement><sec>0</sec><nanosec>{nanosec}</nanosec></leaseAnnouncement>
    </discovery_config></builtin></rtps>
  </participant>
</profiles>
"""
_PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def announce_profile() -> str | None:
    """Write the fast-announcing Fast DDS profile and point this process at it; its path.

    None (nothing changed) under another RMW or when the user set a profile file of their own.
    """
    rmw = os.environ.get('RMW_IMPLEMENTATION', '').strip() or 'rmw_fastrtps_cpp'
    if not rmw.startswith('rmw_fastrtps') or any(os.environ.get(v) for v in _PROFILE_VARS):
        return None
    fd, path = tempfile.mkstemp(prefix='kin_ros_daemon_', suffix='.xml')
    with os.fdopen(fd, 'w') as f:
        f.write(_PROFILE.format(nanosec=int(ANNOUNCE_S * 1e9)))
    os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = path
    return path


class _Server(socketserver.ThreadingMixIn, SimpleXMLRPCServer):
    daemon_threads = True
    # Linux's SO_REUSEADDR binds over the last daemon's connections in TIME_WAIT, never beside
    # a listening daemon: the port stays the lock.
    allow_reuse_address = True


class _Quiet(SimpleXMLRPCRequestHandler):
    def log_message(self, *args: Any) -> None:
        pass


def _visible(nodes: tuple) -> tuple:
    """Return the (name, namespace) pairs of the nodes that are not hidden (``_`` first)."""
    return tuple(p for p in nodes if not p[0].startswith('_'))


class GraphDaemon:
    """The node and the answers of the daemon."""

    def __init__(self, idle_timeout: float = IDLE_TIMEOUT):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self.key = daemon_key()
        self.started = time.monotonic()
        self.last_request = time.monotonic()
        self.idle_timeout = idle_timeout
        self.stop = threading.Event()
        self.lock = threading.Lock()
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        profile = announce_profile()
        try:   # rmw_fastrtps creates the participant, reading the profile, with the first node
            self.node = rclpy.create_node(f"{NODE_NAME_PREFIX}{self.key['domain_id']}",
                                          context=self.context, start_parameter_services=False)
        finally:
            if profile is not None:
                os.unlink(profile)
                del os.environ['FASTRTPS_DEFAULT_PROFILES_FILE']
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients: dict[str, Any] = {}
        self._poll_lock = threading.Lock()
        self._fingerprint: tuple = ()
        self.changed = self.nodes_changed = time.monotonic()
        self._spinner = threading.Thread(target=self._spin, daemon=True)
        self._spinner.start()

    def _spin(self) -> None:
        last_poll = 0.0
        while not self.stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=POLL_S)
            if time.monotonic() - last_poll >= POLL_S:
                last_poll = time.monotonic()
                self._poll()

    def _poll(self) -> None:
        """Note when the graph last changed (names, topics, services and endpoint counts).

        Called by the spinning thread every ``POLL_S`` and by each snapshot request, so that a
        request never judges the graph by a look older than itself.
        """
        n = self.node
        with self._poll_lock:
            try:
                topics = n.get_topic_names_and_types()
                nodes = tuple(sorted(n.get_node_names_and_namespaces()))
                now = (nodes,
                       tuple((t, tuple(ts), n.count_publishers(t), n.count_subscribers(t))
                             for t, ts in sorted(topics)),
                       tuple((s, tuple(ts)) for s, ts in sorted(n.get_service_names_and_types())))
            except Exception:  # noqa: BLE001 - a node left between two calls: poll again
                return
            if now == self._fingerprint:
                return
            stamp = time.monotonic()
            if _visible(now[0]) != _visible(self._fingerprint[0] if self._fingerprint else ()):
                self.nodes_changed = stamp
            self._fingerprint, self.changed = now, stamp

    def settled(self) -> bool:
        """Whether the graph looks fully discovered, judged by a look taken now."""
        self._poll()
        from kin_ros.commands.graph import endpoints_known, names_known
        now = time.monotonic()
        return now - self.changed >= SETTLE_S and now - self.nodes_changed >= NODE_SETTLE_S \
            and endpoints_known(self.node) and names_known(self.node)

    def touch(self) -> None:
        self.last_request = time.monotonic()

    # XML-RPC methods.
    def identity(self) -> dict[str, Any]:
        """Return the key, the pid and the node name of this daemon."""
        self.touch()
        return {'key': self.key, 'pid': os.getpid(), 'node': self.node.get_name(),
                'age': time.monotonic() - self.started}

    def snapshot(self, wait: bool = True) -> dict[str, Any]:
        """Return the whole graph: nodes and their endpoints, topics, services and counts.

        Waits for the daemon's warm-up and (up to ``ENDPOINT_WAIT``) for a graph in the middle
        of discovering something: nodes whose names arrived before their endpoints, endpoints
        whose node's name has not arrived yet, a change less than ``SETTLE_S`` ago or a node
        that came or went less than ``NODE_SETTLE_S`` ago. ``complete`` is False when that wait
        ran out. ``wait=False``: the graph as it is now, ``complete`` False.
        """
        self.touch()
        if not wait:
            return self._graph(False)
        left = WARM_UP - (time.monotonic() - self.started)
        if left > 0:
            time.sleep(left)
        deadline = time.monotonic() + ENDPOINT_WAIT
        complete = self.settled()
        while not complete and time.monotonic() < deadline:
            time.sleep(0.02)
            complete = self.settled()
        return self._graph(complete)

    def _graph(self, complete: bool) -> dict[str, Any]:
        from kin_ros.commands.graph import graph_dict
        with self.lock:
            return graph_dict(self.node, complete)

    def list_parameters(self, node: str, prefixes: list[str], timeout: float) -> Any:
        """Return ``node``'s parameter names (sorted) or a one-line error text."""
        from rcl_interfaces.srv import ListParameters
        self.touch()
        name = f'{node}/list_parameters'
        with self.lock:
            client = self._clients.get(name)
            if client is None:
                client = self._clients[name] = self.node.create_client(ListParameters, name)
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() >= deadline:
                return {'error': f"node '{node}' does not offer {name} (waited {timeout:g} s)"}
            time.sleep(0.02)
        while True:
            # A server that has not yet matched a new client's reader drops the answer: resend.
            future = client.call_async(ListParameters.Request(prefixes=prefixes, depth=0))
            done = threading.Event()
            future.add_done_callback(lambda _f, done=done: done.set())
            if done.wait(min(2.0, max(0.0, deadline - time.monotonic()))):
                break
            client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                return {'error': f"node '{node}' did not answer {name} within {timeout:g} s"}
        if future.exception() is not None:
            return {'error': f'calling {name} failed: {future.exception()}'}
        return {'names': sorted(future.result().result.names)}

    def shutdown(self) -> bool:
        """End the daemon (after this answer)."""
        self.stop.set()
        return True

    # Lifetime.
    def should_stop(self, claimed: bool) -> bool:
        if self.stop.is_set() or not self.context.ok():
            return True
        if time.monotonic() - self.last_request > self.idle_timeout:
            return True
        return claimed and claim_released(self.key['domain_id']) is True

    def close(self) -> None:
        import rclpy
        self.stop.set()
        self._spinner.join(timeout=2.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)


def serve(idle_timeout: float = IDLE_TIMEOUT) -> int:
    """Run the daemon until it is stopped; 1 if the port is taken (one runs already)."""
    port = daemon_port()
    if port is None:
        print('kin_ros daemon: ROS_DOMAIN_ID or ROS_AUTOMATIC_DISCOVERY_RANGE is not valid',
              file=sys.stderr)
        return 1
    try:
        server = _Server(('127.0.0.1', port), requestHandler=_Quiet, allow_none=True,
                         logRequests=False)
    except OSError as err:
        print(f'kin_ros daemon: port {port} is taken ({err.strerror})', file=sys.stderr)
        return 1
    domain = daemon_key()['domain_id']
    lock_file = f'/tmp/kin_ros_domain_{domain}.lock'
    claimed = os.path.exists(lock_file) and claim_released(domain) is False
    daemon = GraphDaemon(idle_timeout)
    for method in ('identity', 'snapshot', 'list_parameters', 'shutdown'):
        server.register_function(getattr(daemon, method), method)
    server.timeout = 0.5
    try:
        while not daemon.should_stop(claimed):
            server.handle_request()
    finally:
        server.server_close()
        daemon.close()
    return 0


if __name__ == '__main__':
    sys.exit(serve())

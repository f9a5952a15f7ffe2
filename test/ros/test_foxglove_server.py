"""LiveServer and the protocol client in one process: channels, raw bytes, latching, errors."""

import json
import socket
import struct

from hypothesis import given
from hypothesis import strategies as st
import pytest

from kin_ros.live.front import SUBPROTOCOLS
from kin_ros.live.server import LiveChannel, LiveServer, LiveServerError
from kin_ros.live.ws_client import LEGACY_SUBPROTOCOL, FoxgloveClient, parse_message_data

from conftest import wait_for

STRING_DEFINITION = 'string data\n'


@pytest.fixture
def server():
    live = LiveServer('127.0.0.1', 0)
    yield live
    live.stop()


def test_advertises_raw_channel_and_forwards_bytes_with_log_time(server):
    assert server.port > 0 and server.url == f'ws://127.0.0.1:{server.port}'
    channel = server.add_channel('/chatter', 'std_msgs/msg/String', STRING_DEFINITION)
    with FoxgloveClient(server.url) as client:
        advertised = client.wait_for_channel('/chatter')
        assert (advertised.id, advertised.encoding, advertised.schema_name,
                advertised.schema_encoding, advertised.schema) == (
            channel.id, 'cdr', 'std_msgs/msg/String', 'ros2msg', STRING_DEFINITION)
        assert client.server_info['op'] == 'serverInfo'
        subscription = client.subscribe('/chatter')
        # Nothing was latched: the channel sends only what is logged after the subscription.
        payload = b'\x00\x01\x00\x00\x06\x00\x00\x00hello\x00'
        assert wait_for(lambda: channel.subscribers == 1, timeout=10.0)
        channel.log(payload, 1_234_567_890_123)
        (message,) = client.wait_for_messages('/chatter', count=1, timeout=10.0)
        assert (message.subscription_id, message.log_time_ns, message.payload) == (
            subscription, 1_234_567_890_123, payload)


def test_latched_channel_replays_distinct_messages_to_each_new_subscriber(server):
    channel = server.add_channel('/static', 'std_msgs/msg/String', STRING_DEFINITION,
                                 latched_depth=2)
    channel.log(b'a', 10)
    channel.log(b'b', 20)
    channel.log(b'a', 30)   # the same bytes again: kept once, with the newer log time
    assert channel.kept() == [(b'b', 20), (b'a', 30)]
    channel.log(b'c', 40)   # depth 2: the oldest goes
    assert channel.kept() == [(b'a', 30), (b'c', 40)]
    for _ in range(2):      # every late client gets the kept messages, in order
        with FoxgloveClient(server.url) as client:
            client.subscribe('/static')
            received = client.wait_for_messages('/static', count=2, timeout=10.0)
            assert [(m.payload, m.log_time_ns) for m in received] == [(b'a', 30), (b'c', 40)]


@pytest.mark.parametrize('subprotocol', ['foxglove.sdk.v1', LEGACY_SUBPROTOCOL])
def test_each_subprotocol_is_accepted_and_carries_the_same_frames(server, subprotocol):
    """Studio 1.x offers foxglove.websocket.v1, the SDK's clients foxglove.sdk.v1(.1)."""
    channel = server.add_channel('/chatter', 'std_msgs/msg/String', STRING_DEFINITION)
    with FoxgloveClient(server.url, subprotocol=subprotocol) as client:
        assert client.subprotocol == subprotocol
        assert wait_for(lambda: client.server_info is not None, timeout=10.0)
        assert client.server_info['name'] == 'kin_ros foxglove_bridge'
        assert client.wait_for_channel('/chatter').schema == STRING_DEFINITION
        subscription = client.subscribe('/chatter')
        assert wait_for(lambda: channel.subscribers == 1, timeout=10.0)
        for i in range(3):
            channel.log(bytes([i]) * 8, 100 + i)
        received = client.wait_for_messages('/chatter', count=3, timeout=10.0)
        assert [(m.subscription_id, m.payload, m.log_time_ns) for m in received] == [
            (subscription, bytes([i]) * 8, 100 + i) for i in range(3)]
    assert wait_for(lambda: channel.subscribers == 0, timeout=10.0)


def test_sdk_v1_1_passes_through_with_its_own_advertise_format(server):
    from websockets.sync.client import connect

    assert SUBPROTOCOLS == ('foxglove.sdk.v1.1', 'foxglove.sdk.v1', LEGACY_SUBPROTOCOL)
    server.add_channel('/chatter', 'std_msgs/msg/String', STRING_DEFINITION)
    with connect(server.url, subprotocols=['foxglove.sdk.v1.1', 'foxglove.sdk.v1'],
                 open_timeout=10) as ws:
        assert ws.subprotocol == 'foxglove.sdk.v1.1'   # the newest one both sides speak
        assert json.loads(ws.recv(timeout=10))['op'] == 'serverInfo'
        advertise = json.loads(ws.recv(timeout=10))
        assert advertise['op'] == 'advertise'
        assert advertise['schemas'][0]['data'] == STRING_DEFINITION   # v1.1: schemas apart
        assert advertise['channels'][0]['topic'] == '/chatter'


def test_client_offering_no_foxglove_subprotocol_gets_http_400():
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    refused = []
    live = LiveServer('127.0.0.1', 0, warn=refused.append)
    try:
        with pytest.raises(InvalidStatus) as info:
            connect(live.url, subprotocols=['foxglove.websocket.v2'], open_timeout=10)
        assert info.value.response.status_code == 400
        assert b'foxglove.websocket.v1' in info.value.response.body
        assert len(refused) == 1 and "['foxglove.websocket.v2']" in refused[0]
    finally:
        live.stop()


def test_latched_messages_go_to_each_new_subscription_only(server):
    """A late subscription gets every kept message; the ones already subscribed get nothing new."""
    channel = server.add_channel('/static', 'std_msgs/msg/String', STRING_DEFINITION,
                                 latched_depth=10)
    kept = [(b'world->robot1/odom', 10), (b'world->car1/odom', 20), (b'base->camera', 30)]
    for data, log_time in kept:
        channel.log(data, log_time)
    with FoxgloveClient(server.url, subprotocol=LEGACY_SUBPROTOCOL) as first, \
            FoxgloveClient(server.url) as second:
        first_id = first.subscribe('/static')
        got = first.wait_for_messages('/static', count=3, timeout=10.0)
        assert [(m.subscription_id, m.payload, m.log_time_ns) for m in got] == [
            (first_id, d, t) for d, t in kept]
        second.subscribe('/static')
        assert [(m.payload, m.log_time_ns) for m in
                second.wait_for_messages('/static', count=3, timeout=10.0)] == kept
        # A new static transform goes live to both, once.
        assert wait_for(lambda: channel.subscribers == 2, timeout=10.0)
        channel.log(b'new', 40)
        assert [m.payload for m in second.wait_for_messages('/static', 4)][3:] == [b'new']
        assert [m.payload for m in first.wait_for_messages('/static', 4)][3:] == [b'new']
        # The same client subscribing again (a panel that mounts later) gets them all again.
        first.unsubscribe(first_id)
        again = first.subscribe('/static')
        got = first.wait_for_messages('/static', count=8, timeout=10.0)
        assert [(m.subscription_id, m.payload) for m in got[4:]] == [
            (again, d) for d, _ in kept + [(b'new', 40)]]
        assert len(second.messages('/static')) == 4, 'replayed to a subscription that had them'


def test_removed_channel_is_unadvertised(server):
    server.add_channel('/gone', 'std_msgs/msg/String', STRING_DEFINITION)
    with FoxgloveClient(server.url) as client:
        client.wait_for_channel('/gone')
        server.remove_channel('/gone')
        assert wait_for(lambda: client.channel('/gone') is None, timeout=10.0)
    assert server.topics() == []
    with pytest.raises(LiveServerError, match='already advertised'):
        server.add_channel('/twice', 'std_msgs/msg/String', STRING_DEFINITION)
        server.add_channel('/twice', 'std_msgs/msg/String', STRING_DEFINITION)


def test_taken_port_raises_clear_error():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(('127.0.0.1', 0))
        sock.listen(1)
        port = sock.getsockname()[1]
        with pytest.raises(LiveServerError, match=f'port {port} on 127.0.0.1 is already in use'):
            LiveServer('127.0.0.1', port)
    with pytest.raises(LiveServerError, match='out of range'):
        LiveServer('127.0.0.1', 70000)


def test_message_data_frame_layout():
    frame = struct.pack('<BIQ', 0x01, 7, 2**40 + 5) + b'payload'
    message = parse_message_data(frame, received_ns=9)
    assert (message.subscription_id, message.log_time_ns, message.payload,
            message.received_ns) == (7, 2**40 + 5, b'payload', 9)
    with pytest.raises(ValueError, match='not a messageData frame'):
        parse_message_data(struct.pack('<BQ', 0x02, 5))
    with pytest.raises(ValueError):
        parse_message_data(json.dumps({'op': 'x'}).encode()[:3])


class RecordingChannel:
    """Stands in for foxglove.Channel: records what is logged."""

    def __init__(self):
        self.logged = []

    def log(self, data, log_time=None):
        self.logged.append((data, log_time))


@given(st.lists(st.tuples(st.sampled_from([b'a', b'b', b'c', b'd', b'e']),
                          st.integers(0, 10**18)), max_size=40),
       st.integers(1, 4))
def test_latched_keeps_the_last_distinct_messages_in_order(messages, depth):
    channel = LiveChannel(RecordingChannel(), 'std_msgs/msg/String', latched_depth=depth)
    order: list[bytes] = []   # reference: distinct payloads by last occurrence
    last: dict[bytes, int] = {}
    for data, log_time in messages:
        channel.log(data, log_time)
        if data in order:
            order.remove(data)
        order.append(data)
        last[data] = log_time
    assert channel.kept() == [(d, last[d]) for d in order[-depth:]]
    assert channel._channel.logged == messages   # every message is forwarded live, as is

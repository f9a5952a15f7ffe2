"""A minimal Foxglove WebSocket client (protocol v1), for tests, benchmarks and scripts.

It speaks the protocol as the Foxglove app does, with the ``websockets`` package (a test
dependency, imported when a client is created): the subprotocol ``foxglove.sdk.v1`` (or, with
``subprotocol=``, Foxglove Studio 1.x's ``foxglove.websocket.v1``: the same messages); the server
sends ``serverInfo`` and ``advertise`` (JSON text frames); the client sends ``subscribe``
(``{"op": "subscribe", "subscriptions": [{"id": <subscription id>, "channelId": <id>}]}``); the
server answers with binary ``messageData`` frames: opcode ``0x01``, uint32 subscription id,
uint64 log time (ns), then the payload (CDR bytes for ROS channels), little-endian.

Example::

    with FoxgloveClient('ws://127.0.0.1:8765') as client:
        client.subscribe('/robot1/odom')
        messages = client.wait_for_messages('/robot1/odom', count=1, timeout=5.0)
        print(client.channel('/robot1/odom').schema, messages[0].payload)
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import struct
import threading
import time

__all__ = ['FoxgloveClient', 'AdvertisedChannel', 'ReceivedMessage', 'MESSAGE_DATA',
           'SUBPROTOCOL', 'LEGACY_SUBPROTOCOL', 'parse_message_data']

SUBPROTOCOL = 'foxglove.sdk.v1'
#: The published protocol's name, which Foxglove Studio 1.x and ``@foxglove/ws-protocol`` offer.
LEGACY_SUBPROTOCOL = 'foxglove.websocket.v1'
#: Opcode of a server binary ``messageData`` frame.
MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')


@dataclass(frozen=True)
class AdvertisedChannel:
    """A channel as the server advertised it (``schema`` is the text of the definition)."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: str


@dataclass(frozen=True)
class ReceivedMessage:
    """One ``messageData`` frame: log time (ns), payload, and when it arrived (``time_ns``)."""

    subscription_id: int
    log_time_ns: int
    payload: bytes
    received_ns: int


def parse_message_data(frame: bytes, received_ns: int = 0) -> ReceivedMessage:
    """Decode a binary ``messageData`` frame; raise ValueError for any other frame."""
    if len(frame) < _HEADER.size or frame[0] != MESSAGE_DATA:
        raise ValueError(f'not a messageData frame (opcode {frame[:1].hex() or "none"})')
    _, subscription_id, log_time_ns = _HEADER.unpack_from(frame)
    return ReceivedMessage(subscription_id, log_time_ns, bytes(frame[_HEADER.size:]),
                           received_ns)


class FoxgloveClient:
    """Connect to a Foxglove WebSocket server; collect advertisements and subscribed messages.

    A reader thread receives every frame; ``messages(topic)`` is the list of what arrived on a
    subscribed topic so far, in order.
    """

    def __init__(self, url: str, open_timeout: float = 10.0, subprotocol: str = SUBPROTOCOL):
        """Connect to ``url`` (``ws://host:port``) offering ``subprotocol``; start reading."""
        from websockets.sync.client import connect

        self.url = url
        self._ws = connect(url, subprotocols=[subprotocol], open_timeout=open_timeout,
                           max_size=None, compression=None, legacy=True)
        #: The subprotocol the server accepted.
        self.subprotocol = self._ws.subprotocol
        self.server_info: dict | None = None
        self._channels: dict[int, AdvertisedChannel] = {}
        self._topics: dict[str, AdvertisedChannel] = {}
        self._subscriptions: dict[int, str] = {}
        self._retries: dict[int, int] = {}
        self.statuses: list[dict] = []
        self._messages: dict[str, list[ReceivedMessage]] = {}
        self._next_subscription = 1
        self._cond = threading.Condition()
        self._closed = False
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._read, name='foxglove-client', daemon=True)
        self._thread.start()

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _read(self) -> None:
        try:
            for frame in self._ws:
                now = time.time_ns()
                if isinstance(frame, bytes):
                    self._on_binary(frame, now)
                else:
                    self._on_text(json.loads(frame))
        except Exception as exc:  # noqa: BLE001 - reported through ``error``
            if not self._closed:
                self.error = exc
        finally:
            with self._cond:
                self._closed = True
                self._cond.notify_all()

    def _on_text(self, message: dict) -> None:
        with self._cond:
            op = message.get('op')
            if op == 'serverInfo':
                self.server_info = message
            elif op == 'advertise':
                for item in message['channels']:
                    channel = AdvertisedChannel(
                        id=item['id'], topic=item['topic'], encoding=item['encoding'],
                        schema_name=item['schemaName'],
                        schema_encoding=item.get('schemaEncoding', ''),
                        schema=item.get('schema', ''))
                    self._channels[channel.id] = channel
                    self._topics[channel.topic] = channel
            elif op == 'status':
                self.statuses.append(message)
                self._retry_unknown(message.get('message', ''))
            elif op == 'unadvertise':
                for channel_id in message['channelIds']:
                    channel = self._channels.pop(channel_id, None)
                    if channel is not None and self._topics.get(channel.topic) == channel:
                        del self._topics[channel.topic]
            self._cond.notify_all()

    def _retry_unknown(self, text: str) -> None:
        """Subscribe again when the server did not know an advertised channel yet.

        foxglove-sdk 0.30 now and then answers a subscription sent right after a channel's
        advertisement with ``Unknown channel ID: <id>``; the channel is still advertised, so the
        same subscription is sent again (at most 5 times). Called with the lock held.
        """
        prefix = 'Unknown channel ID: '
        if not text.startswith(prefix):
            return
        try:
            channel_id = int(text[len(prefix):])
        except ValueError:
            return
        channel = self._channels.get(channel_id)
        if channel is None:
            return
        for subscription_id, topic in self._subscriptions.items():
            if topic == channel.topic and self._retries.get(subscription_id, 0) < 5:
                self._retries[subscription_id] = self._retries.get(subscription_id, 0) + 1
                self._send_subscribe(subscription_id, channel_id)

    def _send_subscribe(self, subscription_id: int, channel_id: int) -> None:
        self._ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': subscription_id, 'channelId': channel_id}]}))

    def _on_binary(self, frame: bytes, received_ns: int) -> None:
        if not frame or frame[0] != MESSAGE_DATA:
            return
        message = parse_message_data(frame, received_ns)
        with self._cond:
            topic = self._subscriptions.get(message.subscription_id)
            if topic is not None:
                self._messages[topic].append(message)
                self._cond.notify_all()

    def _wait(self, predicate, timeout: float):
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                value = predicate()
                remaining = deadline - time.monotonic()
                if value or remaining <= 0 or self._closed:
                    return value
                self._cond.wait(remaining)

    def channel(self, topic: str) -> AdvertisedChannel | None:
        """Return the advertised channel of ``topic``, if any."""
        with self._cond:
            return self._topics.get(topic)

    def topics(self) -> list[str]:
        """Return the advertised topics, sorted."""
        with self._cond:
            return sorted(self._topics)

    def wait_for_channel(self, topic: str, timeout: float = 10.0) -> AdvertisedChannel:
        """Wait until ``topic`` is advertised; raise TimeoutError naming what was seen."""
        channel = self._wait(lambda: self._topics.get(topic), timeout)
        if channel is None:
            raise TimeoutError(f'{topic} not advertised by {self.url} within {timeout} s; '
                               f'advertised: {self.topics()}')
        return channel

    def subscribe(self, topic: str, timeout: float = 10.0) -> int:
        """Subscribe to ``topic`` (waiting for its advertisement); return the subscription id."""
        channel = self.wait_for_channel(topic, timeout)
        with self._cond:
            subscription_id = self._next_subscription
            self._next_subscription += 1
            self._subscriptions[subscription_id] = topic
            self._messages.setdefault(topic, [])
        self._send_subscribe(subscription_id, channel.id)
        return subscription_id

    def unsubscribe(self, subscription_id: int) -> None:
        """End subscription ``subscription_id``; what arrived on its topic stays in messages()."""
        with self._cond:
            self._subscriptions.pop(subscription_id, None)
        self._ws.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': [subscription_id]}))

    def messages(self, topic: str) -> list[ReceivedMessage]:
        """Return a copy of what arrived on subscribed ``topic`` so far."""
        with self._cond:
            return list(self._messages.get(topic, []))

    def wait_for_messages(self, topic: str, count: int = 1,
                          timeout: float = 10.0) -> list[ReceivedMessage]:
        """Wait until ``count`` messages arrived on ``topic``; return them all (maybe fewer)."""
        self._wait(lambda: len(self._messages.get(topic, [])) >= count, timeout)
        return self.messages(topic)

    def close(self) -> None:
        """Close the connection and stop the reader thread."""
        self._closed = True
        try:
            self._ws.close()
        finally:
            self._thread.join(timeout=5.0)

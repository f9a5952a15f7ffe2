"""A WebSocket front for the foxglove-sdk server: both subprotocols, latching per subscription.

foxglove-sdk 0.30 accepts only the subprotocols ``foxglove.sdk.v1`` / ``foxglove.sdk.v1.1`` and
answers HTTP 400 to a client offering the published ``foxglove.websocket.v1`` (Foxglove Studio
1.x, ``@foxglove/ws-protocol``, Lichtblick before 1.22.1), although the messages are the same.
The SDK has no option for it, so ``WebSocketFront`` listens on the public address and relays
each client, frame by frame, to the SDK server on a loopback port of its own:

- the handshake accepts ``foxglove.sdk.v1.1``, ``foxglove.sdk.v1`` and ``foxglove.websocket.v1``
  (the first of them the client offers); the upstream connection offers the same SDK
  subprotocol, or ``foxglove.sdk.v1`` for a ``foxglove.websocket.v1`` client. A client that
  offers none of them gets HTTP 400 naming the three.
- Latching per subscription: when a client subscribes to a channel that ``latched(channel_id)``
  returns messages for, those messages (CDR bytes, original log time in ns) are sent to that
  subscription only, as ``messageData`` frames, right after the subscription is relayed. A
  second client, or a second subscription of the same client, gets them again; nobody else
  does.
- foxglove-sdk now and then answers a subscription sent within milliseconds of a channel's
  advertisement with the status ``Unknown channel ID: <id>``. While the channel still exists
  (``latched`` does not return None) the front sends that subscription again (up to 5 times,
  10 ms apart) instead of showing the client the status.

Everything else passes through unchanged. The front runs an asyncio loop in a thread of its
own and uses the ``websockets`` package.
"""

from __future__ import annotations

import asyncio
from http import HTTPStatus
import json
import struct
import threading
from typing import Callable

__all__ = ['WebSocketFront', 'SUBPROTOCOLS', 'SDK_SUBPROTOCOL', 'LEGACY_SUBPROTOCOL']

#: What the SDK speaks, and what Foxglove Studio 1.x and ``@foxglove/ws-protocol`` offer.
SDK_SUBPROTOCOL = 'foxglove.sdk.v1'
LEGACY_SUBPROTOCOL = 'foxglove.websocket.v1'
#: Accepted at the handshake, in the order of preference when a client offers several.
SUBPROTOCOLS = ('foxglove.sdk.v1.1', SDK_SUBPROTOCOL, LEGACY_SUBPROTOCOL)
_MESSAGE_DATA = struct.Struct('<BIQ')
_UNKNOWN_CHANNEL = 'Unknown channel ID: '
_RESUBSCRIBE_TRIES = 5
_RESUBSCRIBE_DELAY_S = 0.01

#: channel id -> its kept (bytes, log time ns) messages; [] when not latched; None: no channel.
LatchedLookup = Callable[[int], 'list[tuple[bytes, int]] | None']


def _offered(request) -> list[str]:
    header = ','.join(request.headers.get_all('Sec-WebSocket-Protocol'))
    return [p.strip() for p in header.split(',') if p.strip()]


def _choose(offered: list[str]) -> str | None:
    for subprotocol in SUBPROTOCOLS:
        if subprotocol in offered:
            return subprotocol
    return None


class _Relay:
    """One client connection and its upstream connection to the SDK server."""

    def __init__(self, front: WebSocketFront, client):
        self.front = front
        self.client = client
        self.upstream = None
        #: subscription id -> channel id, as the client subscribed.
        self.subscriptions: dict[int, int] = {}
        self.retries: dict[int, int] = {}

    async def run(self) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed, InvalidHandshake

        chosen = self.client.subprotocol
        upstream_subprotocol = SDK_SUBPROTOCOL if chosen == LEGACY_SUBPROTOCOL else chosen
        try:
            self.upstream = await connect(
                self.front.upstream_url, subprotocols=[upstream_subprotocol],
                compression=None, max_size=None, ping_interval=None, open_timeout=10)
        except (OSError, InvalidHandshake, asyncio.TimeoutError) as exc:
            self.front.warn(f'Foxglove client {self.client.remote_address}: the server behind '
                            f'the front refused the connection ({exc})')
            await self.client.close(1011, 'server unavailable')
            return
        peer = self.client.remote_address
        peer = f'{peer[0]}:{peer[1]}' if peer else 'unknown'
        self.front.info(f'Foxglove client {peer} connected ({chosen})')
        down = asyncio.create_task(self._downstream())
        up = asyncio.create_task(self._upstream())
        try:
            await asyncio.wait({down, up}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            self.front.info(f'Foxglove client {peer} disconnected')
            for task in (down, up):
                task.cancel()
            await asyncio.gather(down, up, return_exceptions=True)
            for connection in (self.upstream, self.client):
                try:
                    await connection.close()
                except ConnectionClosed:
                    pass

    async def _upstream(self) -> None:
        """Client -> SDK server: relay every frame; latched replay after a subscribe."""
        from websockets.exceptions import ConnectionClosed

        try:
            async for frame in self.client:
                await self.upstream.send(frame)
                if isinstance(frame, str):
                    await self._on_client_text(frame)
        except ConnectionClosed:
            pass

    async def _downstream(self) -> None:
        """SDK server -> client: relay every frame, except statuses answered by a retry."""
        from websockets.exceptions import ConnectionClosed

        try:
            async for frame in self.upstream:
                if isinstance(frame, str) and await self._retried(frame):
                    continue
                await self.client.send(frame)
        except ConnectionClosed:
            pass

    async def _on_client_text(self, frame: str) -> None:
        try:
            message = json.loads(frame)
        except ValueError:
            return
        if not isinstance(message, dict):
            return
        op = message.get('op')
        if op == 'subscribe':
            for item in message.get('subscriptions') or []:
                try:
                    subscription_id, channel_id = int(item['id']), int(item['channelId'])
                except (KeyError, TypeError, ValueError):
                    continue
                self.subscriptions[subscription_id] = channel_id
                self.retries.pop(subscription_id, None)
                await self._replay(subscription_id, channel_id)
        elif op == 'unsubscribe':
            for subscription_id in message.get('subscriptionIds') or []:
                self.subscriptions.pop(subscription_id, None)
                self.retries.pop(subscription_id, None)

    async def _replay(self, subscription_id: int, channel_id: int) -> None:
        for data, log_time_ns in self.front.latched(channel_id) or []:
            await self.client.send(_MESSAGE_DATA.pack(0x01, subscription_id, log_time_ns) + data)

    async def _retried(self, frame: str) -> bool:
        """Answer an ``Unknown channel ID`` status for a live channel by subscribing again."""
        if _UNKNOWN_CHANNEL not in frame:
            return False
        try:
            message = json.loads(frame)
            text = message.get('message', '')
            start = text.index(_UNKNOWN_CHANNEL) + len(_UNKNOWN_CHANNEL)
            channel_id = int(text[start:].split()[0])
        except (ValueError, AttributeError, IndexError):
            return False
        if message.get('op') != 'status' or self.front.latched(channel_id) is None:
            return False
        pending = [s for s, c in self.subscriptions.items() if c == channel_id
                   and self.retries.get(s, 0) < _RESUBSCRIBE_TRIES]
        if not pending:
            return False
        await asyncio.sleep(_RESUBSCRIBE_DELAY_S)
        for subscription_id in pending:
            self.retries[subscription_id] = self.retries.get(subscription_id, 0) + 1
        await self.upstream.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': s, 'channelId': channel_id} for s in pending]}))
        return True


class WebSocketFront:
    """Listen on ``host:port`` and relay each Foxglove client to ``upstream_url``.

    ``latched(channel_id)`` gives the messages a new subscription of that channel gets first
    (see the module docstring). Raises OSError when ``host:port`` cannot be bound.
    """

    def __init__(self, host: str, port: int, upstream_url: str, latched: LatchedLookup,
                 warn: Callable[[str], None] | None = None,
                 info: Callable[[str], None] | None = None):
        """Bind ``host:port`` (0: a free port) and start serving in a thread.

        ``warn`` gets one line per refused client, ``info`` one per connection and its end.
        """
        self.upstream_url = upstream_url
        self.latched = latched
        self.warn = warn or (lambda text: None)
        self.info = info or (lambda text: None)
        self._loop = asyncio.new_event_loop()
        self._relays: set[asyncio.Task] = set()
        self._server = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port), daemon=True,
                                        name='foxglove-front')
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            self._thread.join(timeout=5.0)
            raise self._error
        self.port = self._server.sockets[0].getsockname()[1]

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(self._serve(host, port))
        except BaseException as exc:  # noqa: BLE001 - re-raised in the constructor
            self._error = exc
            self._ready.set()
            self._loop.close()
            return
        self._ready.set()
        try:
            self._loop.run_forever()
        finally:
            self._loop.close()

    async def _serve(self, host: str, port: int):
        from websockets.asyncio.server import serve

        return await serve(self._handle, host, port, process_request=self._check,
                           select_subprotocol=lambda _, offered: _choose(list(offered)),
                           compression=None, max_size=None, ping_interval=None)

    def _check(self, connection, request):
        offered = _offered(request)
        if _choose(offered) is None:
            self.warn(f'Foxglove client {connection.remote_address} refused: it offered the '
                      f'subprotocols {offered or "none"}, not one of {", ".join(SUBPROTOCOLS)}')
            return connection.respond(
                HTTPStatus.BAD_REQUEST,
                f'offer one of the WebSocket subprotocols {", ".join(SUBPROTOCOLS)}\n')
        return None

    async def _handle(self, connection) -> None:
        task = asyncio.current_task()
        self._relays.add(task)
        try:
            await _Relay(self, connection).run()
        finally:
            self._relays.discard(task)

    def stop(self) -> None:
        """Close the listening socket and every relayed connection (idempotent)."""
        if not self._thread.is_alive():
            return

        async def shutdown():
            self._server.close()
            for task in list(self._relays):
                task.cancel()
            await asyncio.gather(*self._relays, return_exceptions=True)
            await self._server.wait_closed()
            self._loop.stop()

        asyncio.run_coroutine_threadsafe(shutdown(), self._loop)
        self._thread.join(timeout=10.0)

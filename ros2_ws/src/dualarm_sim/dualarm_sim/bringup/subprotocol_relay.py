"""Accept Foxglove clients of either WebSocket subprotocol; relay them to foxglove-sdk's server.

foxglove-sdk's server accepts one subprotocol, ``foxglove.sdk.v1``, and answers any other
offer with HTTP 400 (it has no option for another name). The classic
``foxglove.websocket.v1`` that Lichtblick and older Foxglove clients offer is the same
protocol under its first name: the SDK's messages are those of the ws-protocol
specification (serverInfo, advertise, subscribe, unsubscribe, status: the same JSON
fields; messageData: opcode 1, uint32 subscription id, uint64 timestamp [ns], payload).

So a :class:`SubprotocolRelay` listens on the public address, agrees either name with
each client (``foxglove.sdk.v1`` when it offers both), opens one ``foxglove.sdk.v1``
connection per client to the SDK's server on its own loopback port, and passes every
message across unchanged, text as text and binary as binary, both ways, until either end
closes. It reads from the SDK's server only as fast as its client takes the messages: a
slow client still loses the oldest ones, in the SDK's per-client backlog. The relay runs
its asyncio loop on a thread of its own; it imports nothing of ROS.
"""

from __future__ import annotations

import asyncio
import threading

from websockets.asyncio.client import ClientConnection, connect
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed, WebSocketException
from websockets.frames import CloseCode

SDK_SUBPROTOCOL = 'foxglove.sdk.v1'
CLASSIC_SUBPROTOCOL = 'foxglove.websocket.v1'
SUBPROTOCOLS = (SDK_SUBPROTOCOL, CLASSIC_SUBPROTOCOL)   # in the order of preference
START_TIMEOUT = 10.0     # [s] for the relay to listen
STOP_TIMEOUT = 3.0       # [s] for its clients' connections to close at a stop

Peer = ClientConnection | ServerConnection


async def _forward(source: Peer, sink: Peer) -> None:
    """Send each message of ``source`` to ``sink`` until one of them closes."""
    try:
        async for message in source:
            await sink.send(message)
    except ConnectionClosed:
        pass


class SubprotocolRelay:
    """A WebSocket server on host:port for either subprotocol, in front of the SDK's server."""

    def __init__(self, host: str, port: int, upstream: str) -> None:
        """Listen on host:port (0: a free port), relaying to the ``upstream`` URL.

        :raises OSError: the address is not to be had (a port in use, an unknown host).
        """
        self._upstream = upstream
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name='foxglove_relay',
                                        daemon=True)
        self._thread.start()
        try:
            self._server: Server = asyncio.run_coroutine_threadsafe(
                self._listen(host, port), self._loop).result(START_TIMEOUT)
        except BaseException:
            self._end_loop()
            raise
        self.port: int = self._server.sockets[0].getsockname()[1]

    async def _listen(self, host: str, port: int) -> Server:
        # no compression: each message is relayed as it is, at the cost of a copy
        return await serve(self._relay, host, port, subprotocols=list(SUBPROTOCOLS),
                           compression=None)

    async def _relay(self, client: ServerConnection) -> None:
        try:
            server = await connect(self._upstream, subprotocols=[SDK_SUBPROTOCOL],
                                   compression=None, max_size=None, ping_interval=None)
        except (OSError, WebSocketException, TimeoutError) as error:
            await client.close(CloseCode.INTERNAL_ERROR, f'no Foxglove server: {error}'[:120])
            return
        async with server:
            pumps = [asyncio.create_task(_forward(server, client)),
                     asyncio.create_task(_forward(client, server))]
            _, pending = await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
            for pump in pending:
                pump.cancel()
            await asyncio.gather(*pending, return_exceptions=True)

    def stop(self) -> None:
        """Close every client's connection (going away) and stop listening."""
        async def close() -> None:
            self._server.close()
            await self._server.wait_closed()

        try:
            asyncio.run_coroutine_threadsafe(close(), self._loop).result(STOP_TIMEOUT)
        except TimeoutError:
            pass                # a client that does not answer the close: dropped below
        finally:
            self._end_loop()

    def _end_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(STOP_TIMEOUT)
        if not self._thread.is_alive():
            self._loop.close()

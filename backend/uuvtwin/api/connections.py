"""Connections that send nothing, send their headers a byte at a time, or ping without
reading, are closed.

uvicorn times out a keep-alive connection between requests, but not one that never
completes a request's headers: two thousand of those hold as many descriptors for ever. This
protocol gives every connection :data:`HEADER_TIMEOUT` seconds, from its opening or from its
last response, to complete the next request's headers. And at the connection limit a new
connection makes room: the oldest that is waiting for a request head goes, so that a flood
of idle connections does not keep others out until it times out (uvicorn answers every
request past the limit with a 503), nor holds more descriptors than the limit but for a moment.

uvicorn's WebSocket answers each ping at once, whether or not the client reads: a client
that sends pings and reads nothing grows the server's write buffer by a pong a ping, as fast
as it can send (a gigabyte in seconds). Past :data:`MAX_UNREAD` bytes unsent it is cut off.
"""

import asyncio
import logging
from typing import Any, ClassVar

from uvicorn.protocols.http.h11_impl import H11Protocol
from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol

HEADER_TIMEOUT = 10.0
"""s a connection has to send a complete request head."""
MAX_UNREAD = 4 * 2**20
"""bytes a WebSocket client may leave unread when it pings (a stream's largest message, its
hello, is a few hundred kB)."""
log = logging.getLogger("uuvtwin.api")


class TimedH11Protocol(H11Protocol):
    _head_timer: asyncio.TimerHandle | None = None
    waiting: ClassVar[dict["TimedH11Protocol", object]] = {}
    """The connections waiting for a request head, oldest first, each with the request
    cycle it waits after (one server a process)."""

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()
        if self.limit_concurrency is not None and len(self.connections) >= self.limit_concurrency:
            self._make_room()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._arm()

    def connection_lost(self, exc: Exception | None) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
        self.waiting.pop(self, None)
        super().connection_lost(exc)

    def handle_websocket_upgrade(self, event: Any) -> None:
        # the WebSocket's protocol has the connection now: this one hears no more of it
        self.waiting.pop(self, None)
        super().handle_websocket_upgrade(event)

    def _arm(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
        waiting_for = self.cycle
        self._head_timer = self.loop.call_later(HEADER_TIMEOUT, self._too_slow, waiting_for)
        self.waiting.pop(self, None)
        self.waiting[self] = waiting_for

    def _idle(self, waiting_for: object) -> bool:
        """No request head since it began to wait after ``waiting_for`` (nor an upgrade)."""
        upgraded = self.transport.get_protocol() is not self
        return self.cycle is waiting_for and not upgraded and not self.transport.is_closing()

    def _too_slow(self, waiting_for: object) -> None:
        self._head_timer = None
        if self._idle(waiting_for):
            # nothing to answer, just let go
            self.transport.close()

    def _make_room(self) -> None:
        for other, waiting_for in list(self.waiting.items()):
            if other is self:
                break
            del self.waiting[other]  # gone, busy or upgraded: waits no more, or waits anew
            if other._idle(waiting_for):
                other.transport.close()
                return


class BoundedWebSocketProtocol(WebSocketsSansIOProtocol):
    def handle_ping(self) -> None:
        if self.transport.is_closing():
            return  # cut off already: the rest of what it sent goes unanswered
        super().handle_ping()
        if self.transport.get_write_buffer_size() > MAX_UNREAD:
            log.warning("websocket cut off: it pings and does not read its pongs")
            self.transport.abort()

"""Request size limits, enforced while the body streams in (a Content-Length can lie)."""

import contextlib
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from uuvtwin.api.errors import error


class BodyTooLargeError(Exception):
    pass


class BodyLimit:
    """JSON bodies up to ``json_limit`` bytes; multipart uploads up to ``upload_limit``."""

    def __init__(self, app: ASGIApp, json_limit: int, upload_limit: int) -> None:
        self.app = app
        self.json_limit = json_limit
        self.upload_limit = upload_limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        multipart = headers.get(b"content-type", b"").startswith(b"multipart/")
        # the multipart envelope around the file is small: allow it on top of the file
        limit = self.upload_limit + 64 * 1024 if multipart else self.json_limit
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await self._refuse(scope, receive, send, limit)
            return
        seen = 0
        exceeded = False
        started = False

        async def counted() -> Message:
            nonlocal seen, exceeded
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    exceeded = True
                    raise BodyTooLargeError
            return message

        async def watched(message: Message) -> None:
            # once the body is over the limit, whatever the app makes of the error (FastAPI
            # calls it a body it cannot parse) is dropped for the 413 below
            nonlocal started
            if exceeded:
                return
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        with contextlib.suppress(BodyTooLargeError):
            await self.app(scope, counted, watched)
        if exceeded and not started:
            await self._refuse(scope, receive, send, limit)

    async def _refuse(self, scope: Scope, receive: Receive, send: Send, limit: int) -> None:
        response: Any = error(413, "too_large", f"request body over the {limit} byte limit")
        await response(scope, receive, send)

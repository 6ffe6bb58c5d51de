"""Who is calling: the bearer token a request carries, and the address quotas count by.

Its own module so that the route modules (``app``, ``campaigns``) share it without
importing each other."""

from typing import Annotated

from fastapi import Depends, Header, Request, WebSocket

from uuvtwin.session.session import SessionError


def bearer(authorization: Annotated[str | None, Header()] = None) -> str | None:
    """The token of ``Authorization: Bearer <token>``, if any."""
    if not authorization:
        return None
    scheme, _, token = authorization.partition(" ")
    if scheme.lower() != "bearer" or not token.strip():
        raise SessionError("unauthorized", "Authorization must be 'Bearer <token>'", 401)
    return token.strip()


Token = Annotated[str | None, Depends(bearer)]


def client_of(request: Request | WebSocket) -> str:
    """The caller's address: what the quotas count by."""
    return request.client.host if request.client else "unknown"

"""The service's outer guard: the token and the body size, checked before any body is read.

:class:`RequestGuard` is an ASGI middleware around every HTTP route:

1. with ``SOCSIM_API_TOKEN`` set, a mutating request (``POST``, ``PUT``, ``PATCH``, ``DELETE``)
   without ``Authorization: Bearer <token>`` is answered 401 from its headers alone, so an
   unauthenticated client cannot make the service read (or parse) a body at all;
2. a body longer than ``SOCSIM_MAX_BODY_BYTES`` is answered 413: at once when its
   ``Content-Length`` says so, else (a chunked body) as soon as the bytes read pass the limit —
   never more than the limit is held in memory.

The routes keep their own token dependency (it documents the requirement in the OpenAPI
schema); this guard only makes sure it is checked first.
"""

from __future__ import annotations

from fastapi import HTTPException
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.deps import token_matches
from app.safety import clean_msg

MUTATING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
UNAUTHORIZED = "a valid 'Authorization: Bearer <token>' header is needed"


def too_large(limit: int, got: str) -> list:
    return [{"loc": ["body"], "msg": f"body: the request body is larger than this service's limit "
                                     f"max_body_bytes = {limit} bytes (SOCSIM_MAX_BODY_BYTES; got {got})",
             "type": "limit_exceeded"}]


def _bearer(headers: dict[bytes, bytes]) -> object:
    value = headers.get(b"authorization", b"").decode("latin-1")
    scheme, _, credentials = value.partition(" ")
    return credentials.strip() if scheme.lower() == "bearer" and credentials.strip() else None


class RequestGuard:
    def __init__(self, app: ASGIApp, settings) -> None:
        self.app = app
        self.settings = settings

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {}
        for name, value in scope.get("headers", ()):
            headers.setdefault(name.lower(), value)
        settings = self.settings
        if scope.get("method") in MUTATING and settings.api_token and not token_matches(settings, _bearer(headers)):
            close = {"Connection": "close"} if b"content-length" in headers or b"transfer-encoding" in headers else {}
            await JSONResponse({"detail": UNAUTHORIZED}, status_code=401,
                               headers={"WWW-Authenticate": "Bearer", **close})(scope, receive, send)
            return   # (an unread body: the connection is closed, not drained)
        limit = settings.max_body_bytes
        length = headers.get(b"content-length")
        if length is not None:
            text = length.decode("latin-1").strip()
            if not text.isascii() or not text.isdigit() or len(text) > 18:
                await JSONResponse({"detail": clean_msg(f"Content-Length: not a length ({text!r})")},
                                   status_code=400)(scope, receive, send)
                return
            if int(text) > limit:
                await JSONResponse({"detail": too_large(limit, f"{int(text)} bytes")},
                                   status_code=413, headers={"Connection": "close"})(scope, receive, send)
                return
        await self.app(scope, _counting(receive, limit), send)


def _counting(receive: Receive, limit: int) -> Receive:
    """``receive`` that refuses (413, through FastAPI's HTTPException) a body past ``limit`` bytes."""
    seen = 0

    async def counted() -> Message:
        nonlocal seen
        message = await receive()
        if message["type"] == "http.request":
            seen += len(message.get("body", b""))
            if seen > limit:
                raise HTTPException(413, too_large(limit, f"more than {limit} bytes"),
                                    headers={"Connection": "close"})
        return message

    return counted

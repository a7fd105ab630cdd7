"""What a request may cost the server: its body's size and the time its headers and body may take
to arrive, and the connections uvicorn handles at once.

A body over its path's limit is refused before it is read (by Content-Length) or as soon as it
passes the limit (a chunked body), so a huge upload costs nothing. A body that has not all arrived
`body_timeout_s` after its request started is answered 408 and its connection closed, so a client
sending half a body and stalling holds nothing for long (uvicorn has no body timeout: the
deadline is kept here, around each `receive()`). A connection that has not sent a whole request
head `header_timeout_s` after it opened (or after its last response) is closed by the protocol
`header_deadline_protocol` makes (uvicorn's h11 protocol has no header timeout either).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

import h11
from fastapi.exceptions import HTTPException
from fastapi.responses import JSONResponse
from python_multipart.multipart import parse_options_header
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from uvicorn.protocols.http.h11_impl import H11Protocol

from grader.service.settings import ServiceSettings

# The whole body of a grading request (a shader of at most a few hundred KB and its fields).
MAX_GRADE_REQUEST = 2 * 1024 * 1024
# What a multipart form adds around the class's zip.
_FORM_OVERHEAD = 64 * 1024
MAX_HEADER_BYTES = 16 * 1024
"""A request line and headers longer than this are refused (400) by uvicorn's h11 parser."""
KEEP_ALIVE_S = 5
"""Seconds an idle keep-alive connection stays open (a proxy in front keeps its own idle
upstream connections for less)."""


def limit_for(settings: ServiceSettings) -> Callable[[str], int]:
    """The body limit of each path: the class's zip for /batch, a grading request elsewhere."""
    zip_limit = settings.zip_limits.max_bytes + _FORM_OVERHEAD
    return lambda path: zip_limit if path == "/batch" else MAX_GRADE_REQUEST


def connection_limit(settings: ServiceSettings) -> int:
    """uvicorn's limit_concurrency: `max_connections`, by default 4 per place in the queue (at
    least 64), so that the queue's 503 answers, not uvicorn's, are what a busy service says."""
    return settings.max_connections or max(64, 4 * settings.queue_size)


class BodyLimit:
    """Refuses a request body larger than its path allows before it is read (by Content-Length)
    or while it is read (a chunked body), so that a huge upload costs no memory or disk; answers
    408 (closing the connection) when the body has not all arrived `body_timeout_s` after the
    request started; and 400 for a form upload cut short (no closing boundary), which the form
    parser would otherwise take as a form without its last part."""

    def __init__(self, app: ASGIApp, limit_for: Callable[[str], int], body_timeout_s: float = 30.0) -> None:
        self.app = app
        self.limit_for = limit_for
        self.body_timeout_s = body_timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope["path"])
        headers = dict(scope["headers"])
        length = headers.get(b"content-length")
        if length is not None and length.isdigit() and int(length) > limit:
            response = JSONResponse({"detail": _too_large(limit)}, status_code=413, headers=_CLOSE)
            await response(scope, receive, send)
            return
        deadline = asyncio.get_running_loop().time() + self.body_timeout_s
        body = _Body(receive, limit, deadline, self.body_timeout_s, _closing_delimiter(headers))
        await self.app(scope, body.receive, send)


_CLOSE = {"Connection": "close"}


def _too_large(limit: int) -> str:
    return f"the upload is too large; the limit is {limit // 1024} KB"


def _closing_delimiter(headers: dict[bytes, bytes]) -> bytes | None:
    """The line that ends a multipart body ("--BOUNDARY--"); None for a body of another type."""
    kind, options = parse_options_header(headers.get(b"content-type"))
    boundary = options.get(b"boundary")
    return b"--" + boundary + b"--" if kind == b"multipart/form-data" and boundary else None


class _Body:
    """A request's `receive` under its size limit and deadline, watching a multipart body for its
    closing delimiter."""

    def __init__(
        self, receive: Receive, limit: int, deadline: float, timeout_s: float, delimiter: bytes | None
    ) -> None:
        self._receive = receive
        self.limit = limit
        self.deadline = deadline
        self.timeout_s = timeout_s
        self.delimiter = delimiter
        self.seen = 0
        self.complete = False
        self.tail = b""  # the end of what came, to find a delimiter split across messages

    async def receive(self) -> Message:
        if self.complete:  # after the body: waits for a disconnect, with no deadline
            return await self._receive()
        try:
            async with asyncio.timeout_at(self.deadline):
                got = await self._receive()
        except TimeoutError:
            raise HTTPException(
                408, f"the request's body did not arrive within {self.timeout_s:g} s; send it again", _CLOSE
            ) from None
        chunk = got.get("body", b"")
        self.seen += len(chunk)
        if self.seen > self.limit:
            raise HTTPException(413, _too_large(self.limit), _CLOSE)
        self.complete = got["type"] != "http.request" or not got.get("more_body", False)
        if self.delimiter is not None:
            self._watch(chunk, got["type"] == "http.request")
        return got

    def _watch(self, chunk: bytes, arrived: bool) -> None:
        """Raises 400 when a non-empty multipart body ended without its closing delimiter."""
        assert self.delimiter is not None
        window = self.tail + chunk
        if self.delimiter in window:
            self.delimiter = None  # found: nothing more to watch
            return
        self.tail = window[-len(self.delimiter) :]
        if self.complete and arrived and self.seen:
            raise HTTPException(
                400,
                "the form upload is cut short: it does not end with its closing boundary; send it again",
                _CLOSE,
            )


_HEAD_TIMEOUT = b"the request's headers did not arrive in time; send the request again"
_REQUEST_TIMEOUT = (
    b"HTTP/1.1 408 Request Timeout\r\ncontent-type: text/plain; charset=utf-8\r\n"
    b"content-length: %d\r\nconnection: close\r\n\r\n%s" % (len(_HEAD_TIMEOUT), _HEAD_TIMEOUT)
)


def header_deadline_protocol(header_timeout_s: float) -> type[H11Protocol]:
    """uvicorn's h11 protocol with a deadline on each request's head: a connection that has not
    sent a whole request line and headers `header_timeout_s` after it opened, or after it began
    its next request, is closed (408 when it had sent part of one)."""

    class HeaderDeadline(H11Protocol):
        _head_timer: asyncio.TimerHandle | None = None

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._arm()

        def data_received(self, data: bytes) -> None:
            if self._head_timer is None and self.conn.their_state is h11.IDLE:
                self._arm()  # the next request on a kept-alive connection
            super().data_received(data)
            if self.conn.their_state is not h11.IDLE:
                self._disarm()

        def connection_lost(self, exc: Exception | None) -> None:
            self._disarm()
            super().connection_lost(exc)

        def _arm(self) -> None:
            self._disarm()
            self._head_timer = self.loop.call_later(header_timeout_s, self._too_slow)

        def _disarm(self) -> None:
            if self._head_timer is not None:
                self._head_timer.cancel()
                self._head_timer = None

        def _too_slow(self) -> None:
            self._head_timer = None
            if self.conn.their_state is not h11.IDLE or self.transport.is_closing():
                return
            if self.conn.trailing_data[0]:  # part of a request head: say why
                self.transport.write(_REQUEST_TIMEOUT)
            self.transport.close()

    return HeaderDeadline

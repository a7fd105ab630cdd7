"""The cap on a request's body, enforced before the body is read so a huge upload costs nothing."""

from __future__ import annotations

from collections.abc import Callable

from fastapi.exceptions import HTTPException
from fastapi.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from grader.service.settings import ServiceSettings

# The whole body of a grading request (a shader of at most a few hundred KB and its fields).
MAX_GRADE_REQUEST = 2 * 1024 * 1024
# What a multipart form adds around the class's zip.
_FORM_OVERHEAD = 64 * 1024


def limit_for(settings: ServiceSettings) -> Callable[[str], int]:
    """The body limit of each path: the class's zip for /batch, a grading request elsewhere."""
    zip_limit = settings.zip_limits.max_bytes + _FORM_OVERHEAD
    return lambda path: zip_limit if path == "/batch" else MAX_GRADE_REQUEST


class BodyLimit:
    """Refuses a request body larger than its path allows before it is read (by Content-Length)
    or while it is read (a chunked body), so that a huge upload costs no memory or disk."""

    def __init__(self, app: ASGIApp, limit_for: Callable[[str], int]) -> None:
        self.app = app
        self.limit_for = limit_for

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope["path"])
        message = f"the upload is too large; the limit is {limit // 1024} KB"
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > limit:
            response = JSONResponse({"detail": message}, status_code=413, headers={"Connection": "close"})
            await response(scope, receive, send)
            return
        seen = 0

        async def bounded() -> Message:
            nonlocal seen
            got = await receive()
            seen += len(got.get("body", b""))
            if seen > limit:
                raise HTTPException(413, message)
            return got

        await self.app(scope, bounded, send)

"""The security headers of every response, and the opt-in API documentation pages.

The pages load only the service's own files: the stylesheet and the upload page's script are
static files (`static/`), no page has inline script, style or event attributes, and the report's
pictures are data URLs. /docs and /redoc (on with GRADER_API_DOCS=1) load Swagger UI and ReDoc
from their CDN, so they alone get a policy that allows it, with their one inline script hashed.
"""

from __future__ import annotations

import base64
import hashlib
import re
from collections.abc import Awaitable, Callable, Mapping

from fastapi import FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "object-src 'none'; frame-ancestors 'none'; base-uri 'none'; form-action 'self'"
)
"""The Content-Security-Policy of every response but the documentation pages."""
HEADERS: Mapping[str, str] = {
    "Content-Security-Policy": POLICY,
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cross-Origin-Opener-Policy": "same-origin",
}
"""Added to every response that does not set them itself."""
_CDN = "https://cdn.jsdelivr.net"
_INLINE_SCRIPT = re.compile(r"<script>(.*?)</script>", re.DOTALL)


class SecurityHeaders:
    """Adds `HEADERS` to every HTTP response, errors included, keeping any the response set."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for name, value in HEADERS.items():
                    headers.setdefault(name, value)
            await send(message)

        await self.app(scope, receive, with_headers)


def _script_hash(script: str) -> str:
    digest = hashlib.sha256(script.encode("utf-8")).digest()
    return f"'sha256-{base64.b64encode(digest).decode('ascii')}'"


def docs_policy(page: str) -> str:
    """The policy of a documentation page: the CDN's scripts and styles, the page's inline scripts
    by their hashes, and inline styles (ReDoc and Swagger UI write their own)."""
    hashes = "".join(f" {_script_hash(s)}" for s in _INLINE_SCRIPT.findall(page))
    return (
        f"default-src 'self'; script-src 'self' {_CDN}{hashes}; "
        f"style-src 'self' {_CDN} 'unsafe-inline'; img-src 'self' data:; worker-src 'self' blob:; "
        "object-src 'none'; frame-ancestors 'none'; base-uri 'none'; form-action 'self'"
    )


def add_docs_pages(app: FastAPI) -> None:
    """Serves /docs (Swagger UI) and /redoc (ReDoc) over the app's /openapi.json."""
    assert app.openapi_url is not None
    pages = {
        "/docs": get_swagger_ui_html(
            openapi_url=app.openapi_url, title=f"{app.title}: API", swagger_favicon_url="data:,"
        ),
        "/redoc": get_redoc_html(
            openapi_url=app.openapi_url,
            title=f"{app.title}: API",
            redoc_favicon_url="data:,",
            with_google_fonts=False,
        ),
    }
    for path, response in pages.items():
        app.add_api_route(path, _page(bytes(response.body).decode("utf-8")), include_in_schema=False)


def _page(html: str) -> Callable[[], Awaitable[HTMLResponse]]:
    policy = docs_policy(html)

    async def page() -> HTMLResponse:
        return HTMLResponse(html, headers={"Content-Security-Policy": policy})

    return page

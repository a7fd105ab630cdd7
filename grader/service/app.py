"""The HTTP service: an upload page for students, a JSON API, and batch jobs for teachers.

A thin layer over the library: requests are turned into gradings for the worker pool (grading
never runs in the server process; see `grading.py`) and reports are turned back into JSON or HTML.
Errors are mapped to HTTP in one place, `errors.py`.

    app = create_app(ServiceSettings.from_env())    # settings read from the environment here only
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp

from grader.grading.pool import Runner
from grader.service import batch_routes, grading_routes, pages
from grader.service.errors import install_error_handlers
from grader.service.headers import SecurityHeaders, add_docs_pages
from grader.service.limits import (
    KEEP_ALIVE_S,
    MAX_HEADER_BYTES,
    BodyLimit,
    connection_limit,
    header_deadline_protocol,
    limit_for,
)
from grader.service.settings import ServiceSettings
from grader.service.state import Service

_STATIC = Path(__file__).resolve().parent / "static"


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Starts the app's Service (its pool, store and runner) and stops it when the app stops."""
    service: Service = app.state.service
    service.start()
    try:
        yield
    finally:
        await asyncio.to_thread(service.stop)


class _App(FastAPI):
    """FastAPI whose outermost layer adds the security headers, so that every response has them,
    Starlette's own 500 page included."""

    def build_middleware_stack(self) -> ASGIApp:
        return SecurityHeaders(super().build_middleware_stack())


def create_app(settings: ServiceSettings | None = None, *, pool: Runner | None = None) -> FastAPI:
    """The service's app. `pool` replaces the worker pool (tests); by default the app starts
    `settings.worker_count` workers when it starts and stops them when it stops. /docs and
    /redoc are served only with `settings.api_docs`; /openapi.json always."""
    settings = settings or ServiceSettings()
    app = _App(
        title="GLSL lighting lab grader",
        summary="Grades vertex shaders of the lighting lab (OpenGL session 3.1) under headless EGL.",
        version="0.1.0",
        lifespan=_lifespan,
        docs_url=None,
        redoc_url=None,
    )
    app.state.service = Service(settings, pool)
    install_error_handlers(app)
    app.add_middleware(
        BodyLimit,  # type: ignore[arg-type]
        limit_for=limit_for(settings),
        body_timeout_s=settings.body_timeout_s,
    )
    app.include_router(grading_routes.router)
    app.include_router(pages.router)
    app.include_router(batch_routes.router)
    app.include_router(batch_routes.sign_in_router)
    app.mount("/static", StaticFiles(directory=_STATIC), name="static")
    if settings.api_docs:
        add_docs_pages(app)
    return app


GRACEFUL_SHUTDOWN_S = 10
"""Seconds a stopping service waits for requests in flight before it closes them."""


def serve(settings: ServiceSettings) -> None:
    """Runs the service with uvicorn until it is stopped (Ctrl-C or SIGTERM), with bounds on
    what a client may hold: the request head's size and time, idle keep-alive connections, and
    the connections handled at once (the body's time is bounded by `BodyLimit`)."""
    import uvicorn

    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level="info",
        http=header_deadline_protocol(settings.header_timeout_s),
        h11_max_incomplete_event_size=MAX_HEADER_BYTES,
        timeout_keep_alive=KEEP_ALIVE_S,
        limit_concurrency=connection_limit(settings),
        # A request held by a frozen worker is answered at its deadline; SIGTERM does not wait that long.
        timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S,
    )

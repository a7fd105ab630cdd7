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

from fastapi import FastAPI

from grader.grading.pool import Runner
from grader.service import batch_routes, grading_routes, pages
from grader.service.errors import install_error_handlers
from grader.service.limits import BodyLimit, limit_for
from grader.service.settings import ServiceSettings
from grader.service.state import Service


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Starts the app's Service (its pool, store and runner) and stops it when the app stops."""
    service: Service = app.state.service
    service.start()
    try:
        yield
    finally:
        await asyncio.to_thread(service.stop)


def create_app(settings: ServiceSettings | None = None, *, pool: Runner | None = None) -> FastAPI:
    """The service's app. `pool` replaces the worker pool (tests); by default the app starts
    `settings.worker_count` workers when it starts and stops them when it stops."""
    settings = settings or ServiceSettings()
    app = FastAPI(
        title="GLSL lighting lab grader",
        summary="Grades vertex shaders of the lighting lab (OpenGL session 3.1) under headless EGL.",
        version="0.1.0",
        lifespan=_lifespan,
    )
    app.state.service = Service(settings, pool)
    install_error_handlers(app)
    app.add_middleware(BodyLimit, limit_for=limit_for(settings))  # type: ignore[arg-type]
    app.include_router(grading_routes.router)
    app.include_router(pages.router)
    app.include_router(batch_routes.router)
    return app


def serve(settings: ServiceSettings) -> None:
    """Runs the service with uvicorn until it is stopped (Ctrl-C or SIGTERM)."""
    import uvicorn

    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")

"""The HTTP service: an upload page for students, a JSON API, and batch jobs for teachers.

A thin layer over the library: requests are turned into GradeJobs for the worker pool (grading
never runs in the server process) and reports are turned back into JSON or HTML. Errors are
mapped to HTTP in one place (`_install_error_handlers`): a student's fault in the shader is a
graded report (200); a request that cannot be carried out is a 4xx with a sentence saying why.

    app = create_app(ServiceSettings.from_env())    # settings read from the environment here only
"""

from __future__ import annotations

import asyncio
import base64
import hmac
import json
import math
import os
import threading
import time
from collections.abc import AsyncIterator, Callable, Mapping
from concurrent.futures import Future
from contextlib import ExitStack, asynccontextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from fastapi import Depends, FastAPI, File, Form, Request, UploadFile
from fastapi.exceptions import HTTPException, RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from jinja2 import Environment, FileSystemLoader, select_autoescape
from starlette.datastructures import FormData
from starlette.datastructures import UploadFile as StarletteUpload
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from grader.batch import Pool, ZipLimits, read_class_zip, results_csv
from grader.errors import InvalidClass, InvalidSubmission, InvalidWidget, UnknownExercise, UsageError
from grader.grading.exercises import load_exercises, select
from grader.grading.pool import KILL_GRACE_S, GradeJob, WorkerPool
from grader.jobs.store import DONE, BatchRunner, JobStatus, JobStore
from grader.report.catalog import catalog
from grader.report.images import to_png
from grader.report.records import Report
from grader.settings import PROJECT_ROOT, Settings
from grader.submission.source import decode_source
from grader.submission.widget import load_widget_text, parse_widget

_TEMPLATES = Path(__file__).resolve().parent / "templates"
# Text fields of a form (a pasted shader, widget JSON) and the whole body of a grading request.
_MAX_FORM_FIELD = 1024 * 1024
_MAX_GRADE_REQUEST = 2 * 1024 * 1024


# ---- settings ----------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class ServiceSettings:
    """How the service runs. Every field has a default; `from_env` reads GRADER_* variables."""

    grading: Settings = field(default_factory=Settings)
    host: str = "127.0.0.1"
    port: int = 8000
    token: str | None = None
    """Bearer token teachers send to POST /batch and GET /batch/{id}; batch jobs are off without."""
    data_dir: Path = PROJECT_ROOT / "data"
    db_url: str | None = None
    """SQLAlchemy URL of the job store; by default a SQLite file in data_dir."""
    workers: int | None = None
    """Grading worker processes; one per core when None."""
    queue_size: int = 32
    """Students' gradings waiting or running at once; past it the service answers 503."""
    max_tasks: int = 1000
    """Jobs a worker runs before it is replaced by a fresh one."""
    kill_grace_s: float = KILL_GRACE_S
    zip_limits: ZipLimits = field(default_factory=ZipLimits)
    replica: str | None = None
    """This replica's name in the batch jobs' claims (by default the host's name); replicas
    that share a database on one host need different names."""

    @property
    def database_url(self) -> str:
        return self.db_url or f"sqlite:///{self.data_dir / 'grader.db'}"

    @property
    def worker_count(self) -> int:
        return self.workers or os.cpu_count() or 1

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> ServiceSettings:
        """Settings from GRADER_TOKEN, GRADER_DATA_DIR, GRADER_DB_URL, GRADER_REPLICA, GRADER_WORKERS,
        GRADER_QUEUE_SIZE, GRADER_MAX_TASKS, GRADER_KILL_GRACE and the grading settings'
        variables; explicit overrides (not None) win."""
        env = os.environ if environ is None else environ
        values: dict[str, Any] = {"grading": Settings.from_env()}
        if env.get("GRADER_TOKEN"):
            values["token"] = env["GRADER_TOKEN"]
        if env.get("GRADER_DATA_DIR"):
            values["data_dir"] = Path(env["GRADER_DATA_DIR"])
        if env.get("GRADER_DB_URL"):
            values["db_url"] = env["GRADER_DB_URL"]
        if env.get("GRADER_REPLICA"):
            values["replica"] = env["GRADER_REPLICA"]
        for name, key, kind in (
            ("workers", "GRADER_WORKERS", int),
            ("queue_size", "GRADER_QUEUE_SIZE", int),
            ("max_tasks", "GRADER_MAX_TASKS", int),
            ("kill_grace_s", "GRADER_KILL_GRACE", float),
        ):
            if env.get(key):
                values[name] = kind(env[key])
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)


# ---- errors of requests, and the one place that maps errors to HTTP ----------------------------


class RequestError(UsageError):
    """A request the service cannot carry out, with its HTTP status."""

    status_code = 400
    headers: dict[str, str] = {}

    def __init__(self, message: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        if headers is not None:
            self.headers = headers


class MissingField(RequestError):
    status_code = 422


class UploadTooLarge(RequestError):
    status_code = 413


class UnsupportedMediaType(RequestError):
    status_code = 415


class Unauthorized(RequestError):
    status_code = 401
    headers = {"WWW-Authenticate": "Bearer"}


class BatchDisabled(RequestError):
    status_code = 403


class JobNotFound(RequestError):
    status_code = 404


class JobNotDone(RequestError):
    status_code = 409


class ServiceBusy(RequestError):
    status_code = 503


_STATUS: dict[type[Exception], int] = {
    InvalidSubmission: 400,
    InvalidClass: 400,
    UnknownExercise: 422,
    InvalidWidget: 422,
    UsageError: 400,
}


def _status_of(exc: Exception) -> int:
    if isinstance(exc, RequestError):
        return exc.status_code
    for kind in type(exc).__mro__:
        if kind in _STATUS:
            return _STATUS[kind]
    return 500


def _wants_html(request: Request) -> bool:
    return request.url.path == "/"


def _install_error_handlers(app: FastAPI) -> None:
    async def usage(request: Request, exc: Exception) -> Response:
        headers = exc.headers if isinstance(exc, RequestError) else {}
        return _error_response(request, _status_of(exc), str(exc), headers)

    async def validation(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, RequestValidationError)
        words = []
        for error in exc.errors():
            where = ".".join(str(p) for p in error.get("loc", ()) if p not in ("body", "query", "path"))
            words.append(f"{where}: {error.get('msg', 'invalid')}" if where else str(error.get("msg")))
        return _error_response(request, 422, "; ".join(words) or "the request is not valid", {})

    async def http(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, StarletteHTTPException)
        message = exc.detail if isinstance(exc.detail, str) else json.dumps(exc.detail)
        if exc.status_code == 404 and message == "Not Found":
            message = f"there is no page {request.url.path}; the upload page is /, the API is at /docs"
        return _error_response(request, exc.status_code, message, dict(exc.headers or {}))

    app.add_exception_handler(UsageError, usage)
    app.add_exception_handler(RequestValidationError, validation)
    app.add_exception_handler(StarletteHTTPException, http)


def _error_response(request: Request, status: int, message: str, headers: dict[str, str]) -> Response:
    if _wants_html(request):
        service: _Service = request.app.state.service
        page = service.render("form.html", error=message, exercises=service.listing)
        return HTMLResponse(page, status_code=status, headers=headers)
    return JSONResponse({"detail": message}, status_code=status, headers=headers)


class _BodyLimit:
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


class _Service:
    """The state a running app keeps: the pool, the store, the runner, and the count of
    students' gradings waiting or running in the pool (under a lock: a grading's end is counted on
    the pool's thread)."""

    def __init__(self, settings: ServiceSettings, pool: Pool | None) -> None:
        self.settings = settings
        self.grading = settings.grading
        self.table = load_exercises(self.grading.scenes_dir, self.grading.reference_dir)
        self.exercises = sorted(self.table)
        self.listing = catalog(self.grading)
        self._pool = pool
        self._resources = ExitStack()
        self.store: JobStore | None = None
        self.runner: BatchRunner | None = None
        self.in_flight = 0
        self._count = threading.Lock()
        self.average_s = 1.0
        self._templates = Environment(
            loader=FileSystemLoader(_TEMPLATES), autoescape=select_autoescape(["html"])
        )

    @property
    def pool(self) -> Pool:
        assert self._pool is not None, "the service is not started"
        return self._pool

    def start(self) -> None:
        if self._pool is None:
            # Stopped, not closed, when the service stops: a restart resumes what was cut off.
            self._pool = self._resources.enter_context(
                WorkerPool(
                    self.grading,
                    jobs=self.settings.worker_count,
                    max_tasks=self.settings.max_tasks,
                    kill_grace_s=self.settings.kill_grace_s,
                )
            )
        if self.settings.db_url is None:
            self.settings.data_dir.mkdir(parents=True, exist_ok=True)
        self.store = JobStore(self.settings.database_url)
        self.runner = BatchRunner(
            self.store, self.pool, self.exercises, self.settings.worker_count, owner=self.settings.replica
        )
        self.runner.start()

    def stop(self) -> None:
        if self.runner is not None:
            self.runner.stop()
        self._resources.close()
        if self.store is not None:
            self.store.close()

    def render(self, template: str, **values: Any) -> str:
        return self._templates.get_template(template).render(**values)

    async def grade(self, job: GradeJob) -> Report:
        """Grades in the pool without blocking the event loop; refuses past the queue's size."""
        if self.in_flight >= self.settings.queue_size:
            wait_s = math.ceil(self.average_s * (self.in_flight + 1) / self.settings.worker_count)
            raise ServiceBusy(
                f"the grader is busy ({self.in_flight} shaders are being graded); try again in {wait_s} s",
                {"Retry-After": str(max(1, wait_s))},
            )
        started = time.perf_counter()
        future = self.pool.submit(job)
        with self._count:
            self.in_flight += 1
        # Counted until the worker is done, not until the client stops waiting: a client that
        # disconnects leaves its job running (its report is kept for a retry).
        future.add_done_callback(self._job_ended)
        await _finished(future)
        report = self.pool.result(job, future)
        self.average_s = 0.8 * self.average_s + 0.2 * (time.perf_counter() - started)
        return report

    def _job_ended(self, _: Future[Any]) -> None:
        with self._count:  # called on the pool's thread
            self.in_flight -= 1

    def check_token(self, credentials: HTTPAuthorizationCredentials | None) -> None:
        token = self.settings.token
        if not token:
            raise BatchDisabled(
                "batch grading is turned off on this server: its configuration sets no GRADER_TOKEN"
            )
        if credentials is None or credentials.scheme.lower() != "bearer":
            raise Unauthorized("batch grading needs the teachers' token: send 'Authorization: Bearer TOKEN'")
        if not hmac.compare_digest(credentials.credentials.encode(), token.encode()):
            raise Unauthorized("the token is not the one this server was given")


async def _finished(future: Future[Any]) -> None:
    """Waits for a pool's future without blocking the event loop. (An asyncio future wrapping
    it would hold the job's exception, and log it when collected, since pool.result reads it.)"""
    loop = asyncio.get_running_loop()
    done = asyncio.Event()

    def wake(_: Future[Any]) -> None:
        with suppress(RuntimeError):  # the loop closed: the service stopped meanwhile
            loop.call_soon_threadsafe(done.set)

    future.add_done_callback(wake)
    await done.wait()


# ---- turning requests into library calls -------------------------------------------------------


def _exercise_numbers(values: list[str] | None, known: list[int]) -> tuple[int, ...]:
    numbers = []
    for value in values or []:
        text = value.strip()
        if not text:
            continue
        if not text.isdigit():
            listed = ", ".join(str(n) for n in known)
            raise UnknownExercise(f"unknown exercise {text!r}; the exercises are {listed}")
        numbers.append(int(text))
    return tuple(numbers)


def _seed(value: str | None) -> int | None:
    if value is None or not value.strip():
        return None
    try:
        return int(value.strip())
    except ValueError:
        raise RequestError(f"the seed must be a whole number, got {value!r}") from None


def _widget(text: str | None) -> dict[str, Any]:
    if text is None or not text.strip():
        return {}
    return load_widget_text(text).to_json()


async def _read_upload(upload: StarletteUpload, limit: int) -> bytes:
    data = await upload.read(limit + 1)
    if len(data) > limit:
        name = upload.filename or "the file"
        raise UploadTooLarge(
            f"{name} is larger than {limit // 1024} KB, the limit; a vertex shader is a few KB. "
            "Upload the .vert file itself"
        )
    return data


def _check_multipart(request: Request) -> None:
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "multipart/form-data":
        example = (
            "curl -H 'Authorization: Bearer TOKEN' -F zip=@class.zip URL/batch"
            if request.url.path == "/batch"
            else "curl -F shader=@ex2.vert -F exercise=2 URL/grade"
        )
        raise UnsupportedMediaType(
            f"send a form upload (multipart/form-data), not {kind or 'a body without a type'}; e.g. {example}"
        )


def _image_urls(images: dict[str, np.ndarray]) -> dict[str, str]:
    return {
        name: "data:image/png;base64," + base64.b64encode(to_png(pixels)).decode("ascii")
        for name, pixels in sorted(images.items())
    }


def _job(
    service: _Service,
    data: bytes,
    name: str,
    exercises: tuple[int, ...],
    widget: dict[str, Any],
    seed: int | None,
    images: bool,
) -> GradeJob:
    """A checked job: known exercises, and source text (raises InvalidSubmission otherwise)."""
    select(service.table, list(exercises) or None)
    source = decode_source(data, name, service.grading.max_source_bytes)
    return GradeJob(source, exercises, widget, seed, images=images)


def _colour(value: str, what: str) -> list[float]:
    text = value.strip().lstrip("#")
    if len(text) != 6 or any(c not in "0123456789abcdefABCDEF" for c in text):
        raise InvalidWidget(f"the {what} must be a colour like #0000cc, got {value!r}")
    return [int(text[i : i + 2], 16) / 255 for i in (0, 2, 4)]


def _number(value: str, what: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise InvalidWidget(f"the {what} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InvalidWidget(f"the {what} must be a number, got {value!r}")
    return number


def widget_from_form(form: FormData) -> dict[str, Any]:
    """The widget values of the upload page: its material and key fields, over the optional
    JSON of the other values."""
    raw = form.get("widget")
    data: dict[str, Any] = {}
    if isinstance(raw, str) and raw.strip():
        data = _widget(raw)
    if form.get("fw_on"):
        data["floor_wall_material"] = {
            "amb": _colour(str(form.get("fw_amb", "")), "floor/wall ambient colour"),
            "diff": _colour(str(form.get("fw_diff", "")), "floor/wall diffuse colour"),
            "spec": _colour(str(form.get("fw_spec", "")), "floor/wall specular colour"),
            "shin": _number(str(form.get("fw_shin", "")), "floor/wall shininess"),
        }
    if form.get("keys_on"):
        data["key_moves"] = {
            key: [
                _number(str(form.get(f"{key.lower()}_{axis}", "0") or "0"), f"{key} move's {axis}")
                for axis in "xyz"
            ]
            for key in ("K", "L")
        }
    return parse_widget(data or None).to_json()


_bearer = HTTPBearer(auto_error=False, description="The teachers' token (GRADER_TOKEN).")


def _teacher(
    request: Request, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> None:
    request.app.state.service.check_token(credentials)


async def _page_job(form: FormData, service: _Service) -> GradeJob:
    """The job of the upload page's form: a file or pasted text, ticked exercises, widget fields."""
    grading = service.grading
    upload = form.get("shader")
    pasted = form.get("source")
    if isinstance(upload, StarletteUpload) and upload.filename:
        data = await _read_upload(upload, grading.max_source_bytes)
        name = upload.filename
    elif isinstance(pasted, str) and pasted.strip():
        data = pasted.encode("utf-8")
        if len(data) > grading.max_source_bytes:
            raise UploadTooLarge(f"the pasted shader is larger than {grading.max_source_bytes // 1024} KB")
        name = "pasted.vert"
    else:
        raise MissingField("choose a .vert file or paste the shader's text")
    chosen = _exercise_numbers([v for v in form.getlist("exercise") if isinstance(v, str)], service.exercises)
    return _job(service, data, name, chosen, widget_from_form(form), None, True)


# ---- the app -----------------------------------------------------------------------------------


def create_app(settings: ServiceSettings | None = None, *, pool: Pool | None = None) -> FastAPI:
    """The service's app. `pool` replaces the worker pool (tests); by default the app starts
    `settings.worker_count` workers when it starts and stops them when it stops."""
    settings = settings or ServiceSettings()
    service = _Service(settings, pool)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        service.start()
        try:
            yield
        finally:
            await asyncio.to_thread(service.stop)

    app = FastAPI(
        title="GLSL lighting lab grader",
        summary="Grades vertex shaders of the lighting lab (OpenGL session 3.1) under headless EGL.",
        version="0.1.0",
        lifespan=lifespan,
    )
    app.state.service = service
    _install_error_handlers(app)
    zip_limit = settings.zip_limits.max_bytes + 64 * 1024
    app.add_middleware(
        _BodyLimit,  # type: ignore[arg-type]
        limit_for=lambda path: zip_limit if path == "/batch" else _MAX_GRADE_REQUEST,
    )
    grading = settings.grading

    @app.get("/health", summary="Answers while the service is up")
    async def health() -> dict[str, Any]:
        return {
            "status": "ok",
            "workers": settings.worker_count,
            "grading": service.in_flight,
            "queue_size": settings.queue_size,
        }

    @app.get("/exercises", summary="The exercises and their checks")
    async def exercises() -> list[dict[str, Any]]:
        return service.listing

    @app.post(
        "/grade",
        summary="Grade a vertex shader",
        description=(
            "Multipart form: `shader` (the .vert file), `exercise` (repeatable; all six when "
            "absent), `widget` (JSON text of the values set in MyGLWidget, optional), `seed` "
            "(optional). Answers the report of `grader grade --format json` with `images` as PNG "
            "data URLs. A shader that does not compile, loops or is wrong is a graded report (200)."
        ),
        dependencies=[Depends(_check_multipart)],
    )
    async def grade(
        shader: Annotated[UploadFile | None, File(description="The vertex shader (.vert)")] = None,
        exercise: Annotated[list[str] | None, Form(description="Exercise number, repeatable")] = None,
        widget: Annotated[str | None, Form(description="Widget values as JSON text")] = None,
        seed: Annotated[str | None, Form(description="Seed of the variants")] = None,
        images: Annotated[bool, Form(description="Include the PNG images as data URLs")] = True,
    ) -> dict[str, Any]:
        if shader is None:
            raise MissingField("no shader: send the .vert file in the form field 'shader'")
        data = await _read_upload(shader, grading.max_source_bytes)
        job = _job(
            service,
            data,
            shader.filename or "shader.vert",
            _exercise_numbers(exercise, service.exercises),
            _widget(widget),
            _seed(seed),
            images,
        )
        report = await service.grade(job)
        body = report.to_dict()
        body["images"] = await asyncio.to_thread(_image_urls, report.images) if images else {}
        return body

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    async def page() -> HTMLResponse:
        return HTMLResponse(service.render("form.html", exercises=service.listing, error=""))

    @app.post("/", response_class=HTMLResponse, include_in_schema=False)
    async def page_grade(request: Request) -> HTMLResponse:
        _check_multipart(request)
        async with request.form(max_files=2, max_fields=40, max_part_size=_MAX_FORM_FIELD) as form:
            job = await _page_job(form, service)
        name = job.source.name
        report = await service.grade(job)
        pictures = await asyncio.to_thread(_image_urls, report.images)
        return HTMLResponse(
            service.render(
                "result.html",
                report=report.to_dict(timing=False),
                name=name,
                images=pictures,
                exercises=service.listing,
            )
        )

    @app.post(
        "/batch",
        status_code=202,
        summary="Grade a class (teachers)",
        description=(
            "Multipart form: `zip`, a zip of the class in the layout of `grader batch` (one folder "
            "per student with exN.vert or one .vert, and widget.json), and `seed` (optional). "
            "Needs the bearer token. Answers 202 with the job's id; GET /batch/{id} follows it."
        ),
        dependencies=[Depends(_teacher), Depends(_check_multipart)],
    )
    def batch(
        request: Request,
        archive: Annotated[UploadFile | None, File(alias="zip", description="The class as a zip")] = None,
        seed: Annotated[str | None, Form()] = None,
    ) -> JSONResponse:
        if archive is None:
            raise MissingField("no zip: send the class's zip in the form field 'zip'")
        chosen_seed = _seed(seed)
        limit = settings.zip_limits.max_bytes
        data = archive.file.read(limit + 1)
        if len(data) > limit:
            raise UploadTooLarge(f"the zip is larger than {limit // (1024 * 1024)} MB, the limit")
        students = read_class_zip(data, grading, settings.zip_limits)
        assert service.store is not None and service.runner is not None
        job_id = service.store.create(students, service.exercises, chosen_seed)
        service.runner.notify()
        url = str(request.url_for("batch_status", job_id=job_id).path)
        return JSONResponse(
            {"id": job_id, "state": "queued", "students": len(students), "url": url},
            status_code=202,
            headers={"Location": url},
        )

    def job_status(job_id: str) -> JobStatus:
        assert service.store is not None
        status = service.store.status(job_id)
        if status is None:
            raise JobNotFound(f"there is no batch job {job_id}")
        return status

    @app.get(
        "/batch/{job_id}", summary="A batch job's progress and results", dependencies=[Depends(_teacher)]
    )
    def batch_status(request: Request, job_id: str) -> dict[str, Any]:
        status = job_status(job_id)
        assert service.store is not None
        body: dict[str, Any] = {
            "id": status.id,
            "state": status.state,
            "students": status.total,
            "graded": status.done,
            "created_at": status.created_at.isoformat(),
            "finished_at": status.finished_at.isoformat() if status.finished_at else None,
            "error": status.error,
        }
        if status.state == DONE:
            results = service.store.results(job_id)
            body["exercises"] = status.exercises
            body["results"] = [r.to_dict() for r in results]
            body["csv"] = results_csv(results, status.exercises)
            body["csv_url"] = str(request.url_for("batch_csv", job_id=job_id).path)
        return body

    @app.get(
        "/batch/{job_id}/results.csv",
        summary="A finished batch job's results as CSV",
        response_class=PlainTextResponse,
        dependencies=[Depends(_teacher)],
    )
    def batch_csv(job_id: str) -> PlainTextResponse:
        status = job_status(job_id)
        if status.state != DONE:
            raise JobNotDone(f"the job is not finished: {status.done} of {status.total} students graded")
        assert service.store is not None
        text = results_csv(service.store.results(job_id), status.exercises)
        return PlainTextResponse(
            text,
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="results-{job_id}.csv"'},
        )

    return app


def serve(settings: ServiceSettings) -> None:
    """Runs the service with uvicorn until it is stopped (Ctrl-C or SIGTERM)."""
    import uvicorn

    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")

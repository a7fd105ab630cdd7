"""What a running app keeps: the worker pool, the job store and its runner, the count of gradings
in flight (in all, and per client), the page templates and the teachers' token check, in one
`Service` on `app.state`."""

from __future__ import annotations

import asyncio
import hmac
import math
import threading
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from concurrent.futures import Future
from contextlib import ExitStack, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fastapi import Request
from fastapi.security import HTTPAuthorizationCredentials
from jinja2 import Environment, FileSystemLoader, select_autoescape

from grader.grading.exercises import load_exercises
from grader.grading.job import GradeJob
from grader.grading.pool import PoolHealth, Runner, WorkerPool
from grader.i18n import DEFAULT_LANGUAGE, translator
from grader.jobs.store import BatchRunner, JobStore
from grader.report.catalog import catalog
from grader.report.localize import localized, page_helpers
from grader.report.records import Report
from grader.service.errors import BatchDisabled, RequestError, ServiceBusy, Unauthorized
from grader.service.language import NAMES as LANGUAGE_NAMES
from grader.service.settings import ServiceSettings

_TEMPLATES = Path(__file__).resolve().parent / "templates"
_CLIENT_CHECK_S = 0.5
"""How often a job waiting for a worker checks whether its client is still there."""


class TooManyRequests(RequestError):
    """One client has its share of the queue already; sent with Retry-After."""

    status_code = 429


class ClientGone(RequestError):
    """The client closed its connection before a worker took its job, which was dropped (the
    answer goes nowhere; 499 is what nginx logs for it)."""

    status_code = 499


@dataclass(frozen=True)
class Client:
    """Who sent a grading request: the host of `request.client` (the socket's peer; uvicorn puts
    X-Forwarded-For's address there only for a peer in FORWARDED_ALLOW_IPS, by default the
    loopback, i.e. a proxy on this host), and how to ask whether it has gone."""

    host: str
    disconnected: Callable[[], Awaitable[bool]] | None = None

    @classmethod
    def of(cls, request: Request) -> Client:
        return cls(request.client.host if request.client else "unknown", request.is_disconnected)


class Service:
    """The state a running app keeps: the pool, the store, the runner, and the count of
    students' gradings waiting or running in the pool, in all and per client (under a lock: a
    grading's end is counted on the pool's thread)."""

    def __init__(self, settings: ServiceSettings, pool: Runner | None) -> None:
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
        self.clients: Counter[str] = Counter()  # gradings waiting or running, by client host
        self._count = threading.Lock()
        self.average_s = 1.0
        self._templates = Environment(
            loader=FileSystemLoader(_TEMPLATES), autoescape=select_autoescape(["html"])
        )
        self._templates.globals["languages"] = LANGUAGE_NAMES

    @property
    def pool(self) -> Runner:
        """The worker pool (the one given, or the one `start` opened)."""
        assert self._pool is not None, "the service is not started"
        return self._pool

    def start(self) -> None:
        """Opens the pool (unless one was given), the job store, and the batch runner."""
        if self._pool is None:
            # Stopped, not closed, when the service stops: a restart resumes what was cut off.
            self._pool = self._resources.enter_context(
                WorkerPool(
                    self.grading,
                    jobs=self.settings.worker_count,
                    max_tasks=self.settings.max_tasks,
                    kill_grace_s=self.settings.kill_grace_s,
                    warm=True,  # in the background: the first requests go to whichever worker is up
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
        """Stops the runner, the pool it opened (in a few seconds: its workers are terminated,
        whatever they run), and the store."""
        if self.runner is not None:
            self.runner.stop()
        self._resources.close()
        if self.store is not None:
            self.store.close()

    def listing_in(self, lang: str) -> list[dict[str, Any]]:
        """The exercises the upload form lists, their titles in `lang`."""
        return localized(self.listing, translator(lang))

    def render(self, template: str, lang: str = DEFAULT_LANGUAGE, **values: Any) -> str:
        """A page from the templates folder, in `lang` (its text translated already)."""
        # A report the grader failed on has no points.
        helpers = page_helpers(lang, translator(lang).gettext("not graded"))
        return self._templates.get_template(template).render(**helpers, **values)

    def health(self) -> PoolHealth:
        """Whether a worker can take a job now (always, for a pool that cannot tell)."""
        return self._pool.status() if isinstance(self._pool, WorkerPool) else PoolHealth(True)

    async def grade(self, job: GradeJob, client: Client | None = None) -> Report:
        """Grades in the pool without blocking the event loop; refuses past the queue's size
        (503) or past the client's share of it (429). A job whose client leaves before a worker
        takes it is dropped (ClientGone)."""
        host = None if client is None else client.host
        self._admit(host)
        started = time.perf_counter()
        try:
            pool = self.pool
            future = pool.submit(job, host) if isinstance(pool, WorkerPool) else pool.submit(job)
        except BaseException:
            self._job_ended(host)
            raise
        # Counted until the worker is done, not until the client stops waiting: a client that
        # disconnects once its job runs leaves it running (its report is kept for a retry).
        future.add_done_callback(lambda _: self._job_ended(host))
        try:
            await _finished(future, None if client is None else client.disconnected)
        except asyncio.CancelledError:
            future.cancel()  # dropped if no worker has taken it yet
            raise
        report = self.pool.result(job, future)
        self.average_s = 0.8 * self.average_s + 0.2 * (time.perf_counter() - started)
        return report

    def _admit(self, host: str | None) -> None:
        """Counts a job in, or raises ServiceBusy or TooManyRequests."""
        with self._count:
            if self.in_flight >= self.settings.queue_size:
                wait_s = math.ceil(self.average_s * (self.in_flight + 1) / self.settings.worker_count)
                raise ServiceBusy(
                    f"the grader is busy ({self.in_flight} shaders are being graded); "
                    f"try again in {wait_s} s",
                    {"Retry-After": str(max(1, wait_s))},
                )
            if host is not None and self.clients[host] >= self.settings.client_queue_size:
                wait_s = max(1, math.ceil(self.average_s))
                raise TooManyRequests(
                    f"you already have {self.clients[host]} shaders waiting or being graded, the most "
                    f"one client may have at once; try again in {wait_s} s, when one of them is done",
                    {"Retry-After": str(wait_s)},
                )
            self.in_flight += 1
            if host is not None:
                self.clients[host] += 1

    def _job_ended(self, host: str | None) -> None:
        with self._count:  # called on the pool's thread
            self.in_flight -= 1
            if host is not None:
                self.clients[host] -= 1
                if self.clients[host] <= 0:
                    del self.clients[host]

    def check_token(self, credentials: HTTPAuthorizationCredentials | None) -> None:
        """Lets a teacher's request through; raises BatchDisabled or Unauthorized otherwise."""
        token = self.settings.token
        if not token:
            raise BatchDisabled(
                "batch grading is turned off on this server: its configuration sets no GRADER_TOKEN"
            )
        if credentials is None or credentials.scheme.lower() != "bearer":
            raise Unauthorized("batch grading needs the teachers' token: send 'Authorization: Bearer TOKEN'")
        if not hmac.compare_digest(credentials.credentials.encode(), token.encode()):
            raise Unauthorized("the token is not the one this server was given")


async def get_service(request: Request) -> Service:
    """The app's Service, for handlers as a dependency (`Depends(get_service)`)."""
    service: Service = request.app.state.service
    return service


async def _finished(future: Future[Any], disconnected: Callable[[], Awaitable[bool]] | None = None) -> None:
    """Waits for a pool's future without blocking the event loop. (An asyncio future wrapping
    it would hold the job's exception, and log it when collected, since pool.result reads it.)
    While no worker has taken the job, checks every `_CLIENT_CHECK_S` whether the client is
    still there, and if not, cancels the job and raises ClientGone."""
    loop = asyncio.get_running_loop()
    done = asyncio.Event()

    def wake(_: Future[Any]) -> None:
        with suppress(RuntimeError):  # the loop closed: the service stopped meanwhile
            loop.call_soon_threadsafe(done.set)

    future.add_done_callback(wake)
    while disconnected is not None and not done.is_set() and not future.running():
        with suppress(TimeoutError):
            await asyncio.wait_for(done.wait(), _CLIENT_CHECK_S)
        if not done.is_set() and not future.running() and await disconnected() and future.cancel():
            raise ClientGone("the client closed the connection before a worker took its shader")
    await done.wait()

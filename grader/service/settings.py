"""How the service runs: one frozen `ServiceSettings`, read from the environment only by `from_env`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar

from pydantic import Field, InstanceOf
from pydantic_settings import SettingsConfigDict

from grader.batch import ZipLimits
from grader.cpus import process_cpus
from grader.grading.pool import KILL_GRACE_S
from grader.settings import (
    DATA_ROOT,
    PACKAGED_DATA,
    PROJECT_ROOT,
    EnvSettings,
    Positive,
    Settings,
    at_least,
    between,
    only_set,
)


def _default_data_dir() -> Path:
    """data/ of the checkout; for an installed wheel, data/ in the folder the service runs in."""
    return Path.cwd() / "data" if DATA_ROOT == PACKAGED_DATA else PROJECT_ROOT / "data"


class ServiceSettings(EnvSettings):
    """How the service runs. Every field has a default; `from_env` reads GRADER_* variables (an
    empty one counts as unset)."""

    model_config = SettingsConfigDict(env_ignore_empty=True)
    ENVIRONMENT: ClassVar[tuple[str, ...]] = (
        "token",
        "data_dir",
        "db_url",
        "replica",
        "workers",
        "queue_size",
        "client_queue_size",
        "max_tasks",
        "kill_grace_s",
        "api_docs",
        "body_timeout_s",
        "header_timeout_s",
        "max_connections",
    )

    grading: Settings = Field(default_factory=Settings)
    """How each submission is graded (read by `Settings.from_env`)."""
    host: str = "127.0.0.1"
    """Address to listen on."""
    port: Annotated[int, between(1, 65535)] = 8000
    """Port to listen on."""
    token: str | None = None
    """Bearer token teachers send to POST /batch and GET /batch/{id}; batch jobs are off without."""
    data_dir: Path = Field(default_factory=_default_data_dir)
    """Where the job store's SQLite file is kept."""
    db_url: str | None = None
    """SQLAlchemy URL of the job store; by default a SQLite file in data_dir."""
    workers: Annotated[int | None, at_least(0, " (0: one per core)")] = None
    """Grading worker processes; one per core when None (or 0)."""
    queue_size: Annotated[int, at_least(1)] = 32
    """Students' gradings waiting or running at once; past it the service answers 503."""
    client_queue_size: Annotated[int, at_least(1)] = 4
    """Gradings one client (one address) may have waiting or running at once; past it, 429."""
    max_tasks: Annotated[int, at_least(1)] = 1000
    """Jobs a worker runs before it is replaced by a fresh one."""
    kill_grace_s: Annotated[float, at_least(0), Field(validation_alias="GRADER_KILL_GRACE")] = KILL_GRACE_S
    """Seconds a worker past its time limit gets to stop before it is killed."""
    zip_limits: InstanceOf[ZipLimits] = Field(default_factory=ZipLimits)
    """What a class zip sent to POST /batch may hold."""
    replica: str | None = None
    """This replica's name in the batch jobs' claims (by default the host's name); replicas
    that share a database on one host need different names."""
    api_docs: bool = False
    """Whether /docs and /redoc are served (their pages load Swagger UI and ReDoc from a CDN);
    /openapi.json is served either way."""
    body_timeout_s: Annotated[Positive, Field(validation_alias="GRADER_BODY_TIMEOUT")] = 30.0
    """Seconds a request's whole body may take to arrive; a slower one is answered 408."""
    header_timeout_s: Annotated[Positive, Field(validation_alias="GRADER_HEADER_TIMEOUT")] = 10.0
    """Seconds a connection may take to send a request's headers; then it is closed (408)."""
    max_connections: Annotated[int | None, at_least(1)] = None
    """Connections and requests uvicorn handles at once (its limit_concurrency), past which it
    answers 503; by default 4 per place in the queue, at least 64."""

    @property
    def database_url(self) -> str:
        """The job store's URL: `db_url`, or the SQLite file in `data_dir`."""
        return self.db_url or f"sqlite:///{self.data_dir / 'grader.db'}"

    @property
    def worker_count(self) -> int:
        """The number of grading workers: `workers`, or one per CPU this process may use (its
        affinity, capped by its cgroup's CPU quota)."""
        return self.workers or process_cpus()

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> ServiceSettings:
        """Settings from GRADER_TOKEN, GRADER_DATA_DIR, GRADER_DB_URL, GRADER_REPLICA, GRADER_WORKERS,
        GRADER_QUEUE_SIZE, GRADER_MAX_TASKS, GRADER_KILL_GRACE, GRADER_API_DOCS, GRADER_BODY_TIMEOUT,
        GRADER_HEADER_TIMEOUT, GRADER_MAX_CONNECTIONS and the grading settings'
        variables in `environ` (by default os.environ); explicit overrides (not None) win. A bad
        value is an InvalidSetting naming the variable."""
        given = only_set(overrides)
        if "grading" not in given:
            given["grading"] = Settings.from_env(environ)
        return cls._from(environ, given)

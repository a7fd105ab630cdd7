"""How the service runs: one frozen `ServiceSettings`, read from the environment only by `from_env`."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grader.batch import ZipLimits
from grader.grading.pool import KILL_GRACE_S
from grader.settings import DATA_ROOT, PACKAGED_DATA, PROJECT_ROOT, Settings


def _default_data_dir() -> Path:
    """data/ of the checkout; for an installed wheel, data/ in the folder the service runs in."""
    return Path.cwd() / "data" if DATA_ROOT == PACKAGED_DATA else PROJECT_ROOT / "data"


@dataclass(frozen=True, kw_only=True)
class ServiceSettings:
    """How the service runs. Every field has a default; `from_env` reads GRADER_* variables."""

    grading: Settings = field(default_factory=Settings)
    host: str = "127.0.0.1"
    port: int = 8000
    token: str | None = None
    """Bearer token teachers send to POST /batch and GET /batch/{id}; batch jobs are off without."""
    data_dir: Path = field(default_factory=_default_data_dir)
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
        """The job store's URL: `db_url`, or the SQLite file in `data_dir`."""
        return self.db_url or f"sqlite:///{self.data_dir / 'grader.db'}"

    @property
    def worker_count(self) -> int:
        """The number of grading workers: `workers`, or one per core."""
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

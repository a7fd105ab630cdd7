"""The job store's schema, made and changed by Alembic migrations (versions/, one file per
change, applied in order), run whenever a store opens.

Any number of replicas may open stores at the same moment: the migrations run in one
transaction that first takes a lock (PostgreSQL: an advisory lock; SQLite: the database's write
lock), so that the first replica migrates and the others, let in after it, find nothing left to
do. A database made before there were migrations (by `create_all`, the claims then added by an
`ALTER TABLE`) has no version: it is stamped with the revision its tables match, then upgraded.

There are no downgrades: going back to an earlier version of the grader means going back to the
database's backup. A change to the schema is a new file in versions/ whose `down_revision` is
the latest one's, and the tables in `grader/jobs/store.py` changed to match.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import Connection, Engine, inspect, text

SCRIPTS = Path(__file__).resolve().parent
"""Alembic's script folder: env.py and versions/."""
LOCK_KEY = 0x6772616465720001
"""The advisory lock's key ("grader" and 1), apart from other users of the database's locks."""


def upgrade(engine: Engine) -> None:
    """Brings the database's schema to the latest revision, under the lock."""
    config = Config()
    # The location is read through ConfigParser, where a % starts an interpolation.
    config.set_main_option("script_location", str(SCRIPTS).replace("%", "%%"))
    with _locked(engine) as connection:
        config.attributes["connection"] = connection  # what env.py runs the migrations on
        earlier = _revision_before_migrations(connection)
        if earlier is not None:
            command.stamp(config, earlier)
        command.upgrade(config, "head")


@contextmanager
def _locked(engine: Engine) -> Iterator[Connection]:
    """A connection in a transaction that holds the migrations' lock until it commits; on
    another database, the transaction alone (a store there is for one replica)."""
    with engine.connect() as connection:
        if engine.dialect.name == "postgresql":
            connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": LOCK_KEY})
        elif engine.dialect.name == "sqlite":
            # The write lock at once, not at the first write: a second store waits here (its
            # busy timeout) and then reads the version the first one wrote.
            connection.exec_driver_sql("BEGIN IMMEDIATE")
        yield connection
        connection.commit()


def _revision_before_migrations(connection: Connection) -> str | None:
    """The revision whose tables a database made before the migrations has: 0002 with the
    jobs' claims, 0001 without; None for a database with a version, or an empty one."""
    found = inspect(connection)
    tables = set(found.get_table_names())
    if "batch_jobs" not in tables or "alembic_version" in tables:
        return None
    columns = {column["name"] for column in found.get_columns("batch_jobs")}
    return "0002" if "owner" in columns else "0001"

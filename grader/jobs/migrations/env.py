"""Alembic's entry point: runs the migrations on the connection that
`grader.jobs.migrations.upgrade` hands over, in its transaction (which holds its lock)."""

from alembic import context

context.configure(connection=context.config.attributes["connection"])
with context.begin_transaction():
    context.run_migrations()

"""The HTTP service (FastAPI): `create_app(settings)` builds the app, `serve(settings)` runs it.

Its modules: `settings` (ServiceSettings), `state` (Service: the pool, the job store and runner,
the queue count, the templates), `errors` (the request errors and the one mapping of errors to
HTTP), `forms` (form fields read into the library's values), `grading` (the service's calls into
the grading library), `limits` (the request body cap and deadline), `headers` (the security
headers, and the API docs pages when they are on), the routers `grading_routes` (/health,
/exercises, POST /grade), `pages` (the upload page, /) and `batch_routes` (the teachers' /batch
jobs), and `app` (create_app, serve).
"""

from __future__ import annotations

from grader.service.app import create_app, serve
from grader.service.errors import ServiceBusy
from grader.service.forms import widget_from_form
from grader.service.settings import ServiceSettings
from grader.service.state import Service

__all__ = ["Service", "ServiceBusy", "ServiceSettings", "create_app", "serve", "widget_from_form"]

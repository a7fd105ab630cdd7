"""The errors of requests, and the one place that maps errors to HTTP.

A student's fault in the shader is a graded report (200), never an error here; a request that
cannot be carried out is a 4xx with a sentence saying why, as JSON or, on the upload page, as the
page with the sentence on it.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from grader.errors import InvalidClass, InvalidSubmission, InvalidWidget, UnknownExercise, UsageError

if TYPE_CHECKING:
    from grader.service.state import Service


class RequestError(UsageError):
    """A request the service cannot carry out, with its HTTP status."""

    status_code = 400
    headers: dict[str, str] = {}

    def __init__(self, message: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        if headers is not None:
            self.headers = headers


class MissingField(RequestError):
    """A form field the request needs is absent."""

    status_code = 422


class UploadTooLarge(RequestError):
    """An upload or a pasted shader is over its limit."""

    status_code = 413


class UnsupportedMediaType(RequestError):
    """A body that is not a multipart form."""

    status_code = 415


class Unauthorized(RequestError):
    """No teachers' token, or the wrong one."""

    status_code = 401
    headers = {"WWW-Authenticate": "Bearer"}


class BatchDisabled(RequestError):
    """Batch jobs asked of a server that was given no token."""

    status_code = 403


class JobNotFound(RequestError):
    """A batch job id the store does not know."""

    status_code = 404


class JobNotDone(RequestError):
    """The CSV of a batch job that is still running."""

    status_code = 409


class ServiceBusy(RequestError):
    """The queue of students' gradings is full; sent with Retry-After."""

    status_code = 503


_STATUS: dict[type[Exception], int] = {
    InvalidSubmission: 400,
    InvalidClass: 400,
    UnknownExercise: 422,
    InvalidWidget: 422,
    UsageError: 400,
}


def _status_of(exc: Exception) -> int:
    """The HTTP status of an error: its own for a RequestError, else by its nearest listed kind."""
    if isinstance(exc, RequestError):
        return exc.status_code
    for kind in type(exc).__mro__:
        if kind in _STATUS:
            return _STATUS[kind]
    return 500


def _wants_html(request: Request) -> bool:
    """Whether the error goes back to the upload page (a person) rather than to a program."""
    return request.url.path == "/"


async def _usage(request: Request, exc: Exception) -> Response:
    headers = exc.headers if isinstance(exc, RequestError) else {}
    return _error_response(request, _status_of(exc), str(exc), headers)


async def _validation(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, RequestValidationError)
    words = []
    for error in exc.errors():
        where = ".".join(str(p) for p in error.get("loc", ()) if p not in ("body", "query", "path"))
        words.append(f"{where}: {error.get('msg', 'invalid')}" if where else str(error.get("msg")))
    return _error_response(request, 422, "; ".join(words) or "the request is not valid", {})


async def _http(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, StarletteHTTPException)
    message = exc.detail if isinstance(exc.detail, str) else json.dumps(exc.detail)
    if exc.status_code == 404 and message == "Not Found":
        message = f"there is no page {request.url.path}; the upload page is /, the API is at /docs"
    return _error_response(request, exc.status_code, message, dict(exc.headers or {}))


def install_error_handlers(app: FastAPI) -> None:
    """Answers the library's usage errors, FastAPI's validation errors and HTTP errors with a
    sentence, so that no request gets a bare 500 or FastAPI's own error format."""
    app.add_exception_handler(UsageError, _usage)
    app.add_exception_handler(RequestValidationError, _validation)
    app.add_exception_handler(StarletteHTTPException, _http)


def _error_response(request: Request, status: int, message: str, headers: dict[str, str]) -> Response:
    """The error as `{"detail": message}`, or as the upload page showing it."""
    if _wants_html(request):
        service: Service = request.app.state.service
        page = service.render("form.html", error=message, exercises=service.listing)
        return HTMLResponse(page, status_code=status, headers=headers)
    return JSONResponse({"detail": message}, status_code=status, headers=headers)

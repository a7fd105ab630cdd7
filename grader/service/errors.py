"""The errors of requests, and the one place that maps errors to HTTP.

A student's fault in the shader is a graded report (200), never an error here; a request that
cannot be carried out is a 4xx with a sentence saying why, as JSON or, on the upload page, as the
page with the sentence on it.
"""

from __future__ import annotations

import json
import reprlib
import unicodedata
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from grader.errors import InvalidClass, InvalidSubmission, InvalidWidget, UnknownExercise, UsageError, said
from grader.i18n import translator
from grader.service.language import page_language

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
    return _error_response(request, _status_of(exc), said(exc), headers)


async def _validation(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, RequestValidationError)
    words = [_field_problem(error) for error in exc.errors()]
    return _error_response(request, 422, "; ".join(words) or "the request is not valid", {})


def _field_problem(error: Mapping[str, Any]) -> str:
    """One of FastAPI's validation errors in words: the field and what it must be."""
    where = ".".join(str(p) for p in error.get("loc", ()) if p not in ("body", "query", "path", "header"))
    message = str(error.get("msg", "is not valid"))
    kind = error.get("type", "")
    if "Expected UploadFile" in message:
        what = "must be a file (a form part with a file name), not a text field"
    elif kind in ("bool_parsing", "bool_type"):
        what = f"must be true or false, got {reprlib.repr(error.get('input'))}"
    elif kind == "string_type":
        what = "must be a text field, not a file"
    elif kind == "missing":
        what = "is missing"
    else:
        what = message.removeprefix("Value error, ").replace("Input should be", "must be")
    return f"{where} {what}" if where else what


# Starlette's and FastAPI's words for a body that is no form, in the service's words.
_FORM_PROBLEMS = {
    "Invalid multipart data.": "the form upload is not valid multipart/form-data",
    "Missing boundary in multipart.": "the form upload's Content-Type names no boundary",
    "There was an error parsing the body": "the request's body could not be read as a form",
}


async def _http(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, StarletteHTTPException)
    message = exc.detail if isinstance(exc.detail, str) else json.dumps(exc.detail)
    headers = dict(exc.headers or {})
    if exc.status_code == 404 and message == "Not Found":
        docs = "/docs" if request.app.state.service.settings.api_docs else "/openapi.json"
        message = f"there is no page {request.url.path}; the upload page is /, the API is described at {docs}"
    elif exc.status_code == 405 and message == "Method Not Allowed":
        allowed = headers.get("Allow") or headers.get("allow") or "other methods"
        message = f"{request.method} is not allowed on {request.url.path}; it takes {allowed}"
    elif message in _FORM_PROBLEMS:
        message = (
            f"{_FORM_PROBLEMS[message]}; let the client build the form (curl -F shader=@ex2.vert URL/grade, "
            "or the upload page) rather than writing it by hand"
        )
    return _error_response(request, exc.status_code, message, headers)


def install_error_handlers(app: FastAPI) -> None:
    """Answers the library's usage errors, FastAPI's validation errors and HTTP errors with a
    sentence, so that no request gets a bare 500 or FastAPI's own error format."""
    app.add_exception_handler(UsageError, _usage)
    app.add_exception_handler(RequestValidationError, _validation)
    app.add_exception_handler(StarletteHTTPException, _http)
    app.add_exception_handler(Exception, _unexpected)


async def _unexpected(request: Request, exc: Exception) -> Response:
    # A bug: answered with a sentence rather than a bare 500 (Starlette still raises it, so the
    # server logs its traceback and the tests fail on it).
    return JSONResponse(
        {"detail": "the grader failed on this request (a bug on our side, logged); try again later"},
        status_code=500,
    )


def _error_response(request: Request, status: int, message: str, headers: dict[str, str]) -> Response:
    """The error as `{"detail": message}`, or as the upload page showing it; on one line."""
    if _wants_html(request):  # the upload page, in its language
        service: Service = request.app.state.service
        lang = page_language(request, service.grading.lang)
        error = _one_line(translator(lang).text(message))
        page = service.render("form.html", lang, error=error, exercises=service.listing_in(lang))
        return HTMLResponse(page, status_code=status, headers=headers)
    return JSONResponse({"detail": _one_line(message)}, status_code=status, headers=headers)


def _one_line(message: str) -> str:
    """The message with control characters and line breaks (from a client's input it quotes)
    written as escapes, so that it stays one line wherever it is shown or logged."""
    return "".join(
        c.encode("unicode_escape").decode("ascii") if unicodedata.category(c) in ("Cc", "Zl", "Zp") else c
        for c in message
    )

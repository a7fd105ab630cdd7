"""The teachers' batch jobs: POST /batch queues a class's zip, GET /batch/{id} follows it and
GET /batch/{id}/results.csv gives its results; all behind the bearer token. A browser (one that
asks for text/html) gets GET /batch/{id} as the class's page, each student's page at
GET /batch/{id}/students/{n}, their pictures rendered again when asked for.

The GET handlers carry comments, not docstrings: FastAPI would publish a docstring as the
OpenAPI description, and the API's description is kept as it was.
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
from typing import Annotated, Any
from urllib.parse import quote

from fastapi import APIRouter, Depends, File, Form, HTTPException, Request, Response, UploadFile
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from grader.batch import StudentWork, prepare_work
from grader.i18n import Message, translator
from grader.jobs.store import DONE, FAILED, JobStatus, JobStore
from grader.report.classes import StudentResult, results_csv
from grader.report.classpage import (
    class_page,
    progress_page,
    sign_in_form,
    student_page,
    style_source,
)
from grader.report.classview import class_view, copies
from grader.report.images import picture_urls
from grader.report.localize import localized
from grader.report.records import STATUS_GRADED
from grader.service.errors import JobNotDone, JobNotFound, MissingField, UploadTooLarge
from grader.service.forms import check_multipart, seed_of
from grader.service.grading import plan_class_zip, queue_batch
from grader.service.headers import POLICY
from grader.service.language import page_language
from grader.service.state import Client, Service, get_service

_bearer = HTTPBearer(auto_error=False, description="The teachers' token (GRADER_TOKEN).")
TEACHER_COOKIE = "grader_teacher"
"""Where a browser keeps a teacher's sign-in: a keyed digest of the token, never the token."""


def signed_in(token: str) -> str:
    return hmac.new(token.encode(), b"grader: a teacher's pages", hashlib.sha256).hexdigest()


def _teacher(
    request: Request,
    service: Annotated[Service, Depends(get_service)],
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Lets only requests with the teachers' token through: the bearer token, or for reading the
    pages (GET), a browser's sign-in cookie. A browser with neither is sent to sign in."""
    token = service.settings.token
    cookie = request.cookies.get(TEACHER_COOKIE, "")
    if credentials is None and token and request.method == "GET":
        if cookie and hmac.compare_digest(cookie, signed_in(token)):
            return
        if _wants_html(request):
            target = quote(request.url.path, safe="/")
            raise HTTPException(
                303, "sign in with the teachers' token", {"Location": f"/sign-in?next={target}"}
            )
    service.check_token(credentials)


router = APIRouter(dependencies=[Depends(_teacher)])
sign_in_router = APIRouter()


@sign_in_router.get("/sign-in", include_in_schema=False)
def sign_in_page(next: str = "/batch") -> HTMLResponse:  # noqa: A002 - the query's name
    # The form a teacher's browser signs in with, to read the batch pages.
    return _page(sign_in_form(_local(next), ""))


@sign_in_router.post("/sign-in", include_in_schema=False)
def sign_in(
    request: Request,
    service: Annotated[Service, Depends(get_service)],
    token: Annotated[str, Form()] = "",
    next: Annotated[str, Form()] = "/batch",  # noqa: A002 - the form's field
) -> Response:
    # The token checked, the browser keeps a digest of it (HttpOnly, SameSite=Strict, only for
    # the batch pages) and goes where it was going.
    expected = service.settings.token
    if not expected or not hmac.compare_digest(token.encode(), expected.encode()):
        return _page(sign_in_form(_local(next), "That is not this server's token."), 401)
    response = Response(status_code=303, headers={"Location": _local(next)})
    response.set_cookie(
        TEACHER_COOKIE,
        signed_in(expected),
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
        path="/batch",
    )
    return response


def _local(target: str) -> str:
    """Only a batch page of this server: never another site's address."""
    return target if target.startswith("/batch") and "//" not in target and "\\" not in target else "/batch"


_BATCH_DESCRIPTION = (
    "Multipart form: `zip`, a zip of the class in the layout of `grader batch` (one folder "
    "per student with exN.vert or one .vert, and widget.json), and `seed` (optional). "
    "Needs the bearer token. Answers 202 with the job's id; GET /batch/{id} follows it."
)


@router.post(
    "/batch",
    status_code=202,
    summary="Grade a class (teachers)",
    description=_BATCH_DESCRIPTION,
    dependencies=[Depends(check_multipart)],
)
def batch(
    request: Request,
    service: Annotated[Service, Depends(get_service)],
    archive: Annotated[UploadFile | None, File(alias="zip", description="The class as a zip")] = None,
    seed: Annotated[str | None, Form()] = None,
) -> JSONResponse:
    """Queues the class's zip as a batch job; answers 202 with its id and where to follow it."""
    if archive is None:
        raise MissingField("no zip: send the class's zip in the form field 'zip'")
    chosen_seed = seed_of(seed)
    limit = service.settings.zip_limits.max_bytes
    data = archive.file.read(limit + 1)
    if len(data) > limit:
        raise UploadTooLarge(f"the zip is larger than {limit // (1024 * 1024)} MB, the limit")
    students = plan_class_zip(service, data)
    job_id = queue_batch(service, students, chosen_seed)
    url = str(request.url_for("batch_status", job_id=job_id).path)
    return JSONResponse(
        {"id": job_id, "state": "queued", "students": len(students), "url": url},
        status_code=202,
        headers={"Location": url},
    )


def _job_status(service: Service, job_id: str) -> JobStatus:
    """The job's status; raises JobNotFound (404) for an id the store does not know."""
    assert service.store is not None
    status = service.store.status(job_id)
    if status is None:
        raise JobNotFound(f"there is no batch job {job_id}")
    return status


@router.get("/batch/{job_id}", summary="A batch job's progress and results", response_model=dict[str, Any])
def batch_status(
    request: Request, response: Response, service: Annotated[Service, Depends(get_service)], job_id: str
) -> Any:
    # The job's progress; once done, its results as records and as CSV text.
    status = _job_status(service, job_id)
    assert service.store is not None
    response.headers["Vary"] = "Accept"
    if _wants_html(request):
        return _class_page(request, service, status)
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


def _wants_html(request: Request) -> bool:
    """A browser asks for text/html first; a program (curl, httpx: */*) gets the JSON."""
    return "text/html" in request.headers.get("accept", "")


def _page(html: str, status: int = 200) -> HTMLResponse:
    """A class's or a student's page, under the service's policy plus the pages' one inline style."""
    policy = POLICY.replace("style-src 'self'", f"style-src 'self' {style_source()}", 1)
    return HTMLResponse(html, status, headers={"Content-Security-Policy": policy, "Vary": "Accept"})


def _class_page(request: Request, service: Service, status: JobStatus) -> HTMLResponse:
    assert service.store is not None
    lang = page_language(request, service.grading.lang)
    tr = translator(lang)
    heading = Message("Batch job {id}", id=status.id)
    if status.state != DONE:
        error = status.error or ("the job failed" if status.state == FAILED else "")
        return _page(progress_page(heading, status.done, status.total, status.state, error, lang=lang))
    results = localized(service.store.results(status.id), tr)
    works = service.store.works(status.id)
    view = class_view(
        results,
        {n: tr.text(service.table[n].title) for n in status.exercises if n in service.table},
        {w.student: w.sources for w in works},
    )
    links = [
        str(request.url_for("batch_student", job_id=status.id, number=str(n)).path)
        for n in range(1, len(results) + 1)
    ]
    finished = status.finished_at.strftime("%Y-%m-%d %H:%M UTC") if status.finished_at else ""
    seed = service.grading.seed if status.seed is None else status.seed
    page = class_page(
        view,
        links.__getitem__,
        heading=heading,
        facts=(Message("Graded {time}, with seed {seed}.", time=finished, seed=str(seed)),),
        csv_url=str(request.url_for("batch_csv", job_id=status.id).path),
        lang=lang,
    )
    return _page(page)


@router.get("/batch/{job_id}/students/{number}", include_in_schema=False)
async def batch_student(
    request: Request, service: Annotated[Service, Depends(get_service)], job_id: str, number: int
) -> HTMLResponse:
    # A student's page of a finished job: their stored report, with pictures rendered now
    # (the store keeps no pictures; the same seed renders the same ones).
    status = await asyncio.to_thread(_job_status, service, job_id)
    if status.state != DONE:
        raise JobNotDone(f"the job is not finished: {status.done} of {status.total} students graded")
    assert service.store is not None
    results, works = await asyncio.to_thread(_job_students, service.store, job_id)
    if not 1 <= number <= len(results):
        raise JobNotFound(f"batch job {job_id} has no student {number}; it has {len(results)}")
    row, work = results[number - 1], works[number - 1]
    pictures = await _pictures(service, work, row, status.seed, Client.of(request))
    groups = copies([w.student for w in works], {w.student: w.sources for w in works})
    mine = tuple(g.name for g in groups if number - 1 in g.students)
    back = str(request.url_for("batch_status", job_id=job_id).path)
    lang = page_language(request, service.grading.lang)
    return _page(student_page(row, pictures, back=back, groups=mine, lang=lang))


def _job_students(store: JobStore, job_id: str) -> tuple[list[StudentResult], list[StudentWork]]:
    return store.results(job_id), store.works(job_id)


async def _pictures(
    service: Service, work: StudentWork, row: StudentResult, seed: int | None, client: Client
) -> dict[str, dict[str, str]]:
    """The pictures of the student's files that were graded, by file, as data URLs."""
    graded = {f["file"] for f in row.files if f["report"]["status"] == STATUS_GRADED}
    prepared = prepare_work(work, service.table, seed, images=True)
    pictures = {}
    for shader, job in zip(work.files, prepared.jobs, strict=True):
        if job is not None and shader.name in graded:
            report = await service.grade(job, client)
            pictures[shader.name] = await asyncio.to_thread(picture_urls, report.images)
    return pictures


@router.get(
    "/batch/{job_id}/results.csv",
    summary="A finished batch job's results as CSV",
    response_class=PlainTextResponse,
)
def batch_csv(service: Annotated[Service, Depends(get_service)], job_id: str) -> PlainTextResponse:
    # A finished job's results as a CSV download; 409 while it is still running.
    status = _job_status(service, job_id)
    if status.state != DONE:
        raise JobNotDone(f"the job is not finished: {status.done} of {status.total} students graded")
    assert service.store is not None
    text = results_csv(service.store.results(job_id), status.exercises)
    return PlainTextResponse(
        text,
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="results-{job_id}.csv"'},
    )

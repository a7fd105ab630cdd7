"""The teachers' batch jobs: POST /batch queues a class's zip, GET /batch/{id} follows it and
GET /batch/{id}/results.csv gives its results; all behind the bearer token.

The GET handlers carry comments, not docstrings: FastAPI would publish a docstring as the
OpenAPI description, and the API's description is kept as it was.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, File, Form, Request, UploadFile
from fastapi.responses import JSONResponse, PlainTextResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from grader.jobs.store import DONE, JobStatus
from grader.report.classes import results_csv
from grader.service.errors import JobNotDone, JobNotFound, MissingField, UploadTooLarge
from grader.service.forms import check_multipart, seed_of
from grader.service.grading import plan_class_zip, queue_batch
from grader.service.state import Service, get_service

_bearer = HTTPBearer(auto_error=False, description="The teachers' token (GRADER_TOKEN).")


def _teacher(
    service: Annotated[Service, Depends(get_service)],
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Lets only requests with the teachers' token through."""
    service.check_token(credentials)


router = APIRouter(dependencies=[Depends(_teacher)])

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


@router.get("/batch/{job_id}", summary="A batch job's progress and results")
def batch_status(
    request: Request, service: Annotated[Service, Depends(get_service)], job_id: str
) -> dict[str, Any]:
    # The job's progress; once done, its results as records and as CSV text.
    status = _job_status(service, job_id)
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

"""The students' JSON API: the service's health, the exercises, and POST /grade.

Handlers without an explicit `description` carry comments, not docstrings: FastAPI publishes a
handler's docstring as its OpenAPI description, and the API's description is kept as it was.
"""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

from fastapi import APIRouter, Depends, File, Form, Request, UploadFile
from fastapi.responses import JSONResponse

from grader.i18n import translator
from grader.report.images import picture_urls
from grader.report.localize import localized
from grader.service.errors import MissingField
from grader.service.forms import check_multipart, exercise_numbers, read_upload, seed_of, widget_of
from grader.service.grading import grade_upload
from grader.service.language import page_language
from grader.service.state import Client, Service, get_service

router = APIRouter()

_GRADE_DESCRIPTION = (
    "Multipart form: `shader` (the .vert file), `exercise` (repeatable; all six when "
    "absent), `widget` (JSON text of the values set in MyGLWidget, optional), `seed` "
    "(optional). Answers the report of `grader grade --format json` with `images` as PNG "
    "data URLs. A shader that does not compile, loops or is wrong is a graded report (200). "
    "Its text is in the language `Accept-Language` prefers (en, ca or es; else GRADER_LANG), "
    "its ids (check names, mistake ids, statuses) the same in every language."
)


@router.get(
    "/health",
    summary="Whether a grading worker can take a job",
    responses={503: {"description": "No worker can take a job now (`status` degraded, and why)"}},
)
async def health(service: Annotated[Service, Depends(get_service)]) -> JSONResponse:
    # 200 and status "ok" while a worker can take a job; 503, "degraded" and the reason while
    # none can (the workers cannot start, or the pool is being rebuilt). With the workers, the
    # gradings in flight and the queue's sizes, for probes and load tests.
    settings = service.settings
    state = service.health()
    body: dict[str, Any] = {
        "status": "ok" if state.ok else "degraded",
        "workers": settings.worker_count,
        "grading": service.in_flight,
        "queue_size": settings.queue_size,
        "client_queue_size": settings.client_queue_size,
    }
    if not state.ok:
        body["reason"] = state.reason
    return JSONResponse(body, status_code=200 if state.ok else 503)


@router.get("/exercises", summary="The exercises and their checks")
async def exercises(service: Annotated[Service, Depends(get_service)]) -> list[dict[str, Any]]:
    # The catalogue of exercises and checks the upload page also lists.
    return service.listing


@router.post(
    "/grade",
    summary="Grade a vertex shader",
    description=_GRADE_DESCRIPTION,
    dependencies=[Depends(check_multipart)],
)
async def grade(
    request: Request,
    service: Annotated[Service, Depends(get_service)],
    shader: Annotated[UploadFile | None, File(description="The vertex shader (.vert)")] = None,
    exercise: Annotated[list[str] | None, Form(description="Exercise number, repeatable")] = None,
    widget: Annotated[str | None, Form(description="Widget values as JSON text")] = None,
    seed: Annotated[str | None, Form(description="Seed of the variants")] = None,
    images: Annotated[bool, Form(description="Include the PNG images as data URLs")] = True,
) -> dict[str, Any]:
    """The report of one shader as JSON, with its images as data URLs unless `images` is false."""
    if shader is None:
        raise MissingField("no shader: send the .vert file in the form field 'shader'")
    data = await read_upload(shader, service.grading.max_source_bytes)
    report = await grade_upload(
        service,
        data,
        shader.filename or "shader.vert",
        exercise_numbers(exercise, service.exercises),
        widget_of(widget),
        seed_of(seed),
        images,
        Client.of(request),
    )
    # The text in the client's language (Accept-Language, else GRADER_LANG); the ids as they are.
    body = localized(report, translator(page_language(request, service.grading.lang))).to_dict()
    body["images"] = await asyncio.to_thread(picture_urls, report.images) if images else {}
    return body

"""The upload page for students: GET / shows the form, POST / grades it and shows the result."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import HTMLResponse

from grader.i18n import translator
from grader.report.images import picture_urls
from grader.report.localize import localized
from grader.service.forms import (
    MAX_FORM_FIELD,
    check_multipart,
    page_exercises,
    page_shader,
    widget_from_form,
)
from grader.service.grading import grade_upload
from grader.service.language import chosen_language, page_language, remember
from grader.service.state import Client, Service, get_service

router = APIRouter()


@router.get("/", response_class=HTMLResponse, include_in_schema=False)
async def page(request: Request, service: Annotated[Service, Depends(get_service)]) -> HTMLResponse:
    """The empty upload form, in the page's language; a link of its switch (`?lang=ca`) makes
    that language the one the next pages are shown in."""
    lang = page_language(request, service.grading.lang)
    response = HTMLResponse(service.render("form.html", lang, exercises=service.listing_in(lang), error=""))
    if chosen_language(request):
        remember(response, lang)
    return response


@router.post("/", response_class=HTMLResponse, include_in_schema=False)
async def page_grade(request: Request, service: Annotated[Service, Depends(get_service)]) -> HTMLResponse:
    """The page of a graded upload: scores, findings and pictures. The form is parsed here, not
    by FastAPI, for its caps on files, fields and part sizes."""
    check_multipart(request)
    async with request.form(max_files=2, max_fields=40, max_part_size=MAX_FORM_FIELD) as form:
        data, name = await page_shader(
            form, service.grading.max_source_bytes, service.settings.zip_limits.max_bytes
        )
        chosen = page_exercises(form, service.exercises)
        widget = widget_from_form(form)
    report = await grade_upload(service, data, name, chosen, widget, None, True, Client.of(request))
    lang = page_language(request, service.grading.lang)
    said = localized(report, translator(lang))
    # Each graded shader's report with its own pictures (a project's zip may hold several).
    parts = [
        (
            shader.name,
            shader.report.to_dict(timing=False),
            await asyncio.to_thread(picture_urls, shader.report.images),
        )
        for shader in said.shaders
    ]
    return HTMLResponse(
        service.render(
            "result.html",
            lang,
            total={"score": report.score, "max_score": report.max_score, "status": report.status},
            parts=parts,
            problems=said.problems,
            widget=report.widget,
            name=name,
        )
    )

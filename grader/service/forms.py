"""Reading a request's form fields into the library's values: exercise numbers, the seed, the
widget (as JSON text or as the upload page's fields), an upload within its limit. Each bad field
raises an error that names the field and says what it must be."""

from __future__ import annotations

import math
import reprlib
from typing import Any

from fastapi import Request
from starlette.datastructures import FormData
from starlette.datastructures import UploadFile as StarletteUpload

from grader.errors import InvalidWidget, UnknownExercise
from grader.i18n import N_, Message
from grader.service.errors import MissingField, RequestError, UnsupportedMediaType, UploadTooLarge
from grader.settings import MAX_SEED
from grader.submission.widget import load_widget_text, parse_widget

# Text fields of a form (a pasted shader, widget JSON).
MAX_FORM_FIELD = 1024 * 1024


def exercise_numbers(values: list[str] | None, known: list[int]) -> tuple[int, ...]:
    """The exercise fields as numbers, blanks left out; raises UnknownExercise for a non-number."""
    numbers = []
    for value in values or []:
        text = value.strip()
        if not text:
            continue
        if not (text.isascii() and text.isdigit()) or len(text) > 3:  # "²" is a digit to isdigit
            listed = ", ".join(str(n) for n in known)
            raise UnknownExercise(f"unknown exercise {reprlib.repr(text)}; the exercises are {listed}")
        numbers.append(int(text))
    return tuple(numbers)


def seed_of(value: str | None) -> int | None:
    """The seed field as a whole number, or None when absent or blank."""
    if value is None or not value.strip():
        return None
    text = value.strip()
    digits = text.lstrip("0") or "0"
    # Checked by length before int(): Python refuses to convert text of over 4,300 digits.
    if not (text.isascii() and text.isdigit()) or len(digits) > len(str(MAX_SEED)) or int(digits) > MAX_SEED:
        raise RequestError(f"the seed must be a whole number from 0 to {MAX_SEED}, got {reprlib.repr(value)}")
    return int(digits)


def widget_of(text: str | None) -> dict[str, Any]:
    """The widget field's JSON text as checked widget values; {} when absent or blank."""
    if text is None or not text.strip():
        return {}
    return load_widget_text(text).to_json()


async def read_upload(upload: StarletteUpload, limit: int) -> bytes:
    """An uploaded file's bytes; raises UploadTooLarge past `limit` without reading further."""
    data = await upload.read(limit + 1)
    if len(data) > limit:
        raise UploadTooLarge(
            Message(
                "{name} is larger than {kb} KB, the limit; a vertex shader is a few KB "
                "(and a project's zip, without its build folder, a few hundred)",
                name=upload.filename or "the file",
                kb=str(limit // 1024),
            )
        )
    return data


def check_multipart(request: Request) -> None:
    """Refuses (415) a body that is not a multipart form, with a curl line that would do."""
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "multipart/form-data":
        example = (
            "curl -H 'Authorization: Bearer TOKEN' -F zip=@class.zip URL/batch"
            if request.url.path == "/batch"
            else "curl -F shader=@ex2.vert -F exercise=2 URL/grade"
        )
        raise UnsupportedMediaType(
            f"send a form upload (multipart/form-data), not {kind or 'a body without a type'}; e.g. {example}"
        )


async def page_shader(form: FormData, max_bytes: int, max_zip_bytes: int) -> tuple[bytes, str]:
    """The upload page's shader and its name: the chosen file (a shader, or a zip of a student's
    Qt project or exercise folders), or else the pasted text."""
    upload = form.get("shader")
    pasted = form.get("source")
    if isinstance(upload, StarletteUpload) and upload.filename:
        if upload.filename.lower().endswith(".zip"):
            return await read_upload(upload, max_zip_bytes), upload.filename
        return await read_upload(upload, max_bytes), upload.filename
    if isinstance(pasted, str) and pasted.strip():
        data = pasted.encode("utf-8")
        if len(data) > max_bytes:
            raise UploadTooLarge(
                Message("the pasted shader is larger than {kb} KB", kb=str(max_bytes // 1024))
            )
        return data, "pasted.vert"
    raise MissingField(N_("choose a .vert file or paste the shader's text"))


def page_exercises(form: FormData, known: list[int]) -> tuple[int, ...]:
    """The exercises ticked on the upload page."""
    return exercise_numbers([v for v in form.getlist("exercise") if isinstance(v, str)], known)


def _colour(value: str, what: str) -> list[float]:
    text = value.strip().lstrip("#")
    if len(text) != 6 or any(c not in "0123456789abcdefABCDEF" for c in text):
        raise InvalidWidget(f"the {what} must be a colour like #0000cc, got {reprlib.repr(value)}")
    return [int(text[i : i + 2], 16) / 255 for i in (0, 2, 4)]


def _number(value: str, what: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise InvalidWidget(f"the {what} must be a number, got {reprlib.repr(value)}") from None
    if not math.isfinite(number):
        raise InvalidWidget(f"the {what} must be a number, got {reprlib.repr(value)}")
    return number


def widget_from_form(form: FormData) -> dict[str, Any]:
    """The widget values of the upload page: its material and key fields, over the optional
    JSON of the other values."""
    raw = form.get("widget")
    data: dict[str, Any] = {}
    if isinstance(raw, str) and raw.strip():
        data = widget_of(raw)
    if form.get("fw_on"):
        data["floor_wall_material"] = {
            "amb": _colour(str(form.get("fw_amb", "")), "floor/wall ambient colour"),
            "diff": _colour(str(form.get("fw_diff", "")), "floor/wall diffuse colour"),
            "spec": _colour(str(form.get("fw_spec", "")), "floor/wall specular colour"),
            "shin": _number(str(form.get("fw_shin", "")), "floor/wall shininess"),
        }
    if form.get("keys_on"):
        data["key_moves"] = {
            key: [
                _number(str(form.get(f"{key.lower()}_{axis}", "0") or "0"), f"{key} move's {axis}")
                for axis in "xyz"
            ]
            for key in ("K", "L")
        }
    return parse_widget(data or None).to_json()

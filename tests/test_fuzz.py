"""Fuzzing the HTTP surface in-process, with a fake pool: no input gets a 5xx, every 4xx says why
in a sentence, and every response carries the security headers.

Schemathesis drives every operation of the app's OpenAPI schema (valid and invalid requests,
with and without the teachers' token); hypothesis drives the form fields of POST /grade and of the
upload page (POST /) as raw multipart bodies, so that names, file names and contents can be any
text or bytes: huge and non-ASCII numbers, deeply nested or broken widget JSON, broken framing.
Derandomized and bounded, for CI: the file runs in well under a minute.
"""

from __future__ import annotations

import json
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.config import SchemathesisConfig
from schemathesis.python import asgi

from conftest import REFERENCES, ROOT, FakePool
from grader.service import ServiceSettings, create_app

TOKEN = "fuzz-token"
SHADER = (REFERENCES / "ex1.vert").read_bytes()
SECURITY_HEADERS = ("content-security-policy", "x-content-type-options", "x-frame-options", "referrer-policy")
FUZZ = settings(
    max_examples=250,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.function_scoped_fixture,
        HealthCheck.data_too_large,
    ],
)


def fuzz_settings(data_dir: Path) -> ServiceSettings:
    return ServiceSettings(data_dir=data_dir, token=TOKEN, workers=1, queue_size=64)


def assert_answered(response: Any, *, page: bool = False) -> None:
    """A status below 500; a 4xx with a sentence (`detail`, or the upload page's error); the headers."""
    status = response.status_code
    assert status < 500, f"{status}: {response.text[:500]}"
    headers = {name.lower() for name in response.headers}
    assert all(name in headers for name in SECURITY_HEADERS), dict(response.headers)
    if 400 <= status < 500:
        if page:
            error = re.search(r'<p class="error" id="error" role="alert">([^<]+)</p>', response.text)
            assert error and len(error.group(1).strip()) > 3, response.text[:500]
        else:
            detail = response.json()["detail"]
            assert isinstance(detail, str) and len(detail.strip()) > 3 and "\n" not in detail, detail


# ---- schemathesis over the OpenAPI schema ------------------------------------------------------

_DATA = tempfile.TemporaryDirectory(prefix="grader-fuzz-")
APP = create_app(fuzz_settings(Path(_DATA.name)), pool=FakePool())  # type: ignore[arg-type]
SCHEMA = schemathesis.openapi.from_asgi(
    "/openapi.json",
    APP,
    config=SchemathesisConfig.from_dict(
        {"generation": {"mode": "all", "max-examples": 100, "deterministic": True}}
    ),
)


@pytest.fixture(scope="module", autouse=True)
def _stop_the_schema_app() -> Iterator[None]:
    """Schemathesis starts APP's lifespan on its first call; it is stopped after this file."""
    yield
    asgi.shutdown_lifespans()
    _DATA.cleanup()


@SCHEMA.parametrize()
@settings(FUZZ, max_examples=100)
def test_every_operation_answers_below_500_with_a_sentence(case):
    for headers in (None, {"Authorization": f"Bearer {TOKEN}"}):
        assert_answered(case.call(headers=headers))


# ---- hypothesis over the form fields -----------------------------------------------------------

NUMBERS = [
    "",
    " ",
    "0",
    "1",
    "6",
    "-1",
    "+2",
    " 3 ",
    "1.0",
    "1e309",
    "-0",
    "nan",
    "inf",
    "0x10",
    "1_000",
    "9" * 400,
    "9" * 5000,
    str(2**63),
    str(2**64),
    "\u00b2",  # superscript two: a digit to str.isdigit
    "\u0663",  # Arabic-Indic three
    "\U0001d7d9",  # mathematical double-struck one
    "\uff11",  # fullwidth one
    "\x00",
    "true",
]
texts = st.one_of(st.sampled_from(NUMBERS), st.text(max_size=40))
json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4),
    max_leaves=16,
)
widget_shaped = st.fixed_dictionaries(
    {},
    optional={
        "key_moves": st.dictionaries(st.sampled_from(["K", "L", "M"]), json_values, max_size=3),
        "floor_wall_material": st.dictionaries(
            st.sampled_from(["amb", "diff", "spec", "shin", "x"]), json_values, max_size=5
        ),
        "uniform_names": st.dictionaries(st.text(max_size=20), json_values, max_size=3),
        "light_position_space": json_values,
    },
)
deep = st.integers(1, 200_000).flatmap(
    lambda n: st.sampled_from(["[" * n + "]" * n, '{"a":' * n + "1" + "}" * n, "[" * n])
)
widget_texts = st.one_of(
    json_values.map(json.dumps),
    widget_shaped.map(json.dumps),
    deep,
    st.integers(300, 20_000).map(lambda n: '{"key_moves": {"K": [' + "1" * n + ", 0, 0]}}"),
    st.sampled_from(["NaN", "[Infinity]", '{"key_moves": {"K": [1e999, 0, 0]}}', '"\\ud800"', "\ufeff{}"]),
    st.text(max_size=60),
)
contents = st.one_of(
    st.just(SHADER),
    st.binary(max_size=200),
    st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")),
    st.sampled_from([b"", b"\xef\xbb\xbf" + SHADER, SHADER.replace(b"\n", b"\r\n"), b"\x00" * 64]),
    st.integers(256 * 1024 - 2, 256 * 1024 + 2).map(lambda n: b"/" * n),
)
names = st.one_of(
    st.sampled_from(["ex1.vert", "ex9.vert", "../../etc/passwd", "a\\b.vert", ".vert", "x" * 5000, ""]),
    st.text(max_size=40),
)


def encode(value: str | bytes) -> bytes:
    return value if isinstance(value, bytes) else value.encode("utf-8", "surrogatepass")


def multipart(parts: list[tuple[str, str | None, str | bytes]], boundary: str = "fuzzBoundary7") -> bytes:
    """A multipart/form-data body of (name, file name or None, content) parts, header text as sent."""
    body = b""
    for name, filename, content in parts:
        disposition = f'form-data; name="{name}"' + (
            f'; filename="{filename}"' if filename is not None else ""
        )
        body += b"--" + encode(boundary) + b"\r\nContent-Disposition: " + encode(disposition) + b"\r\n"
        if filename is not None:
            body += b"Content-Type: application/octet-stream\r\n"
        body += b"\r\n" + encode(content) + b"\r\n"
    return body + b"--" + encode(boundary) + b"--\r\n"


def post(client: TestClient, path: str, body: bytes, boundary: str = "fuzzBoundary7") -> Any:
    headers = {"Content-Type": f"multipart/form-data; boundary={boundary}"}
    return client.post(path, content=body, headers=headers)


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    app = create_app(fuzz_settings(tmp_path_factory.mktemp("fuzz")), pool=FakePool())  # type: ignore[arg-type]
    with TestClient(app) as running:
        yield running


shaders = st.one_of(
    st.tuples(names, contents), st.tuples(st.just("ex1.vert"), contents), st.tuples(names, st.just(SHADER))
)
grade_fields = st.fixed_dictionaries(
    {"shader": shaders | st.none()},
    optional={
        "exercise": st.lists(texts, max_size=4),
        "seed": texts,
        "widget": widget_texts,
        "images": st.sampled_from(["true", "false", "0", "1", "yes", "", "maybe", "\u0661"]),
        "extra": st.lists(st.tuples(st.text(max_size=10), st.text(max_size=10)), max_size=3),
    },
)


def grade_parts(fields: dict[str, Any]) -> list[tuple[str, str | None, str | bytes]]:
    parts: list[tuple[str, str | None, str | bytes]] = []
    if fields["shader"] is not None:
        name, data = fields["shader"]
        parts.append(("shader", name, data))
    parts += [("exercise", None, e) for e in fields.get("exercise", [])]
    parts += [(k, None, fields[k]) for k in ("seed", "widget", "images") if k in fields]
    parts += [(k, None, v) for k, v in fields.get("extra", [])]
    return parts


@given(fields=grade_fields)
@FUZZ
def test_post_grade_form_fields_never_get_a_5xx(client, fields):
    response = post(client, "/grade", multipart(grade_parts(fields)))
    assert_answered(response)
    if response.status_code == 200:
        assert response.json()["status"] == "graded"


page_fields = st.fixed_dictionaries(
    {"source": st.one_of(st.just(SHADER.decode()), st.text(max_size=80), st.just(""))},
    optional={
        "shader": shaders,
        "exercise": st.lists(texts, max_size=4),
        "widget": widget_texts,
        "fw_on": st.sampled_from(["1", "", "on"]),
        "fw_amb": st.one_of(
            st.sampled_from(["#000033", "blue", "#GGGGGG", "#12345", ""]), st.text(max_size=9)
        ),
        "fw_diff": texts,
        "fw_spec": texts,
        "fw_shin": texts,
        "keys_on": st.sampled_from(["1", "", "on"]),
        "k_x": texts,
        "l_z": texts,
    },
)


@given(fields=page_fields)
@FUZZ
def test_upload_page_form_fields_never_get_a_5xx(client, fields):
    parts: list[tuple[str, str | None, str | bytes]] = []
    for key, value in fields.items():
        if key == "shader":
            parts.append(("shader", value[0], value[1]))
        elif key == "exercise":
            parts += [("exercise", None, e) for e in value]
        else:
            parts.append((key, None, value))
    assert_answered(post(client, "/", multipart(parts)), page=True)


@given(
    path=st.sampled_from(["/grade", "/", "/batch"]),
    content_type=st.one_of(
        st.sampled_from(
            [
                "multipart/form-data",
                "multipart/form-data; boundary=",
                "multipart/form-data; boundary=fuzzBoundary7",
                'multipart/form-data; boundary="fuzz Boundary"',
                "multipart/form-data; boundary=" + "b" * 5000,
                "multipart/form-data; charset=\u00e9; boundary=fuzzBoundary7",
                "application/x-www-form-urlencoded",
                "application/json",
            ]
        ),
        st.text(st.characters(min_codepoint=32, max_codepoint=255), max_size=60),
    ),
    body=st.one_of(
        st.binary(max_size=300),
        st.lists(st.tuples(st.text(max_size=12), st.none() | st.text(max_size=12), contents), max_size=3).map(
            multipart
        ),
        st.binary(max_size=100).map(lambda junk: multipart([("shader", "ex1.vert", SHADER)])[:-20] + junk),
    ),
)
@FUZZ
def test_raw_bodies_and_content_types_never_get_a_5xx(client, path, content_type, body):
    headers = {"Content-Type": content_type.encode("latin-1"), "Authorization": f"Bearer {TOKEN}"}
    assert_answered(client.post(path, content=body, headers=headers), page=path == "/")


# ---- the headers of every response -------------------------------------------------------------


@pytest.mark.parametrize("path", ["/", "/health", "/openapi.json", "/static/grader.css", "/nothing-here"])
def test_every_response_has_the_security_headers(client, path):
    response = client.get(path)
    policy = response.headers["Content-Security-Policy"]
    for directive in (
        "default-src 'self'",
        "script-src 'self';",
        "style-src 'self';",
        "img-src 'self' data:",
        "frame-ancestors 'none'",
        "base-uri 'none'",
        "form-action 'self'",
    ):
        assert directive in policy
    assert "unsafe-inline" not in policy and "unsafe-eval" not in policy
    assert response.headers["X-Content-Type-Options"] == "nosniff"
    assert response.headers["X-Frame-Options"] == "DENY"
    assert response.headers["Referrer-Policy"] == "no-referrer"


def test_a_413_before_the_body_and_a_500_have_the_headers_too(tmp_path):
    app = create_app(fuzz_settings(tmp_path), pool=FakePool())  # type: ignore[arg-type]

    @app.get("/boom")
    async def boom() -> None:
        raise RuntimeError("a bug")

    with TestClient(app, raise_server_exceptions=False) as running:
        big = running.post("/grade", content=b"x", headers={"Content-Length": str(10**9)})
        broken = running.get("/boom")
    assert big.status_code == 413 and broken.status_code == 500
    assert all(r.headers["X-Content-Type-Options"] == "nosniff" for r in (big, broken))
    assert "a bug on our side" in broken.json()["detail"]


def test_the_pages_have_no_inline_script_style_or_event_handler():
    for page in (ROOT / "grader" / "service" / "templates").glob("*.html"):
        text = page.read_text()
        assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", text), page.name
        assert "<style" not in text and not re.search(r"\sstyle=", text), page.name
        assert not re.search(r"\son[a-z]+\s*=", text), page.name
        assert not re.search(r"javascript:", text, re.IGNORECASE), page.name

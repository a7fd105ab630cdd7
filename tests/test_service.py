"""The HTTP service in-process (FastAPI's TestClient): the API's answers and its 4xx for every
kind of bad input, the upload page, the bounded queue, the teachers' batch jobs; most with a fake
pool, and a few with real workers: a grading, a timeout and a crashed worker."""

from __future__ import annotations

import asyncio
import base64
import hashlib
import io
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from PIL import Image

from conftest import REFERENCES, ROOT, SHADERS, FakePool, class_zip, reference
from grader import Settings, decode_source
from grader.grading.pool import GradeJob
from grader.report.records import CompileResult, ExerciseResult, Report
from grader.service import ServiceSettings, create_app
from grader.service.errors import ServiceBusy
from grader.service.forms import widget_from_form
from grader.service.state import Service as _Service

TOKEN = "s3cret-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
SHADER = (REFERENCES / "ex1.vert").read_bytes()


@pytest.fixture
def fake(tmp_path: Path) -> Iterator[tuple[TestClient, FakePool]]:
    pool = FakePool(Settings())
    settings = ServiceSettings(data_dir=tmp_path / "data", token=TOKEN, queue_size=1, workers=1)
    with TestClient(create_app(settings, pool=pool)) as client:
        yield client, pool
        pool.gate.set()


def upload(name: str = "ex1.vert", data: bytes = SHADER) -> dict[str, Any]:
    return {"shader": (name, data, "application/octet-stream")}


def test_health_exercises_and_docs(fake):
    client, _ = fake
    assert client.get("/health").json()["status"] == "ok"
    listing = client.get("/exercises").json()
    assert [e["exercise"] for e in listing] == [1, 2, 3, 4, 5, 6]
    assert all(sum(c["points"] for c in e["checks"]) == 10 for e in listing)
    assert client.get("/docs").status_code == client.get("/redoc").status_code == 404  # GRADER_API_DOCS=1
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/grade", "/exercises", "/health", "/batch", "/batch/{job_id}"} <= set(paths)


def test_docs_are_served_only_with_api_docs_and_then_under_their_own_policy(tmp_path):
    settings = ServiceSettings(data_dir=tmp_path, workers=1, api_docs=True)
    with TestClient(create_app(settings, pool=FakePool(Settings()))) as client:
        docs, redoc = client.get("/docs"), client.get("/redoc")
        missing = client.get("/nothing-here")
    assert docs.status_code == redoc.status_code == 200 and "swagger-ui" in docs.text
    assert "/docs" in missing.json()["detail"]
    for page in (docs, redoc):
        policy = page.headers["Content-Security-Policy"]
        script_src = policy.split(";")[1]
        assert "'self' https://cdn.jsdelivr.net" in script_src and "unsafe-inline" not in script_src
        assert "frame-ancestors 'none'" in policy and page.headers["X-Content-Type-Options"] == "nosniff"
    inline = docs.text.split("<script>")[1].split("</script>")[0]
    digest = base64.b64encode(hashlib.sha256(inline.encode()).digest()).decode()
    assert f"'sha256-{digest}'" in docs.headers["Content-Security-Policy"]


def test_grade_forwards_the_fields_and_answers_the_report_with_images(fake):
    client, pool = fake
    widget = {"key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]}}
    response = client.post(
        "/grade",
        files=upload(),
        data={"exercise": ["2", "5"], "widget": json.dumps(widget), "seed": "42"},
    )
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["score"] == 20 and [e["exercise"] for e in body["exercises"]] == [2, 5]
    (job,) = pool.jobs
    assert job.exercises == (2, 5) and job.seed == 42 and job.images
    assert job.widget == {"key_moves": {"K": [-0.1, 0.0, 0.0], "L": [0.1, 0.0, 0.0]}}
    assert job.source.name == "ex1.vert" and job.source.text == SHADER.decode()
    url = body["images"]["ex2_student"]
    assert url.startswith("data:image/png;base64,")
    picture = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))
    assert picture.size == (4, 4)
    without = client.post("/grade", files=upload("phong.vert"), data={"images": "false"}).json()
    assert without["images"] == {} and len(without["exercises"]) == 6
    # exN.vert alone means exercise N, as on every path, unless exercises are asked for.
    alone = client.post("/grade", files=upload("ex1.vert"), data={"images": "false"}).json()
    assert [e["exercise"] for e in alone["exercises"]] == [1]


@pytest.mark.parametrize(
    ("request_args", "status", "words"),
    [
        ({"files": upload(data=b"")}, 400, "ex1.vert is empty"),
        ({"files": upload(data=b"  \n ")}, 400, "ex1.vert is empty"),
        ({"files": upload(data=b"\x7fELF\x02\x01\x00\x00")}, 400, "binary file, not GLSL"),
        ({"files": upload(data="// caf\u00e9\n".encode("latin-1"))}, 400, "not UTF-8 text"),
        ({"files": upload(data=b"// x\n" * 60_000)}, 413, "larger than 256 KB"),
        ({"files": upload(), "data": {"exercise": "9"}}, 422, "unknown exercise 9; the exercises are 1, 2"),
        ({"files": upload(), "data": {"exercise": "two"}}, 422, "unknown exercise 'two'"),
        ({"files": upload(), "data": {"widget": "{not json"}}, 422, "widget values are not valid JSON"),
        ({"files": upload(), "data": {"widget": '{"key_moves": {"K": 1}}'}}, 422, "key_moves.K must be"),
        ({"files": upload(), "data": {"seed": "soon"}}, 400, "seed must be a whole number"),
        ({"files": upload(), "data": {"exercise": "\u00b2"}}, 422, "unknown exercise"),
        ({"files": upload(), "data": {"exercise": "9" * 400}}, 422, "unknown exercise"),
        ({"files": upload(), "data": {"seed": str(2**63)}}, 400, "from 0 to 9223372036854775807"),
        ({"files": upload(), "data": {"seed": "-1"}}, 400, "seed must be a whole number"),
        (
            {"data": {"exercise": "1"}, "files": {"other": ("x", b"y")}},
            422,
            "send the .vert file in the form field",
        ),
        ({"content": b'{"shader": "x"}', "headers": {"Content-Type": "application/json"}}, 415, "multipart"),
        ({"data": {"shader": "void main() {}"}}, 415, "not application/x-www-form-urlencoded"),
        ({"content": b"void main() {}"}, 415, "form upload"),
        ({"files": upload(data=b"x" * (3 * 1024 * 1024))}, 413, "the upload is too large"),
        # Found by tests/test_fuzz.py: a 500 (int() of 5,000 digits), then words that were not ours.
        ({"files": upload(), "data": {"seed": "9" * 5000}}, 400, "seed must be a whole number from 0"),
        ({"files": upload(), "data": {"images": "maybe"}}, 422, "images must be true or false, got 'maybe'"),
        (
            {"data": {"shader": "void main() {}"}, "files": {"other": ("x", b"y")}},
            422,
            "shader must be a file (a form part with a file name), not a text field",
        ),
        (
            {
                "content": b'--XyZ\r\nContent-Disposition: form-data; name="shader"; filename="a"\r\n\r\nx',
                "headers": {"Content-Type": "multipart/form-data; boundary=XyZ"},
            },
            400,
            "the form upload is cut short",
        ),
        (
            {"content": b"--XyZ\r\n", "headers": {"Content-Type": "multipart/form-data"}},
            400,
            "the form upload's Content-Type names no boundary",
        ),
    ],
)
def test_bad_input_gets_a_4xx_that_says_why(fake, request_args, status, words):
    client, pool = fake
    response = client.post("/grade", **request_args)
    assert response.status_code == status, response.text
    assert words in response.json()["detail"]
    assert pool.jobs == []


def test_unknown_pages_and_methods_are_4xx(fake):
    client, _ = fake
    missing = client.get("/nothing-here")
    assert missing.status_code == 404 and "/openapi.json" in missing.json()["detail"]
    wrong_method = client.get("/grade")
    assert wrong_method.status_code == 405
    assert wrong_method.json()["detail"] == "GET is not allowed on /grade; it takes POST"
    unknown_job = client.get("/batch/a%0Ab", headers=AUTH).json()["detail"]
    assert unknown_job == "there is no batch job a\\nb"  # a client's line break is not echoed as one


def test_upload_page_has_the_fields(fake):
    client, _ = fake
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    for field in (
        'name="exercise"',
        'type="file" name="shader"',
        'name="source"',
        'type="color" name="fw_amb"',
    ):
        assert field in page.text
    assert 'name="fw_shin"' in page.text and 'name="k_x"' in page.text and 'name="l_z"' in page.text


def test_upload_page_grades_a_pasted_shader_with_widget_values(fake):
    client, pool = fake
    form = {
        "exercise": ["3", "6"],
        "source": SHADER.decode(),
        "fw_on": "1",
        "fw_amb": "#000033",
        "fw_diff": "#0000cc",
        "fw_spec": "#ffffff",
        "fw_shin": "100",
        "keys_on": "1",
        "k_x": "-0.1",
        "l_x": "0.1",
    }
    page = client.post("/", data=form, files={"shader": ("", b"", "application/octet-stream")})
    assert page.status_code == 200, page.text
    assert 'id="total-score">20<' in page.text and 'id="ex6-score">10<' in page.text
    assert 'src="data:image/png;base64,' in page.text
    (job,) = pool.jobs
    assert job.exercises == (3, 6) and job.source.name == "pasted.vert"
    assert job.widget["floor_wall_material"] == {
        "amb": [0, 0, 0.2],
        "diff": [0, 0, 0.8],
        "spec": [1, 1, 1],
        "shin": 100,
    }
    assert job.widget["key_moves"] == {"K": [-0.1, 0.0, 0.0], "L": [0.1, 0.0, 0.0]}


def test_upload_page_explains_bad_input_on_the_page(fake):
    client, pool = fake
    nothing = client.post("/", data={"exercise": "1"}, files={"shader": ("", b"")})
    assert nothing.status_code == 422 and 'id="error"' in nothing.text
    assert "choose a .vert file or paste" in nothing.text
    colour = client.post(
        "/", data={"source": "void main() {}", "fw_on": "1", "fw_amb": "blue"}, files={"shader": ("", b"")}
    )
    assert colour.status_code == 422 and "must be a colour like #0000cc" in colour.text
    binary = client.post("/", files={"shader": ("a.vert", b"\x00\x00")})
    assert binary.status_code == 400 and "a.vert is a binary file" in binary.text
    assert pool.jobs == []


def test_widget_from_form_leaves_out_what_is_not_ticked():
    from starlette.datastructures import FormData

    assert widget_from_form(FormData({"fw_amb": "#ffffff", "k_x": "3"})) == {}
    both = widget_from_form(
        FormData({"widget": '{"light_position_space": "SCO"}', "keys_on": "1", "l_y": "2"})
    )
    assert both == {"key_moves": {"K": [0.0, 0.0, 0.0], "L": [0.0, 2.0, 0.0]}, "light_position_space": "SCO"}


def test_a_full_queue_answers_503_with_retry_after_and_health_still_answers(fake):
    client, pool = fake
    pool.gate.clear()
    answers: list[int] = []
    first = threading.Thread(target=lambda: answers.append(client.post("/grade", files=upload()).status_code))
    first.start()
    deadline = time.monotonic() + 10
    while not pool.jobs and time.monotonic() < deadline:
        time.sleep(0.01)
    busy = client.post("/grade", files=upload())
    assert busy.status_code == 503 and int(busy.headers["Retry-After"]) >= 1
    assert "busy" in busy.json()["detail"]
    started = time.monotonic()
    assert client.get("/health").json()["grading"] == 1
    assert time.monotonic() - started < 1
    pool.gate.set()
    first.join(10)
    assert answers == [200]


def wait_done(client: TestClient, job_id: str, timeout: float = 30) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        body = client.get(f"/batch/{job_id}", headers=AUTH).json()
        if body["state"] == "done" or time.monotonic() > deadline:
            return body
        time.sleep(0.05)


def test_batch_grades_a_class_zip_for_a_teacher(fake):
    client, pool = fake
    data = class_zip(
        {
            "ana": {"ex1.vert": SHADER, "ex2.vert": SHADER},
            "bob": {"final.vert": SHADER},
            "cid": {"x.txt": b""},
            "dan": {"src/ex1.vert": SHADER, "widget.json": b"{" * 5000},  # a sub-folder, a bad widget
        }
    )
    answer = client.post("/batch", files={"zip": ("class.zip", data, "application/zip")}, headers=AUTH)
    assert answer.status_code == 202, answer.text
    job = answer.json()
    assert job["students"] == 4 and answer.headers["Location"] == f"/batch/{job['id']}"
    body = wait_done(client, job["id"])
    assert body["state"] == "done" and body["graded"] == 4
    rows = {r["student"]: r for r in body["results"]}
    assert rows["ana"]["total"] == 20 and rows["bob"]["total"] == 60
    assert rows["cid"]["status"] == "invalid" and rows["cid"]["message"] == "no .vert file"
    assert rows["dan"]["total"] == 10 and "graded without widget values" in rows["dan"]["message"]
    csv_text = client.get(body["csv_url"], headers=AUTH)
    assert csv_text.headers["content-type"].startswith("text/csv")
    assert csv_text.text == body["csv"]
    assert csv_text.text.splitlines()[1] == "ana,10,10,,,,,20,graded,"
    assert all(not j.images for j in pool.jobs)


@pytest.mark.parametrize(
    ("headers", "status", "words"),
    [
        ({}, 401, "Authorization: Bearer"),
        ({"Authorization": "Bearer wrong"}, 401, "not the one"),
        ({"Authorization": f"Basic {TOKEN}"}, 401, "Authorization: Bearer"),
    ],
)
def test_batch_needs_the_token(fake, headers, status, words):
    client, _ = fake
    data = class_zip({"ana": {"ex1.vert": SHADER}})
    response = client.post("/batch", files={"zip": ("c.zip", data)}, headers=headers)
    assert response.status_code == status and words in response.json()["detail"]
    assert response.headers.get("WWW-Authenticate") == "Bearer"
    assert client.get("/batch/whatever", headers=headers).status_code == status


def test_batch_is_off_without_a_configured_token(tmp_path):
    settings = ServiceSettings(data_dir=tmp_path, workers=1)
    with TestClient(create_app(settings, pool=FakePool(Settings()))) as client:
        response = client.post("/batch", files={"zip": ("c.zip", b"PK")}, headers=AUTH)
    assert response.status_code == 403 and "GRADER_TOKEN" in response.json()["detail"]


@pytest.mark.parametrize(
    ("request_args", "status", "words"),
    [
        ({"files": {"zip": ("c.zip", b"not a zip at all")}}, 400, "not a zip file"),
        ({"files": {"zip": ("c.zip", class_zip({"../evil": {"ex1.vert": SHADER}}))}}, 400, "unsafe path"),
        ({"files": {"zip": ("c.zip", class_zip({}))}}, 400, "no student folders"),
        (
            {
                "files": {"zip": ("c.zip", class_zip({"ana": {"ex1.vert": SHADER}}))},
                "data": {"seed": str(2**63)},
            },
            400,
            "the seed must be a whole number from 0 to 9223372036854775807",
        ),
        ({"files": {"other": ("c.zip", b"PK")}}, 422, "form field 'zip'"),
        ({"content": b"PK\x03\x04", "headers": {"Content-Type": "application/zip"}}, 415, "zip=@class.zip"),
    ],
)
def test_batch_bad_uploads_are_4xx(fake, request_args, status, words):
    client, _ = fake
    headers = {**AUTH, **request_args.pop("headers", {})}
    response = client.post("/batch", headers=headers, **request_args)
    assert response.status_code == status, response.text
    assert words in response.json()["detail"]


def test_batch_results_wait_for_the_job_and_unknown_jobs_are_404(fake):
    client, pool = fake
    pool.gate.clear()
    data = class_zip({"ana": {"ex1.vert": SHADER}})
    job = client.post("/batch", files={"zip": ("c.zip", data)}, headers=AUTH).json()
    status = client.get(f"/batch/{job['id']}", headers=AUTH).json()
    assert status["state"] in ("queued", "running") and "results" not in status
    early = client.get(f"/batch/{job['id']}/results.csv", headers=AUTH)
    assert early.status_code == 409 and "not finished: 0 of 1" in early.json()["detail"]
    pool.gate.set()
    assert wait_done(client, job["id"])["state"] == "done"
    assert client.get("/batch/0123456789abcdef", headers=AUTH).status_code == 404


def test_service_settings_from_the_environment(tmp_path):
    settings = ServiceSettings.from_env(
        {
            "GRADER_TOKEN": "t",
            "GRADER_DATA_DIR": str(tmp_path),
            "GRADER_WORKERS": "3",
            "GRADER_QUEUE_SIZE": "7",
            "GRADER_KILL_GRACE": "0.5",
            "GRADER_REPLICA": "grader-2",
        },
        port=9000,
    )
    assert (settings.token, settings.worker_count, settings.queue_size, settings.port) == ("t", 3, 7, 9000)
    assert settings.replica == "grader-2" and ServiceSettings.from_env({}).replica is None
    assert settings.database_url == f"sqlite:///{tmp_path / 'grader.db'}"
    assert (
        ServiceSettings.from_env({"GRADER_DB_URL": "postgresql://h/db"}).database_url == "postgresql://h/db"
    )
    assert ServiceSettings.from_env({}).token is None


def test_the_package_exports_the_service_without_importing_it_up_front():
    code = (
        "import sys, grader\n"
        "assert 'fastapi' not in sys.modules\n"
        "assert grader.create_app and grader.ServiceSettings().port == 8000\n"
        "assert all(hasattr(grader, name) for name in grader.__all__)\n"
        "assert grader.__all__ == sorted(grader.__all__, key=lambda n: (n[0].islower(), n))\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# ---- with real workers -------------------------------------------------------------------------

HANG = reference(1).replace(
    "fcolor = Ambient()",
    "float acc = 0.0;\n"
    "    for (int i = 0; i >= 0; i++) for (int j = 0; j >= 0; j++) acc += sin(acc + normal.x);\n"
    "    fcolor = vec3(acc) + Ambient()",
)


@pytest.fixture(scope="module")
def real(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = ServiceSettings(
        grading=Settings(time_limit_s=2.0, slow_draw_s=100.0),
        data_dir=tmp_path_factory.mktemp("service"),
        workers=1,
        kill_grace_s=0.3,
    )
    with TestClient(create_app(settings)) as client:
        yield client


def test_real_grading_of_a_correct_and_a_broken_shader(real):
    good = real.post("/grade", files=upload(), data={"exercise": "1"})
    assert good.status_code == 200
    body = good.json()
    assert body["status"] == "graded" and body["score"] == 10
    assert set(body["images"]) == {"ex1_student", "ex1_reference", "ex1_difference"}
    broken = (SHADERS / "mistakes" / "compile_error_semicolon.vert").read_bytes()
    answer = real.post("/grade", files=upload("mine.vert", broken), data={"exercise": ["1", "2"]})
    assert answer.status_code == 200
    assert answer.json()["status"] == "compile_error" and answer.json()["compile"]["errors"]


def test_real_upload_page_shows_scores_and_pictures(real):
    page = real.post(
        "/", files=upload("ex2.vert", (REFERENCES / "ex2.vert").read_bytes()), data={"exercise": "2"}
    )
    assert page.status_code == 200
    assert 'id="ex2-score">10<' in page.text and 'id="ex2-difference"' in page.text


def test_a_job_past_its_limit_is_answered_with_a_timeout_and_the_worker_replaced(real):
    answer = real.post("/grade", files=upload("hang.vert", HANG.encode()), data={"exercise": "1"})
    assert answer.status_code == 200 and answer.json()["status"] == "timeout"
    assert "time limit" in answer.json()["findings"][0]["message"]
    after = real.post("/grade", files=upload(), data={"exercise": "1"})
    assert after.json()["status"] == "graded" and after.json()["score"] == 10


def cpu_ticks(pid: int | None) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def test_a_crashed_worker_is_replaced_and_its_job_answered_with_an_error(real):
    assert real.post("/grade", files=upload(), data={"exercise": "1"}).json()["status"] == "graded"
    answers: list[Any] = []
    thread = threading.Thread(
        target=lambda: answers.append(real.post("/grade", files=upload("hang.vert", HANG.encode())))
    )
    thread.start()
    workers = multiprocessing.active_children()
    assert workers
    busy_since = {w.pid: cpu_ticks(w.pid) for w in workers}
    deadline = time.monotonic() + 10
    while all(cpu_ticks(pid) - ticks < 30 for pid, ticks in busy_since.items()):
        assert time.monotonic() < deadline  # a worker has spent 0.3 s inside the endless draw
        time.sleep(0.02)
    for worker in workers:
        assert worker.pid is not None
        os.kill(worker.pid, signal.SIGSEGV)  # as a driver crash would
    thread.join(30)
    (answer,) = answers
    assert answer.status_code == 200
    body = answer.json()
    assert body["status"] == "error" and "worker died" in body["findings"][0]["message"]
    assert real.post("/grade", files=upload(), data={"exercise": "1"}).json()["status"] == "graded"


def test_a_client_that_stops_waiting_leaves_its_job_counted_until_it_ends(tmp_path):
    """The queue limit counts the workers' jobs: a disconnect cancels the wait, not the job."""
    pool = FakePool(Settings())
    pool.gate.clear()
    service = _Service(ServiceSettings(data_dir=tmp_path, queue_size=1, workers=1), pool)

    async def scenario() -> list[int]:
        seen = []
        waiting = asyncio.create_task(service.grade(GradeJob(decode_source(SHADER, "ex1.vert"), (1,))))
        await asyncio.sleep(0.05)
        waiting.cancel()  # what Starlette does when the client disconnects
        with pytest.raises(asyncio.CancelledError):
            await waiting
        seen.append(service.in_flight)
        with pytest.raises(ServiceBusy):
            await service.grade(GradeJob(decode_source(SHADER, "ex1.vert"), (1,)))
        pool.gate.set()
        for _ in range(100):
            await asyncio.sleep(0.01)
            if service.in_flight == 0:
                break
        seen.append(service.in_flight)
        return seen

    assert asyncio.run(scenario()) == [1, 0]


def test_a_report_the_grader_failed_on_shows_no_score(fake, monkeypatch):
    client, pool = fake
    failed = Report(
        0.0, 10.0, "error", CompileResult(ok=True), [ExerciseResult(1, "Exercise 1", 0.0, 10.0, [])]
    )
    monkeypatch.setattr(pool, "_answer", lambda job: failed)
    body = client.post("/grade", files=upload(), data={"images": "false"}).json()
    assert body["status"] == "error" and body["score"] is None
    page = client.post("/", files=upload())
    assert page.status_code == 200 and "not graded" in page.text


def test_real_upload_page_grades_a_qt_projects_zip(real):
    """A student's Qt project as a zip: the shader the program loads is graded with the values
    its C++ sets, the page saying where they came from; a broken zip is a 400."""
    project = ROOT / "tests" / "data" / "qt" / "base"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for path in sorted(project.rglob("*")):
            if path.is_file():
                archive.write(path, f"Lab3/{path.relative_to(project)}")
    page = real.post("/", files=upload("Lab3.zip", buffer.getvalue()), data={"exercise": ["3", "6"]})
    assert page.status_code == 200, page.text
    assert 'id="file">Lab3/shaders/basicLlumShader.vert: ' in page.text
    assert 'id="widget-source">Widget values from Lab3/MyGLWidget.cpp.' in page.text
    assert 'id="ex3-score">' in page.text and 'id="ex6-score">' in page.text
    broken = real.post("/", files=upload("Lab3.zip", b"PK not a zip"), data={"exercise": "3"})
    assert broken.status_code == 400 and "not a zip" in broken.text

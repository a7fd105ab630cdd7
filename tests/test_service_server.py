"""The service as it runs: a real uvicorn on 127.0.0.1 with real workers. A student's upload in a
real headless Chromium, /health while every worker is busy, and batch jobs that survive the
service being killed."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest

from conftest import REFERENCES, ROOT, SHADERS, class_zip, reference

TOKEN = "teacher-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
HANG = reference(1).replace(
    "fcolor = Ambient()",
    "float acc = 0.0;\n"
    "    for (int i = 0; i >= 0; i++) for (int j = 0; j >= 0; j++) acc += sin(acc + normal.x);\n"
    "    fcolor = vec3(acc) + Ambient()",
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    process: subprocess.Popen[bytes]
    url: str

    def stop(self, how: signal.Signals = signal.SIGTERM) -> None:
        if self.process.poll() is None:
            if how == signal.SIGKILL:
                os.killpg(self.process.pid, signal.SIGKILL)  # the service and its workers, at once
            else:
                self.process.send_signal(how)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(10)


def start_server(data_dir: Path, workers: int, ready: tuple[int, ...] = (200,), **env: str) -> Server:
    """`grader serve` on a free port, once /health answers one of `ready` (503: degraded)."""
    port = free_port()
    environ = {
        **os.environ,
        "GRADER_DATA_DIR": str(data_dir),
        "GRADER_TOKEN": TOKEN,
        "GRADER_WORKERS": str(workers),
        **env,
    }
    log = data_dir / f"server-{port}.log"
    with log.open("wb") as errors:  # the child keeps its own copy of the descriptor
        process = subprocess.Popen(
            [sys.executable, "-m", "grader.cli", "serve", "--host", "127.0.0.1", "--port", str(port)],
            cwd=ROOT,
            env=environ,
            stdout=subprocess.DEVNULL,
            stderr=errors,
            start_new_session=True,
        )
    server = Server(process, f"http://127.0.0.1:{port}")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(log.read_text())
        try:
            if httpx.get(f"{server.url}/health", timeout=1).status_code in ready:
                return server
        except httpx.TransportError:
            time.sleep(0.1)
    server.stop(signal.SIGKILL)
    raise RuntimeError("the service did not start in 60 s")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    running = start_server(
        tmp_path_factory.mktemp("server"), workers=2, GRADER_TIME_LIMIT="3", GRADER_KILL_GRACE="0.5"
    )
    yield running
    running.stop()


# ---- a student's upload in a real browser ------------------------------------------------------


def browser_paths() -> tuple[str, str]:
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver is None:
        message = "Debian's chromium and chromium-driver are missing: bash scripts/test installs them"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return chromium, driver


def chromium_flags(profile: Path) -> list[str]:
    """Headless, and quiet on a machine whose network is closed (no background connections)."""
    quiet = (
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
    )
    return [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        *quiet,
        "--disable-sync",
        f"--user-data-dir={profile}",
    ]


def test_a_student_uploads_a_shader_and_reads_the_scores_in_chromium(server, tmp_path):
    chromium, driver_path = browser_paths()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions
    from selenium.webdriver.support.ui import WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in chromium_flags(tmp_path / "profile"):
        options.add_argument(flag)
    shader = tmp_path / "ex2.vert"
    shader.write_bytes((ROOT / "examples" / "broken" / "ex2.vert").read_bytes())
    browser = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    try:
        browser.set_page_load_timeout(60)
        browser.get(server.url + "/")
        browser.find_element(By.CSS_SELECTOR, "input[name=exercise][value='2']").click()
        browser.find_element(By.NAME, "shader").send_keys(str(shader))
        browser.find_element(By.ID, "submit").click()
        WebDriverWait(browser, 60).until(
            expected_conditions.presence_of_element_located((By.ID, "total-score"))
        )
        total = float(browser.find_element(By.ID, "total-score").text)
        ex2 = float(browser.find_element(By.ID, "ex2-score").text)
        checks = [row.text for row in browser.find_elements(By.CSS_SELECTOR, "tr.check")]
        mistake = browser.find_element(By.CSS_SELECTOR, ".mistake").text
        pictures = [
            browser.find_element(By.ID, f"ex2-{kind}") for kind in ("student", "reference", "difference")
        ]
        loaded = [browser.execute_script("return arguments[0].naturalWidth", p) for p in pictures]
    finally:
        browser.quit()
    assert 0 < total == ex2 < 10
    assert any(row.startswith("FAIL") for row in checks) and any(row.startswith("ok") for row in checks)
    assert mistake.startswith("Mistake: ") and "It costs 1 point" in mistake and "posFocus" in mistake
    assert loaded == [256, 256, 256]


# ---- isolation under load ----------------------------------------------------------------------


def test_health_answers_within_a_second_while_every_worker_is_busy(server):
    answers: list[Any] = []

    def hang() -> None:
        files = {"shader": ("hang.vert", HANG.encode())}
        answers.append(httpx.post(f"{server.url}/grade", files=files, data={"exercise": "1"}, timeout=60))

    clients = [threading.Thread(target=hang) for _ in range(2)]  # one per worker
    for client in clients:
        client.start()
    deadline = time.monotonic() + 20
    while httpx.get(f"{server.url}/health", timeout=5).json()["grading"] < 2:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)  # both workers are inside their endless draws
    for _ in range(5):
        started = time.monotonic()
        assert httpx.get(f"{server.url}/health", timeout=5).status_code == 200
        assert time.monotonic() - started < 1.0
        time.sleep(0.1)
    for client in clients:
        client.join(60)
    assert [a.status_code for a in answers] == [200, 200]
    assert {a.json()["status"] for a in answers} == {"timeout"}
    good = httpx.post(
        f"{server.url}/grade",
        files={"shader": ("ex1.vert", (REFERENCES / "ex1.vert").read_bytes())},
        data={"exercise": "1"},
        timeout=60,
    )
    assert good.json()["status"] == "graded"


# ---- batch jobs across a restart ---------------------------------------------------------------


def submit(server: Server, data: bytes) -> str:
    answer = httpx.post(f"{server.url}/batch", files={"zip": ("class.zip", data)}, headers=AUTH, timeout=30)
    assert answer.status_code == 202, answer.text
    return str(answer.json()["id"])


def wait_done(server: Server, job_id: str, timeout: float = 120) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        body = httpx.get(f"{server.url}/batch/{job_id}", headers=AUTH, timeout=10).json()
        if body["state"] == "done":
            return dict(body)
        assert time.monotonic() < deadline, body
        time.sleep(0.2)


def test_batch_jobs_survive_the_service_being_killed(tmp_path):
    ref = {n: (REFERENCES / f"ex{n}.vert").read_bytes() for n in (1, 2)}
    broken = (SHADERS / "mistakes" / "compile_error_semicolon.vert").read_bytes()
    # The first service's limit outlasts the test: zed's endless draw holds the job unfinished
    # after the students before zed are graded and stored.
    first = start_server(tmp_path, workers=1, GRADER_TIME_LIMIT="60")
    try:
        finished = submit(first, class_zip({"ana": {"ex1.vert": ref[1]}}, root="class/"))
        before = wait_done(first, finished)
        unfinished = submit(
            first,
            class_zip(
                {
                    "bob": {"ex1.vert": ref[1], "ex2.vert": ref[2]},
                    "cid": {"ex2.vert": broken},
                    "dan": {"notes.txt": b"no shader"},
                    "zed": {"ex1.vert": HANG.encode()},
                },
                root="class/",
            ),
        )
        deadline = time.monotonic() + 60
        while (status := httpx.get(f"{first.url}/batch/{unfinished}", headers=AUTH, timeout=10).json())[
            "graded"
        ] < 3:
            assert time.monotonic() < deadline, status
            time.sleep(0.1)
        assert status["state"] == "running"
    finally:
        first.stop(signal.SIGKILL)  # a crash: no shutdown of any kind
    second = start_server(tmp_path, workers=1, GRADER_TIME_LIMIT="1", GRADER_KILL_GRACE="0.2")
    try:
        again = httpx.get(f"{second.url}/batch/{finished}", headers=AUTH, timeout=10).json()
        assert again["results"] == before["results"] and again["csv"] == before["csv"]
        resumed = wait_done(second, unfinished)
        csv = httpx.get(f"{second.url}{resumed['csv_url']}", headers=AUTH, timeout=10)
    finally:
        second.stop()
    rows = {r["student"]: r for r in resumed["results"]}
    assert list(rows) == ["bob", "cid", "dan", "zed"]
    assert rows["bob"]["total"] == 20 and rows["bob"]["status"] == "graded"
    assert rows["cid"]["status"] == "compile_error" and rows["dan"]["status"] == "invalid"
    assert rows["zed"]["status"] == "timeout" and rows["zed"]["scores"]["1"] == 0
    assert csv.text.splitlines()[1] == "bob,10,10,,,,,20,graded,"


# ---- the page under its Content-Security-Policy, with JavaScript on and off --------------------


def chromium_with(tmp_path: Path, name: str, *, javascript: bool) -> Any:
    """A headless Chromium that keeps the browser console's messages (CSP violations among them)."""
    chromium, driver_path = browser_paths()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in chromium_flags(tmp_path / name):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    if not javascript:
        options.add_experimental_option("prefs", {"profile.managed_default_content_settings.javascript": 2})
    browser = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    browser.set_page_load_timeout(60)
    return browser


def csp_violations(browser: Any) -> list[str]:
    return [e["message"] for e in browser.get_log("browser") if "Content Security Policy" in e["message"]]


def upload_ex2(browser: Any, shader: Path) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions
    from selenium.webdriver.support.ui import WebDriverWait

    browser.find_element(By.CSS_SELECTOR, "input[name=exercise][value='2']").click()
    browser.find_element(By.NAME, "shader").send_keys(str(shader))
    browser.find_element(By.ID, "submit").click()
    WebDriverWait(browser, 60).until(expected_conditions.presence_of_element_located((By.ID, "total-score")))


def test_the_pages_work_under_their_policy_with_javascript_and_break_none_of_it(server, tmp_path):
    from selenium.webdriver.common.by import By

    shader = tmp_path / "ex2.vert"
    shader.write_bytes((ROOT / "examples" / "broken" / "ex2.vert").read_bytes())
    browser = chromium_with(tmp_path, "js-on", javascript=True)
    try:
        browser.get(server.url + "/")
        assert csp_violations(browser) == []
        # The stylesheet (a static file under style-src 'self') is applied: body { max-width: 60rem }.
        width = browser.execute_script("return getComputedStyle(document.body).maxWidth")
        # The page's script (a static file under script-src 'self') runs: a submit disables the button.
        browser.execute_script(
            "document.getElementById('grade-form').addEventListener('submit', e => e.preventDefault())"
        )
        browser.find_element(By.ID, "submit").click()
        disabled = browser.find_element(By.ID, "submit").get_attribute("disabled")
        waiting = browser.find_element(By.ID, "waiting").is_displayed()
        # The policy is enforced: an inline script the page did not carry is refused, and said so.
        ran = browser.execute_script(
            "const s = document.createElement('script'); s.textContent = 'window.injected = 1';"
            "document.body.appendChild(s); return window.injected === 1"
        )
        refused = csp_violations(browser)
        browser.get(server.url + "/")
        upload_ex2(browser, shader)
        total = float(browser.find_element(By.ID, "total-score").text)
        picture = browser.find_element(By.ID, "ex2-student")
        shown = browser.execute_script(
            "return [arguments[0].naturalWidth, arguments[0].clientWidth]", picture
        )
        after = csp_violations(browser)
    finally:
        browser.quit()
    assert width == "960px" and disabled == "true" and waiting
    assert not ran and len(refused) == 1 and "script-src 'self'" in refused[0]
    assert 0 < total < 10 and shown == [256, 256]
    assert after == []


def test_the_upload_page_works_with_javascript_off(server, tmp_path):
    from selenium.webdriver.common.by import By

    shader = tmp_path / "ex2.vert"
    shader.write_bytes((ROOT / "examples" / "broken" / "ex2.vert").read_bytes())
    browser = chromium_with(tmp_path, "js-off", javascript=False)
    try:
        browser.get("data:text/html,<title>off</title><script>document.title = 'on'</script>")
        assert browser.title == "off"  # JavaScript is off in this browser
        browser.get(server.url + "/")
        upload_ex2(browser, shader)
        total = float(browser.find_element(By.ID, "total-score").text)
        ex2 = float(browser.find_element(By.ID, "ex2-score").text)
        loaded = browser.find_element(By.ID, "ex2-difference").get_attribute("src")
        violations = csp_violations(browser)
    finally:
        browser.quit()
    assert 0 < total == ex2 < 10 and loaded.startswith("data:image/png;base64,")
    assert violations == []


# ---- slow clients: the head's and the body's deadlines -----------------------------------------


@pytest.fixture(scope="module")
def strict(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A service with deadlines of 2 s for a request's head and body, and /docs on."""
    running = start_server(
        tmp_path_factory.mktemp("strict"),
        workers=1,
        GRADER_BODY_TIMEOUT="2",
        GRADER_HEADER_TIMEOUT="2",
        GRADER_API_DOCS="1",
    )
    yield running
    running.stop()


def test_docs_when_on_run_their_hashed_inline_script_under_their_policy(strict, tmp_path):
    browser = chromium_with(tmp_path, "docs", javascript=True)
    try:
        browser.get(strict.url + "/docs")
        messages = [e["message"] for e in browser.get_log("browser")]
        # Offline (CI) the CDN's bundle fails to load and the inline script, allowed by its hash,
        # runs into its absence; online it builds the page.
        ran = any("SwaggerUIBundle is not defined" in m for m in messages) or browser.execute_script(
            "return typeof ui !== 'undefined'"
        )
    finally:
        browser.quit()
    assert ran and not [m for m in messages if "Content Security Policy" in m], messages


def raw_connection(server: Server) -> socket.socket:
    host, port = server.url.removeprefix("http://").split(":")
    return socket.create_connection((host, int(port)), timeout=15)


def read_until_closed(connection: socket.socket) -> bytes:
    answer = b""
    while chunk := connection.recv(65536):
        answer += chunk
    return answer


def grade_request(body_length: int) -> bytes:
    return (
        "POST /grade HTTP/1.1\r\nHost: grader\r\n"
        "Content-Type: multipart/form-data; boundary=XyZ\r\n"
        f"Content-Length: {body_length}\r\n\r\n"
    ).encode()


def multipart_shader(data: bytes) -> bytes:
    return (
        b'--XyZ\r\nContent-Disposition: form-data; name="exercise"\r\n\r\n1\r\n'
        b'--XyZ\r\nContent-Disposition: form-data; name="shader"; filename="ex1.vert"\r\n'
        b"Content-Type: application/octet-stream\r\n\r\n" + data + b"\r\n--XyZ--\r\n"
    )


def test_a_body_sent_half_and_stalled_is_answered_408_at_the_deadline(strict):
    body = multipart_shader((REFERENCES / "ex1.vert").read_bytes())
    with raw_connection(strict) as connection:
        connection.sendall(grade_request(len(body)) + body[: len(body) // 2])
        started = time.monotonic()
        answer = read_until_closed(connection)  # the server closes the connection after its answer
        waited = time.monotonic() - started
    head, _, text = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 408 "), answer
    assert b"connection: close" in head.lower() and b"x-content-type-options: nosniff" in head.lower()
    assert b"did not arrive within 2 s" in text
    assert 1.5 < waited < 6


def test_a_slow_body_within_the_deadline_is_graded(strict):
    body = multipart_shader((REFERENCES / "ex1.vert").read_bytes())
    with raw_connection(strict) as connection:
        connection.sendall(grade_request(len(body)) + body[:100])
        time.sleep(0.5)
        connection.sendall(body[100:])
        connection.settimeout(60)
        answer = b""
        while b'"score"' not in answer and (chunk := connection.recv(65536)):
            answer += chunk
    assert answer.startswith(b"HTTP/1.1 200 "), answer[:300]


def test_a_request_head_sent_half_and_stalled_is_closed_at_the_deadline(strict):
    with raw_connection(strict) as connection:
        connection.sendall(b"GET /health HTTP/1.1\r\nHost: grader\r\n")
        started = time.monotonic()
        answer = read_until_closed(connection)
        waited = time.monotonic() - started
    assert answer.startswith(b"HTTP/1.1 408 "), answer
    assert 1.5 < waited < 6
    with raw_connection(strict) as idle:  # a connection that sends nothing is closed too
        started = time.monotonic()
        assert read_until_closed(idle) == b""
        assert 1.5 < time.monotonic() - started < 6
    assert httpx.get(f"{strict.url}/health", timeout=5).status_code == 200


def test_connections_past_the_limit_are_answered_503_and_the_service_goes_on(tmp_path):
    """uvicorn's limit_concurrency (GRADER_MAX_CONNECTIONS): with two connections held open by
    clients that never finish their request, a third is answered 503 at once; once they close,
    the service answers again."""
    running = start_server(tmp_path, workers=1, GRADER_MAX_CONNECTIONS="2")
    try:
        host, port = running.url.removeprefix("http://").split(":")
        held = [socket.create_connection((host, int(port)), timeout=5) for _ in range(2)]
        for connection in held:
            connection.sendall(b"GET /health HTTP/1.1\r\nHost: x\r\n")  # the head never ends
        time.sleep(0.3)
        assert httpx.get(f"{running.url}/health", timeout=5).status_code == 503
        for connection in held:
            connection.close()
        deadline = time.monotonic() + 10
        while httpx.get(f"{running.url}/health", timeout=5).status_code != 200:
            assert time.monotonic() < deadline, "the service did not answer again"
            time.sleep(0.1)
    finally:
        running.stop()

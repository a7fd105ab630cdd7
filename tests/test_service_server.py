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


def start_server(data_dir: Path, workers: int, **env: str) -> Server:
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
            if httpx.get(f"{server.url}/health", timeout=1).status_code == 200:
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


def test_a_student_uploads_a_shader_and_reads_the_scores_in_chromium(server, tmp_path):
    chromium, driver_path = browser_paths()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions
    from selenium.webdriver.support.ui import WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
    ):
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
    assert "Likely mistake" in mistake and "posFocus" in mistake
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

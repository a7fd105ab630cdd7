"""The service heals and shares its workers fairly, with real worker processes: a worker killed
between jobs in a running `grader serve`, workers that cannot start (/health degraded, a report
at once, ok again once they can), SIGTERM that ends the service in seconds, one client's share
of the queue (429) while another is graded, and a job dropped when its client leaves."""

from __future__ import annotations

import os
import signal
import threading
import time
from contextlib import suppress
from dataclasses import replace
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from test_service_server import HANG, Server, start_server

from conftest import REFERENCES
from grader import Settings
from grader.service import ServiceSettings, create_app

pytestmark = pytest.mark.slow
SHADER = (REFERENCES / "ex1.vert").read_bytes()


def workers_of(server: Server) -> list[int]:
    """The service's worker processes, found in /proc: the children of its fork server (or,
    where there is none, the children multiprocessing spawned; not its resource tracker)."""
    children: dict[int, list[tuple[int, bytes]]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            command = (stat.parent / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(parent, []).append((int(stat.parent.name), command))
    mine = children.get(server.process.pid, [])
    servers = [pid for pid, command in mine if b"forkserver" in command]
    if servers:
        return [pid for fork_server in servers for pid, _ in children.get(fork_server, [])]
    return [pid for pid, command in mine if b"spawn_main" in command]


def grade(url: str, data: bytes = SHADER, via: httpx.Client | None = None, **options: Any) -> httpx.Response:
    post = via.post if via is not None else httpx.post
    return post(f"{url}/grade", files={"shader": ("ex1.vert", data)}, data={"exercise": "1"}, **options)


def ended_within(server: Server, seconds: float) -> float:
    started = time.monotonic()
    server.process.send_signal(signal.SIGTERM)
    try:
        server.process.wait(seconds)
    finally:
        server.stop(signal.SIGKILL)
    return time.monotonic() - started


def test_a_killed_idle_worker_is_replaced_and_sigterm_ends_the_service_with_a_job_in_flight(tmp_path):
    server = start_server(
        tmp_path, workers=2, GRADER_TIME_LIMIT="3", GRADER_KILL_GRACE="0.5", ready=(200, 503)
    )
    try:
        assert grade(server.url, timeout=60).json()["status"] == "graded"
        idle = workers_of(server)
        assert len(idle) == 2
        os.kill(idle[0], signal.SIGKILL)  # pebble's pool alone stays in error: 500 for every upload
        after = grade(server.url, timeout=60)
        health = httpx.get(f"{server.url}/health", timeout=5)
        answers: list[httpx.Response] = []
        looping = threading.Thread(
            target=lambda: answers.append(grade(server.url, HANG.encode(), timeout=60))
        )
        looping.start()
        deadline = time.monotonic() + 10
        while httpx.get(f"{server.url}/health", timeout=5).json()["grading"] == 0:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        took = ended_within(server, 10)
        looping.join(10)
    finally:
        server.stop(signal.SIGKILL)
    assert after.status_code == 200 and after.json()["status"] == "graded"
    assert health.status_code == 200 and health.json()["status"] == "ok"
    assert took < 10 and [a.status_code for a in answers] == [200]  # answered, then the service ended


def test_a_service_whose_workers_cannot_start_answers_at_once_and_is_degraded(tmp_path):
    server = start_server(tmp_path, workers=2, GRADER_WORKER_MEMORY_MB="60", ready=(200, 503))
    try:
        started = time.monotonic()
        answer = grade(server.url, timeout=30)
        answered_s = time.monotonic() - started
        health = httpx.get(f"{server.url}/health", timeout=5)
        took = ended_within(server, 10)
    finally:
        server.stop(signal.SIGKILL)
    assert answer.status_code == 200 and answered_s < 10
    report = answer.json()
    assert report["status"] == "error" and report["score"] is None  # no grade, not a 0
    assert "No grading worker could start (" in report["findings"][0]["message"]
    assert health.status_code == 503 and health.json()["status"] == "degraded"
    assert "GRADER_WORKER_MEMORY_MB=60" in health.json()["reason"] and health.json()["workers"] == 2
    assert took < 10


def wait_for(check: Any, seconds: float = 15) -> None:
    deadline = time.monotonic() + seconds
    while not check():
        assert time.monotonic() < deadline
        time.sleep(0.1)


def test_health_is_degraded_while_no_worker_can_start_and_ok_once_one_can(tmp_path):
    grading = Settings(worker_memory_mb=60)
    settings = ServiceSettings(grading=grading, data_dir=tmp_path, workers=1)
    with TestClient(create_app(settings)) as client:
        wait_for(lambda: "no grading worker can start" in client.get("/health").json().get("reason", ""))
        degraded = client.get("/health")
        refused = client.post("/grade", files={"shader": ("ex1.vert", SHADER)}, data={"exercise": "1"})
        client.app.state.service.pool.settings = replace(grading, worker_memory_mb=4096)  # fixed
        wait_for(lambda: client.get("/health").status_code == 200)
        ok = client.get("/health").json()
        graded = client.post("/grade", files={"shader": ("ex1.vert", SHADER)}, data={"exercise": "1"})
    assert degraded.status_code == 503 and degraded.json()["status"] == "degraded"
    assert refused.status_code == 200 and refused.json()["status"] == "error"
    assert ok["status"] == "ok" and "reason" not in ok
    assert graded.json()["status"] == "graded"


def client_at(address: str) -> httpx.Client:
    """A client whose connections come from `address` (any of 127.0.0.0/8 reaches the service)."""
    return httpx.Client(transport=httpx.HTTPTransport(local_address=address), timeout=60)


def test_one_client_past_its_share_gets_429_another_is_graded_and_a_job_whose_client_left_is_dropped(
    tmp_path,
):
    server = start_server(tmp_path, workers=2, GRADER_TIME_LIMIT="3", ready=(200, 503))
    frozen: list[int] = []
    try:
        assert grade(server.url, timeout=60).json()["status"] == "graded"
        frozen = workers_of(server)
        for pid in frozen:
            os.kill(pid, signal.SIGSTOP)  # both workers busy, as if with slow shaders

        def in_flight() -> int:
            return int(httpx.get(f"{server.url}/health", timeout=5).json()["grading"])

        answers: dict[str, list[httpx.Response]] = {"A": [], "B": []}

        def send(who: str, address: str, n: int) -> None:
            with client_at(address) as client:
                answers[who].append(grade(server.url, SHADER + f"// {n}\n".encode(), via=client))

        clients = [threading.Thread(target=send, args=("A", "127.0.0.2", n)) for n in range(4)]
        for thread in clients:
            thread.start()
        wait_for(lambda: in_flight() == 4)
        with client_at("127.0.0.2") as spoofing:  # X-Forwarded-For is believed only of a proxy
            fifth = grade(server.url, via=spoofing, headers={"X-Forwarded-For": "203.0.113.9"})

        def leave() -> None:
            with client_at("127.0.0.4") as leaving, suppress(httpx.ReadTimeout):
                grade(server.url, SHADER + b"// gone\n", via=leaving, timeout=2.0)

        leaving = threading.Thread(target=leave)
        leaving.start()
        wait_for(lambda: in_flight() == 5)
        leaving.join(10)  # it stops waiting and closes its connection
        wait_for(lambda: in_flight() == 4, 5)  # its job was dropped before any worker took it
        clients.append(threading.Thread(target=send, args=("B", "127.0.0.3", 9)))
        clients[-1].start()
        wait_for(lambda: in_flight() == 5)
    finally:
        for pid in frozen:
            os.kill(pid, signal.SIGCONT)
    try:
        for thread in clients:
            thread.join(60)
    finally:
        server.stop()
    assert fifth.status_code == 429 and int(fifth.headers["Retry-After"]) >= 1
    assert "you already have 4 shaders waiting or being graded" in fifth.json()["detail"]
    assert [a.status_code for a in answers["A"] + answers["B"]] == [200] * 5
    assert {a.json()["status"] for a in answers["A"] + answers["B"]} == {"graded"}

"""Load test of the grading service over loopback (not a unit test).

N concurrent clients send a mix of correct, wrong and looping shaders from scenes/corpus/ to
POST /grade, honouring 503 + Retry-After, and the script reports throughput and latency and checks
that every request got an answer. It starts its own service on a free port of 127.0.0.1 unless
--url names one that is already running (which must be on the loopback too). Bounded: at most
--requests requests and --duration seconds.

    .venv/bin/python scripts/loadtest.py --clients 8 --requests 80
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

import httpx

ROOT = Path(__file__).resolve().parent.parent
SHADERS = ROOT / "scenes" / "corpus"


@dataclass(frozen=True)
class Shader:
    kind: str  # correct, mistake, loop
    name: str
    data: bytes
    exercises: tuple[int, ...]


@dataclass
class Outcome:
    shader: Shader
    seconds: float
    http: int | None  # None: no answer
    status: str
    retries: int


def load_mix() -> list[Shader]:
    corpus = tomllib.loads((SHADERS / "corpus.toml").read_text(encoding="utf-8"))
    exercises = {e["file"]: tuple(e["exercises"]) for e in corpus["shader"]}
    mix = []
    for path in sorted(SHADERS.glob("*/*.vert")):
        relative = path.relative_to(SHADERS).as_posix()
        kind = "correct" if relative.startswith("correct/") else "mistake"
        if path.name.startswith("endless_loop_"):
            kind = "loop"
        mix.append(Shader(kind, path.name, path.read_bytes(), exercises.get(relative, ())))
    return mix


def pick(mix: list[Shader], rng: random.Random) -> Shader:
    """About half correct shaders, 40% mistakes and 10% loops, as a lab session might send."""
    roll = rng.random()
    kind = "correct" if roll < 0.5 else "mistake" if roll < 0.9 else "loop"
    return rng.choice([s for s in mix if s.kind == kind])


def loopback(url: str) -> bool:
    host = urlparse(url).hostname or ""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_service(
    workers: int | None, time_limit: float, data_dir: Path
) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {**os.environ, "GRADER_DATA_DIR": str(data_dir), "GRADER_TIME_LIMIT": str(time_limit)}
    if workers:
        env["GRADER_WORKERS"] = str(workers)
    process = subprocess.Popen(
        [sys.executable, "-m", "grader.cli", "serve", "--host", "127.0.0.1", "--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                return process, url
        except httpx.TransportError:
            time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    raise SystemExit("loadtest: the service did not start in 60 s")


def stop_service(process: subprocess.Popen[bytes]) -> None:
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(30)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(10)


def run_clients(
    url: str, clients: int, requests: int, duration: float, seed: int
) -> tuple[list[Outcome], float]:
    mix = load_mix()
    outcomes: list[Outcome] = []
    lock = threading.Lock()
    issued = 0
    started = time.monotonic()
    deadline = started + duration

    def client(index: int) -> None:
        nonlocal issued
        rng = random.Random(seed * 1000 + index)
        with httpx.Client(base_url=url, timeout=httpx.Timeout(120, connect=10)) as http:
            while time.monotonic() < deadline:
                with lock:
                    if issued >= requests:
                        return
                    issued += 1
                shader = pick(mix, rng)
                outcomes_append(http, shader)

    def outcomes_append(http: httpx.Client, shader: Shader) -> None:
        begun = time.monotonic()
        retries = 0
        code: int | None = None
        status = "no answer"
        while True:
            try:
                answer = http.post(
                    "/grade",
                    files={"shader": (shader.name, shader.data)},
                    data={"exercise": [str(n) for n in shader.exercises]},
                )
            except httpx.HTTPError as exc:
                status = f"no answer ({type(exc).__name__})"
                code = None
                break
            code = answer.status_code
            if code == 503 and retries < 20 and time.monotonic() < deadline:
                retries += 1
                time.sleep(min(float(answer.headers.get("Retry-After", "1")), 5.0))
                continue
            status = answer.json().get("status", "?") if code == 200 else answer.json().get("detail", "?")
            break
        with lock:
            outcomes.append(Outcome(shader, time.monotonic() - begun, code, status, retries))

    threads = [threading.Thread(target=client, args=(i,)) for i in range(clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return outcomes, time.monotonic() - started


def percentile(values: list[float], q: float) -> float:
    if len(values) == 1:
        return values[0]
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1]


def report(outcomes: list[Outcome], elapsed: float) -> bool:
    answered = [o for o in outcomes if o.http is not None]
    latencies = sorted(o.seconds for o in answered)
    print(f"requests: {len(outcomes)} in {elapsed:.1f} s; answered: {len(answered)}")
    print(f"throughput: {len(answered) / elapsed:.2f} answers/s")
    if latencies:
        print(
            f"latency: p50 {percentile(latencies, 50):.2f} s, p95 {percentile(latencies, 95):.2f} s, "
            f"max {latencies[-1]:.2f} s"
        )
    for kind in ("correct", "mistake", "loop"):
        mine = sorted(o.seconds for o in answered if o.shader.kind == kind)
        if mine:
            print(
                f"  {kind:8s} {len(mine):4d} requests, p50 {percentile(mine, 50):.2f} s, max {mine[-1]:.2f} s"
            )
    print("HTTP:", dict(sorted(Counter(str(o.http) for o in outcomes).items())))
    print("reports:", dict(sorted(Counter(o.status for o in outcomes).items())))
    print("503 retries:", sum(o.retries for o in outcomes))
    problems = [o for o in outcomes if o.http is None or (o.http >= 500 and o.http != 503)]
    for o in problems[:10]:
        print(f"  NO GOOD ANSWER: {o.shader.name}: {o.http} {o.status}")
    wrong = [o for o in answered if o.http == 200 and o.shader.kind == "correct" and o.status != "graded"]
    for o in wrong[:10]:
        print(f"  note: correct shader {o.shader.name} came back {o.status}")
    return not problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", help="a running service on the loopback (default: start one)")
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--requests", type=int, default=80, help="at most this many requests in all")
    parser.add_argument("--duration", type=float, default=300, help="stop sending after this many seconds")
    parser.add_argument(
        "--workers", type=int, help="workers of the service it starts (default: one per core)"
    )
    parser.add_argument("--time-limit", type=float, default=20, help="grading limit of the service it starts")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    if not 1 <= args.clients <= 64 or not 1 <= args.requests <= 5000 or not 0 < args.duration <= 1800:
        parser.error("keep it bounded: 1-64 clients, 1-5000 requests, at most 1800 s")
    process = None
    url = args.url
    with tempfile.TemporaryDirectory() as data_dir:
        if url is None:
            process, url = start_service(args.workers, args.time_limit, Path(data_dir))
        elif not loopback(url):
            parser.error("the load test only targets the loopback (127.0.0.1, localhost, ::1)")
        try:
            health = httpx.get(f"{url}/health", timeout=5).json()
            print(f"service {url}: {health['workers']} workers, queue of {health['queue_size']}")
            print(f"{args.clients} clients, at most {args.requests} requests or {args.duration:g} s")
            outcomes, elapsed = run_clients(url, args.clients, args.requests, args.duration, args.seed)
        finally:
            if process is not None:
                stop_service(process)
    return 0 if report(outcomes, elapsed) else 1


if __name__ == "__main__":
    sys.exit(main())

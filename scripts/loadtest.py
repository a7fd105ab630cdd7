"""Load test of the grading service over loopback (not a unit test).

N concurrent clients send a mix of correct, wrong and looping shaders from scenes/corpus/ to
POST /grade, with a share of hostile requests mixed in (--hostile: compile bombs, an endless loop,
250 KB of comments, binary junk, an empty file, absurd form fields), honouring 503 and 429 with
Retry-After. Each client sends from its own loopback address (127.0.0.2, 127.0.0.3, ...), so the
service's per-client share applies to each as to the students of a class; --greedy N adds one
more client that keeps N requests going at once. The script reports the normal requests'
throughput and latency apart from the hostile ones', the count of every HTTP status, and checks
that every request got an answer and none a 5xx (exit status 1 otherwise).

It starts its own service on a free port of 127.0.0.1 unless --url names one that is already
running (which must be on the loopback too). Bounded: at most --requests requests (the greedy
client's not counted) and --duration seconds.

    .venv/bin/python scripts/loadtest.py --clients 8 --requests 120 --hostile 0.2
    .venv/bin/python scripts/loadtest.py --clients 8 --requests 120 --greedy 12
"""

from __future__ import annotations

import argparse
import ipaddress
import math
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
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlparse

import httpx

ROOT = Path(__file__).resolve().parent.parent
SHADERS = ROOT / "scenes" / "corpus"
MAX_RETRIES = 20
"""Tries after a 503 or 429 before a request gives up (its last answer is then the 503 or 429)."""
RETRY_STATUSES = (429, 503)


@dataclass(frozen=True)
class Shader:
    """One request's content: the shader file and the form fields sent with it."""

    kind: str  # correct, mistake, loop, hostile
    name: str
    data: bytes
    exercises: tuple[str, ...]
    widget: str | None = None
    seed: str | None = None

    def form(self) -> dict[str, str | list[str]]:
        fields: dict[str, str | list[str]] = {"exercise": list(self.exercises)}
        if self.widget is not None:
            fields["widget"] = self.widget
        if self.seed is not None:
            fields["seed"] = self.seed
        return fields


@dataclass
class Outcome:
    shader: Shader
    client: str  # "normal" or "greedy"
    seconds: float
    http: int | None  # the last answer's status; None: no answer
    status: str  # the report's status, or the error's detail
    answers: list[int] = field(default_factory=list)  # every answer's status, retries included


def load_mix() -> list[Shader]:
    corpus = tomllib.loads((SHADERS / "corpus.toml").read_text(encoding="utf-8"))
    exercises = {e["file"]: tuple(str(n) for n in e["exercises"]) for e in corpus["shader"]}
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


# ---- hostile requests ------------------------------------------------------------------------

_HEAD = (
    "#version 330 core\nin vec3 vertex;\nin vec3 normal;\nuniform mat4 proj, view, TG;\nout vec3 fcolor;\n"
)


def _main(colour: str) -> str:
    position = "gl_Position = proj * view * TG * vec4(vertex, 1.0);"
    return f"void main() {{\n    fcolor = vec3({colour});\n    {position}\n}}\n"


def doubling_functions(levels: int = 20) -> str:
    """g_k(x) = g_{k-1}(x) + g_{k-1}(x / 2): inlined, 2^levels copies of g_0 from under 1.5 KB."""
    lines = ["float g0(float x) { return cos(x); }"]
    lines += [f"float g{k}(float x) {{ return g{k - 1}(x) + g{k - 1}(0.5 * x); }}" for k in range(1, levels)]
    return _HEAD + "\n".join(lines) + "\n" + _main(f"g{levels - 1}(normal.y)")


def doubling_defines(levels: int = 20) -> str:
    """#define D_k (D_{k-1} * D_{k-1}): 2^levels copies of normal.z once the macros are expanded."""
    lines = ["#define D0 normal.z"] + [f"#define D{k} (D{k - 1} * D{k - 1})" for k in range(1, levels + 1)]
    return _HEAD + "\n".join(lines) + "\n" + _main(f"D{levels}")


def huge_array(values: int = 20_000) -> str:
    """A const array of 20,000 listed values (the compiler's time grows with their square)."""
    listed = ", ".join(f"{(k * 7) % 101 / 100:.2f}" for k in range(values))
    table = f"const float W[{values}] = float[{values}]({listed});\n"
    return _HEAD + table + _main(f"W[int(abs(normal.x) * {values - 1}.0)]")


def deep_expression(terms: int = 20_000) -> str:
    """One sum of 20,000 terms: the compiler's recursion would overflow its stack."""
    return _HEAD + _main(" + ".join(["normal.x"] * terms))


def endless_loop() -> str:
    """A loop whose condition stays true: s grows to +inf, which is still >= 0."""
    body = (
        "void main() {\n    float s = 1.0;\n    while (s >= 0.0) {\n        s = s * 1.5 + abs(normal.x);\n"
        "    }\n    fcolor = vec3(s);\n    gl_Position = proj * view * TG * vec4(vertex, 1.0);\n}\n"
    )
    return _HEAD + body


def commented(shader: bytes, size: int = 250 * 1024) -> bytes:
    """A real shader after `size` bytes of comment lines, in all just under `size`."""
    line = b"// " + b"lorem ipsum dolor sit amet " * 3 + b"\n"
    filler = line * ((size - len(shader)) // len(line))
    version, _, rest = shader.partition(b"\n")  # #version must stay the first line
    return version + b"\n" + filler + rest


def hostile_inputs(mix: list[Shader]) -> list[Shader]:
    """What a hostile (or very unlucky) student might send, each one request."""
    good = next(s for s in mix if s.kind == "correct" and s.exercises)
    junk = random.Random(20261215).randbytes(4096)
    nested = "{" + '"a": {' * 4999 + "}" * 5000  # JSON objects nested 5,000 deep
    return [
        Shader("hostile", "bomb_functions.vert", doubling_functions().encode(), ("1",)),
        Shader("hostile", "bomb_defines.vert", doubling_defines().encode(), ("1",)),
        Shader("hostile", "bomb_array.vert", huge_array().encode(), ("1",)),
        Shader("hostile", "bomb_deep_sum.vert", deep_expression().encode(), ("1",)),
        Shader("hostile", "endless_while.vert", endless_loop().encode(), ("1",)),
        Shader("hostile", "comments_250k.vert", commented(good.data), good.exercises),
        Shader("hostile", "binary_junk.vert", junk, ("1",)),
        Shader("hostile", "empty.vert", b"", ("1",)),
        Shader("hostile", "widget_nested_5000", good.data, good.exercises, widget=nested),
        Shader("hostile", "exercise_superscript_2", good.data, ("²",)),
        Shader("hostile", "seed_400_digits", good.data, good.exercises, seed="7" * 400),
    ]


# ---- the service -----------------------------------------------------------------------------


def loopback(url: str) -> bool:
    host = urlparse(url).hostname or ""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def ipv4_target(url: str) -> bool:
    """Whether the service is reached over IPv4, so that 127.0.0.x source addresses can reach it."""
    host = urlparse(url).hostname or ""
    try:
        return ipaddress.ip_address(host).version == 4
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


# ---- the clients -----------------------------------------------------------------------------


@dataclass
class Plan:
    url: str
    clients: int
    requests: int
    duration: float
    seed: int
    hostile: float
    greedy: int
    own_addresses: bool


def retry_after(answer: httpx.Response) -> float | None:
    """The seconds its Retry-After asks to wait (at most 5), or None without one in seconds."""
    try:
        return min(max(float(answer.headers["Retry-After"]), 0.0), 5.0)
    except (KeyError, ValueError):
        return None


def address_of(index: int, plan: Plan) -> str | None:
    """Client `index`'s source address: 127.0.0.2 for the first, and so on (None: the default)."""
    return f"127.0.0.{index + 2}" if plan.own_addresses else None


def run_clients(plan: Plan) -> tuple[list[Outcome], float, float]:
    """Runs the clients; their outcomes, the seconds until the last normal client was done, and
    the seconds until the greedy one was too."""
    mix = load_mix()
    hostile = hostile_inputs(mix)
    outcomes: list[Outcome] = []
    lock = threading.Lock()
    issued = 0
    sent_hostile = 0
    normal_done = threading.Event()
    started = time.monotonic()
    deadline = started + plan.duration

    def next_request(rng: random.Random) -> Shader | None:
        """The next request of a normal client: every 1/share-th one is hostile, in turns."""
        nonlocal issued, sent_hostile
        with lock:
            if issued >= plan.requests:
                return None
            k = issued
            issued += 1
            if math.floor((k + 1) * plan.hostile) > math.floor(k * plan.hostile):
                sent_hostile += 1
                return hostile[(sent_hostile - 1) % len(hostile)]
        return pick(mix, rng)

    def connect(address: str | None) -> httpx.Client:
        transport = httpx.HTTPTransport(local_address=address) if address else None
        return httpx.Client(base_url=plan.url, timeout=httpx.Timeout(120, connect=10), transport=transport)

    def normal(index: int) -> None:
        rng = random.Random(plan.seed * 1000 + index)
        with connect(address_of(index, plan)) as http:
            while time.monotonic() < deadline:
                shader = next_request(rng)
                if shader is None:
                    return
                record(send(http, shader, "normal"))

    def greedy(index: int) -> None:
        rng = random.Random(plan.seed * 1000 + 500 + index)
        with connect(address_of(plan.clients, plan)) as http:
            while not normal_done.is_set() and time.monotonic() < deadline:
                record(send(http, pick(mix, rng), "greedy"))

    def record(outcome: Outcome) -> None:
        with lock:
            outcomes.append(outcome)

    def send(http: httpx.Client, shader: Shader, who: str) -> Outcome:
        begun = time.monotonic()
        answers: list[int] = []
        while True:
            try:
                answer = http.post("/grade", files={"shader": (shader.name, shader.data)}, data=shader.form())
            except httpx.HTTPError as exc:
                return Outcome(shader, who, time.monotonic() - begun, None, type(exc).__name__, answers)
            code = answer.status_code
            answers.append(code)
            wait = retry_after(answer)
            if code in RETRY_STATUSES and wait is not None and len(answers) <= MAX_RETRIES:
                if time.monotonic() < deadline:
                    time.sleep(wait)
                    continue
            try:
                body = answer.json()
                status = str(body.get("status", "?") if code == 200 else body.get("detail", "?"))
            except ValueError:
                status = answer.text[:80]
            return Outcome(shader, who, time.monotonic() - begun, code, status, answers)

    normals = [threading.Thread(target=normal, args=(i,)) for i in range(plan.clients)]
    greedies = [threading.Thread(target=greedy, args=(i,)) for i in range(plan.greedy)]
    for thread in normals + greedies:
        thread.start()
    for thread in normals:
        thread.join()
    normal_elapsed = time.monotonic() - started
    normal_done.set()
    for thread in greedies:
        thread.join()
    return outcomes, normal_elapsed, time.monotonic() - started


# ---- the report ------------------------------------------------------------------------------


def percentile(values: list[float], q: float) -> float:
    if len(values) == 1:
        return values[0]
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1]


def latency(outcomes: list[Outcome]) -> str:
    times = sorted(o.seconds for o in outcomes if o.http is not None)
    if not times:
        return "no answers"
    p50, p95 = percentile(times, 50), percentile(times, 95)
    return f"p50 {p50:.2f} s, p95 {p95:.2f} s, max {times[-1]:.2f} s"


def counts(values: list[str] | list[int] | list[int | None]) -> dict[str, int]:
    return dict(sorted(Counter(str(v) for v in values).items()))


def errors_of(outcome: Outcome) -> list[int]:
    """A request's server errors: every 5xx answer, except a 503 with Retry-After that the client
    waited out and sent again (the service's "busy, come back in N s", meant to be honoured; a
    request whose last answer is a 503 counts)."""
    last = len(outcome.answers) - 1
    return [a for i, a in enumerate(outcome.answers) if a >= 500 and not (a == 503 and i < last)]


def report(outcomes: list[Outcome], normal_elapsed: float, elapsed: float, plan: Plan) -> bool:
    mine = [o for o in outcomes if o.client == "normal"]
    normal = [o for o in mine if o.shader.kind != "hostile"]
    hostile = [o for o in mine if o.shader.kind == "hostile"]
    greedy = [o for o in outcomes if o.client == "greedy"]
    answered = [o for o in outcomes if o.http is not None]
    print(
        f"requests: {len(mine)} ({len(normal)} normal, {len(hostile)} hostile) in {normal_elapsed:.1f} s; "
        f"answered: {sum(o.http is not None for o in mine)}"
    )
    normal_answered = sum(o.http is not None for o in normal)
    print(f"normal:  {normal_answered / normal_elapsed:.2f} answers/s, latency {latency(normal)}")
    for kind in ("correct", "mistake", "loop"):
        these = [o for o in normal if o.shader.kind == kind]
        if these:
            print(f"  {kind:8s} {len(these):4d} requests, {latency(these)}")
    if hostile:
        print(f"hostile: {len(hostile) / normal_elapsed:.2f} answers/s, latency {latency(hostile)}")
        for name in sorted({o.shader.name for o in hostile}):
            these = [o for o in hostile if o.shader.name == name]
            answers = ", ".join(
                f"{n} x {what}" for what, n in counts([f"{o.http} {o.status}" for o in these]).items()
            )
            print(f"  {name:24s} {answers[:150]}, max {max(o.seconds for o in these):.2f} s")
    if greedy:
        refused = sum(a == 429 for o in greedy for a in o.answers)
        graded = sum(o.http == 200 for o in greedy)
        print(
            f"greedy ({address_of(plan.clients, plan) or 'the default address'}, {plan.greedy} at once): "
            f"{len(greedy)} requests in {elapsed:.1f} s, {graded} graded ({graded / elapsed:.2f}/s), "
            f"{refused} answers 429, latency {latency(greedy)}"
        )
    every = [a for o in outcomes for a in o.answers]
    print("HTTP, every answer (retries included):", counts(every))
    print("HTTP, last answer of each request:", counts([o.http for o in outcomes]))
    print("reports:", counts([o.status for o in answered if o.http == 200]))
    print(
        f"retries: {sum(o.answers[:-1].count(503) for o in outcomes)} after 503, "
        f"{sum(o.answers[:-1].count(429) for o in mine)} after 429 to the normal clients, "
        f"{sum(o.answers[:-1].count(429) for o in greedy)} to the greedy one"
    )
    server_errors = sum(len(errors_of(o)) for o in outcomes)
    print(f"5xx: {server_errors}")
    problems = [o for o in outcomes if o.http is None or errors_of(o)]
    for o in problems[:10]:
        print(f"  NO GOOD ANSWER: {o.client} {o.shader.name}: {o.answers} {o.http} {o.status[:200]}")
    wrong = [o for o in normal if o.http == 200 and o.shader.kind == "correct" and o.status != "graded"]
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
        "--hostile", type=float, default=0.0, metavar="SHARE", help="share of hostile requests (0.2: 1 in 5)"
    )
    parser.add_argument(
        "--greedy", type=int, default=0, metavar="N", help="add a client that keeps N requests going at once"
    )
    parser.add_argument(
        "--workers", type=int, help="workers of the service it starts (default: one per core)"
    )
    parser.add_argument("--time-limit", type=float, default=20, help="grading limit of the service it starts")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    if not 1 <= args.clients <= 64 or not 1 <= args.requests <= 5000 or not 0 < args.duration <= 1800:
        parser.error("keep it bounded: 1-64 clients, 1-5000 requests, at most 1800 s")
    if not 0 <= args.hostile <= 1 or not 0 <= args.greedy <= 64:
        parser.error("--hostile is a share from 0 to 1, --greedy at most 64")
    process = None
    url = args.url
    with tempfile.TemporaryDirectory() as data_dir:
        if url is None:
            process, url = start_service(args.workers, args.time_limit, Path(data_dir))
        elif not loopback(url):
            parser.error("the load test only targets the loopback (127.0.0.1, localhost, ::1)")
        plan = Plan(
            url,
            args.clients,
            args.requests,
            args.duration,
            args.seed,
            args.hostile,
            args.greedy,
            ipv4_target(url),
        )
        try:
            health = httpx.get(f"{url}/health", timeout=5).json()
            print(
                f"service {url}: {health['workers']} workers, queue of {health['queue_size']}, "
                f"{health.get('client_queue_size', '?')} per client"
            )
            sources = "from 127.0.0.2 on" if plan.own_addresses else "all from one address (not IPv4)"
            print(
                f"{args.clients} clients ({sources}), at most {args.requests} requests or "
                f"{args.duration:g} s, hostile share {args.hostile:g}"
                + (f", a greedy client with {args.greedy} at once" if args.greedy else "")
            )
            outcomes, normal_elapsed, elapsed = run_clients(plan)
        finally:
            if process is not None:
                stop_service(process)
    return 0 if report(outcomes, normal_elapsed, elapsed, plan) else 1


if __name__ == "__main__":
    sys.exit(main())

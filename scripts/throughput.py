"""Grading throughput of one core: one Grader in one process grades the corpus of student-like
shaders (scenes/corpus/corpus.toml) as new submissions, and prints seconds per submission and
submissions per core-second.

    .venv/bin/python scripts/throughput.py            # 3 rounds over the corpus
    .venv/bin/python scripts/throughput.py --rounds 5 --json

Every submission is made unique (a comment with a counter), so that neither the grader's reuse of
a byte-identical submission's report nor Mesa's shader cache (keyed by the exact source text)
hides the driver's compile, which a new student's shader always pays. The reference side is
warmed first, as in a long-running worker. CPU time counts every thread of the process
(llvmpipe rasterizes on its own threads), so submissions per CPU-second is what one core gives.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


KINDS = ("correct", "mistake", "no compile", "slow loop", "all six")


def kind(entry: dict[str, object]) -> str:
    """The corpus entry's kind: they cost very different times (a loop runs to the driver's cap)."""
    mistake = entry.get("mistake")
    if entry["expect"] == "full":
        return "correct"
    return {"compile_error": "no compile", "endless_loop": "slow loop"}.get(str(mistake), "mistake")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="passes over the corpus (default 3)")
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = parser.parse_args()
    # A fresh shader cache: a warm one from earlier runs would hide nothing (the sources are new),
    # but it keeps this script from writing into the project's.
    os.environ["MESA_SHADER_CACHE_DIR"] = tempfile.mkdtemp(prefix="grader-throughput-")

    from grader import Grader, Settings, decode_source, parse_widget

    corpus = tomllib.loads((ROOT / "scenes" / "corpus" / "corpus.toml").read_text(encoding="utf-8"))["shader"]
    final_widget = json.loads((ROOT / "examples" / "final" / "widget.json").read_text(encoding="utf-8"))
    final = (ROOT / "reference_shaders" / "ex6.vert").read_text(encoding="utf-8")
    counter = 0

    def unique(text: str) -> str:
        nonlocal counter
        counter += 1
        return f"{text}\n// submission {counter}\n"

    with Grader(Settings()) as grader:
        started = time.perf_counter()
        for number, exercise in grader.exercises.items():  # the reference side, once per process
            grader.grade(
                decode_source(exercise.reference_source.encode()), [number], parse_widget(final_widget)
            )
        warm_up = time.perf_counter() - started
        rows: dict[str, list[tuple[float, float, int]]] = {k: [] for k in KINDS}
        for _ in range(args.rounds):
            for entry in corpus:
                text = (ROOT / "scenes" / "corpus" / entry["file"]).read_text(encoding="utf-8")
                widget = parse_widget(entry.get("widget") or None)
                wall, cpu = time.perf_counter(), time.process_time()
                grader.grade(decode_source(unique(text).encode(), entry["file"]), entry["exercises"], widget)
                rows[kind(entry)].append(
                    (time.perf_counter() - wall, time.process_time() - cpu, len(entry["exercises"]))
                )
            wall, cpu = time.perf_counter(), time.process_time()
            grader.grade(
                decode_source(unique(final).encode(), "final.vert"), None, parse_widget(final_widget)
            )
            rows["all six"].append((time.perf_counter() - wall, time.process_time() - cpu, 6))
        renderer = grader.gl.info["GL_RENDERER"]
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    results = {
        "renderer": renderer,
        "cpus": os.cpu_count(),
        "warm_up_s": round(warm_up, 3),
        "peak_rss_mib": round(peak_mib),
        "kinds": {},
    }
    every = [s for kind_ in KINDS[:-1] for s in rows[kind_]]
    for name, samples in [*rows.items(), ("corpus", every)]:
        walls = sorted(s[0] for s in samples)
        cpus = [s[1] for s in samples]
        results["kinds"][name] = {
            "submissions": len(samples),
            "exercises_per_submission": round(statistics.mean(s[2] for s in samples), 2),
            "wall_mean_s": round(statistics.mean(walls), 4),
            "wall_median_s": round(statistics.median(walls), 4),
            "wall_p95_s": round(walls[min(len(walls) - 1, int(0.95 * len(walls)))], 4),
            "cpu_mean_s": round(statistics.mean(cpus), 4),
            "per_core_per_s": round(1.0 / statistics.mean(cpus), 2),
            "per_core_per_min": round(60.0 / statistics.mean(cpus)),
        }
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(
        f"{renderer}, {results['cpus']} CPUs; reference side warmed in {warm_up:.2f} s; "
        f"peak memory {peak_mib:.0f} MiB"
    )
    print(
        f"{'kind':<10} {'n':>4} {'ex/sub':>6} {'wall mean':>10} {'median':>8} {'p95':>8} "
        f"{'cpu mean':>9} {'per core':>12}"
    )
    for name, r in results["kinds"].items():
        print(
            f"{name:<10} {r['submissions']:>4} {r['exercises_per_submission']:>6} {r['wall_mean_s']:>9.3f}s "
            f"{r['wall_median_s']:>7.3f}s {r['wall_p95_s']:>7.3f}s {r['cpu_mean_s']:>8.3f}s "
            f"{r['per_core_per_s']:>6.1f} /s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

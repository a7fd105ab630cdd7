"""Compares the cold-start commands of `grader bench` between checkouts in one run, so that a
change to the cold path is measured as a ratio on the same machine at the same time:

    mkdir /tmp/before && git archive <commit> | tar -x -C /tmp/before
    .venv/bin/python scripts/cold_compare.py /tmp/before . --rounds 3

Each round runs every command of every checkout once, in turns, each in a fresh process whose
working folder and PYTHONPATH are the checkout; each keeps its fastest round (noise on a shared
machine only adds time). The shaders are new copies (a unique comment), made once, so that later
rounds meet Mesa's shader cache as the bench's do; every class is a new one. The naive grader and
the service's measures (`first_request`, its workers' memory) are this checkout's code, run
against each checkout's `grader serve`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from grader.selfcheck.coldstart import NAIVE_GRADER, _fresh_copy, first_request  # noqa: E402
from grader.settings import DEFAULT_REFERENCE_SHADERS as REFERENCES  # noqa: E402


def _seconds(tree: Path, command: list[str]) -> float:
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    started = time.perf_counter()
    subprocess.run(command, cwd=tree, env=environment, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started


def _service(tree: Path, root: Path) -> tuple[float, float, float]:
    # The server first_request starts is the checkout's: `-m` imports from the working folder.
    here, os.environ["PYTHONPATH"] = Path.cwd(), str(tree)
    os.chdir(tree)
    try:
        return first_request(root, REFERENCES / "ex2.vert")
    finally:
        os.chdir(here)
        del os.environ["PYTHONPATH"]


def compare(trees: list[Path], rounds: int, class_size: int = 60) -> dict[str, float]:
    best: dict[str, float] = {}

    def keep(key: str, value: float) -> None:
        best[key] = min(best.get(key, float("inf")), value)

    grader = [sys.executable, "-m", "grader.cli"]
    with tempfile.TemporaryDirectory(prefix="cold-compare-") as temp:
        root = Path(temp)
        _fresh_copy(REFERENCES / "ex2.vert", root, "student.vert")
        for n in range(1, 7):
            _fresh_copy(REFERENCES / f"ex{n}.vert", root / "repo", f"ex{n}.vert")
        naive = [sys.executable, "-c", NAIVE_GRADER, str(root / "student.vert"), str(REFERENCES / "ex2.vert")]
        for r in range(rounds):
            keep("naive_s", _seconds(ROOT, naive))
            for i, tree in enumerate(trees):
                keep(
                    f"{i}:one_exercise_s",
                    _seconds(tree, [*grader, "grade", str(root / "student.vert"), "-e", "2"]),
                )
                keep(f"{i}:all_six_s", _seconds(tree, [*grader, "grade", str(root / "repo")]))
                students = root / f"class{r}_{i}"
                for s in range(class_size):
                    n = s % 6 + 1
                    _fresh_copy(REFERENCES / f"ex{n}.vert", students / f"student{s:02d}", f"ex{n}.vert")
                batch = [*grader, "batch", str(students), "--out", str(root / "class.csv")]
                keep(f"{i}:class_s", _seconds(tree, batch))
                first, launch, memory = _service(tree, root)
                keep(f"{i}:first_request_s", first)
                keep(f"{i}:service_start_s", launch)
                keep(f"{i}:worker_mb", memory / 1024)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trees", nargs="+", type=Path, help="checkouts to compare (0, 1, ... in the output)")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    measured = compare([t.resolve() for t in args.trees], args.rounds)
    print(json.dumps({k: round(v, 3) for k, v in sorted(measured.items())}))


if __name__ == "__main__":
    main()

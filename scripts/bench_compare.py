"""Compares the speed targets of `grader bench` between two checkouts in one run, so that a
refactor's cost is measured as a ratio on the same machine at the same time:

    git worktree add /tmp/before <commit>
    .venv/bin/python scripts/bench_compare.py /tmp/before . --rounds 3

Each round measures every checkout once, in turns, each in a fresh process with its own
PYTHONPATH; each target keeps its fastest round (noise on a shared machine only adds time).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

MEASURE = """
import json, sys
try:
    from grader.selfcheck.bench import load_cases, targets
except ImportError:  # a checkout from before the modules were laid out by stage
    from grader._bench import load_cases, targets
import grader
assert grader.__file__.startswith(sys.argv[1]), grader.__file__
measured, _ = targets(load_cases(), passes=int(sys.argv[2]))
print(json.dumps(measured))
"""


def measure(tree: Path, passes: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [sys.executable, "-c", MEASURE, str(tree), str(passes)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs=2, type=Path, help="the checkout before, and the one after")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--passes", type=int, default=3, help="passes over the corpus per measurement")
    args = parser.parse_args()
    trees = [t.resolve() for t in args.trees]
    best: list[dict[str, float]] = [{}, {}]
    for _ in range(args.rounds):
        for i, tree in enumerate(trees):
            for key, value in measure(tree, args.passes).items():
                best[i][key] = min(value, best[i].get(key, float("inf")))
    print("| target | before (ms) | after (ms) | after / before |")
    print("|---|---|---|---|")
    for key in best[0]:
        before, after = best[0][key] * 1000, best[1][key] * 1000
        print(f"| {key} | {before:.1f} | {after:.1f} | {after / before:.2f} |")


if __name__ == "__main__":
    main()

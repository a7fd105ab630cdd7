"""Prints the verdicts of the reference shaders and of the corpus in scenes/corpus/ as JSON:
per shader and exercise, the score, the checks that failed and the mistake named. Two runs on
two drivers can then be compared line by line:

    .venv/bin/python scripts/verdicts.py > here.json
    .venv/bin/python scripts/verdicts.py --compare docs/verdicts-llvmpipe.json   # exit 1 if one differs
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path
from typing import Any

from grader import Grader, Settings, decode_source, parse_widget
from grader.selfcheck.mutants import CORRECT_WIDGET

ROOT = Path(__file__).resolve().parent.parent


def verdicts() -> dict[str, Any]:
    corpus = tomllib.loads((ROOT / "scenes" / "corpus" / "corpus.toml").read_text())["shader"]
    cases = [
        (f"reference_shaders/ex{n}.vert", ROOT / "reference_shaders" / f"ex{n}.vert", [n], CORRECT_WIDGET)
        for n in range(1, 7)
    ]
    cases += [
        (
            f"scenes/corpus/{e['file']}",
            ROOT / "scenes" / "corpus" / e["file"],
            e["exercises"],
            e.get("widget"),
        )
        for e in corpus
    ]
    out: dict[str, Any] = {}
    with Grader(Settings(time_limit_s=10.0)) as grader:
        out["driver"] = grader.gl.info
        for name, path, exercises, widget in cases:
            report = grader.grade(
                decode_source(path.read_bytes(), path.name), exercises, parse_widget(widget)
            )
            for exercise in report.exercises:
                out[f"{name} ex{exercise.exercise}"] = {
                    "status": report.status,
                    "score": exercise.score,
                    "failed": sorted(c.name for c in exercise.checks if not c.passed),
                    "mistake": exercise.mistake.id if exercise.mistake else None,
                }
    return out


def _same(a: dict[str, Any] | None, b: dict[str, Any] | None) -> bool:
    """The same verdict: status, failed checks and mistake alike, scores within 0.1 (partial
    credit may move a little from one driver's rounding to another's)."""
    if a is None or b is None:
        return a is b
    same_facts = all(a[k] == b[k] for k in ("status", "failed", "mistake"))
    return same_facts and abs(a["score"] - b["score"]) <= 0.1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", type=Path, help="a JSON file from another driver to compare with")
    args = parser.parse_args()
    mine = verdicts()
    if args.compare is None:
        print(json.dumps(mine, indent=1, sort_keys=True))
        return 0
    theirs = json.loads(args.compare.read_text())
    print(f"here: {mine['driver']}\nthere: {theirs['driver']}")
    differ = [
        k for k in sorted(set(mine) | set(theirs)) if k != "driver" and not _same(mine.get(k), theirs.get(k))
    ]
    for key in differ:
        print(f"DIFFERS {key}: here {mine.get(key)}, there {theirs.get(key)}")
    print(f"{len(mine) - 1} verdicts, {len(differ)} differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

"""Reports of the whole corpus, the reference shaders and the examples are byte-identical to
those saved in tests/golden/reports.json.gz before the grading core was laid out by stage
(timing fields, the driver's name and the measured milliseconds of a loop's message aside).

A change meant to move grades re-saves them: `pytest tests/test_saved_reports.py --update-reports`.
"""

from __future__ import annotations

import difflib
import gzip
import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from conftest import FULL_WIDGET, REFERENCES, ROOT, SHADERS
from grader import (
    HandIn,
    LocalRunner,
    discover_class,
    grade_class,
    grade_submission,
    load_widget_file,
    parse_widget,
    results_json,
)

SAVED = Path(__file__).parent / "golden" / "reports.json.gz"
EXAMPLES = ("examples/broken/ex2.vert", "examples/lambert/ex1.vert", "examples/final")
_MEASURED = [
    (re.compile(r"took \d+\.\d+ s"), "took T s"),
    (re.compile(r"takes \d+\.\d+ ms"), "takes T ms"),
    (re.compile(r"at least \d+ ms, \d+x"), "at least T ms, Nx"),
]


def _clean(data: dict[str, Any]) -> Any:
    for part in (data, *data.get("shaders", [])):
        part.pop("timing", None)
        part.pop("driver", None)
    text = json.dumps(data, sort_keys=True)
    for pattern, placeholder in _MEASURED:
        text = pattern.sub(placeholder, text)
    return json.loads(text)


def _reports(grader: Any) -> dict[str, Any]:
    runner = LocalRunner(grader)
    out: dict[str, Any] = {}

    def grade(key: str, handed_in: HandIn, **kw: Any) -> None:
        out[key] = _clean(grade_submission(handed_in, runner, **kw).to_dict())

    for entry in tomllib.loads((SHADERS / "corpus.toml").read_text(encoding="utf-8"))["shader"]:
        path = SHADERS / entry["file"]
        widget = parse_widget(entry.get("widget") or None)
        shader = HandIn.shader(path.read_bytes(), path.name)
        grade(
            f"corpus:{entry['file']}:{entry['exercises']}",
            shader,
            exercises=entry["exercises"],
            widget=widget,
        )
    for path in sorted(SHADERS.rglob("*.vert")):
        name = path.relative_to(SHADERS).as_posix()
        grade(f"all:{name}", HandIn.shader(path.read_bytes(), path.name), widget=parse_widget(FULL_WIDGET))
    for n in range(1, 7):
        shader = HandIn.shader((REFERENCES / f"ex{n}.vert").read_bytes(), f"ex{n}.vert")
        grade(f"reference:ex{n}", shader, widget=parse_widget(FULL_WIDGET))
    for example in EXAMPLES:
        grade(f"example:{example}", HandIn.from_path(ROOT / example, grader.settings.max_source_bytes))
    widget = load_widget_file(ROOT / "examples" / "final" / "widget.json")
    shader = ROOT / "examples" / "final" / "shader.vert"
    grade(
        "example:examples/final/shader.vert", HandIn.shader(shader.read_bytes(), shader.name), widget=widget
    )
    return out


def _class(grader: Any) -> Any:
    rows = grade_class(discover_class(ROOT / "examples", grader.settings), LocalRunner(grader))
    return json.loads(results_json(rows))


def _diff(saved: Any, now: Any) -> str:
    lines = difflib.unified_diff(
        json.dumps(saved, indent=1).splitlines(), json.dumps(now, indent=1).splitlines(), lineterm=""
    )
    return "\n".join(list(lines)[:60])


@pytest.mark.slow
def test_reports_are_the_saved_ones(grader, request):
    now = {"reports": _reports(grader), "batch_examples": _class(grader)}
    if request.config.getoption("--update-reports"):
        SAVED.write_bytes(gzip.compress(json.dumps(now, sort_keys=True).encode(), mtime=0))
    saved = json.loads(gzip.decompress(SAVED.read_bytes()))
    saved["reports"] = {k: _clean(v) for k, v in saved["reports"].items()}
    assert sorted(now["reports"]) == sorted(saved["reports"])
    differ = [k for k in saved["reports"] if now["reports"][k] != saved["reports"][k]]
    assert not differ, f"{len(differ)} reports changed, e.g. {differ[0]}:\n" + _diff(
        saved["reports"][differ[0]], now["reports"][differ[0]]
    )
    assert now["batch_examples"] == saved["batch_examples"]

"""Renders what the README shows: the six reference images and a sample report.

    .venv/bin/python scripts/render_docs.py

Writes docs/images/ex1.png ... ex6.png (each reference shader on its exercise's default view)
and docs/sample_report.txt (the text report of examples/broken/ex2.vert).
"""

from __future__ import annotations

import json
from pathlib import Path

from grader import Grader, decode_source, parse_widget, to_text
from grader.report.images import to_png

ROOT = Path(__file__).resolve().parent.parent
WIDGET = json.loads((ROOT / "examples" / "final" / "widget.json").read_text())


def main() -> None:
    images = ROOT / "docs" / "images"
    images.mkdir(parents=True, exist_ok=True)
    with Grader() as grader:
        for n in range(1, 7):
            source = decode_source((ROOT / "reference_shaders" / f"ex{n}.vert").read_bytes(), f"ex{n}.vert")
            report = grader.grade(source, [n], parse_widget(WIDGET), images=True)
            (images / f"ex{n}.png").write_bytes(to_png(report.images[f"ex{n}_reference"]))
        broken = ROOT / "examples" / "broken" / "ex2.vert"
        report = grader.grade(decode_source(broken.read_bytes(), broken.name), [2], images=True)
        (ROOT / "docs" / "sample_report.txt").write_text(to_text(report, name=broken.name) + "\n")
        for kind in ("student", "difference"):
            (images / f"broken_ex2_{kind}.png").write_bytes(to_png(report.images[f"ex2_{kind}"]))


if __name__ == "__main__":
    main()

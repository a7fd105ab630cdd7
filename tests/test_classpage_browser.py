"""The teacher's view of a real class in a real headless Chromium, with JavaScript off. A class of
36 students of our own making (correct shaders, named mistakes, shaders that do not compile, a
loop, no shader, an empty file, copies, hostile folder names) is graded once by `grader batch
--report` with the real grader; its page and a student's page are opened from disk, and the
service's GET /batch/{id} shows the same class to a browser that sends the token."""

from __future__ import annotations

import base64
import csv
import io
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from PIL import Image
from test_service_server import browser_paths, chromium_flags, csp_violations, free_port

from conftest import REFERENCES, ROOT, SHADERS, FakePool, class_zip
from grader import Settings
from grader.batch import discover_class, prepare_work
from grader.grading.job import GradeJob
from grader.report.records import (
    CheckResult,
    CompileResult,
    ExerciseResult,
    Finding,
    MistakeMatch,
    Report,
    format_points,
)
from grader.service import ServiceSettings, create_app
from grader.submit import exercise_table

TOKEN = "teacher-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
HOSTILE = "<img src=x onerror=alert(1)>"
REF = (REFERENCES / "ex6.vert").read_text(encoding="utf-8")
WIDGET = json.loads((ROOT / "examples" / "final" / "widget.json").read_text(encoding="utf-8"))
SKELETON = "shaders/basicLlumShader.vert"
LOOP = REF.replace(
    "fcolor = Ambient()",
    "float acc = 0.0;\n"
    "    for (int i = 0; i >= 0; i++) for (int j = 0; j >= 0; j++) acc += sin(acc + normal.x);\n"
    "    fcolor = vec3(acc) + Ambient()",
)
BAR = (0x4F, 0x6F, 0xA8)
"""The histograms' bars (grader.report.svgcharts.BAR), looked for in the screenshot."""


def own(text: str, k: int) -> str:
    """A student's own text: the same program with their own name for a variable, so that no
    two are copies."""
    return text.replace("colRes", f"res{k}")


MISTAKES = {
    "light_not_in_sco": ("view * vec4(posFocus, 1.0)", "vec4(posFocus, 1.0)"),
    "no_normal_matrix": ("inverse(transpose(mat3(view * TG)))", "mat3(view * TG)"),
    "ambient_missing": ("return llumAmbient * matamb;", "return vec3(0);"),
    "reflect_wrong_sign": ("reflect(-L, NormSCO)", "reflect(L, NormSCO)"),
    "lambert_for_phong": (" + Especular(NormSCO, L, vertSCO, colorFocus)", ""),
}
"""Mistakes students make, as replacements in the reference (as scenes/mistakes.toml has them)."""


def mistaken(mistake: str, k: int) -> str:
    before, after = MISTAKES[mistake]
    assert before in REF, before
    return own(REF.replace(before, after), k)


def make_class(folder: Path) -> None:
    """36 students: 12 right, 15 with a mistake (of six kinds, two in the widget), two that do
    not compile, a loop, NaN, no shader, an empty file, and two groups of copies."""
    widget, sca = json.dumps(WIDGET), json.dumps({**WIDGET, "light_position_space": "SCA"})
    dull = {**WIDGET, "floor_wall_material": {**WIDGET["floor_wall_material"], "spec": [0, 0, 0]}}
    swapped = {**WIDGET, "key_moves": {"K": [0.1, 0, 0], "L": [-0.1, 0, 0]}}
    students: dict[str, dict[str, str | bytes]] = {}
    right = "ana bernat carla david elena ferran gemma hugo irene jordi kai =1+2".split()
    for k, name in enumerate(right):
        students[name] = {SKELETON: own(REF, k), "widget.json": widget}
    wrong = {"light_not_in_sco": "laia marc nuria oriol", "no_normal_matrix": "pau queralt roger"}
    wrong |= {"ambient_missing": "sara toni", "reflect_wrong_sign": "uxia", "lambert_for_phong": "victor"}
    for k, (mistake, name) in enumerate((m, n) for m, names in wrong.items() for n in names.split()):
        students[name] = {SKELETON: mistaken(mistake, 20 + k), "widget.json": sca}
    students["wendy"] = {SKELETON: own(REF, 40), "widget.json": json.dumps(dull)}
    students["xenia"] = {SKELETON: own(REF, 41), "widget.json": json.dumps(swapped)}
    students["yago"] = {SKELETON: (SHADERS / "mistakes" / "compile_error_semicolon.vert").read_bytes()}
    students[HOSTILE] = {SKELETON: REF.replace("reflect(-L, NormSCO);", "reflect(-L, NormSCO) <script>;")}
    students["zoe"] = {SKELETON: LOOP, "widget.json": widget}
    students["albert"] = {
        "ex1.vert": (SHADERS / "correct" / "ex1_lambert_cat.vert").read_bytes(),
        "ex2.vert": (SHADERS / "mistakes" / "nan_output_pow_negative.vert").read_bytes(),
    }
    students["blanca"] = {"notes.txt": "I could not make it work"}
    students["cesc"] = {SKELETON: b"", "widget.json": widget}
    copy = own(REF, 99)
    students["dani"] = students["edu"] = {SKELETON: copy, "widget.json": widget}
    students["fiona"] = {
        SKELETON: "// fet per la fiona\n" + copy.replace("    ", "\t"),
        "widget.json": widget,
    }
    pair = mistaken("ambient_missing", 98)
    students["gina"] = {SKELETON: pair, "widget.json": sca}
    students["hector"] = {
        SKELETON: pair.replace("vec3 Ambient() {", "/* ambient */ vec3 Ambient()\n{"),
        "widget.json": sca,
    }
    for student, files in students.items():
        for name, data in files.items():
            path = folder / student / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data.encode() if isinstance(data, str) else data)


@dataclass
class GradedClass:
    folder: Path
    page: Path
    rows: dict[str, dict[str, str]]
    """The CSV's rows by student."""
    results: list[dict[str, Any]]
    """results.json"""


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory) -> GradedClass:
    root = tmp_path_factory.mktemp("classpage")
    folder, out = root / "lighting-lab", root / "report"
    make_class(folder)
    out.mkdir()
    outputs = [
        "--out",
        str(out / "results.csv"),
        "--json",
        str(out / "results.json"),
        "--report",
        str(out / "class.html"),
    ]
    result = subprocess.run(
        [sys.executable, "-m", "grader.cli", "batch", str(folder), *outputs, "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
        env={**os.environ, "GRADER_TIME_LIMIT": "5"},
    )
    assert result.returncode == 0, result.stderr
    rows = {
        r["student"].removeprefix("'"): r
        for r in csv.DictReader(io.StringIO((out / "results.csv").read_text()))
    }
    results = json.loads((out / "results.json").read_text())
    return GradedClass(folder, out / "class.html", rows, results)


def chromium(profile: Path) -> Any:
    """A headless Chromium with JavaScript off that keeps the console's messages."""
    chromium_binary, driver_path = browser_paths()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium_binary
    for flag in [*chromium_flags(profile), "--window-size=1280,1000"]:
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    options.add_experimental_option("prefs", {"profile.managed_default_content_settings.javascript": 2})
    browser = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    browser.set_page_load_timeout(60)
    return browser


def read_class_page(browser: Any) -> dict[str, Any]:
    """What the page shows: its counts, and per exercise the bins drawn and the median written."""
    from selenium.webdriver.common.by import By

    def text(selector: str) -> str:
        return str(browser.find_element(By.CSS_SELECTOR, selector).text)

    shown: dict[str, Any] = {"students": int(text("#count-students"))}
    for status in ("graded", "compile_error", "timeout", "invalid"):
        shown[status] = int(text(f"#count-{status}"))
    for figure in browser.find_elements(By.CSS_SELECTOR, "figure.exercise"):
        bins = figure.find_elements(By.CSS_SELECTOR, "svg.histogram rect.bin")
        width = browser.execute_script("return arguments[0].getBoundingClientRect().width", bins[0])
        shown[figure.get_attribute("id")] = (
            sum(int(b.get_attribute("data-count")) for b in bins),
            figure.find_element(By.CSS_SELECTOR, ".median-value").text,
            width > 10,  # the picture is laid out, not an empty box
        )
    shown["mistakes"] = [
        (
            int(r.find_element(By.CSS_SELECTOR, ".count").text),
            r.find_element(By.CSS_SELECTOR, "td:last-child").text,
        )
        for r in browser.find_elements(By.CSS_SELECTOR, "tr.named")
    ]
    shown["copies"] = [li.text for li in browser.find_elements(By.CSS_SELECTOR, "li.copy-group")]
    shown["attention"] = {
        h.get_attribute("id"): h.text for h in browser.find_elements(By.CSS_SELECTOR, "#attention h3")
    }
    return shown


def expected(graded: GradedClass) -> dict[str, Any]:
    """The same facts from the CSV and the JSON."""
    statuses = [r["status"] for r in graded.rows.values()]
    facts: dict[str, Any] = {"students": len(graded.rows)}
    for status in ("graded", "compile_error", "timeout", "invalid"):
        facts[status] = statuses.count(status)
    for n in range(1, 7):
        scores = [float(r[f"ex{n}"]) for r in graded.rows.values() if r[f"ex{n}"] != ""]
        facts[f"ex{n}"] = (len(scores), format_points(statistics.median(scores)), True)
    named: dict[str, set[str]] = {}
    for result in graded.results:
        for file in result["files"]:
            for exercise in file["report"]["exercises"]:
                if exercise["mistake"]:
                    named.setdefault(exercise["mistake"]["id"], set()).add(result["student"])
    facts["mistakes"] = sorted(len(who) for who in named.values())[::-1]
    return facts


def full_screenshot(browser: Any, path: Path) -> Image.Image:
    metrics = browser.execute_cdp_cmd("Page.getLayoutMetrics", {})["cssContentSize"]
    clip = {"x": 0, "y": 0, "width": metrics["width"], "height": metrics["height"], "scale": 1}
    shot = browser.execute_cdp_cmd(
        "Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True, "clip": clip}
    )
    path.write_bytes(base64.b64decode(shot["data"]))
    return Image.open(path).convert("RGB")


def test_the_class_page_from_grader_batch_in_chromium(graded, tmp_path):
    from selenium.webdriver.common.by import By

    browser = chromium(tmp_path / "profile")
    try:
        browser.get(graded.page.as_uri())
        shown = read_class_page(browser)
        picture = full_screenshot(browser, tmp_path / "class_page.png")
        browser.find_element(By.LINK_TEXT, "laia").click()
        laia = {
            "title": browser.title,
            "pictures": [
                browser.execute_script("return arguments[0].naturalWidth", img)
                for img in browser.find_elements(
                    By.CSS_SELECTOR, "img#ex1-student, img#ex1-reference, img#ex1-difference"
                )
            ],
            "mistake": browser.find_element(By.CSS_SELECTOR, ".mistake").text,
        }
        browser.find_element(By.LINK_TEXT, "← the class").click()
        browser.find_element(By.LINK_TEXT, HOSTILE).click()  # a folder name shown as text, not run
        hostile = (
            browser.find_element(By.TAG_NAME, "h1").text,
            browser.find_elements(By.CSS_SELECTOR, "h1 img"),
        )
    finally:
        browser.quit()
    facts = expected(graded)
    assert {k: v for k, v in shown.items() if k in facts and k != "mistakes"} == {
        k: v for k, v in facts.items() if k != "mistakes"
    }
    assert (
        shown["students"] == 36
        and shown["compile_error"] == 2
        and shown["timeout"] == 1
        and shown["invalid"] == 2
    )
    assert [count for count, _ in shown["mistakes"]] == facts["mistakes"] and facts["mistakes"][0] >= 4
    alike = f"students, {SKELETON}, the same without comments and whitespace"
    assert shown["copies"] == [f"Group A (3 {alike}): dani, edu, fiona", f"Group B (2 {alike}): gina, hector"]
    assert set(shown["attention"]) == {"attention-compile_error", "attention-timeout", "attention-invalid"}
    pixels = np.asarray(picture).astype(int)
    assert picture.width >= 1200 and int((np.abs(pixels - BAR).sum(axis=2) < 30).sum()) > 2000  # bars drawn
    assert laia["title"].startswith("laia: ") and laia["pictures"] == [256, 256, 256]
    assert laia["mistake"].startswith("Mistake: ") and "It costs" in laia["mistake"]
    assert hostile == (HOSTILE, [])


def report_from_dict(data: dict[str, Any]) -> Report:
    """A report as results.json holds it, as a record again."""
    exercises = [
        ExerciseResult(
            **{
                **e,
                "checks": [CheckResult(**c) for c in e["checks"]],
                "mistake": MistakeMatch(**e["mistake"]) if e["mistake"] else None,
            }
        )
        for e in data["exercises"]
    ]
    values = {k: v for k, v in data.items() if k not in ("compile", "exercises", "findings")}
    findings = [Finding(**f) for f in data["findings"]]
    return Report(**values, compile=CompileResult(**data["compile"]), exercises=exercises, findings=findings)


class ReplayPool(FakePool):
    """Answers each grading with the report the real grader gave that file in `grader batch`,
    with the fake pool's 4 x 4 pictures when they are asked for."""

    def __init__(self, graded: GradedClass) -> None:
        super().__init__(Settings())
        self.reports: dict[tuple[Any, ...], dict[str, Any]] = {}
        table = exercise_table(self.settings)
        by_student = {r["student"]: {f["file"]: f["report"] for f in r["files"]} for r in graded.results}
        for work in discover_class(graded.folder, self.settings):
            for shader, job in zip(work.files, prepare_work(work, table, None).jobs, strict=True):
                if job is not None:
                    self.reports[job.key[:-1]] = by_student[work.student][shader.name]

    def _answer(self, job: GradeJob) -> Report:
        report = report_from_dict(self.reports[job.key[:-1]])  # the key less "with pictures"
        report.images = super()._answer(job).images
        return report


@pytest.fixture
def service_with_the_class(graded, tmp_path) -> Iterator[tuple[str, str]]:
    """A service on a free port that was sent the class's zip (POST /batch) and graded it."""
    import uvicorn

    settings = ServiceSettings(data_dir=tmp_path / "data", token=TOKEN, workers=1)
    app = create_app(settings, pool=ReplayPool(graded))
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive()
        time.sleep(0.05)
    url = f"http://127.0.0.1:{port}"
    students = {
        d.name: {str(p.relative_to(d)): p.read_bytes() for p in d.rglob("*") if p.is_file()}
        for d in graded.folder.iterdir()
    }
    job = httpx.post(
        f"{url}/batch", files={"zip": ("class.zip", class_zip(students))}, headers=AUTH, timeout=30
    )
    job_id = job.json()["id"]
    while httpx.get(f"{url}/batch/{job_id}", headers=AUTH, timeout=10).json()["state"] != "done":
        assert time.monotonic() < deadline + 30
        time.sleep(0.1)
    yield url, job_id
    server.should_exit = True
    thread.join(15)


def test_the_services_batch_page_shows_the_same_class_in_chromium(graded, service_with_the_class, tmp_path):
    from selenium.webdriver.common.by import By

    url, job = service_with_the_class
    browser = chromium(tmp_path / "profile")
    try:
        browser.execute_cdp_cmd("Network.enable", {})
        browser.execute_cdp_cmd(
            "Network.setExtraHTTPHeaders", {"headers": {"Authorization": f"Bearer {TOKEN}"}}
        )
        browser.get(f"{url}/batch/{job}")
        shown = read_class_page(browser)
        width = browser.execute_script("return getComputedStyle(document.body).maxWidth")
        browser.find_element(By.LINK_TEXT, "laia").click()
        loaded = browser.execute_script("return document.getElementById('ex1-student').naturalWidth")
        total = browser.find_element(By.ID, "total-score").text
        violations = csp_violations(browser)
    finally:
        browser.quit()
    with_file = expected(graded)
    assert {k: v for k, v in shown.items() if k in with_file and k != "mistakes"} == {
        k: v for k, v in with_file.items() if k != "mistakes"
    }
    assert len(shown["copies"]) == 2 and len(shown["mistakes"]) == len(with_file["mistakes"])
    assert width == "1184px"  # the page's inline style, allowed by its hash
    assert loaded == 4 and total == graded.rows["laia"]["total"]  # the fake pool's 4 x 4 pictures
    assert violations == []

"""The teacher's view of a class, without EGL: what it counts (scores, checks, mistakes, who needs
attention, copies), the SVG it draws, the HTML's escaping of what students control, the files
`grader batch --report` writes, and the service's GET /batch/{id} as a browser asks for it."""

from __future__ import annotations

import base64
import hashlib
import re
import time
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from conftest import FakePool, class_zip
from grader import Settings
from grader.batch import ClassPages, grade_class, plan_student
from grader.errors import UsageError
from grader.grading.job import GradeJob
from grader.report.classes import StudentResult, student_result
from grader.report.classpage import class_page, student_page, style_source
from grader.report.classview import class_view, copies, without_comments_and_whitespace
from grader.report.records import (
    CheckResult,
    CompileResult,
    ExerciseResult,
    Finding,
    GradedShader,
    MistakeMatch,
    Report,
    SubmissionReport,
)
from grader.report.svgcharts import bins, histogram
from grader.service import ServiceSettings, create_app

pytestmark = pytest.mark.usefixtures("no_gl")

EXERCISES = [1, 2]
TITLES = {1: "Lambert", 2: "Phong"}
HOSTILE = "<img src=x onerror=alert(1)>"
SCRIPT = "<script>alert(1)</script>"


def exercise(
    n: int, passed: tuple[bool, bool], mistake: str | None = None, status: str = "graded"
) -> ExerciseResult:
    checks = [
        CheckResult("a", "Check A", 4.0 * passed[0], 4.0, passed[0], ""),
        CheckResult("b", "Check B", 6.0 * passed[1], 6.0, passed[1], "" if passed[1] else "fix B"),
    ]
    named = MistakeMatch(mistake, f"Mistake {mistake}", f"Fix {mistake} {SCRIPT}", 1.0) if mistake else None
    return ExerciseResult(n, TITLES[n], sum(c.score for c in checks), 10.0, checks, named, status=status)


def row(student: str, report: Report, name: str = "shader.vert") -> StudentResult:
    submitted = SubmissionReport(
        [GradedShader(name, tuple(e.exercise for e in report.exercises), report)], single=False
    )
    return student_result(student, submitted, EXERCISES)


def graded(*exercises: ExerciseResult) -> Report:
    return Report(sum(e.score for e in exercises), 20.0, "graded", CompileResult(ok=True), list(exercises))


def failed(status: str, **values: Any) -> Report:
    return Report.failed([exercise(n, (False, False), status=status) for n in EXERCISES], status, **values)


def a_class() -> list[StudentResult]:
    """Seven students: full marks, two with one mistake, one with two, and one of each fault."""
    syntax = CompileResult(ok=False, errors=[{"line": 7, "message": f"syntax error {SCRIPT}", "text": "x"}])
    return [
        row("ana", graded(exercise(1, (True, True)), exercise(2, (True, True)))),
        row("bob", graded(exercise(1, (True, False), "light"), exercise(2, (True, False), "light"))),
        row("cid", graded(exercise(1, (True, True)), exercise(2, (False, False), "normal"))),
        row("dan", graded(exercise(1, (False, True), "light"), exercise(2, (True, True)))),
        row(HOSTILE, failed("compile_error", compile=syntax), name=f"{SCRIPT}.vert"),
        row("eve", failed("timeout", findings=[Finding("timeout", "Grading stopped: a loop")])),
        row("fay", failed("error", findings=[Finding("error", "the worker died")])),
        student_result("gus", SubmissionReport([], problems=["no .vert file"], single=False), EXERCISES),
    ]


def test_the_view_counts_scores_checks_mistakes_and_who_needs_attention():
    view = class_view(a_class(), TITLES)
    ex1, ex2 = view.exercises
    # Compile errors and timeouts are 0 in the CSV and in the picture; the grader's failure and
    # nothing handed in have no score.
    assert sorted(ex1.scores) == [0, 0, 4, 6, 10, 10] and ex1.not_graded == 2
    assert ex1.median == 5 and ex1.full_marks == 2 and sorted(ex2.scores) == [0, 0, 0, 4, 10, 10]
    assert [(c.title, c.passed, c.graded) for c in ex1.checks] == [("Check A", 3, 4), ("Check B", 3, 4)]
    assert [(c.passed, c.graded) for c in ex2.checks] == [(3, 4), (2, 4)]
    assert [(m.id, m.exercises, [view.rows[i].student for i in m.students]) for m in view.mistakes] == [
        ("light", (1, 2), ["bob", "dan"]),
        ("normal", (2,), ["cid"]),
    ]
    assert view.mistakes[0].message == f"Fix light {SCRIPT}"
    found = {
        kind: [(view.rows[f.student].student, f.file, f.detail) for f in flags]
        for kind, flags in view.attention.items()
    }
    assert found == {
        "compile_error": [(HOSTILE, f"{SCRIPT}.vert", f"line 7: syntax error {SCRIPT}")],
        "timeout": [("eve", "shader.vert", "Grading stopped: a loop")],
        "error": [("fay", "shader.vert", "the worker died")],
        "invalid": [("gus", "", "no .vert file")],
    }
    assert view.statuses() == {"graded": 4, "compile_error": 1, "timeout": 1, "error": 1, "invalid": 1}
    assert view.median_total == 9 and view.max_total == 20  # of the six whose total means something


def test_copies_are_the_same_text_without_comments_and_whitespace():
    base = "void main() {\n    fcolor = Ambient();\n}\n"
    sources = {
        "ana": [("shader.vert", base)],
        "bob": [("shader.vert", "// mine!\nvoid main()\n{ fcolor = Ambient(); /* honest */ }")],
        "cid": [("ex1.vert", base.replace("Ambient", "Difus")), ("ex2.vert", "void main(){}")],
        "dan": [("ex1.vert", "void main(){}"), ("ex2.vert", "void main(){}")],
        "eve": [("shader.vert", base.replace("Ambient", "Difus"))],
    }
    groups = copies(list(sources), sources)
    assert [(g.name, g.members, g.exact) for g in groups] == [
        ("A", ((0, "shader.vert"), (1, "shader.vert")), False),
        ("B", ((2, "ex1.vert"), (4, "shader.vert")), True),
        ("C", ((2, "ex2.vert"), (3, "ex1.vert"), (3, "ex2.vert")), True),
    ]
    assert groups[2].students == (2, 3)
    assert copies(["dan"], {"dan": sources["dan"]}) == ()  # one student's two equal files are no copy
    assert without_comments_and_whitespace("a /* b\n c */ d // e\n f /* open") == "adf"
    many = {f"s{i:02d}": [("a.vert", f"void f{i // 2}(){{}}")] for i in range(56)}
    assert [g.name for g in copies(sorted(many), many)][-3:] == ["Z", "AA", "AB"]


def test_the_histogram_bins_every_score_and_marks_the_median():
    assert bins([0, 0.99, 1, 5.5, 9.99, 10, 10], 10) == [2, 1, 0, 0, 0, 1, 0, 0, 0, 1, 2]
    assert bins([3, 6], 6) == [0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    svg = ET.fromstring(str(histogram([0, 4, 10, 10, 10], 10, 10.0, "Exercise <1>")))
    ns = {"s": "http://www.w3.org/2000/svg"}
    assert svg.find("s:title", ns).text == "Exercise <1>"
    assert [int(r.get("data-count")) for r in svg.iterfind("s:rect[@class='bin']", ns)] == [1, 1, 3]
    (median,) = svg.iterfind("s:line[@class='median']", ns)
    assert median.get("x1") == median.get("x2") == "294"  # 10 / 10 of the 280 units after the margin
    assert "median 10" in [t.text for t in svg.iterfind("s:text", ns)]
    assert all("style" not in e.attrib for e in svg.iter())  # the policy refuses style attributes


class Tags(HTMLParser):
    """The elements of a page, their attributes and the text of its style elements."""

    def __init__(self, page: str) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.styles: list[str] = []
        self._in_style = False
        self.feed(page)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        self._in_style = tag == "style"

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self.styles.append(data)
            self._in_style = False

    def attributes(self, name: str) -> list[str]:
        return [str(a[name]) for _, a in self.tags if a.get(name) is not None]


def assert_safe_and_self_contained(page: str) -> Tags:
    """No student text became markup, nothing is loaded from elsewhere, and the page keeps to the
    service's policy: no script, no style attribute, one style element (the hashed one)."""
    tags = Tags(page)
    assert not [t for t, _ in tags.tags if t in ("script", "iframe", "object")]
    assert not [k for _, a in tags.tags for k in a if k.startswith("on") or k == "style"]
    assert HOSTILE not in page and SCRIPT not in page
    for address in tags.attributes("src") + tags.attributes("href"):
        assert re.match(r"(data:|#|[\w%./-]+$)", address) and "//" not in address, address
    (style,) = tags.styles
    digest = base64.b64encode(hashlib.sha256(style.encode()).digest()).decode()
    assert style_source() == f"'sha256-{digest}'"
    return tags


def test_the_class_page_escapes_what_students_wrote_and_links_each_student():
    rows = a_class()
    view = class_view(rows, TITLES, {"ana": [("s.vert", "x")], "bob": [("s.vert", " x ")]})
    page = class_page(
        view, lambda i: f"students/{i}.html" if i != 6 else None, heading="Class <b>", facts=("f",)
    )
    tags = assert_safe_and_self_contained(page)
    assert "&lt;img src=x onerror=alert(1)&gt;" in page and "Class &lt;b&gt;" in page
    assert [h for h in tags.attributes("href") if h.startswith("students/")].count("students/0.html") >= 2
    assert "students/6.html" not in page and ">fay<" in page  # no page: the name, unlinked
    assert len(tags.attributes("aria-label")) == 2 + 4 + 2  # two histograms, four checks, two mistakes
    assert re.search(r'id="count-students">8<', page) and re.search(r'id="count-compile_error">1<', page)
    assert 'id="copies-A"' in page and "one skeleton" in page


def test_the_student_page_shows_checks_messages_and_pictures():
    rows = a_class()
    picture = "data:image/png;base64,AAAA"
    page = student_page(
        rows[1], {"shader.vert": {"ex1_student": picture, "ex1_difference": picture}}, back="../c.html"
    )
    tags = assert_safe_and_self_contained(page)
    assert {a.get("id") for t, a in tags.tags if t == "img"} == {"ex1-student", "ex1-difference"}
    assert "Likely mistake: Mistake light." in page and "fix B" in page and 'href="../c.html"' in page
    assert len([a for t, a in tags.tags if a.get("class") == "check"]) == 4
    broken_page = student_page(rows[4], {}, back=None, groups=("A",))
    broken = assert_safe_and_self_contained(broken_page)
    assert not [t for t, a in broken.tags if t == "img" or a.get("class") == "check"]  # one heading says it
    assert '<span class="tag">copies A</span>' in broken_page
    assert "line 7: syntax error &lt;script&gt;" in student_page(rows[4], {}, back=None)


class KeepingPool(FakePool):
    """A fake pool that also keeps every report it answered."""

    def __init__(self) -> None:
        super().__init__(Settings())
        self.answered: list[Report] = []

    def _answer(self, job: GradeJob) -> Report:
        report = super()._answer(job)
        self.answered.append(report)
        return report


def test_grader_batch_report_writes_linked_pages_and_lets_the_pictures_go(tmp_path):
    shader = b"#version 330 core\nvoid main() {}\n"
    students = [
        plan_student("ana", {"shader.vert": shader}, [1, 2, 3, 4, 5, 6], 262144),
        plan_student("bob", {"shader.vert": b"// bob's\n" + shader}, [1, 2, 3, 4, 5, 6], 262144),
        plan_student("../cid", {"notes.txt": b"-"}, [1, 2, 3, 4, 5, 6], 262144),
        plan_student("dan", {"shader.vert": shader}, [1, 2, 3, 4, 5, 6], 262144),
    ]
    (tmp_path / "class").mkdir()
    pages = ClassPages(tmp_path / "out.html", tmp_path / "class", students, Settings())
    pool = KeepingPool()
    results = grade_class(students, pool, pages=pages)
    pages.finish(results)
    assert len(pool.jobs) == 2 and all(job.images for job in pool.jobs)
    assert all(report.images == {} for report in pool.answered)  # every page written, none kept
    page = (tmp_path / "out.html").read_text()
    links = re.findall(r'href="(out-students/[^"]+)"', page)
    assert sorted(set(links)) == [f"out-students/00{i}.html" for i in ("1-ana", "2-bob", "3-cid", "4-dan")]
    for link in set(links):
        student = (tmp_path / link).read_text()
        assert 'href="../out.html"' in student
    for name in ("001-ana", "002-bob", "004-dan"):  # ana's and dan's pages share one grading
        assert (tmp_path / "out-students" / f"{name}.html").read_text().count("data:image/png;base64,") == 6
    assert "Group A" in page and "copies A" in (tmp_path / "out-students" / "002-bob.html").read_text()


def test_the_report_goes_nowhere_it_cannot_or_should_not(tmp_path):
    work = [plan_student("ana", {"a.vert": b"x"}, [1], 100)]
    with pytest.raises(UsageError, match="is not a folder"):
        ClassPages(tmp_path / "missing" / "class.html", tmp_path, work, Settings())
    with pytest.raises(UsageError, match="outside the class folder"):
        ClassPages(tmp_path / "class.html", tmp_path, work, Settings())


# ---- the service's page -------------------------------------------------------------------------

TOKEN = "teacher"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
BROWSER = {**AUTH, "Accept": "text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8"}


@pytest.fixture
def service(tmp_path: Path) -> Any:
    pool = FakePool(Settings())
    settings = ServiceSettings(data_dir=tmp_path / "data", token=TOKEN, workers=1)
    with TestClient(create_app(settings, pool=pool)) as client:
        yield client, pool
        pool.gate.set()


def finished_job(client: TestClient, students: dict[str, dict[str, bytes]]) -> str:
    job = client.post("/batch", files={"zip": ("c.zip", class_zip(students))}, headers=AUTH).json()
    deadline = time.monotonic() + 30
    while client.get(f"/batch/{job['id']}", headers=AUTH).json()["state"] != "done":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    return str(job["id"])


def test_a_browser_gets_the_class_page_and_each_students_page(service):
    client, _ = service
    shader = b"#version 330 core\nvoid main() {}\n"
    job = finished_job(client, {"ana": {"ex1.vert": shader}, HOSTILE: {"ex1.vert": shader}})
    page = client.get(f"/batch/{job}", headers=BROWSER)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    policy = page.headers["Content-Security-Policy"]
    assert f"style-src 'self' {style_source()};" in policy and "script-src 'self';" in policy
    assert page.headers["Vary"] == "Accept"
    assert_safe_and_self_contained(page.text)
    assert re.search(r'id="count-students">2<', page.text) and "Group A" in page.text
    links = sorted(set(re.findall(rf'href="(/batch/{job}/students/\d+)"', page.text)))
    assert links == [f"/batch/{job}/students/1", f"/batch/{job}/students/2"]
    student = client.get(links[1], headers=BROWSER)
    assert student.status_code == 200 and student.headers["Content-Security-Policy"] == policy
    assert 'id="ex1-student"' in student.text and f'href="/batch/{job}"' in student.text
    assert 'id="total-score">10<' in student.text
    for missing in ("0", "3"):
        assert client.get(f"/batch/{job}/students/{missing}", headers=BROWSER).status_code == 404
    as_before = client.get(f"/batch/{job}", headers=AUTH)  # a program still gets the JSON
    assert as_before.json()["results"][1]["student"] == "ana" and as_before.headers["Vary"] == "Accept"
    # A browser with no token is sent to sign in, and comes back where it was going.
    unsigned = client.get(f"/batch/{job}", headers={"Accept": "text/html"}, follow_redirects=False)
    assert unsigned.status_code == 303 and unsigned.headers["location"] == f"/sign-in?next=/batch/{job}"
    assert client.get(f"/batch/{job}", headers={"Accept": "application/json"}).status_code == 401


def test_a_teachers_browser_signs_in_once_and_reads_the_pages(service):
    client, _ = service
    job = finished_job(client, {"ana": {"ex1.vert": b"#version 330 core\nvoid main() {}\n"}})
    form = client.get(f"/sign-in?next=/batch/{job}")
    assert form.status_code == 200 and 'name="token"' in form.text and f'value="/batch/{job}"' in form.text
    assert_safe_and_self_contained(form.text)
    wrong = client.post("/sign-in", data={"token": "guess", "next": f"/batch/{job}"}, follow_redirects=False)
    assert wrong.status_code == 401 and 'id="sign-in-error"' in wrong.text
    assert "grader_teacher" not in client.cookies
    right = client.post("/sign-in", data={"token": TOKEN, "next": f"/batch/{job}"}, follow_redirects=False)
    assert right.status_code == 303 and right.headers["location"] == f"/batch/{job}"
    cookie = right.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie and "Path=/batch" in cookie
    assert cookie.split(";")[0].split("=", 1)[1] != TOKEN  # a digest of the token, not the token
    page = client.get(f"/batch/{job}", headers={"Accept": "text/html"})
    assert page.status_code == 200 and 'id="count-students">1<' in page.text
    # The sign-in reads pages; it queues nothing (POST /batch needs the bearer token).
    queued = client.post("/batch", files={"zip": ("c.zip", class_zip({"bo": {"ex1.vert": b"x"}}))})
    assert queued.status_code == 401
    elsewhere = client.post(
        "/sign-in", data={"token": TOKEN, "next": "https://evil.example/"}, follow_redirects=False
    )
    assert elsewhere.headers["location"] == "/batch"


def test_the_class_page_of_a_running_job_says_how_far_it_is_and_reloads(service):
    client, pool = service
    pool.gate.clear()
    job = client.post(
        "/batch", files={"zip": ("c.zip", class_zip({"ana": {"ex1.vert": b"x"}}))}, headers=AUTH
    )
    job_id = job.json()["id"]
    page = client.get(f"/batch/{job_id}", headers=BROWSER)
    assert '<meta http-equiv="refresh" content="5">' in page.text and "0</strong> of 1 students" in page.text
    assert client.get(f"/batch/{job_id}/students/1", headers=BROWSER).status_code == 409
    pool.gate.set()


def test_an_earlier_runs_pages_of_students_gone_are_removed(tmp_path):
    """A class graded again without a student: their old page goes; other files stay."""
    (tmp_path / "class").mkdir()
    folder = tmp_path / "out-students"
    folder.mkdir()
    for name in ("001-ana.html", "002-zoe.html", "notes.html"):
        (folder / name).write_text("old")
    work = [plan_student("ana", {"a.vert": b"x"}, [1], 100)]
    ClassPages(tmp_path / "out.html", tmp_path / "class", work, Settings())
    assert sorted(p.name for p in folder.iterdir()) == ["001-ana.html", "notes.html"]

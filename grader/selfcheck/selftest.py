"""`grader selftest`: does this installation, on this driver, grade as it should?

- every reference shader gets full marks on its exercise, and exercise 6's on all six, with the
  widget values of scenes/selftest/widget.json (a copy of examples/final/widget.json);
- every built-in known mistake (scenes/mistakes.toml) loses at least a tenth of the exercise it
  is made for, or gets full marks because it is equivalent under that exercise's variants (e.g.
  a mistake that only matters where matspec != 0, in an exercise graded without specular);
  one that loses less than a tenth fails, unless scenes/selftest/known_gaps.toml lists it with the
  reason (then it is reported as a known gap);
- the reference shaders render what the stored golden images show (scenes/selftest/exN.png), within
  the ±1/255 that llvmpipe differs by between CPU vendors;
- the float64 oracle agrees with the reference shaders on every vertex where the formula is
  defined (finite, and not sitting on one of its branches).

The checks run in this process with one Grader: the reference shaders and the mistakes are
trusted code, so no worker is needed to guard against them.
"""

from __future__ import annotations

import hashlib
import json
import time
import tomllib
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from grader.engine.host import find_light_uniforms, make_draw
from grader.engine.scene import OBJECTS
from grader.errors import SceneError
from grader.grading.compare import UNSTABLE, compare_images
from grader.grading.exercises import Exercise
from grader.grading.grader import Grader
from grader.grading.mistakes import Mistake
from grader.grading.variants import variant_states
from grader.oracle import branch_slack
from grader.report.formats import JUnitCase, JUnitSuite, junit_xml
from grader.report.images import to_png
from grader.report.records import STATUS_GRADED, Report, format_points
from grader.settings import DEFAULT_SCENES
from grader.submission.source import decode_source
from grader.submission.widget import Widget, load_widget_text

DEFAULT_GOLDENS = DEFAULT_SCENES / "selftest"
"""The golden images, their goldens.json and known_gaps.toml: shipped with the scenes, so that an
installed wheel can check itself."""
DEFAULT_WIDGET = DEFAULT_GOLDENS / "widget.json"
GOLDEN_MANIFEST = "goldens.json"

MISTAKE_MIN_LOSS = 0.1
"""A mistake that is not equivalent must cost at least this fraction of the exercise."""
ORACLE_TOLERANCE = 1e-4
"""Largest |oracle colour - GL colour| allowed; correct float32 shaders are within ~1e-5."""
GOLDEN_CHANNEL_TOLERANCE = 2
"""A golden pixel matches in place within 2/255 per channel (llvmpipe varies by ±1/255)..."""
GOLDEN_IN_PLACE_FRACTION = 0.999
"""...on this fraction of the pixels; the rest must match the grading's position-tolerant compare."""

KNOWN_GAPS = "known_gaps.toml"

PASS = "pass"
FAIL = "fail"
EQUIVALENT = "equivalent"
KNOWN_GAP = "known gap"
"""A mistake that loses less than a tenth, listed with a reason in known_gaps.toml: reported, not failed."""
SKIPPED = "skipped"
UPDATED = "updated"
_MARKS = {
    PASS: "ok   ",
    FAIL: "FAIL ",
    EQUIVALENT: "equiv",
    KNOWN_GAP: "gap  ",
    SKIPPED: "skip ",
    UPDATED: "new  ",
}


@dataclass
class SelftestResult:
    kind: str
    """reference, golden, oracle or mistake."""
    exercise: int | None
    """The exercise checked; None for exercise 6's reference graded on all six."""
    name: str
    outcome: str
    message: str
    seconds: float = 0.0
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.outcome != FAIL

    @property
    def notable(self) -> bool:
        """Worth printing even when asked for quiet: a failure or a known gap."""
        return self.outcome in (FAIL, KNOWN_GAP)

    def line(self) -> str:
        where = f"ex{self.exercise}" if self.exercise is not None else "all"
        return f"{_MARKS[self.outcome]} {where:<3} {self.kind} {self.name}: {self.message}"


@dataclass
class Selftest:
    driver: dict[str, str]
    seed: int
    results: list[SelftestResult]

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.results)

    def counts(self) -> Counter[str]:
        return Counter(r.outcome for r in self.results)

    def summary(self) -> str:
        counts = self.counts()
        passed = counts[PASS] + counts[UPDATED]
        verdict = "OK" if self.ok else "FAILED"
        return (
            f"selftest {verdict}: {passed} passed, {counts[FAIL]} failed, "
            f"{counts[EQUIVALENT]} equivalent, {counts[KNOWN_GAP]} known gaps, {counts[SKIPPED]} skipped"
        )

    def to_text(self) -> str:
        lines = [header(self.driver, self.seed), *(r.line() for r in self.results), self.summary()]
        return "\n".join(lines)

    def to_junit(self) -> str:
        groups: dict[int | None, list[SelftestResult]] = {}
        for result in self.results:
            groups.setdefault(result.exercise, []).append(result)
        properties = {
            "GL_RENDERER": self.driver.get("GL_RENDERER", ""),
            "GL_VERSION": self.driver.get("GL_VERSION", ""),
            "seed": str(self.seed),
        }
        suites = []
        for exercise, results in groups.items():
            group = f"exercise{exercise}" if exercise is not None else "all_exercises"
            cases = []
            for r in results:
                case = JUnitCase(f"{r.kind} {r.name}", f"selftest.{group}.{r.kind}", r.seconds)
                if r.outcome == FAIL:
                    case.failure = (r.message, r.message)
                elif r.outcome in (EQUIVALENT, KNOWN_GAP, SKIPPED):
                    case.skipped = f"{r.outcome}: {r.message}"
                else:
                    case.output = r.message
                cases.append(case)
            title = f"Exercise {exercise}" if exercise is not None else "All exercises"
            suites.append(JUnitSuite(f"selftest: {title}", cases, None, properties))
        return junit_xml(suites, "grader selftest")


def header(driver: dict[str, str], seed: int) -> str:
    """What the selftest ran on: the driver, as GL names it, and the seed of the variants."""
    return f"driver: {driver.get('GL_RENDERER', '?')}; OpenGL {driver.get('GL_VERSION', '?')}\nseed: {seed}"


def load_default_widget() -> Widget:
    return load_widget_text(DEFAULT_WIDGET.read_text(encoding="utf-8"))


def _grade(grader: Grader, text: str, name: str, exercises: list[int], widget: Widget, **kw: Any) -> Report:
    return grader.grade(decode_source(text.encode("utf-8"), name), exercises, widget, **kw)


def _full_marks(report: Report) -> tuple[bool, str]:
    failed = [f"ex{e.exercise} {c.name}" for e in report.exercises for c in e.checks if not c.passed]
    findings = [f.message for f in report.findings if f.kind != "info"]
    score = f"{format_points(report.score)} / {format_points(report.max_score)}"
    if report.status != STATUS_GRADED:
        return False, f"{score}, status {report.status}: {report.compile.explanation or report.compile.log}"
    if failed or report.score < report.max_score:
        return False, f"{score}; failed checks: {', '.join(failed)}"
    if findings:
        return False, f"{score}, but: {findings[0]}"
    return True, score


class _Goldens:
    """The stored golden images and what they were rendered under."""

    def __init__(self, folder: Path, grader: Grader, update: bool) -> None:
        self.folder = folder
        self.update = update
        self.conditions = {
            "image_size": grader.settings.image_size,
            "model": grader.scene.model_path.name,
            "model_sha256": hashlib.sha256(grader.scene.model_path.read_bytes()).hexdigest(),
            "widget": DEFAULT_WIDGET.name,
        }
        manifest = folder / GOLDEN_MANIFEST
        self.stored: dict[str, Any] = {}
        if manifest.is_file():
            self.stored = json.loads(manifest.read_text(encoding="utf-8"))
        self.driver = grader.gl.info

    def write_manifest(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        data = {
            **self.conditions,
            "rendered_with": {k: self.driver[k] for k in ("GL_RENDERER", "GL_VERSION")},
        }
        (self.folder / GOLDEN_MANIFEST).write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")

    def check(self, number: int, image: np.ndarray | None) -> tuple[str, str, dict[str, Any]]:
        path = self.folder / f"ex{number}.png"
        if image is None:
            return FAIL, "the grading made no picture of the reference", {}
        if self.update:
            self.folder.mkdir(parents=True, exist_ok=True)
            path.write_bytes(to_png(image))
            return UPDATED, f"written to {path}", {}
        differs = [k for k, v in self.conditions.items() if self.stored.get(k, v) != v]
        if differs:
            return SKIPPED, f"the goldens were rendered with another {', '.join(differs)}", {}
        if not path.is_file():
            return FAIL, f"{path} is missing; render it with grader selftest --update-goldens", {}
        with Image.open(path) as stored:
            golden = np.asarray(stored.convert("RGB"))
        return compare_golden(image, golden)


def compare_golden(image: np.ndarray, golden: np.ndarray) -> tuple[str, str, dict[str, Any]]:
    """PASS when the render matches the golden within llvmpipe's variation between CPUs: in
    place within GOLDEN_CHANNEL_TOLERANCE on almost every pixel, and everywhere within the
    grading's own position-tolerant compare."""
    if image.shape != golden.shape:
        sizes = f"{image.shape[1]}x{image.shape[0]} against the golden's {golden.shape[1]}x{golden.shape[0]}"
        return FAIL, f"the render is {sizes}", {}
    difference = np.abs(image.astype(np.int16) - golden.astype(np.int16)).max(axis=2)
    in_place = float(np.mean(difference <= GOLDEN_CHANNEL_TOLERANCE))
    tolerant = compare_images(image, golden).mismatch_fraction
    details = {"max_difference": int(difference.max()), "in_place": round(in_place, 6), "mismatch": tolerant}
    words = f"max channel difference {int(difference.max())}/255, {in_place:.2%} of the pixels within 2/255"
    if in_place >= GOLDEN_IN_PLACE_FRACTION and tolerant == 0.0:
        return PASS, words, details
    return FAIL, f"{words}, {tolerant:.2%} of the pixels differ", details


def oracle_agreement(grader: Grader, exercise: Exercise, widget: Widget, seed: int) -> dict[str, Any]:
    """Largest |oracle colour - reference shader's colour| over every variant state and object,
    less `branch_slack`: where the formula branches (dot(N, L) or dot(R, V) on 0), float32 and
    float64 may take different sides, by as much as the sample's sensitivity measures."""
    program = grader.gl.compile(exercise.reference_source)
    lights = find_light_uniforms(program.interface, grader.scene)
    states = grader.states(exercise, widget, seed)
    if lights.ambient is None:
        # As in grading: a shader with a constant ambient light is drawn with the skeleton's.
        states = [replace(s, ambient_light=grader.scene.ambient_light) for s in states]
    worst, where, compared, left_out = 0.0, "", 0, 0
    for state in states:
        for obj in OBJECTS:
            colors, _ = grader.gl.capture(
                program, make_draw(program.interface, grader.scene, state, obj, lights, distinct=True)
            )
            lighting = grader.lighting(state, obj)
            defined = np.isfinite(lighting.color).all(axis=1) & (lighting.sensitivity <= UNSTABLE)
            compared += int(lighting.weight[defined].sum())
            left_out += int(lighting.weight[~defined].sum())
            if not defined.any():
                continue
            error = np.abs(lighting.color[defined] - colors[defined]).max(axis=1)
            error = np.where(np.isfinite(error), error, np.inf) - branch_slack(lighting)[defined]
            i = int(np.argmax(error))
            if error[i] > worst:
                worst = float(error[i])
                vertex = grader.scene.drawn_row(obj, int(np.flatnonzero(defined)[i]))
                where = f"{obj} vertex {vertex}, {state.label}"
    return {"max_error": worst, "where": where, "vertices": compared, "left_out": left_out}


def _mistake_names(mistakes: Sequence[Mistake]) -> list[str]:
    """Ids, numbered where one id has several forms (e.g. two hard-coded light positions)."""
    total = Counter(m.id for m in mistakes)
    seen: Counter[str] = Counter()
    names = []
    for m in mistakes:
        seen[m.id] += 1
        names.append(m.id if total[m.id] == 1 else f"{m.id} #{seen[m.id]}")
    return names


def load_known_gaps(path: Path) -> dict[tuple[int, str], str]:
    """(exercise, mistake name) -> why that mistake costs less than a tenth there."""
    if not path.is_file():
        return {}
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        return {(int(g["exercise"]), str(g["mistake"])): str(g["reason"]) for g in data.get("gap", [])}
    except (OSError, KeyError, TypeError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise SceneError(f"{path}: {exc}") from exc


def judge_mistake(
    report: Report, mistake: Mistake, gap: str | None = None
) -> tuple[str, str, dict[str, Any]]:
    """The verdict on a built-in mistake graded on its exercise. `gap` is the reason it is listed
    as a known gap, if it is: then losing less than a tenth is reported, not failed."""
    exercise = report.exercises[0]
    lost = round(exercise.max_score - exercise.score, 2)
    named = exercise.mistake
    names = {named.id, *named.alternatives} if named else set()
    said = f"named {named.id}" if named else "named no mistake"
    if named and mistake.id not in names:
        said += f" (not {mistake.id})"
    details = {"score": exercise.score, "max_score": exercise.max_score, "named": sorted(names)}
    if report.status != STATUS_GRADED:
        return FAIL, f"status {report.status}: {report.compile.explanation or report.compile.log}", details
    if lost <= 0:
        message = f"full marks: equivalent under exercise {exercise.exercise}'s variants"
        if gap is not None:
            message += f" (listed in {KNOWN_GAPS} as a known gap: remove it)"
        return EQUIVALENT, message, details
    if lost < MISTAKE_MIN_LOSS * exercise.max_score - 1e-9:
        message = (
            f"loses only {format_points(lost)} of {format_points(exercise.max_score)} points, "
            f"less than a tenth; {said}"
        )
        if gap is not None:
            return KNOWN_GAP, f"{message}. Known gap: {gap}", details
        return FAIL, message, details
    message = f"loses {format_points(lost)} of {format_points(exercise.max_score)}; {said}"
    if gap is not None:
        message += f" (listed in {KNOWN_GAPS} as a known gap: remove it)"
    return PASS, message, details


def _exercise_results(
    grader: Grader,
    exercise: Exercise,
    widget: Widget,
    store: _Goldens,
    known_gaps: dict[tuple[int, str], str],
    names: list[str],
) -> Iterator[SelftestResult]:
    """The reference's full marks, its render against the golden, the oracle against GL, and
    every known mistake's loss, on one exercise."""
    number = exercise.number
    reference = exercise.reference.name
    report = _grade(grader, exercise.reference_source, reference, [number], widget, images=True)
    ok, message = _full_marks(report)
    elapsed = report.timing.get("total", 0.0)
    yield SelftestResult("reference", number, reference, PASS if ok else FAIL, message, elapsed)

    started = time.perf_counter()
    outcome, message, details = store.check(number, report.images.get(f"ex{number}_student"))
    yield SelftestResult(
        "golden", number, f"ex{number}.png", outcome, message, time.perf_counter() - started, details
    )
    yield _oracle_result(grader, exercise, widget)

    for mistake, name in zip(grader.mistakes, names, strict=True):
        source = mistake.source_for(exercise)
        if source is None:
            continue
        started = time.perf_counter()
        report = _grade(grader, source, f"{mistake.id}.vert", [number], widget)
        gap = known_gaps.get((number, name))
        outcome, message, details = judge_mistake(report, mistake, gap)
        if outcome == EQUIVALENT:
            # Full marks is equivalence only if no state the program could set tells them apart.
            differs = probe_difference(grader, exercise, source, widget)
            if differs is not None:
                outcome = KNOWN_GAP if gap is not None else FAIL
                message = (
                    f"full marks, but not equivalent: {differs}, and no variant of exercise {number} "
                    f"shows it. Add a variant that does{'' if gap is None else f'. Known gap: {gap}'}"
                )
        yield SelftestResult(
            "mistake", number, name, outcome, message, time.perf_counter() - started, details
        )


PROBE = {
    "name": "probe",
    "count": 8,
    "angle_y": [-150.0, 150.0],
    "angle_x": [-45.0, 45.0],
    "rotate": [30.0, 150.0],
    "scale": [0.35, 1.9],
    "model_ambient": [0.25, 0.7],
    "model_specular": [0.3, 0.9],
    "model_shininess": [3.0, 40.0],
    "light_position": [[-2.0, 2.0], [-0.8, 2.0], [-0.5, 2.0]],
    "light_color": [0.25, 1.0],
    "ambient_light": [0.05, 0.45],
}
"""States beyond any exercise's variants, everything the program can set moved at once: where a
mistake and the reference are told apart if anything tells them apart."""


def probe_difference(grader: Grader, exercise: Exercise, source: str, widget: Widget) -> str | None:
    """Where a mistake's outputs differ from the reference's under the probe states, in words;
    None where they are the same everywhere."""
    probing = replace(exercise, variants=(PROBE,))
    seed = grader.settings.seed
    for state in variant_states(probing, grader.scene, seed, widget.floor_wall_material, widget.key_moves):
        for obj in OBJECTS:
            mine = grader.known_outputs(source, state, obj)
            theirs = grader.known_outputs(exercise.reference_source, state, obj)
            colors = np.abs(np.clip(mine[0], 0, 1) - np.clip(theirs[0], 0, 1))
            positions = np.abs(mine[1] - theirs[1])
            if not (
                np.nan_to_num(colors, nan=1.0).max() <= 0.5 / 255
                and np.nan_to_num(positions, nan=1.0).max() <= 1e-4
            ):
                return f"its outputs differ from the reference's on the {obj} in {state.describe()}"
    return None


def _oracle_result(grader: Grader, exercise: Exercise, widget: Widget) -> SelftestResult:
    started = time.perf_counter()
    agreement = oracle_agreement(grader, exercise, widget, grader.settings.seed)
    ok = agreement["max_error"] < ORACLE_TOLERANCE
    message = (
        f"max |oracle - GL| (less a branch's slack) = {agreement['max_error']:.2g} "
        f"over {agreement['vertices']} vertices "
        f"({agreement['left_out']} on a branch left out)"
    )
    if not ok:
        message += f", at {agreement['where']}"
    return SelftestResult(
        "oracle",
        exercise.number,
        "agrees with the reference",
        PASS if ok else FAIL,
        message,
        time.perf_counter() - started,
        agreement,
    )


def run_selftest(
    grader: Grader,
    *,
    exercises: Sequence[int] | None = None,
    widget: Widget | None = None,
    goldens: Path = DEFAULT_GOLDENS,
    update_goldens: bool = False,
    known_gaps: dict[tuple[int, str], str] | None = None,
    on_result: Callable[[SelftestResult], None] | None = None,
) -> Selftest:
    """Runs every check on `grader` (its settings' seed); `on_result` sees each as it is done.
    `known_gaps` (default: the goldens folder's known_gaps.toml) names mistakes allowed to lose
    less than a tenth, with the reason."""
    if known_gaps is None:
        known_gaps = load_known_gaps(goldens / KNOWN_GAPS)
    widget = widget or load_default_widget()
    seed = grader.settings.seed
    numbers = sorted(exercises) if exercises else sorted(grader.exercises)
    store = _Goldens(goldens, grader, update_goldens)
    results: list[SelftestResult] = []

    def record(result: SelftestResult) -> None:
        results.append(result)
        if on_result is not None:
            on_result(result)

    names = _mistake_names(grader.mistakes)
    for number in numbers:
        for result in _exercise_results(grader, grader.exercises[number], widget, store, known_gaps, names):
            record(result)

    if not exercises or set(numbers) == set(grader.exercises):
        final = grader.exercises[max(grader.exercises)]
        report = _grade(grader, final.reference_source, final.reference.name, numbers, widget)
        ok, message = _full_marks(report)
        name = f"{final.reference.name} on exercises {numbers[0]}-{numbers[-1]}"
        record(
            SelftestResult(
                "reference", None, name, PASS if ok else FAIL, message, report.timing.get("total", 0.0)
            )
        )
    if update_goldens:
        store.write_manifest()
    return Selftest(grader.gl.info, seed, results)

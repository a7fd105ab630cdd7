"""Run time against error: grades the corpus in scenes/corpus/ under settings that trade time
for accuracy, against a ground truth made with the most expensive settings, and measures the
targets of a warm worker and of a batch.

    grader bench [--out docs] [--quick]

Every configuration grades sources it has never seen (a unique comment is appended), so each
pays the driver's compile as a new student's shader does.
"""

from __future__ import annotations

import cProfile
import io
import json
import pstats
import random
import statistics
import time
import tomllib
import uuid
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from grader.cpus import process_cpus
from grader.engine.host import find_light_uniforms, make_draw
from grader.engine.scene import DRAWN
from grader.grading.grader import Grader
from grader.grading.pool import GradeJob, WorkerPool, warm_up_jobs
from grader.report.records import Report
from grader.selfcheck.coldstart import cold_rows, cold_starts
from grader.settings import DEFAULT_SCENES, Settings
from grader.submission.source import Source
from grader.submission.widget import Widget, parse_widget

CORPUS = DEFAULT_SCENES / "corpus"
FINAL_WIDGET = {
    "floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100},
    "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]},
}


@dataclass(frozen=True)
class Case:
    name: str
    source: str
    exercises: tuple[int, ...]
    widget: dict[str, Any]


def load_cases(limit: int | None = None) -> list[Case]:
    """The corpus, less the shaders whose grading does not depend on the settings (compile
    errors) or that only measure the time limit (endless loops); `limit` of them, spread over it."""
    entries = tomllib.loads((CORPUS / "corpus.toml").read_text(encoding="utf-8"))["shader"]
    cases = [
        Case(
            e["file"],
            (CORPUS / e["file"]).read_text(encoding="utf-8"),
            tuple(e["exercises"]),
            e.get("widget", {}),
        )
        for e in entries
        if e.get("mistake") not in ("compile_error", "endless_loop")
    ]
    if not limit or limit >= len(cases):
        return cases
    # Spread over the corpus (its correct shaders come first): a quick run has mistakes too.
    return [cases[i * len(cases) // limit] for i in range(limit)]


def _fresh(source: str) -> Source:
    return Source(f"{source}\n// {uuid.uuid4()}\n", "bench.vert")


@dataclass(frozen=True)
class Run:
    label: str
    settings: Settings
    seconds_per_submission: float
    reports: dict[str, Report]


# Passes over the corpus per timing; the fastest is kept, since one pass (2 s) can meet a
# moment of load on a shared machine (a pass's time only ever grows with noise).
PASSES = 3


def run_configurations(
    configurations: list[tuple[str, Settings]], cases: list[Case], passes: int = PASSES
) -> list[Run]:
    """Grades the corpus `passes` times under each configuration, each in its own warm grader,
    each source new each time. The passes take turns across the configurations, so that a
    spell of load on the machine falls on one pass of several rather than on every pass of
    one; each configuration's time is its fastest pass's. Grading is deterministic: every pass
    gives the same grades."""
    with ExitStack() as stack:
        graders = [stack.enter_context(Grader(settings)) for _, settings in configurations]
        for grader in graders:
            grader.warm()
        reports: list[dict[str, Report]] = [{} for _ in configurations]
        times: list[list[float]] = [[] for _ in configurations]
        for _ in range(passes):
            for grader, mine, spent in zip(graders, reports, times, strict=True):
                started = time.perf_counter()
                for case in cases:
                    mine[case.name] = grader.grade(
                        _fresh(case.source), case.exercises, parse_widget(case.widget or None)
                    )
                spent.append(time.perf_counter() - started)
    return [
        Run(label, settings, min(spent) / len(cases), mine)
        for (label, settings), mine, spent in zip(configurations, reports, times, strict=True)
    ]


def errors(run: Run, truth: Run) -> dict[str, float]:
    """How far a run's grades are from the ground truth's."""
    score_error: list[float] = []
    verdicts = checks = disagree_checks = 0
    for name, report in run.reports.items():
        for mine, theirs in zip(report.exercises, truth.reports[name].exercises, strict=True):
            score_error.append(abs(mine.score - theirs.score))
            verdicts += (mine.score == mine.max_score) != (theirs.score == theirs.max_score)
            theirs_by_name = {c.name: c.passed for c in theirs.checks}
            for check in mine.checks:
                if check.name in theirs_by_name:
                    checks += 1
                    disagree_checks += check.passed != theirs_by_name[check.name]
    return {
        "mean_score_error": statistics.fmean(score_error),
        "max_score_error": max(score_error),
        "exercise_verdicts_flipped": verdicts / len(score_error),
        "check_verdicts_flipped": disagree_checks / max(checks, 1),
    }


def configurations(quick: bool) -> list[tuple[str, Settings]]:
    base = Settings()
    sweep: list[tuple[str, Settings]] = [("default (256 px, no MSAA, variants x1, images, tolerant)", base)]
    sizes = (64, 512) if quick else (32, 64, 128, 512)
    sweep += [(f"image {n} px", replace(base, image_size=n)) for n in sizes]
    sweep += [("MSAA 4x", replace(base, msaa_samples=4))]
    scales = (0.17,) if quick else (0.17, 0.25, 0.5, 1.5)
    sweep += [(f"variants x{s:g}", replace(base, variant_scale=s)) for s in scales]
    sweep += [("samples alone (no images)", replace(base, image_checks=False))]
    sweep += [(f"image compare: {m}", replace(base, image_compare=m)) for m in ("exact", "mean")]
    return sweep


# Twice the states of the sweep's largest, so that no setting is measured against its own states.
GROUND_TRUTH = Settings(image_size=512, msaa_samples=4, variant_scale=3.0)


def floor_seconds(grader: Grader, cases: list[Case], passes: int = PASSES) -> float:
    """The bare floor per shader: one compile, one capture and one draw of a new source."""
    return min(_floor_pass(grader, cases) for _ in range(passes))


def _floor_pass(grader: Grader, cases: list[Case]) -> float:
    state = grader.states(grader.exercises[2], Widget(), grader.settings.seed)[0]
    started = time.perf_counter()
    for case in cases:
        program = grader.gl.compile(_fresh(case.source).text)
        lights = find_light_uniforms(program.interface, grader.scene)
        draws = [make_draw(program.interface, grader.scene, state, obj, lights) for obj in DRAWN]
        # The capture a grading makes: of Patricio's distinct vertices (Scene.samples).
        grader.gl.capture(
            program, make_draw(program.interface, grader.scene, state, "figure", lights, distinct=True)
        )
        grader.gl.render(program, draws, grader.scene.clear_color)
        grader.gl.forget(program)
    return (time.perf_counter() - started) / len(cases)


def own_widget(rng: random.Random, widget: dict[str, Any]) -> dict[str, Any]:
    """`widget` with a floor and wall material and key moves of a student's own choosing."""
    step = round(rng.uniform(0.05, 0.5), 2)
    return {
        **widget,
        "floor_wall_material": {
            "amb": [round(rng.uniform(0, 0.3), 2) for _ in range(3)],
            "diff": [round(rng.uniform(0, 1), 2) for _ in range(3)],
            "spec": [round(rng.uniform(0, 1), 2) for _ in range(3)],
            "shin": rng.choice([5, 10, 20, 50, 100]),
        },
        "key_moves": {"K": [-step, 0, 0], "L": [step, 0, 0]},
    }


def batch_seconds(cases: list[Case], jobs: int, passes: int = PASSES, own_widgets: bool = False) -> float:
    """Wall time per shader of one batch through the warm worker pool: the corpus `passes`
    times over, every source new, as a class of that many students. With `own_widgets`, each
    student has chosen their own floor material and key moves, so that the variants of
    exercises 3-6 and their reference side are new for every one."""
    settings = Settings()
    rng = random.Random(settings.seed)
    with WorkerPool(settings, jobs=jobs) as pool:
        # Every exercise's reference side once per worker, as far as the pool spreads the jobs
        # (a worker that has one answers its copy at once and takes the next).
        warm = [pool.submit(job) for job in warm_up_jobs(settings) * jobs]
        for future in warm:
            future.result()
        started = time.perf_counter()
        futures = [
            pool.submit(
                GradeJob(
                    _fresh(c.source), c.exercises, own_widget(rng, c.widget) if own_widgets else c.widget
                )
            )
            for _ in range(passes)
            for c in cases
        ]
        for future in futures:
            future.result()
        return (time.perf_counter() - started) / len(futures)


def diagnosis_share(grader: Grader, cases: list[Case]) -> dict[str, float]:
    """What naming the mistake adds to a failing grading: the diagnosis' time over the rest of
    the grading's, for each corpus shader graded on its exercises that loses points (median and
    worst), and the same for it graded on all six (most of them far off on the others)."""
    found: dict[str, float] = {}
    for label, exercises in (("own", None), ("all_six", ())):
        shares = []
        for case in cases:
            report = grader.grade(
                _fresh(case.source), case.exercises if exercises is None else None, parse_widget(case.widget)
            )
            spent = report.timing.get("diagnosis", 0.0)
            if report.status == "graded" and report.score < report.max_score:
                shares.append(spent / (report.timing["total"] - spent))
        found[f"diagnosis_share_{label}_median"] = statistics.median(shares)
        found[f"diagnosis_share_{label}_max"] = max(shares)
    return found


def targets(cases: list[Case], passes: int = PASSES) -> tuple[dict[str, float], str]:
    results: dict[str, float] = {}
    with Grader() as grader:
        grader.warm()
        results["floor_s"] = floor_seconds(grader, cases, passes)
        final = (CORPUS / "correct" / "ex6_final.vert").read_text()
        widget = parse_widget(FINAL_WIDGET)
        times = []
        for _ in range(9):
            started = time.perf_counter()
            grader.grade(_fresh(final), None, widget)
            times.append(time.perf_counter() - started)
        results["one_shader_all_six_median_s"] = statistics.median(times)
        references = {n: e.reference_source for n, e in grader.exercises.items()}
        times = []
        for _ in range(7):
            started = time.perf_counter()
            for number, source in references.items():
                grader.grade(_fresh(source), [number], widget)
            times.append(time.perf_counter() - started)
        results["six_distinct_shaders_median_s"] = statistics.median(times)
        results.update(diagnosis_share(grader, cases))
        profiler = cProfile.Profile()
        profiler.enable()
        grader.grade(_fresh(final), None, widget)
        profiler.disable()
        out = io.StringIO()
        pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(12)
    for jobs in sorted({1, process_cpus()}):
        results[f"batch_jobs{jobs}_s_per_shader"] = batch_seconds(cases, jobs, passes)
    jobs = process_cpus()
    results[f"batch_own_widgets_jobs{jobs}_s_per_shader"] = batch_seconds(
        cases, jobs, passes, own_widgets=True
    )
    results.update({f"cold_{k}": v for k, v in cold_starts(results["floor_s"], runs=passes).items()})
    return results, out.getvalue()


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(10, 5), dpi=110)
    markers = "osD^vP*Xhp<>dH8"
    for i, row in enumerate(rows):
        default = row["label"].startswith("default")
        axis.scatter(
            row["ms"],
            row["mean_score_error"],
            s=110 if default else 45,
            edgecolors="black" if default else "none",
            zorder=3 if default else 2,
            marker=markers[i % len(markers)],
            label=f"{row['label']} ({row['ms']:.0f} ms, {row['mean_score_error']:.3f})",
        )
    axis.set_yscale("symlog", linthresh=1e-3)
    axis.set_xlabel("grading time per submission (ms, warm worker, new source)")
    axis.set_ylabel("mean |score - ground truth| per exercise\n(points of 10, symlog)")
    axis.set_title("Run time against error")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def run_bench(out: Path, quick: bool = False) -> str:
    cases = load_cases(12 if quick else None)
    passes = 1 if quick else PASSES
    # The targets first: measured after the sweep (fourteen graders made and closed, their
    # reports kept), the all-six median came out at 94 ms against ~65 ms before it; the cause
    # was not found (not the garbage collector: freezing it changes nothing).
    measured, profile = targets(cases, passes)
    truth, *runs = run_configurations(
        [("ground truth (512 px, MSAA 4x, variants x3)", GROUND_TRUTH), *configurations(quick)], cases, passes
    )
    rows = []
    for run in runs:
        rows.append({"label": run.label, "ms": 1000 * run.seconds_per_submission, **errors(run, truth)})
    rows.append({"label": truth.label, "ms": 1000 * truth.seconds_per_submission, **errors(truth, truth)})
    out.mkdir(parents=True, exist_ok=True)
    plot(rows, out / "bench.png")
    (out / "bench.json").write_text(json.dumps({"rows": rows, "targets": measured}, indent=2) + "\n")
    lines = [
        "| setting | ms per submission | mean score error | max score error "
        "| exercise verdicts flipped | check verdicts flipped |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['label']} | {row['ms']:.0f} | {row['mean_score_error']:.3f} "
            f"| {row['max_score_error']:.2f} | "
            f"{row['exercise_verdicts_flipped']:.1%} | {row['check_verdicts_flipped']:.1%} |"
        )
    floor = measured["floor_s"]
    lines += [
        "",
        "| target | measured | goal |",
        "|---|---|---|",
        f"| bare floor per shader (compile + capture + draw) | {floor * 1000:.0f} ms | |",
    ]
    for key, value in measured.items():
        if key.startswith("batch_"):
            workers = key.removesuffix("_s_per_shader").rpartition("jobs")[2]
            own = "own_widgets" in key
            lines.append(
                f"| batch through {workers} warm worker(s), {passes}x the corpus"
                f"{', each student with their own widget values' if own else ''}, wall time per shader "
                f"| {value * 1000:.0f} ms = {value / floor:.2f}x the floor "
                f"| {'(not a target)' if own else '<= 1.5x (stretch 1.2x)'} |"
            )
    lines.append(
        "| one shader, all six exercises, warm (median) "
        f"| {measured['one_shader_all_six_median_s'] * 1000:.0f} ms | <= 100 ms |"
    )
    lines.append(
        "| six distinct shaders, one per exercise (median) "
        f"| {measured['six_distinct_shaders_median_s'] * 1000:.0f} ms | <= 350 ms |"
    )
    for label, what in (("own", "on the exercises each is written for"), ("all_six", "on all six exercises")):
        lines.append(
            f"| naming the mistake of a failing grading (the corpus {what}), time added to the rest "
            f"| median +{measured[f'diagnosis_share_{label}_median']:.0%}, "
            f"worst +{measured[f'diagnosis_share_{label}_max']:.0%} | <= +50% (median) |"
        )
    lines += cold_rows(measured)
    lines += [
        "",
        "Where the time of one all-six grading goes (cProfile, by own time):",
        "",
        "```",
        profile.strip(),
        "```",
    ]
    return "\n".join(lines) + "\n"

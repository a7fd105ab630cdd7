"""Measures what docs/accuracy.md reports and rewrites it:

    .venv/bin/python scripts/accuracy.py

- the oracle's agreement with the reference shaders, per exercise;
- the mutation score per exercise (the same run as `grader mutants`);
- how many samples each variant leaves out as too sensitive to judge;
- how often the grader names the right mistake on the corpus in scenes/corpus/.
"""

from __future__ import annotations

import time
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np

from grader import Grader, Settings, decode_source, parse_widget
from grader.engine.scene import OBJECTS
from grader.explain.knobs import KNOBS
from grader.grading.compare import UNSTABLE
from grader.oracle import branch_slack
from grader.selfcheck.bench import diagnosis_share, load_cases
from grader.selfcheck.mutants import CORRECT_WIDGET, run_mutants

ROOT = Path(__file__).resolve().parent.parent


def oracle_agreement(grader: Grader) -> list[str]:
    rows = [
        "| exercise | variants | vertices compared | max colour difference "
        "| max off a branch's slack | max position difference |",
        "|---|---|---|---|---|---|",
    ]
    widget = parse_widget(CORRECT_WIDGET)
    for number, exercise in sorted(grader.exercises.items()):
        states = grader.states(exercise, widget, grader.settings.seed)
        worst_colour = worst_beyond = worst_position = 0.0
        compared = 0
        for state in states:
            for obj in OBJECTS:
                colours, positions = grader.known_outputs(exercise.reference_source, state, obj)
                lighting = grader.lighting(state, obj)
                defined = np.isfinite(lighting.sensitivity)
                difference = np.abs(colours - lighting.color).max(axis=1)[defined]
                worst_colour = max(worst_colour, float(difference.max()))
                beyond = difference - branch_slack(lighting)[defined]
                worst_beyond = max(worst_beyond, float(beyond.max()))
                scale = 1.0 + np.abs(lighting.position[:, 3:])
                worst_position = max(
                    worst_position, float((np.abs(positions - lighting.position) / scale).max())
                )
                compared += int(lighting.weight[defined].sum())  # drawn vertices
        rows.append(
            f"| {number} | {len(states)} | {compared} | {worst_colour:.1e} | {max(worst_beyond, 0):.1e} "
            f"| {worst_position:.1e} |"
        )
    return rows


def left_out(grader: Grader) -> list[str]:
    rows = ["| exercise | variant | samples | left out |", "|---|---|---|---|"]
    widget = parse_widget(CORRECT_WIDGET)
    for number, exercise in sorted(grader.exercises.items()):
        counts: Counter[str] = Counter()
        totals: Counter[str] = Counter()
        for state in grader.states(exercise, widget, grader.settings.seed):
            for obj in OBJECTS:
                lighting = grader.lighting(state, obj)
                counts[state.variant] += int(lighting.weight[lighting.sensitivity > UNSTABLE].sum())
                totals[state.variant] += int(lighting.weight.sum())
        rows.extend(f"| {number} | {v} | {totals[v]} | {counts[v]} |" for v in totals)
    return rows


def mutation(grader: Grader) -> list[str]:
    results = run_mutants(grader)
    rows = ["| exercise | mutants | killed | equivalent | survivors |", "|---|---|---|---|---|"]
    for number in sorted({r.exercise for r in results}):
        mine = [r for r in results if r.exercise == number]
        verdicts = Counter(r.verdict for r in mine)
        rows.append(
            f"| {number} | {len(mine)} | {verdicts['killed']} | {verdicts['equivalent']} | "
            f"{verdicts['survivor']} |"
        )
    reasons = sorted(
        {
            f"- exercise {r.exercise}: *{r.mutant.description}*: {r.reason}"
            for r in results
            if r.verdict == "equivalent"
        }
    )
    return rows + ["", "Equivalent mutants and why:", "", *reasons]


def naming(grader: Grader) -> tuple[list[str], str]:
    corpus = tomllib.loads((ROOT / "scenes" / "corpus" / "corpus.toml").read_text())["shader"]
    rows = ["| shader | exercise | expected | named | right |", "|---|---|---|---|---|"]
    right = total = 0
    for entry in (e for e in corpus if e["expect"] == "mistake"):
        path = ROOT / "scenes" / "corpus" / entry["file"]
        report = grader.grade(
            decode_source(path.read_bytes(), path.name), entry["exercises"], parse_widget(entry.get("widget"))
        )
        for exercise in report.exercises:
            if report.status in ("compile_error", "timeout"):
                named = [
                    report.status.replace("compile_error", "compile_error").replace("timeout", "endless_loop")
                ]
            else:
                named = [exercise.mistake.id, *exercise.mistake.alternatives] if exercise.mistake else ["-"]
            hit = bool({entry["mistake"], *entry.get("also_accept", ())} & set(named))
            right += hit
            total += 1
            rows.append(
                f"| {entry['file']} | {exercise.exercise} | {entry['mistake']} | {' / '.join(named)} | "
                f"{'yes' if hit else 'no'} |"
            )
    return rows, f"{right} of {total} ({100 * right / total:.0f}%)"


def knob_table(grader: Grader) -> list[str]:
    """Each knob of the diagnosis' model: what it changes, whether a value is fitted, and what it
    costs in each exercise (the owning check of its concept, from the exercise files)."""
    numbers = sorted(grader.exercises)
    rows = [
        "| mistake | model | fitted | concept | " + " | ".join(f"ex{n}" for n in numbers) + " |",
        "|---|---|---|---|" + "---|" * len(numbers),
    ]
    for knob in KNOBS:
        changes = ", ".join(f"{k}={v}" for k, v in knob.changes.items()) or "-"
        costs = []
        for number in numbers:
            owner = grader.exercises[number].owner(knob.concept)
            if not knob.priced:
                costs.append("checks as they are")
            else:
                costs.append(f"{owner.name} {owner.points:g}" if owner else "not named")
        rows.append(
            f"| {knob.id} | {changes} | {knob.fitted or '-'} | {knob.concept} | " + " | ".join(costs) + " |"
        )
    return rows


def main() -> None:
    started = time.perf_counter()
    with Grader(Settings(time_limit_s=4.0)) as grader:
        agreement = oracle_agreement(grader)
        unstable = left_out(grader)
        mutants = mutation(grader)
        named_rows, named = naming(grader)
        knobs = knob_table(grader)
        grader.warm()
        share = diagnosis_share(grader, load_cases())
        driver = grader.gl.info
    text = f"""# Accuracy

Every figure here is measured by `.venv/bin/python scripts/accuracy.py` (it rewrites this file),
on {driver["GL_RENDERER"]}, {driver["GL_VERSION"]}, seed {Settings().seed}; the run took
{time.perf_counter() - started:.0f} s. The tests in `tests/test_accuracy.py`, `tests/test_stress.py`
and `tests/test_corpus.py` assert the same properties on every CI run.

## The oracle agrees with the reference shaders

`grader/oracle.py` is the lab's formula in float64 numpy, fed the same scene data. On every variant
of every exercise, over Patricio, the floor and the wall (vertices where the formula is defined):

{chr(10).join(agreement)}

Position differences are relative to 1 + |w|. Where the formula branches (dot(N, L) or
dot(R, V) within 1e-6 of 0, e.g. a grazing light), float32 and float64 can take different sides
of a guard: the colour then differs by as much as the sample's sensitivity (how far its colour
moves under perturbations of 1e-4), which is also the slack the grader gives it. The column
"max off a branch's slack" takes that sensitivity off at such samples only (`branch_slack` in
`grader/oracle.py`); `tests/test_accuracy.py` and `grader selftest` require it under 1e-4.

## Mutation score

Mutants derived automatically from each reference shader (`grader mutants`; the full list with
every mutant's score is in [mutants.md](mutants.md)):

{chr(10).join(mutants)}

## Samples left out as too sensitive to judge

A sample is left out when its reference colour moves by more than {UNSTABLE} under perturbations
of 1e-4 of its normal, light and view directions or of its shininess (it sits on a branch of the
formula), or where the formula is undefined. Every other sample gets a slack of 1.5/255 plus 3x
its sensitivity. On the lab's scene:

{chr(10).join(unstable)}

The stress tests (`tests/test_stress.py`: random scenes, scales 1e-3 to 1e3, shininess 0 to 10,000,
grazing lights, a light on a vertex, zero-length normals) are where samples get left out.

## Mistakes named, and what they cost

A mistake is named only when the lighting model of `grader/explain/model.py` with its knob turned
(its value fitted from the student's outputs where it has one, by least squares from a few
starts) reproduces **every** captured sample of every variant drawn for the exercise, the ones
the student got right included, within the checks' own tolerance and pass fraction. Knobs are
tried one at a time in the order below (simplest first, so the name does not depend on the seed),
then in pairs; the first that explains is the name. When none does, the report names nothing and
grading is as the checks say. An explained mistake costs the points of the check that owns its
concept (`owns` in `scenes/exercises/exN.toml`) and no other: the other checks are judged against
the explaining model, which reproduces them. Knobs that mean the work is missing (no specular
term, the untouched skeleton) name the mistake and leave every check's verdict as it is.

{chr(10).join(knobs)}

`tests/test_explain.py` grades a shader of our own for every knob (and pairs, and shaders no knob
explains) through GL; `tests/test_diagnosis.py` does the same on the numpy fake engine.

What the diagnosis costs, measured here on a warm grader (the same row as `grader bench`): the
time spent naming the mistake over the rest of a failing grading's, for each corpus shader that
loses points, graded on the exercises it is written for: median
+{share["diagnosis_share_own_median"]:.0%}, worst +{share["diagnosis_share_own_max"]:.0%}; graded on
all six exercises (most far off on the others, where the search goes through pairs and fits
before it says nothing explains them): median +{share["diagnosis_share_all_six_median"]:.0%}, worst
+{share["diagnosis_share_all_six_max"]:.0%}. A worker's first failing grading of an exercise also
stacks the scene data of its draws (~25 ms, once per process).

On the corpus of student-like shaders with one mistake each (`scenes/corpus/corpus.toml`), the
name the grader gives is the right one **{named}** of the time. A compile error counts as named
when the report's status is `compile_error`; an endless loop when it is `timeout`. Where two
mistakes give the same outputs (reflect(L, N) and a flipped V both negate R.V), both are named.

{chr(10).join(named_rows)}

## Determinism

The same input with the same seed gives a byte-identical JSON report, timing fields aside, from the
same process or a fresh one: `tests/test_grader.py::test_a_fresh_grader_gives_the_same_report`.
"""
    (ROOT / "docs" / "accuracy.md").write_text(text, encoding="utf-8")
    print(f"docs/accuracy.md written; mistakes named {named}")


if __name__ == "__main__":
    main()

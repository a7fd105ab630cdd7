"""Which mistake explains what the student's shader computed: the model of `model` with one knob
turned (then two), its value fitted where it has one, held against every captured sample of
every draw of the exercise, the ones the student got right included, within the checks'
tolerance. The first that explains, in the stated order (simplest first), is the name; when
none does, there is none."""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np

from grader.engine.scene import DRAWN
from grader.explain.knobs import KNOBS, Knob
from grader.explain.model import Knobs, Stack, colors, positions, stack
from grader.grading.capture import StudentRun
from grader.grading.compare import PASS_FRACTION, POSITION_TOLERANCE, UNSTABLE, color_tolerance
from grader.grading.exercises import Exercise
from grader.grading.reference import ReferenceSide, canonical
from grader.i18n import N_, Message, Point

# Rows a candidate is tried on first (half where the student differs from the reference):
# most candidates are turned down there, on a fiftieth of the rows.
PROBE_ROWS = 120
PROBE_AGREEMENT = 0.9
# Knobs kept for pairs: those that bring the probe closest to the student's outputs, and of
# the fitted ones, the closest few, each fitted again with the closest plain partners.
PAIR_CANDIDATES = 6
FITTED_PAIRS = 2
# Half the probe is rows the student gets right; one of two mistakes alone leaves those right
# and some of the others: when no single knob gets this much of the probe, no pair is tried.
PAIR_PROMISE = 0.6
# Where fitted lights start: the handouts' lights, the one the exercise sets, the origin.
LIGHT_STARTS = (
    (1.0, 1.0, 1.0),
    (1.0, 0.0, 1.0),
    (0.0, 1.0, -1.0),
    (1.0, 0.0, -1.0),
    (-1.0, 0.0, 1.0),
    (0.0, 0.0, 5.0),
)
COLOR_STARTS = ((1.0, 1.0, 1.0), (0.8, 0.8, 0.8), (0.5, 0.5, 0.5))
AMBIENT_STARTS = ((0.2, 0.2, 0.2), (0.1, 0.1, 0.1), (0.4, 0.4, 0.4))
SHININESS_STARTS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0)


@dataclass(frozen=True)
class Turned:
    """A knob as it explained the outputs, with its fitted value."""

    knob: Knob
    value: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Explanation:
    turned: tuple[Turned, ...]
    agreement: float
    """Weighted fraction of the judged samples (colours and positions) the model reproduces."""
    alternatives: tuple[str, ...] = ()
    """Other single knobs that reproduce the outputs as well (reflect(L, N) and a flipped V)."""


@dataclass
class Evidence:
    """Every captured sample of an exercise's draws, the student's and the reference's, as rows."""

    rows: Stack
    student_colors: np.ndarray
    student_positions: np.ndarray
    reference_colors: np.ndarray  # the model with no knob turned
    reference_positions: np.ndarray
    tolerance: np.ndarray
    judged: np.ndarray  # stable in the reference: what the checks judge
    weight: np.ndarray

    def color_verdicts(
        self, model: np.ndarray, rows: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per row, whether the model's colour is the student's, and whether it is judged there
        (the reference judges it and the model defines it: GLSL leaves some undefined)."""
        student, tolerance, judged = self.student_colors, self.tolerance, self.judged
        if rows is not None:
            student, tolerance, judged = student[rows], tolerance[rows], judged[rows]
        defined = judged & np.isfinite(model).all(axis=1)
        with np.errstate(invalid="ignore"):
            ok = np.abs(np.clip(student, 0, 1) - np.clip(model, 0, 1)).max(axis=1) <= tolerance
        return ok, defined

    def color_agreement(self, model: np.ndarray, rows: np.ndarray | None = None) -> float:
        ok, defined = self.color_verdicts(model, rows)
        weight = self.weight if rows is None else self.weight[rows]
        total = weight[defined].sum()
        return float(weight[defined & ok].sum() / total) if total else 0.0

    def position_agreement(self, model: np.ndarray) -> float:
        difference = np.abs(self.student_positions - model)
        if float(difference.max()) <= POSITION_TOLERANCE:  # the usual case, in one reduction
            return 1.0
        error = difference.max(axis=1)
        ok = error <= POSITION_TOLERANCE * (1.0 + np.abs(model[:, 3]))
        return float(self.weight[ok].sum() / self.weight.sum())


@dataclass(frozen=True)
class _Scene:
    """The reference side of some draws, stacked: the same for every submission drawn there."""

    rows: Stack
    reference_colors: np.ndarray
    reference_positions: np.ndarray
    tolerance: np.ndarray
    judged: np.ndarray
    weight: np.ndarray


def gather(ref: ReferenceSide, run: StudentRun, states: list[Any]) -> Evidence | None:
    """The evidence of the draws captured for these states in the run's light space."""
    draws, keys, found = [], [], []
    for state in states:
        for drawn in DRAWN:
            key = (canonical(state, drawn), drawn, run.space if run.lights.position else "")
            captured = run.captures.outputs.get(key)
            if captured is not None and key not in keys:
                keys.append(key)
                draws.append((state, drawn))
                found.append(captured)
    if not draws:
        return None

    def make() -> _Scene:
        lightings = [ref.lighting(state, drawn) for state, drawn in draws]
        rows = stack(ref.scene, draws)
        return _Scene(
            rows=rows,
            reference_colors=colors(rows, Knobs()),
            reference_positions=positions(rows, Knobs()),
            tolerance=np.concatenate([color_tolerance(lighting) for lighting in lightings]),
            judged=np.concatenate([lighting.sensitivity <= UNSTABLE for lighting in lightings]),
            weight=np.concatenate([ref.scene.samples(drawn).weight for _, drawn in draws]).astype(np.float64),
        )

    shared: _Scene = ref.kept(("explain", tuple(keys)), make)
    return Evidence(
        rows=shared.rows,
        student_colors=np.concatenate([c[0] for c in found]).astype(np.float64),
        student_positions=np.concatenate([c[1] for c in found]).astype(np.float64),
        reference_colors=shared.reference_colors,
        reference_positions=shared.reference_positions,
        tolerance=shared.tolerance,
        judged=shared.judged,
        weight=shared.weight,
    )


def explain(
    ref: ReferenceSide, exercise: Exercise, run: StudentRun, states: list[Any], deadline: float
) -> Explanation | None:
    """The simplest mistake (one knob, else two) that reproduces the student's outputs, or None."""
    evidence = gather(ref, run, states)
    if evidence is None:
        return None
    usable = [k for k in KNOBS if not k.priced or exercise.owner(k.concept) is not None]
    turned: list[Turned] = []
    agreements: list[float] = []
    alternatives: tuple[str, ...] = ()
    if evidence.position_agreement(evidence.reference_positions) < PASS_FRACTION:
        found = _positions(evidence, [k for k in usable if k.quantity == "position"])
        if found is None:
            return None
        turned.append(found[0])
        agreements.append(found[1])
    ok, judged = evidence.color_verdicts(evidence.reference_colors)
    if evidence.weight[judged & ok].sum() < PASS_FRACTION * evidence.weight[judged].sum():
        colored = [k for k in usable if k.quantity == "color"]
        search = _ColorSearch(evidence, _probe_rows(ok, judged), colored, deadline)
        found_colors = search.run()
        if found_colors is None:
            return None
        turned.extend(found_colors[0])
        agreements.append(found_colors[1])
        alternatives = found_colors[2]
    if not turned:
        return None
    return Explanation(tuple(turned), round(min(agreements), 4), alternatives)


def _positions(evidence: Evidence, knobs: list[Knob]) -> tuple[Turned, float] | None:
    for knob in knobs:
        agreement = evidence.position_agreement(positions(evidence.rows, Knobs(**knob.changes)))
        if agreement >= PASS_FRACTION:
            return Turned(knob), agreement
    return None


class _ColorSearch:
    """Singles in order, then fitted singles, then pairs, each tried on the probe rows first."""

    def __init__(self, evidence: Evidence, probe: np.ndarray, knobs: list[Knob], deadline: float) -> None:
        self.evidence = evidence
        self.knobs = knobs
        self.deadline = deadline
        self.probe = probe
        self.probe_rows = evidence.rows.subset(probe)

    def probe_agreement(self, knobs: Knobs) -> float:
        return self.evidence.color_agreement(colors(self.probe_rows, knobs), self.probe)

    def agreement(self, knobs: Knobs, probe: float | None = None) -> float | None:
        """The full agreement of a candidate that passes the probe; None when it does not."""
        if (self.probe_agreement(knobs) if probe is None else probe) < PROBE_AGREEMENT:
            return None
        agreement = self.evidence.color_agreement(colors(self.evidence.rows, knobs))
        return agreement if agreement >= PASS_FRACTION else None

    def run(self) -> tuple[list[Turned], float, tuple[str, ...]] | None:
        plain = [k for k in self.knobs if k.fitted is None]
        scores = []
        for number, knob in enumerate(plain):
            probe = self.probe_agreement(Knobs(**knob.changes))
            agreement = self.agreement(Knobs(**knob.changes), probe)
            if agreement is not None:
                # Knobs of the same concept may give the same outputs (reflect(L, N) and a
                # flipped V): named as alternatives; they cost the same check.
                same = [
                    k.id
                    for k in plain[number + 1 :]
                    if k.concept == knob.concept and self.agreement(Knobs(**k.changes)) is not None
                ]
                return [Turned(knob)], agreement, tuple(dict.fromkeys(i for i in same if i != knob.id))
            scores.append((probe, number))
        # Pairs are made of the knobs that, alone, bring the probe closest.
        closer = [plain[n] for _, n in sorted(scores, key=lambda s: (-s[0], s[1]))[:PAIR_CANDIDATES]]
        closer.sort(key=plain.index)
        fitted_closer = []
        for number, knob in enumerate(k for k in self.knobs if k.fitted is not None):
            found = self.fitted(knob, {})
            if found is None:
                continue
            if found[1] is not None:
                return [found[0]], found[1], ()
            fitted_closer.append((-found[2], number, knob, found[0].value))
            if time.perf_counter() > self.deadline:
                return None
        best = max([p for p, _ in scores] + [-f[0] for f in fitted_closer], default=0.0)
        if best < PAIR_PROMISE:
            return None
        return self.pairs(closer, [(k, v) for _, _, k, v in sorted(fitted_closer)[:FITTED_PAIRS]])

    def fitted(
        self, knob: Knob, base: dict[str, Any], start: tuple[float, ...] | None = None
    ) -> tuple[Turned, float | None, float] | None:
        """The knob with its value fitted (on top of `base`, from `start` or the knob's starts):
        the full agreement where it explains, and its probe agreement."""
        value = _fit(self.evidence, self.probe, self.probe_rows, knob, base, start)
        if value is None:
            return None
        knobs = Knobs(**base, **knob.changes, **_fitted_field(knob, value))
        probe = self.probe_agreement(knobs)
        return Turned(knob, value), self.agreement(knobs, probe), probe

    def pairs(
        self, closer: list[Knob], fitted: list[tuple[Knob, tuple[float, ...] | None]]
    ) -> tuple[list[Turned], float, tuple[str, ...]] | None:
        """Two knobs: among the singles that bring the probe closest, then a fitted one with each."""
        for first, second in combinations(closer, 2):
            if time.perf_counter() > self.deadline:
                return None
            if first.changes.keys() & second.changes.keys():
                continue
            agreement = self.agreement(Knobs(**first.changes, **second.changes))
            if agreement is not None:
                return [Turned(first), Turned(second)], agreement, ()
        for knob, alone in fitted:
            for partner in closer:
                if time.perf_counter() > self.deadline:
                    return None
                if partner.changes.keys() & knob.changes.keys():
                    continue
                found = self.fitted(knob, partner.changes, alone)
                if found is not None and found[1] is not None:
                    return [Turned(partner), found[0]], found[1], ()
        return None


def _probe_rows(ok: np.ndarray, judged: np.ndarray) -> np.ndarray:
    """Up to PROBE_ROWS judged rows, half where the student differs from the reference (`ok`
    false), evenly spread over the draws (the same rows for the same outputs)."""
    differ = np.flatnonzero(judged & ~ok)
    agree = np.flatnonzero(judged & ok)
    half = PROBE_ROWS // 2

    def spread(index: np.ndarray) -> np.ndarray:
        if len(index) <= half:
            return index
        return index[np.linspace(0, len(index) - 1, half).astype(int)]

    return np.sort(np.concatenate([spread(differ), spread(agree)]))


def _exponent(log: float) -> float:
    """A fitted exponent from its logarithm, within what a shininess can be (the fit may stray)."""
    return float(np.exp(np.clip(log, -5.0, 12.0)))


def _fitted_field(knob: Knob, value: tuple[float, ...]) -> dict[str, Any]:
    if knob.fitted == "shininess":
        return {"shininess": value[0]}
    return {str(knob.fitted): value}


def _fit(
    evidence: Evidence,
    probe: np.ndarray,
    rows: Stack,
    knob: Knob,
    base: dict[str, Any],
    start: tuple[float, ...] | None = None,
) -> tuple[float, ...] | None:
    """The knob's value that brings the model closest to the student on the probe rows: from
    `start`, or the best of a few starts, refined by least squares."""
    from scipy.optimize import least_squares  # only a diagnosis fits, and few gradings need one

    student = np.clip(evidence.student_colors[probe], 0, 1)
    usable = np.isfinite(student).all(axis=1) & evidence.judged[probe]
    if usable.sum() < 10:
        return None

    def knobs_of(x: np.ndarray) -> Knobs:
        value = (_exponent(x[0]),) if knob.fitted == "shininess" else tuple(float(v) for v in x)
        return Knobs(**base, **knob.changes, **_fitted_field(knob, value))

    def residual(x: np.ndarray) -> np.ndarray:
        model = np.clip(colors(rows, knobs_of(x)), 0, 1)
        return np.nan_to_num((model - student)[usable], nan=1.0).ravel()

    starts = {
        "light_position": LIGHT_STARTS,
        "light_color": COLOR_STARTS,
        "ambient_light": AMBIENT_STARTS,
        "shininess": tuple((float(np.log(s)),) for s in SHININESS_STARTS),
    }[str(knob.fitted)]
    if start is not None:
        starts = ((float(np.log(start[0])),) if knob.fitted == "shininess" else start,)
    start = min(
        (np.array(s, dtype=np.float64) for s in starts), key=lambda s: float(np.square(residual(s)).sum())
    )
    found = least_squares(residual, start, method="lm", xtol=1e-10, ftol=1e-10, max_nfev=60)
    x = found.x
    return (_exponent(x[0]),) if knob.fitted == "shininess" else tuple(float(v) for v in x)


# What a fitted value is, in the report's words: (what, the program's uniform, what it sets).
# A fitted value the program never changes, whatever it sets: (title, message, what the
# exercise sets), each in full so that a translation can agree with its noun.
FITTED_WORDS = {
    "light_position": (
        N_("The light stays at {value} whatever the program sets"),
        N_(
            "Your light stays at {value} whichever position the program sets: use the posFocus "
            "uniform, not a constant."
        ),
        N_("exercise {number} has it at {value} in SCA"),
    ),
    "light_color": (
        N_("The light's colour stays at {value} whatever the program sets"),
        N_(
            "Your light's colour stays at {value} whichever colour the program sets: use the "
            "colorFocus uniform, not a constant."
        ),
        N_("exercise {number} has it at {value}"),
    ),
    "ambient_light": (
        N_("The ambient light stays at {value} whatever the program sets"),
        N_(
            "Your ambient light stays at {value} whichever ambient light the program sets: use the "
            "llumAmbient uniform, not a constant."
        ),
        N_("exercise {number} has it at {value}"),
    ),
}


def describe(turned: Turned, exercise: Exercise, states: list[Any]) -> tuple[str, str, str]:
    """The id, title and message of a turned knob, its fitted value and what the exercise sets."""
    knob = turned.knob
    if turned.value is None:
        return knob.id, knob.title, knob.message
    value = _point(turned.value)
    if knob.fitted == "shininess":
        # The exponent is GLSL (pow(..., 8.5)), written as GLSL in every language.
        exponent = f"{turned.value[0]:.4g}"
        return knob.id, Message(knob.title, value=exponent), knob.message
    fitted = str(knob.fitted)
    stays, stays_message, has_it = FITTED_WORDS[fitted]
    set_values = {tuple(getattr(s, fitted)) for s in states}
    if len(set_values) > 1:
        knob_id = "light_hardcoded" if fitted == "light_position" else knob.id
        return knob_id, Message(stays, value=value), Message(stays_message, value=value)
    expected = Message(has_it, number=exercise.number, value=_point(next(iter(set_values))))
    return knob.id, Message(knob.title, value=value), Message(knob.message, value=value, expected=expected)


def _point(values: tuple[float, ...]) -> Point:
    return Point(0.0 if abs(v) < 5e-3 else v for v in values)

"""The report for people: a table of exercises and checks, then what to fix, in one of the
course's languages (`grader.i18n`; the report's own text is translated by `localized`)."""

from __future__ import annotations

from grader.i18n import ENGLISH, N_, Translator, translator
from grader.report.localize import localized
from grader.report.records import STATUS_ERROR, Report, SubmissionReport


def to_text(report: Report, *, name: str = "", lang: str = "en") -> str:
    """The report for people: a table of exercises and checks, then what to fix."""
    tr = translator(lang)
    return _text(localized(report, tr), name, tr)


def _text(report: Report, name: str, tr: Translator) -> str:
    lines = []
    head = f"{name}: " if name else ""
    if report.status == STATUS_ERROR:  # the grader's fault: no points to show, not even 0
        lines.append(f"{head}{tr.gettext('not graded')}  [{report.status}]")
    else:
        lines.append(f"{head}{points_of(tr, report.score, report.max_score)}  [{report.status}]")
    if not report.compile.ok:
        lines.append("")
        lines.append(tr.gettext("The shader does not compile or link:"))
        if report.compile.explanation:
            lines.append(f"  {report.compile.explanation}")
        for error in report.compile.errors:
            lines.append(f"  {compile_error(error, tr)}")
            if error.get("text"):
                lines.append(f"      {error['text']}")
    for finding in report.findings:
        lines.append(f"! {finding.message}")
    if report.uniforms:
        uniforms = "; ".join(f"{name} = {what}" for name, what in report.uniforms.items())
        lines.append(tr.say("Uniforms set: {uniforms}.", uniforms=uniforms))
    ok, fail = tr.gettext("ok"), tr.gettext("FAIL")
    marks = max(len(ok), len(fail))
    for ex in report.exercises:
        lines.append("")
        title = tr.say("Exercise {number}: {title}", number=ex.exercise, title=ex.title)
        lines.append(f"{title}   {tr.points(ex.score)} / {tr.points(ex.max_score)}")
        width = max((len(c.title) for c in ex.checks), default=10)
        for check in ex.checks:
            mark = (ok if check.passed else fail).ljust(marks)
            points = f"{tr.points(check.score):>4} / {tr.points(check.max_score)}"
            lines.append(f"  {mark} {check.title.ljust(width)}  {points}")
        if ex.light_position_space:
            lines.append(
                "  " + tr.say("(light position uniform taken in {space})", space=ex.light_position_space)
            )
        fixes = [c for c in ex.checks if not c.passed]
        if ex.mistake is not None:
            lines.append(f"  {ex.mistake.headline({c.name: c.title for c in ex.checks}, tr)}")
            lines.append(f"    {ex.mistake.message}")
            fixes = [c for c in fixes if not ex.mistake.owns(c)]
        for check in fixes:
            lines.append(f"  - {check.title}: {check.message}")
    return "\n".join(lines)


def compile_error(error: dict[str, object], tr: Translator = ENGLISH) -> str:
    """One compiler message, with the student's line where it has one."""
    if error.get("line"):
        return tr.say("line {line}: {message}", line=str(error["line"]), message=error["message"])
    return str(error["message"])


def points_of(tr: Translator, score: float, max_score: float) -> str:
    return tr.say("{score} / {max_score} points", score=tr.points(score), max_score=tr.points(max_score))


def submission_text(result: SubmissionReport, *, lang: str = "en") -> str:
    """Every shader's report, then what could not be graded and the total of a set of files."""
    tr = translator(lang)
    result = localized(result, tr)
    parts = [_text(s.report, s.name, tr) for s in result.shaders]
    if result.problems:
        parts.append("\n".join(f"! {problem}" for problem in result.problems))
    if not result.single or len(result.shaders) > 1:
        if result.widget:
            widget = tr.say("widget values from {widget}", widget=result.widget)
        else:
            widget = tr.gettext("no widget.json")
        count = len(result.shaders)
        total = (
            N_("Total: {score} / {max_score} points ({count} shader, {widget})")
            if count == 1
            else N_("Total: {score} / {max_score} points ({count} shaders, {widget})")
        )
        parts.append(
            tr.say(
                total,
                score=tr.points(result.score),
                max_score=tr.points(result.max_score),
                count=count,
                widget=widget,
            )
        )
    return "\n\n".join(parts)

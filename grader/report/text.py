"""The report for people: a table of exercises and checks, then what to fix."""

from __future__ import annotations

from grader.report.records import STATUS_ERROR, Report, SubmissionReport, format_points


def to_text(report: Report, *, name: str = "") -> str:
    """The report for people: a table of exercises and checks, then what to fix."""
    lines = []
    head = f"{name}: " if name else ""
    if report.status == STATUS_ERROR:  # the grader's fault: no points to show, not even 0
        lines.append(f"{head}not graded  [{report.status}]")
    else:
        points = f"{format_points(report.score)} / {format_points(report.max_score)} points"
        lines.append(f"{head}{points}  [{report.status}]")
    if not report.compile.ok:
        lines.append("")
        lines.append("The shader does not compile or link:")
        if report.compile.explanation:
            lines.append(f"  {report.compile.explanation}")
        for error in report.compile.errors:
            where = f"line {error['line']}: " if error.get("line") else ""
            lines.append(f"  {where}{error['message']}")
            if error.get("text"):
                lines.append(f"      {error['text']}")
    for finding in report.findings:
        lines.append(f"! {finding.message}")
    if report.uniforms:
        uniforms = "; ".join(f"{name} = {what}" for name, what in report.uniforms.items())
        lines.append(f"Uniforms set: {uniforms}.")
    for ex in report.exercises:
        lines.append("")
        lines.append(
            f"Exercise {ex.exercise}: {ex.title}   {format_points(ex.score)} / {format_points(ex.max_score)}"
        )
        width = max((len(c.title) for c in ex.checks), default=10)
        for check in ex.checks:
            mark = "ok  " if check.passed else "FAIL"
            points = f"{format_points(check.score):>4} / {format_points(check.max_score)}"
            lines.append(f"  {mark} {check.title.ljust(width)}  {points}")
        if ex.light_position_space:
            lines.append(f"  (light position uniform taken in {ex.light_position_space})")
        fixes = [c for c in ex.checks if not c.passed]
        if ex.mistake is not None:
            lines.append(f"  {ex.mistake.headline({c.name: c.title for c in ex.checks})}")
            lines.append(f"    {ex.mistake.message}")
            fixes = [c for c in fixes if not ex.mistake.owns(c)]
        for check in fixes:
            lines.append(f"  - {check.title}: {check.message}")
    return "\n".join(lines)


def submission_text(result: SubmissionReport) -> str:
    """Every shader's report, then what could not be graded and the total of a set of files."""
    parts = [to_text(s.report, name=s.name) for s in result.shaders]
    if result.problems:
        parts.append("\n".join(f"! {problem}" for problem in result.problems))
    if not result.single or len(result.shaders) > 1:
        widget = f"widget values from {result.widget}" if result.widget else "no widget.json"
        count = len(result.shaders)
        parts.append(
            f"Total: {format_points(result.score)} / {format_points(result.max_score)} points "
            f"({count} shader{'s' if count != 1 else ''}, {widget})"
        )
    return "\n\n".join(parts)

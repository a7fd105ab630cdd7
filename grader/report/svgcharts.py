"""The class page's pictures as hand-built SVG, drawn on the server: a histogram of scores with
the median, and a bar for a fraction. Presentation attributes only (no style attributes, which
the service's Content-Security-Policy refuses), dark enough to read in black and white print."""

from __future__ import annotations

from collections.abc import Sequence

from markupsafe import Markup, escape

from grader.report.records import format_points

BAR = "#4f6fa8"
FULL = "#24553a"
MEDIAN = "#b00020"
TRACK = "#e4e4e4"
INK = "#222"
_FONT = 'font-family="sans-serif"'

# The histogram's geometry, in user units: ten bins of a tenth of the points each, then a bar
# of its own for full marks (what a teacher looks for first).
_LEFT, _BIN, _GAP, _TOP, _PLOT = 14.0, 28.0, 10.0, 16.0, 90.0
_BASE = _TOP + _PLOT
_WIDTH = _LEFT + 11 * _BIN + _GAP + 6
_HEIGHT = _BASE + 34


def bins(scores: Sequence[float], max_score: float) -> list[int]:
    """Counts of scores in [0, max/10), ... [9 max/10, max), and at max (full marks)."""
    counts = [0] * 11
    for score in scores:
        if score >= max_score - 1e-9:
            counts[10] += 1
        else:
            counts[min(9, max(0, int(score / max_score * 10)))] += 1
    return counts


def _x(score: float, max_score: float) -> float:
    return _LEFT + 10 * _BIN * min(max(score / max_score, 0.0), 1.0)


def histogram(scores: Sequence[float], max_score: float, median: float | None, label: str) -> Markup:
    """The scores' histogram with the median marked; `label` is its accessible description."""
    counts = bins(scores, max_score) if max_score > 0 else [0] * 11
    tallest = max(counts) or 1
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="histogram" viewBox="0 0 {_WIDTH:g} {_HEIGHT:g}" '
        f'width="100%" role="img" aria-label="{escape(label)}">',
        f"<title>{escape(label)}</title>",
    ]
    if median is not None:  # behind the bars and their counts
        parts.extend(_median(median, max_score))
    for k, count in enumerate(counts):
        left = _LEFT + k * _BIN + (_GAP if k == 10 else 0)
        height = _PLOT * count / tallest
        if count:
            parts.append(
                f'<rect class="bin" data-count="{count}" x="{left + 1:g}" y="{_BASE - height:g}" '
                f'width="{_BIN - 2:g}" height="{height:g}" fill="{FULL if k == 10 else BAR}"/>'
            )
            parts.append(_count(left + _BIN / 2, _BASE - height - 3, count))
    parts.append(f'<line x1="{_LEFT:g}" y1="{_BASE:g}" x2="{_WIDTH - 6:g}" y2="{_BASE:g}" stroke="{INK}"/>')
    for k in range(0, 11, 2):
        x = _LEFT + k * _BIN
        parts.append(f'<line x1="{x:g}" y1="{_BASE:g}" x2="{x:g}" y2="{_BASE + 4:g}" stroke="{INK}"/>')
        parts.append(
            f'<text x="{x:g}" y="{_BASE + 15:g}" font-size="10" text-anchor="middle" fill="{INK}" '
            f"{_FONT}>{format_points(max_score * k / 10)}</text>"
        )
    full_x = _LEFT + 10 * _BIN + _GAP + _BIN / 2
    parts.append(
        f'<text x="{full_x:g}" y="{_BASE + 15:g}" font-size="10" text-anchor="middle" fill="{INK}" '
        f"{_FONT}>full</text>"
    )
    parts.append("</svg>")
    return Markup("".join(parts))


def _count(x: float, y: float, count: int) -> str:
    """A bar's count, on white where the median's line would cross it."""
    width = 7 * len(str(count)) + 2
    return (
        f'<rect x="{x - width / 2:g}" y="{y - 10:g}" width="{width:g}" height="12" fill="#fff"/>'
        f'<text x="{x:g}" y="{y:g}" font-size="11" text-anchor="middle" fill="{INK}" {_FONT}>{count}</text>'
    )


def _median(median: float, max_score: float) -> list[str]:
    x = _x(median, max_score)
    anchor = "start" if x < _WIDTH / 3 else "end" if x > 2 * _WIDTH / 3 else "middle"
    return [
        f'<line class="median" x1="{x:g}" y1="{_TOP - 6:g}" x2="{x:g}" y2="{_BASE:g}" stroke="{MEDIAN}" '
        'stroke-width="2" stroke-dasharray="5 3"/>',
        f'<text x="{x:g}" y="{_BASE + 29:g}" font-size="11" font-weight="bold" text-anchor="{anchor}" '
        f'fill="{MEDIAN}" {_FONT}>median {format_points(median)}</text>',
    ]


def fraction_bar(part: int, whole: int, label: str, width: float = 140.0) -> Markup:
    """A bar filled to part / whole; `label` is its accessible description."""
    filled = width * part / whole if whole else 0.0
    return Markup(
        f'<svg xmlns="http://www.w3.org/2000/svg" class="bar" viewBox="0 0 {width:g} 14" width="{width:g}" '
        f'height="14" role="img" aria-label="{escape(label)}"><title>{escape(label)}</title>'
        f'<rect x="0.5" y="0.5" width="{width - 1:g}" height="13" fill="{TRACK}" stroke="#888"/>'
        f'<rect class="filled" x="0.5" y="0.5" width="{max(0.0, filled - 1):g}" height="13" fill="{BAR}"/>'
        "</svg>"
    )

"""The Jinja templates and the style of the class's and the students' pages (`classpage`).

They are Python strings, not files, so that they travel inside the package wherever it goes
(the wheel's package data names only the service's own templates). The style is one inline
element whose text must not change between pages: the service allows it by its hash."""

from __future__ import annotations

CSS = (
    "body{font-family:system-ui,sans-serif;max-width:74rem;margin:1.5rem auto;padding:0 1rem;"
    "line-height:1.4;color:#222}"
    "h1{margin:0 0 .3rem}h2{border-bottom:2px solid #4f6fa8;margin:2rem 0 .6rem;padding-bottom:.1rem}"
    "h3{margin:1.2rem 0 .3rem}"
    "table{border-collapse:collapse;margin:.4rem 0}"
    "td,th{padding:.2rem .5rem;border-bottom:1px solid #ddd;text-align:left;vertical-align:top}"
    "th{background:#f0f0f0}"
    ".num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}"
    ".summary{font-size:1.1rem}.facts{color:#555;margin:.2rem 0}"
    ".exercises{display:grid;grid-template-columns:repeat(auto-fill,minmax(23rem,1fr));gap:1.2rem 2rem}"
    "figure.exercise{margin:0}figure.exercise figcaption{margin-bottom:.3rem}svg.histogram{max-width:26rem}"
    "table.checks{font-size:.9rem;width:100%}"
    ".low{font-weight:bold;color:#b00020}.none{color:#777}"
    ".example{color:#555;font-size:.9rem}.note{color:#555}"
    ".tag{border:1px solid #888;border-radius:3px;padding:0 .25rem;font-size:.85rem;white-space:nowrap}"
    ".ok{color:#176f2c;font-weight:bold}.fail{color:#b00020;font-weight:bold}"
    ".mistake{background:#fff6db;padding:.4rem;border-radius:4px}"
    ".pictures{display:flex;gap:1rem;flex-wrap:wrap}.pictures figure{margin:0}"
    ".pictures img{width:256px;height:256px;image-rendering:pixelated;border:1px solid #ccc}"
    "pre{background:#f4f4f4;padding:.4rem;white-space:pre-wrap;margin:.2rem 0}"
    "ul.flags li{margin:.15rem 0}"
    "@media print{body{max-width:none;margin:0;font-size:10pt}.screen-only{display:none}"
    "a{color:inherit;text-decoration:none}figure,tr,li,.mistake{break-inside:avoid}"
    "h2,h3{break-after:avoid}th{background:none;border-bottom:2px solid #222}"
    ".exercises{grid-template-columns:1fr 1fr}}"
)

_BASE = """<!doctype html>
<html lang="{{ lang }}">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
{% if refresh %}<meta http-equiv="refresh" content="{{ refresh }}">
{% endif %}
<title>{% block title %}{% endblock %}</title>
<link rel="icon" href="data:,">
<style>{{ css|safe }}</style>
</head>
<body>
{% block body %}{% endblock %}
</body>
</html>
"""

_NAME = """{% macro name(i) %}{% set href = link(i) %}{% set who = view.rows[i].student %}\
{% if href %}<a href="{{ href }}">{{ who }}</a>{% else %}{{ who }}{% endif %}{% endmacro %}"""

_CLASS = (
    """{% extends "base.html" %}
{% block title %}{{ heading }}{% endblock %}
{% block body %}
"""
    + _NAME
    + """
{% set statuses = view.statuses() %}
<header>
<h1>{{ heading }}</h1>
<p class="summary"><strong id="count-students">{{ view.rows|length }}</strong> {{
_("students, median total") }}
<strong id="median-total">{{ points(view.median_total) }}</strong> / {{ points(view.max_total) }}:
{% for status, count in statuses.items() if count %}
<span class="count"><strong id="count-{{ status }}">{{ count }}</strong> {{ _(count_words[status]) }}</span>
{{- "," if not loop.last }}
{% endfor %}
</p>
{% for fact in facts %}<p class="facts">{{ fact }}</p>
{% endfor %}
<p class="screen-only"><a href="#exercises">{{ _("Exercises") }}</a> · <a href="#mistakes">{{
_("Common mistakes") }}</a> ·
<a href="#attention">{{ _("Needs attention") }}</a> · <a href="#copies">{{ _("Copies")
}}</a> · <a href="#students">{{ _("Students") }}</a>
{% if csv_url %} · <a href="{{ csv_url }}">results.csv</a>{% endif %}</p>
</header>

<section id="exercises">
<h2>{{ _("Exercises") }}</h2>
<div class="exercises">
{% for e in view.exercises %}
<figure class="exercise" id="ex{{ e.number }}">
<figcaption><strong>{{ e.number }}. {{ e.title }}</strong><br>
{{ _("median") }} <strong class="median-value">{{ points(e.median) }}</strong> / {{ points(e.max_score) }};
{{ say("{full} of {count} with full marks", full=e.full_marks, count=e.scores|length) }}{% if e.not_graded %};
{{ say("{count} without a score", count=e.not_graded) }}{% endif %}</figcaption>
{{ histogram(e.scores, e.max_score, e.median,
   say("Exercise {number}: scores of {count} students, median {median}",
       number=e.number, count=e.scores|length, median=points(e.median))) }}
{% if e.checks %}
<table class="checks">
<tr><th>{{ _("Check") }}</th><th colspan="2">{{ _("Passed") }}</th></tr>
{% for c in e.checks %}
<tr class="check"><td>{{ c.title }}</td>
<td>{{ fraction_bar(c.passed, c.graded, say("{check}: {passed} of {count} passed", check=c.title,
   passed=c.passed, count=c.graded), 100) }}</td>
<td class="num">{{ c.passed }} / {{ c.graded }}</td></tr>
{% endfor %}
</table>
{% endif %}
</figure>
{% endfor %}
</div>
</section>

<section id="mistakes">
<h2>{{ _("Common mistakes") }}</h2>
{% if view.mistakes %}
<p>{{ _("The mistakes the diagnosis named, most students first; a student counts once per "
        "mistake, on however many exercises it was named.") }}</p>
<table class="mistakes">
<tr><th>{{ _("Mistake, and one student's message") }}</th><th>{{ _("Exercises") }}</th>
<th colspan="2">{{ _("Students") }}</th><th>{{ _("Who") }}</th></tr>
{% for m in view.mistakes %}
<tr class="named" id="mistake-{{ m.id }}"><td><strong>{{ m.title }}</strong><br>
<span class="example">{{ m.message }}</span></td>
<td>{{ exercises(m.exercises) }}</td>
<td class="num count">{{ m.students|length }}</td>
<td>{{ fraction_bar(m.students|length, view.rows|length,
   say("{some} of {count} students", some=m.students|length, count=view.rows|length), 80) }}</td>
<td>{% for i in m.students %}{{ name(i) }}{{ ", " if not loop.last }}{% endfor %}</td></tr>
{% endfor %}
</table>
{% else %}
<p>{{ _("The diagnosis named no mistake.") }}</p>
{% endif %}
</section>

<section id="attention">
<h2>{{ _("Needs attention") }}</h2>
{% for kind, flags in view.attention.items() %}
<h3 id="attention-{{ kind }}">{{ _(attention_titles[kind]) }}: {{ flags|length }}</h3>
<ul class="flags">
{% for f in flags %}
<li>{{ name(f.student) }}{% if f.file %} — {{ f.file }}{% endif %}:
<span class="detail">{{ _(f.detail) }}</span></li>
{% endfor %}
</ul>
{% else %}
<p>{{ _("Every student's shaders compiled and were graded in time.") }}</p>
{% endfor %}
</section>

<section id="copies">
<h2>{{ _("Copies") }}</h2>
{% if view.copies %}
<p>{{ skeleton_note }}</p>
<ul class="flags">
{% for g in view.copies %}
<li class="copy-group" id="copies-{{ g.name }}"><strong>{{ say("Group {name}", name=g.name) }}</strong>
({{ say("{count} students", count=g.students|length) }}{% if g.file %}, {{ g.file }}{% endif %},
{{ _("the very same file") if g.exact else _("the same without comments and whitespace") }}):
{% for i, file in g.members %}{{ name(i) }}
{%- if not g.file %} <span class="note">({{ file }})</span>{% endif %}
{{- ", " if not loop.last }} {% endfor %}</li>
{% endfor %}
</ul>
{% else %}
<p>{{ _("No two students handed in the same shader (comments and whitespace aside).") }}</p>
{% endif %}
</section>

<section id="students">
<h2>{{ _("Students") }}</h2>
<table class="students">
<tr><th>{{ _("Student") }}</th>{% for e in view.exercises %}<th class="num">{{
say("Ex {number}", number=e.number) }}</th>{% endfor %}
<th class="num">{{ _("Total") }}</th><th>{{ _("Status") }}</th><th>{{ _("Notes") }}</th></tr>
{% for row in view.rows %}
{% set i = loop.index0 %}
<tr class="student">
<td>{{ name(i) }}</td>
{% for e in view.exercises %}{% set s = row.scores.get(e.number) %}
<td class="num{{ ' none' if s is none else ' low' if s < e.max_score / 2 else '' }}">{{ points(s) }}</td>
{% endfor %}
<td class="num total">{{ points(row.total) }}</td>
<td>{{ _(status_words[row.status]) if row.status in status_words else row.status }}</td>
<td>{% for g in view.copy_group_of(i) %}
<a class="tag" href="#copies-{{ g.name }}">{{ say("copies {name}", name=g.name) }}</a>
{% endfor %}
<span class="note">{{ row.message }}</span></td>
</tr>
{% endfor %}
</table>
</section>
{% endblock %}
"""
)

_STUDENT = """{% extends "base.html" %}
{% block title %}{{ row.student }}: {{ points(row.total) }} / {{ points(row.max_score) }}{% endblock %}
{% block body %}
{% if back %}<p class="screen-only"><a href="{{ back }}">← {{ _("the class") }}</a></p>{% endif %}
<h1>{{ row.student }}</h1>
<p class="summary">{{ _("Total") }} <strong id="total-score">{{ points(row.total) }}</strong>
/ {{ points(row.max_score) }}
({{ _(status_words[row.status]) if row.status in status_words else row.status }})
{% for g in groups %}<span class="tag">{{ say("copies {name}", name=g) }}</span> {% endfor %}</p>
{% if row.message %}<p class="note" id="message">{{ row.message }}</p>{% endif %}
{% for f in row.files %}
{% set report = f.report %}
{% set shown = pictures.get(f.file, {}) %}
<section class="file">
<h2>{{ f.file }} <small>({{ say("exercises {numbers}", numbers=exercises(f.exercises)) }})</small></h2>
{% if not report.compile.ok %}
<h3>{{ _("It does not compile or link") }}</h3>
{% if report.compile.explanation %}<p>{{ report.compile.explanation }}</p>{% endif %}
<ul class="compile">{% for e in report.compile.errors %}
<li>{% if e.line %}{{ say("line {line}: {message}", line=e.line|string, message=e.message)
}}{% else %}{{ e.message }}{% endif %}
{% if e.text %}<pre>{{ e.text }}</pre>{% endif %}</li>
{% endfor %}</ul>
{% endif %}
{% if report.findings %}
<ul class="findings">{% for x in report.findings %}<li>{{ x.message }}</li>{% endfor %}</ul>
{% endif %}
{% for ex in report.exercises %}
{% set key = "ex" ~ ex.exercise %}
<h3 id="{{ key }}">{{ say("Exercise {number}: {title}", number=ex.exercise, title=ex.title) }} —
<span id="{{ key }}-score">{{ points(ex.score) }}</span> / {{ points(ex.max_score) }}</h3>
{% if ex.status == "graded" %}{# otherwise every check says the same: what the file's heading says #}
<table>
<tr><th></th><th>{{ _("Check") }}</th><th class="num">{{ _("Points") }}</th><th>{{
_("What to fix") }}</th></tr>
{% for c in ex.checks %}
<tr class="check"><td class="{{ 'ok' if c.passed else 'fail' }}">{{ _("ok") if c.passed else _("FAIL") }}</td>
<td>{{ c.title }}</td><td class="num">{{ points(c.score) }} / {{ points(c.max_score) }}</td>
<td>{{ c.message }}</td></tr>
{% endfor %}
</table>
{% endif %}
{% if ex.mistake %}
<p class="mistake"><strong>{{ mistake_headline(ex) }}</strong> {{ ex.mistake.message }}</p>
{% endif %}
{% if shown.get(key ~ "_student") %}
<div class="pictures">
{% for kind, word in picture_kinds %}{% set label = _(word) %}{% if shown.get(key ~ "_" ~ kind) %}
<figure><img src="{{ shown[key ~ '_' ~ kind] }}" alt="{{
say("{picture}, exercise {number}", picture=label, number=ex.exercise) }}"
id="{{ key }}-{{ kind }}">
<figcaption>{{ label }}</figcaption></figure>
{% endif %}{% endfor %}
</div>
{% endif %}
{% endfor %}
</section>
{% endfor %}
{% endblock %}
"""

_PROGRESS = """{% extends "base.html" %}
{% block title %}{{ heading }}: {{ say("{done} of {total}", done=done, total=total) }}{% endblock %}
{% block body %}
<h1>{{ heading }}</h1>
<p class="summary" id="progress">{{ state }}: <strong>{{ done }}</strong> {{
say("of {total} students graded.", total=total) }}
{% if error %}<span class="fail">{{ error }}</span>
{% else %}{{ say("This page reloads itself every {seconds} s.", seconds=refresh) }}{% endif %}</p>
{% endblock %}
"""

_SIGN_IN = """{% extends "base.html" %}
{% block title %}Sign in: the class pages{% endblock %}
{% block body %}
<h1>The class pages are the teachers'</h1>
<form method="post" action="/sign-in">
<p><label>The teachers' token (GRADER_TOKEN)
<input type="password" name="token" autocomplete="current-password" required></label>
<input type="hidden" name="next" value="{{ target }}"> <button type="submit" id="sign-in">Sign in</button></p>
{% if error %}<p class="fail" id="sign-in-error">{{ error }}</p>{% endif %}
<p>This browser then keeps a sign-in for the batch pages only; programs send the token as
<code>Authorization: Bearer</code>.</p>
</form>
{% endblock %}
"""

TEMPLATES = {
    "base.html": _BASE,
    "class.html": _CLASS,
    "student.html": _STUDENT,
    "progress.html": _PROGRESS,
    "sign_in.html": _SIGN_IN,
}

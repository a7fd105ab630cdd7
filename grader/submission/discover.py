"""The one discovery rule: which of a submission's files is graded for which exercise, with
which widget values. Every way in (the command line, the service, a class, Gradescope,
PrairieLearn) reads a submission into a `HandIn` and plans it here.

- A shader handed in alone is graded on the exercises asked for; when none are, `exN.vert` on
  exercise N and any other name on all of them.
- In a set of files (a folder, a student's part of a class zip), at any depth, shallowest first:
  - `exN.vert` (any case) is graded on exercise N;
  - a shader in a folder named for exercises (`Ex2_3_4`, `Ex5-6`, `exercici1`) on those, where no
    `exN.vert` covers them (one file often serves several exercises);
  - the shader a Qt project's program loads (`vs.compileSourceFile(...)`), else the course
    skeleton's `shaders/basicLlumShader.vert`, else the one other `.vert` nearest the top, on
    every exercise no `exN.vert` covers;
  - the values set on the C++ side (the floor/wall material, the key moves, the light's
    uniforms) are read from the Qt project a shader belongs to (its MyGLWidget and base class,
    see `grader.submission.cpp`), each with where it was read; a `widget.json` gives them for
    every shader, and wins where it gives one (a disagreement with the program is said).
- What cannot be graded is said, in words for the student and the teacher, and the rest is
  graded all the same: two candidates at the same depth, an exercise that does not exist, a
  widget.json that does not parse, a file that is not shader text, a value of the program that
  cannot be read (and why).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import PurePosixPath
from typing import TYPE_CHECKING, Any

from grader.errors import InvalidSubmission, InvalidWidget, said
from grader.i18n import N_, Joined, Message
from grader.submission.files import HandIn, is_project_file, is_widget_source
from grader.submission.source import decode_source
from grader.submission.widget import WIDGET_FILE, WIDGET_KEYS, load_widget_bytes, parse_widget

if TYPE_CHECKING:  # the C++ reader is imported where a submission has C++ (`_projects`)
    from grader.submission.cpp.project import Project

SKELETON_SHADER = PurePosixPath("shaders") / "basicLlumShader.vert"
"""Where the course's skeleton keeps the vertex shader the student edits."""
EXERCISE_FILE = re.compile(r"^ex(\d+)\.vert$", re.IGNORECASE)
EXERCISE_FOLDER = re.compile(
    r"^(?:exercicis?|exercises?|ejercicios?|ex|ej)[\s_.-]*(\d{1,2}(?:[\s_.,+&-]+\d{1,2})*)$", re.IGNORECASE
)
"""A folder named for the exercises its shader serves: Ex2_3_4, Ex5-6, exercici1, Ejercicio_3."""


@dataclass(frozen=True)
class ShaderFile:
    """One shader of a submission and the exercises it is graded on. `text` is None when the
    file is no shader text (empty, binary, too large); `problem` then says why."""

    name: str
    """As reports show it: the path inside the submission."""
    exercises: tuple[int, ...]
    text: str | None
    problem: str = ""
    widget: dict[str, Any] | None = None
    """The widget values it is graded with, where its Qt project's differ from the plan's."""
    origin: dict[str, Any] = field(default_factory=dict)
    """Where each of those values came from (`read_from`), those that could not be read and why
    (`unread`), and the light the program starts with (`light`: reported, not graded)."""


@dataclass(frozen=True)
class Plan:
    """What will be graded of one submission: its shaders, the widget values they share, and
    what could not be graded, in words."""

    shaders: tuple[ShaderFile, ...]
    widget: dict[str, Any] = field(default_factory=dict)
    widget_name: str | None = None
    """The file the widget values came from, as shown to the student."""
    problems: tuple[str, ...] = ()
    single: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        return cls(
            shaders=tuple(
                ShaderFile(
                    s["name"],
                    tuple(s["exercises"]),
                    s["text"],
                    s.get("problem", ""),
                    s.get("widget"),
                    dict(s.get("origin", {})),
                )
                for s in data["shaders"]
            ),
            widget=dict(data["widget"]),
            widget_name=data.get("widget_name"),
            problems=tuple(data["problems"]),
            single=bool(data.get("single", False)),
        )


def _projects(files: Mapping[str, bytes], max_bytes: int, problems: list[str]) -> list[Project]:
    """The submission's Qt projects; the C++ reader is imported only where there is C++ to read."""
    if not any(is_project_file(p) or is_widget_source(p) for p in files):
        return []
    from grader.submission.cpp.project import find_projects

    return find_projects(files, max_bytes, problems)


def plan(handed_in: HandIn, exercises: Sequence[int], chosen: Sequence[int], max_source_bytes: int) -> Plan:
    """Plans `handed_in` for grading on `chosen` of the known `exercises` (all when empty)."""
    wanted = tuple(dict.fromkeys(chosen)) or tuple(sorted(exercises))
    if handed_in.single:
        ((name, data),) = handed_in.files.items()
        match = EXERCISE_FILE.match(PurePosixPath(name).name)
        if match and not chosen and int(match[1]) in exercises:
            wanted = (int(match[1]),)
        return Plan((_shader(name, wanted, data, max_source_bytes),), single=True)
    problems: list[str] = []
    widget, widget_name = _widget(handed_in, problems)
    projects = _projects(handed_in.files, max_source_bytes, problems)
    shaders = [p for p in handed_in.files if p.lower().endswith(".vert")]
    found = _Found(shaders, exercises, problems, {p for project in projects for p in project.loaded})
    assigned: dict[str, list[int]] = {}
    for number in wanted:
        chosen_file = found.named(number) or found.in_folder(number)
        if chosen_file is not None:
            assigned.setdefault(chosen_file, []).append(number)
    rest = tuple(n for n in wanted if not any(n in numbers for numbers in assigned.values()))
    lone = _lone(found.others, problems if rest else [], found.loaded)
    if lone is not None and rest:
        assigned.setdefault(lone, []).extend(rest)
    elif lone is not None and not chosen:
        problems.append(Message("{file} not graded: the exN.vert files cover every exercise", file=lone))
    elif rest and chosen:
        problems.append(
            Message(
                "no ex{number}.vert and no {skeleton}", number=rest[0], skeleton=SKELETON_SHADER.as_posix()
            )
        )
    if not shaders:
        problems.append(N_("no .vert file"))
    files = tuple(
        _shader(name, tuple(numbers), handed_in.files[name], max_source_bytes)
        for name, numbers in assigned.items()
    )
    files, sources = _programs(files, projects, widget, widget_name, problems)
    return Plan(files, widget, ", ".join(sources) or None, tuple(problems))


class _Found:
    """A submission's shaders sorted by what claims an exercise: the file's own name (exN.vert),
    a folder named for exercises (`Ex2_3_4`, `exercici5`, `Ex5-6`: one file serving several), or
    nothing (the skeleton's or a lone shader, for the exercises nothing else covers)."""

    def __init__(
        self, shaders: list[str], exercises: Sequence[int], problems: list[str], loaded: set[str]
    ) -> None:
        self.problems = problems
        self.loaded = loaded
        self.numbered: dict[int, list[str]] = {}
        self.folders: dict[str, tuple[set[int], list[str]]] = {}
        self.others: list[str] = []
        self._folder_choice: dict[str, str | None] = {}
        known = ", ".join(str(n) for n in sorted(exercises))
        for path in shaders:
            match = EXERCISE_FILE.match(PurePosixPath(path).name)
            if match is not None and int(match[1]) in exercises:
                self.numbered.setdefault(int(match[1]), []).append(path)
            elif match is not None:
                problems.append(
                    Message(
                        "{path}: there is no exercise {number} (the exercises are {known})",
                        path=path,
                        number=int(match[1]),
                        known=known,
                    )
                )
            elif (folder := _exercise_folder(path, exercises)) is not None:
                self.folders.setdefault(folder[0], (folder[1], []))[1].append(path)
            else:
                self.others.append(path)

    def named(self, number: int) -> str | None:
        what = Message("ex{number}.vert files", number=number)
        return _shallowest(self.numbered.get(number, []), what, self.problems)

    def in_folder(self, number: int) -> str | None:
        """The shader of the folder named for `number`, when one folder is."""
        folders = [f for f, (numbers, _) in self.folders.items() if number in numbers]
        if not folders:
            return None
        if len(folders) > 1:
            first, second = sorted(folders)[:2]
            self.problems.append(
                Message(
                    "two folders for exercise {number}: {first} and {second}",
                    number=number,
                    first=first,
                    second=second,
                )
            )
            return None
        folder = folders[0]
        if folder not in self._folder_choice:
            self._folder_choice[folder] = _lone(self.folders[folder][1], self.problems, self.loaded)
        return self._folder_choice[folder]


def _exercise_folder(path: str, exercises: Sequence[int]) -> tuple[str, set[int]] | None:
    """The nearest folder above `path` whose name lists exercises, and the known ones it lists."""
    parts = PurePosixPath(path).parts
    for depth in range(len(parts) - 1, 0, -1):
        match = EXERCISE_FOLDER.match(parts[depth - 1])
        if match is not None:
            numbers = set()
            for low, high in re.findall(r"(\d{1,2})(?:\s*-\s*(\d{1,2}))?", match[1]):
                numbers.update(range(int(low), max(int(low), int(high or low)) + 1))
            if numbers & set(exercises):
                return "/".join(parts[:depth]), numbers & set(exercises)
    return None


def nothing_to_grade(handed_in: HandIn, found: Plan) -> InvalidSubmission:
    """The caller's error for a submission with no shader at all to grade."""
    return InvalidSubmission(
        Message(
            "{name} has no shader to grade ({why}): name the shaders ex1.vert ... ex6.vert, or keep "
            "the skeleton's {skeleton}",
            name=handed_in.name or N_("the submission"),
            why=Joined("; ", found.problems),
            skeleton=SKELETON_SHADER.as_posix(),
        )
    )


def _shader(name: str, exercises: tuple[int, ...], data: bytes, max_source_bytes: int) -> ShaderFile:
    try:
        return ShaderFile(name, exercises, decode_source(data, name, max_source_bytes).text)
    except InvalidSubmission as exc:
        return ShaderFile(name, exercises, None, said(exc))


def _widget(handed_in: HandIn, problems: list[str]) -> tuple[dict[str, Any], str | None]:
    widgets = [p for p in handed_in.files if PurePosixPath(p).name == WIDGET_FILE]
    found = _shallowest(widgets, N_("widget.json files (graded without widget values)"), problems)
    if found is None:
        return {}, None
    try:
        return load_widget_bytes(handed_in.files[found], found).to_json(), found
    except InvalidWidget as exc:
        problems.append(Message("{problem}; graded without widget values", problem=said(exc)))
        return {}, None


def _lone(others: list[str], problems: list[str], loaded: set[str]) -> str | None:
    """The shader graded on the exercises no exN.vert covers: the one the program loads, the
    skeleton's, or else the one other shader nearest the top."""
    programs = [p for p in others if p in loaded]
    if programs:
        return _shallowest(programs, N_("shaders the programs load"), problems)
    skeletons = [p for p in others if PurePosixPath(p).parts[-2:] == SKELETON_SHADER.parts]
    if skeletons:
        return _shallowest(skeletons, SKELETON_SHADER.as_posix(), problems)
    if not others:
        return None
    top = _at_top(others)
    if len(top) > 1:
        problems.append(
            Message(
                "cannot tell which shader to grade among {files}: name them ex1.vert ... ex6.vert, or "
                "hand in one .vert for all exercises",
                files=", ".join(top),
            )
        )
        return None
    return top[0]


def _at_top(paths: list[str]) -> list[str]:
    depth = min(len(PurePosixPath(p).parts) for p in paths)
    return sorted(p for p in paths if len(PurePosixPath(p).parts) == depth)


def _shallowest(paths: list[str], what: str, problems: list[str]) -> str | None:
    """The one shallowest of `paths`; two at the same depth are ambiguous, and said so."""
    if not paths:
        return None
    top = _at_top(paths)
    if len(top) > 1:
        problems.append(
            Message("two {what}: {first} and {second}; keep one", what=what, first=top[0], second=top[1])
        )
        return None
    return top[0]


_WHAT = {
    "floor_wall_material": N_("the floor/wall material"),
    "key_moves": N_("what K and L do"),
    "uniform_names": N_("the light's uniform names"),
    "light_position_space": N_("the space the light's position is sent in"),
}


def _programs(
    files: tuple[ShaderFile, ...],
    projects: list[Project],
    given: dict[str, Any],
    given_name: str | None,
    problems: list[str],
) -> tuple[tuple[ShaderFile, ...], list[str]]:
    """Each shader with the values of the Qt project it belongs to (widget.json's first), and
    where the plan's values came from."""
    sources = [given_name] if given_name else []
    if not projects:
        return files, sources
    from grader.submission.cpp.project import declared_uniforms, mismatched_uniforms, owner

    merged: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {}
    out = []
    for shader in files:
        project = owner(projects, shader.name)
        if project is None:
            out.append(shader)
            continue
        if project.root not in merged:  # once per project, however many of its shaders are graded
            merged[project.root] = _merged(project, given, given_name, problems)
            if any(key not in given for key in merged[project.root][0]):
                sources.append(project.label)  # it gave a value widget.json did not
        widget, origin = merged[project.root]
        if shader.text is not None:
            declared = declared_uniforms(shader.text, shader.name)
            for mine, theirs in mismatched_uniforms(project.reading, declared):
                problems.append(
                    Message(
                        "{project} sets the uniform {mine}, but {shader} declares {theirs}: the shader "
                        "never gets the program's value",
                        project=project.label,
                        mine=mine,
                        shader=shader.name,
                        theirs=theirs,
                    )
                )
        out.append(replace(shader, widget=widget, origin=origin))
    return tuple(out), list(dict.fromkeys(sources))


def _merged(
    project: Project, given: dict[str, Any], given_name: str | None, problems: list[str]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A project's widget values and their origin; what could not be read, and where
    widget.json and the program disagree, is said in `problems`."""
    reading, label = project.reading, project.label
    problems.extend(project.problems)
    widget: dict[str, Any] = {}
    read_from: dict[str, str] = {}
    unread: dict[str, str] = {}
    for key in WIDGET_KEYS:
        mine, why, failed = _checked(key, project)
        if key in given:
            widget[key], read_from[key] = given[key], str(given_name)
            if mine is not None and not _close(mine, given[key]):
                problems.append(
                    Message(
                        "{widget} gives {key} {given}, but {project} sets {mine} ({lines}); graded with "
                        "{widget}'s",
                        widget=str(given_name),
                        key=key,
                        given=_shown(given[key]),
                        project=label,
                        mine=_shown(mine),
                        lines=reading.read_from[key],
                    )
                )
        elif mine is not None:
            widget[key], read_from[key] = mine, reading.read_from[key]
        elif why is not None:
            unread[key] = why
            if failed:
                problems.append(
                    Message(
                        "{project}: {what} could not be read: {why}", project=label, what=_WHAT[key], why=why
                    )
                )
    origin: dict[str, Any] = {"read_from": read_from, "unread": unread}
    light = {k: reading.values[k] for k in ("light_position", "light_color") if k in reading.values}
    if light:
        origin["light"] = light
        read_from.update((k, reading.read_from[k]) for k in light)
    problems.extend(Message("{file}: {problem}", file=label, problem=note) for note in reading.notes)
    return widget, origin


def _checked(key: str, project: Project) -> tuple[Any, str | None, bool]:
    """The value the program sets for `key` as widget.json would give it, or why there is none
    and whether that is a failure to read it (rather than the program not setting it)."""
    reading = project.reading
    if key not in reading.values:
        return None, reading.unread.get(key), key in reading.failed
    try:
        return parse_widget({key: reading.values[key]}).to_json()[key], None, False
    except InvalidWidget as exc:  # a value widget.json could not hold either (shin 20000)
        return None, Message("{file}: {problem}", file=reading.read_from[key], problem=said(exc)), True


def _close(mine: Any, given: Any) -> bool:
    """Whether the program's value is widget.json's, on the parts widget.json gives."""
    if isinstance(given, dict):
        return isinstance(mine, dict) and all(k in mine and _close(mine[k], v) for k, v in given.items())
    if isinstance(given, list):
        return isinstance(mine, list) and len(mine) == len(given) and all(map(_close, mine, given))
    if isinstance(given, int | float) and isinstance(mine, int | float):
        return abs(mine - given) <= 1e-6
    return bool(mine == given)


def _shown(value: Any) -> str:
    return json.dumps(value, separators=(", ", ": "))

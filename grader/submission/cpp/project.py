"""The Qt projects in a submission's files: a folder with a `.pro` (or, without one, with a
MyGLWidget.cpp), the widget sources its `.pro` compiles, what they set on the C++ side
(`reading`) and the shaders the program loads, as paths of the submission."""

from __future__ import annotations

import posixpath
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import PurePosixPath

from grader.errors import said
from grader.i18n import N_, Message
from grader.submission.cpp.lexer import Unreadable, decode, lex
from grader.submission.cpp.program import read_program
from grader.submission.cpp.reading import Reading, guess_role, read
from grader.submission.files import is_project_file, is_widget_source

MAX_PROJECTS = 16
_LISTED = re.compile(r"\b(SOURCES|HEADERS)\s*[+*]?=([^}\n]*)")
_GLSL_WORDS = {"uniform", "lowp", "mediump", "highp", "const", "layout", "location"}


@dataclass(frozen=True)
class Project:
    root: str
    """Its folder in the submission ("" at the top)."""
    label: str
    """How reports name it: its widget's .cpp (`Ex5_6/MyGLWidget.cpp`)."""
    sources: tuple[str, ...]
    reading: Reading
    loaded: tuple[str, ...]
    """The submission's shaders the program loads."""
    problems: tuple[str, ...]

    def holds(self, path: str) -> bool:
        return self.root == "" or path.startswith(self.root + "/")


def find_projects(files: Mapping[str, bytes], max_bytes: int, problems: list[str]) -> list[Project]:
    """The submission's Qt projects, each read; what cannot be read is said in `problems`."""
    roots = sorted({_folder(p) for p in files if is_project_file(p)})
    for path in sorted(files):
        name = PurePosixPath(path).name.lower()
        if name.endswith(".cpp") and "glwidget" in name and is_widget_source(path):
            if not any(_under(path, root) for root in roots):
                roots.append(_folder(path))
    roots = sorted(set(roots), key=lambda r: (r.count("/"), r))
    if len(roots) > MAX_PROJECTS:
        problems.append(
            Message("more than {most} Qt projects: the C++ of the others is not read", most=MAX_PROJECTS)
        )
        roots = roots[:MAX_PROJECTS]
    return [_project(root, files, max_bytes) for root in roots]


def owner(projects: list[Project], path: str) -> Project | None:
    """The project a file belongs to: the deepest that holds it, or the only one there is."""
    holding = [p for p in projects if p.holds(path)]
    if holding:
        return max(holding, key=lambda p: p.root.count("/") + (p.root != ""))
    return projects[0] if len(projects) == 1 else None


def _project(root: str, files: Mapping[str, bytes], max_bytes: int) -> Project:
    problems: list[str] = []
    sources = _sources(root, files, max_bytes, problems)
    program = read_program({p: files[p] for p in sources}, max_bytes)
    problems.extend(program.problems)
    reading = read(program)
    label = next((s for s in sources if s.lower().endswith("myglwidget.cpp")), None)
    label = label or next((s for s in sources if s.lower().endswith(".cpp")), root or N_("the C++ program"))
    loaded = tuple(dict.fromkeys(p for s in reading.shaders if (p := _shader(root, s, files)) is not None))
    return Project(root, label, sources, reading, loaded, tuple(problems))


def _sources(root: str, files: Mapping[str, bytes], max_bytes: int, problems: list[str]) -> tuple[str, ...]:
    """The widget files the project's .pro compiles; without a .pro (or a list in it), those
    beside it."""
    listed: list[str] = []
    for pro in sorted(p for p in files if is_project_file(p) and _folder(p) == root):
        try:
            text = decode(files[pro], pro, max_bytes)
        except Unreadable as exc:
            problems.append(said(exc))
            continue
        for match in _LISTED.finditer(text.replace("\\\n", " ")):
            for word in match[2].split():
                word = word.strip('"').replace("\\", "/").removeprefix("$$PWD/").removeprefix("$${PWD}/")
                path = posixpath.normpath(posixpath.join(root, word)) if word else ""
                if path.startswith("..") or not is_widget_source(path):
                    continue  # the model loader outside the project, main.cpp, the form
                if path in files:
                    listed.append(path)
                else:
                    problems.append(
                        Message(
                            "{project} lists {file}, which is not in the submission", project=pro, file=word
                        )
                    )
    if listed:
        return tuple(dict.fromkeys(listed))
    return tuple(p for p in sorted(files) if _folder(p) == root and is_widget_source(p))


def _shader(root: str, named: str, files: Mapping[str, bytes]) -> str | None:
    """The submission's file for a shader path the program names (relative to where it runs,
    or absolute on the student's machine): by path, else by its longest tail that one file
    under the project has."""
    named = named.replace("\\", "/")
    if not named.startswith("/"):
        direct = posixpath.normpath(posixpath.join(root, named))
        if direct in files:
            return direct
    parts = [p for p in named.split("/") if p not in ("", ".", "..")]
    shaders = [p for p in files if p.lower().endswith(".vert") and (root == "" or p.startswith(root + "/"))]
    for size in range(len(parts), 0, -1):
        matches = [p for p in shaders if p.split("/")[-size:] == parts[-size:]]
        if matches:
            return matches[0] if len(matches) == 1 else None
    return None


def declared_uniforms(text: str, name: str) -> set[str]:
    """The uniform names a shader declares (comments and `#if 0` blocks left out)."""
    try:
        tokens = lex(text, name).tokens
    except Unreadable:
        return set()
    names: set[str] = set()
    for i, token in enumerate(tokens):
        if token.text != "uniform":
            continue
        for j in range(i + 1, min(i + 64, len(tokens) - 1)):
            if tokens[j].text == ";":
                break
            after = tokens[j + 1].text
            if tokens[j].kind == "id" and after in (",", ";", "[", "=") and tokens[j].text not in _GLSL_WORDS:
                names.add(tokens[j].text)
    return names


def mismatched_uniforms(reading: Reading, shader_uniforms: set[str]) -> list[tuple[str, str]]:
    """(the name the program sets, the shader's own) where the shader declares a uniform for
    the same role under another name: `colFocus` set, `colorFocus` declared."""
    out = []
    for role, name in reading.values.get("uniform_names", {}).items():
        theirs = sorted(u for u in shader_uniforms if guess_role(u) == role)
        if theirs and name not in shader_uniforms:
            out.append((name, theirs[0]))
    return out


def _folder(path: str) -> str:
    parent = posixpath.dirname(path)
    return "" if parent in ("", ".") else parent


def _under(path: str, root: str) -> bool:
    return root == "" or path.startswith(root + "/")

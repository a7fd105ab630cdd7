"""What a student handed in, read into one shape whatever it came as: a shader file, pasted
text, an upload, a folder (a repository, Gradescope's /autograder/submission), or a student's
members of a class zip. Only the files discovery looks at are read (shaders, widget.json, and a
Qt project's .pro and widget sources), each bounded in size, so a huge or hostile folder costs
little.

    handed_in = HandIn.from_path(Path("student-repo"), max_source_bytes=256 * 1024)
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from grader.errors import InvalidSubmission
from grader.submission.widget import WIDGET_FILE

# Here, not in the C++ reader (`cpp`), so that a lone shader does not import the reader.
PROJECT_SUFFIX = ".pro"
CPP_SUFFIXES = (".cpp", ".cc", ".cxx", ".h", ".hh", ".hpp")
_GENERATED = ("moc_", "ui_", "qrc_")  # Qt's build writes these; they hold none of the student's code


def is_widget_source(relative: str) -> bool:
    """A C++ file the reader reads: the widget's (MyGLWidget, BL3GLWidget, GLWidget), not the
    form, the model loader or the files Qt's build generates."""
    name = PurePosixPath(relative).name.lower()
    return name.endswith(CPP_SUFFIXES) and "widget" in name and not name.startswith(_GENERATED)


def is_project_file(relative: str) -> bool:
    return relative.lower().endswith(PROJECT_SUFFIX)


MAX_WIDGET_BYTES = 64 * 1024
SHADER_SUFFIX = ".vert"
# Folders a repository keeps that never hold the student's shaders.
_SKIPPED_DIRS = {"node_modules", "__pycache__", "build", "venv", "__MACOSX"}


@dataclass(frozen=True)
class HandIn:
    """The files of one submission by their path inside it (POSIX, relative), or one shader
    handed in alone (`single`): a single shader is graded on the exercises asked for, a set of
    files by the discovery rule."""

    files: Mapping[str, bytes]
    name: str = ""
    """Who or what was handed in, as reports name it: a student, a folder, a file's name."""
    single: bool = False

    @classmethod
    def shader(cls, data: bytes, name: str) -> HandIn:
        """One shader's bytes: an upload, pasted text, a file."""
        return cls({name: data}, name, single=True)

    @classmethod
    def from_path(cls, path: Path, max_source_bytes: int) -> HandIn:
        """A shader file, or a folder read by `wanted_files`; raises InvalidSubmission when
        there is nothing at `path`."""
        if path.is_file():
            return cls.shader(_read(path, max_source_bytes), path.name)
        if not path.is_dir():
            raise InvalidSubmission(f"cannot read {path}: No such file or folder")
        files = {
            relative: _read(file, limit(relative, max_source_bytes))
            for relative, file in _walk(path)
            if wanted(relative)
        }
        return cls(files, str(path))


def wanted(relative: str) -> bool:
    """A file discovery looks at: a shader, widget values, a Qt project's .pro or widget
    source (MyGLWidget.cpp, BL3GLWidget.h), outside hidden and build folders."""
    parts = PurePosixPath(relative).parts
    if not parts or any(p.startswith(".") or p in _SKIPPED_DIRS for p in parts[:-1]):
        return False
    if parts[-1].startswith("."):  # macOS's ._ex1.vert beside ex1.vert, editors' backups
        return False
    name = parts[-1]
    if name.lower().endswith(SHADER_SUFFIX) or name == WIDGET_FILE:
        return True
    return is_project_file(name) or is_widget_source(name)


def limit(relative: str, max_source_bytes: int) -> int:
    """The size a file may have; one byte more is read, so that decoding can say it is too large."""
    return MAX_WIDGET_BYTES if PurePosixPath(relative).name == WIDGET_FILE else max_source_bytes


def _read(path: Path, limit: int) -> bytes:
    try:
        with path.open("rb") as handle:
            return handle.read(limit + 1)
    except OSError as exc:
        raise InvalidSubmission(f"cannot read {path}: {exc.strerror or exc}") from None


def _walk(root: Path) -> Iterator[tuple[str, Path]]:
    """Files under `root` with their relative paths, skipping hidden folders (.git, .venv),
    build folders and links; sorted, so the same folder gives the same submission."""
    level = [root]
    while level:
        folders: list[Path] = []
        for folder in level:
            try:
                entries = sorted(folder.iterdir())
            except OSError:
                continue
            for entry in entries:
                if entry.is_symlink():
                    continue  # a link may point out of the submission (at a reference shader)
                if entry.is_dir():
                    if not entry.name.startswith(".") and entry.name not in _SKIPPED_DIRS:
                        folders.append(entry)
                elif entry.is_file():
                    yield entry.relative_to(root).as_posix(), entry
        level = folders

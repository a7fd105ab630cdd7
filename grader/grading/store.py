"""The reference side's cache on disk, shared by the processes of one user: the oracle's lighting
of each draw, which is most of what a cold grading computes besides the student's own draws
(~4 ms a state of Patricio, ~150 of them for the six exercises), and the model as read from its
OBJ (~40 ms of parsing in Python).

Safe to share because an entry is a pure function of its key, and the key is made of teacher
data and code only: the scene as loaded (model, camera, light), the grader's own source files
and the host state drawn. A student's widget values can add states, so entries, never change
one. Writes are atomic (a temporary file renamed); an entry that does not read back as what
was written (cut short, another version's) is ignored and made again. The folder is
GRADER_CACHE_DIR, else the user's cache folder; GRADER_CACHE_DIR=off turns the cache off. Its
size is bounded: past MAX_BYTES the oldest entries are removed."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping
from contextlib import suppress
from dataclasses import fields
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from grader.engine.model import Material, Model, read_obj
from grader.engine.scene import Scene
from grader.oracle import Lighting

MAX_BYTES = 512 * 1024 * 1024
"""Past this the oldest entries go (a state of Patricio is ~260 KB: some 2,000 states)."""
PRUNE_EVERY = 500
"""Entries written between two checks of the folder's size (the first write checks it too)."""
_PACKAGE = Path(__file__).resolve().parent.parent
# Lighting's arrays in the order they are stored, each as columns of one float64 block.
_COLUMNS = {
    "ambient": 3,
    "diffuse": 3,
    "specular": 3,
    "n_dot_l": 1,
    "unguarded_specular": 1,
    "r_dot_v": 1,
    "shininess": 1,
    "normal_length": 1,
    "light_distance": 1,
    "position": 4,
    "sensitivity": 1,
}
_WIDTH = sum(_COLUMNS.values())
_MAGIC = b"grader-lighting-1\n"  # and the block's little-endian float64s, row by row
_MODEL_ARRAYS = (("positions", "<f4", 3), ("normals", "<f4", 3), ("material_index", "<i8", 1))


def cache_dir(environ: Mapping[str, str] = os.environ) -> Path | None:
    """The grader's cache folder (GRADER_CACHE_DIR, else $XDG_CACHE_HOME/grader or
    ~/.cache/grader); None when GRADER_CACHE_DIR is "off" or no absolute folder is known."""
    chosen = environ.get("GRADER_CACHE_DIR", "")
    if chosen.lower() in ("off", "0", "none"):
        return None
    if not chosen:
        base = environ.get("XDG_CACHE_HOME", "")
        if not os.path.isabs(base):
            base = os.path.join(os.path.expanduser("~"), ".cache")
        chosen = os.path.join(base, "grader")
    return Path(chosen) if os.path.isabs(chosen) else None


@cache
def _code_digest() -> bytes:
    """The grader's source files: any change of the code makes new entries."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(str(path.relative_to(_PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.digest()


def scene_digest(scene: Scene) -> bytes:
    """The scene as loaded: its numbers and the model's arrays."""
    digest = hashlib.sha256()
    figure = scene.figure
    arrays = {
        "figure": (figure.positions, figure.normals, figure.material_index),
        "floor_positions": (scene.floor_positions,),
        "wall_positions": (scene.wall_positions,),
    }
    digest.update(repr(figure.materials).encode())
    for f in fields(scene):
        if not f.init or f.name == "model_path":  # where the model was read from is not what it is
            continue
        if f.name not in arrays:
            digest.update(f"{f.name}={getattr(scene, f.name)!r};".encode())
            continue
        for array in arrays[f.name]:
            digest.update(f"{f.name}:{array.dtype}{array.shape}".encode())
            digest.update(np.ascontiguousarray(array).tobytes())
    return digest.digest()


class LightingStore:
    """The oracle's lighting on disk, for one scene. Not thread-safe; one per Grader."""

    def __init__(self, folder: Path, scene: Scene) -> None:
        self.folder = folder / "lighting"
        self.scene = scene
        self._prefix: bytes | None = None
        self._saved = 0

    def _path(self, key: Any) -> Path:
        if self._prefix is None:
            self._prefix = _code_digest() + scene_digest(self.scene)
        name = hashlib.sha256(self._prefix + repr(key).encode()).hexdigest()
        return self.folder / name[:2] / name

    def load(self, key: Any, obj: str) -> Lighting | None:
        """The lighting stored under `key` (a canonical state and the drawn object), or None."""
        weight = self.scene.weights(obj)
        try:
            data = self._path(key).read_bytes()
        except OSError:
            return None
        shape = (len(weight) + 1, _WIDTH)
        if data[: len(_MAGIC)] != _MAGIC or len(data) != len(_MAGIC) + shape[0] * shape[1] * 8:
            return None  # cut short, or another layout's
        block = np.frombuffer(data, "<f8", offset=len(_MAGIC)).reshape(shape)
        values: dict[str, Any] = {}
        start = 0
        for name, width in _COLUMNS.items():
            part = block[1:, start] if width == 1 else block[1:, start : start + width]
            values[name] = np.ascontiguousarray(part, np.float64)  # as evaluate made it: contiguous
            start += width
        return Lighting(model_view_det=float(block[0, 0]), weight=weight, **values)

    def save(self, key: Any, lighting: Lighting) -> None:
        """Stores `lighting` under `key`; a folder that cannot be written is no error."""
        rows = len(lighting.weight)
        block = np.zeros((rows + 1, _WIDTH), np.float64)
        block[0, 0] = lighting.model_view_det
        block[1:] = np.column_stack([getattr(lighting, name).reshape(rows, -1) for name in _COLUMNS])
        _write(self._path(key), _MAGIC + block.astype("<f8").tobytes())
        # The first write checks, then every so often: students with their own key moves add many.
        if self._saved % PRUNE_EVERY == 0:
            prune(self.folder, MAX_BYTES)
        self._saved += 1


def prune(folder: Path, max_bytes: int) -> None:
    """Removes the oldest entries (and stale temporary files) until the folder holds at most
    three quarters of `max_bytes`, if it holds more."""
    entries = []
    try:
        for sub in os.scandir(folder):
            if sub.is_dir():
                entries += [(e.stat().st_mtime, e.stat().st_size, e.path) for e in os.scandir(sub.path)]
    except OSError:
        return
    if sum(size for _, size, _ in entries) <= max_bytes:
        return
    kept = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if kept <= max_bytes * 3 // 4:
            break
        try:
            os.remove(path)
            kept -= size
        except OSError:
            pass


def stored_model(folder: Path, path: Path) -> Model:
    """`read_obj(path)`, kept on disk under the OBJ's bytes and those of the MTL files beside it."""
    try:
        digest = hashlib.sha256(_code_digest() + path.read_bytes())
        for mtl in sorted(path.parent.glob("*.mtl")):
            digest.update(mtl.name.encode() + b"\0" + mtl.read_bytes())
    except OSError:
        return read_obj(path)  # which says what is wrong
    entry = folder / "models" / digest.hexdigest()
    try:
        model = _model_from(entry.read_bytes())
    except (OSError, ValueError, KeyError, TypeError):  # not there, or not what was written
        model = None
    if model is None:
        model = read_obj(path)
        _write(entry, _model_bytes(model))
    return model


def _model_bytes(model: Model) -> bytes:
    materials = [[m.name, m.amb, m.diff, m.spec, m.shin] for m in model.materials]
    header = json.dumps({"rows": model.vertex_count, "materials": materials}).encode()
    arrays = [getattr(model, name).astype(kind).tobytes() for name, kind, _ in _MODEL_ARRAYS]
    return header + b"\n" + b"".join(arrays)


def _model_from(data: bytes) -> Model | None:
    header, _, rest = data.partition(b"\n")
    found = json.loads(header)
    rows, values, offset = found["rows"], {}, 0
    for name, kind, width in _MODEL_ARRAYS:
        size = rows * width * np.dtype(kind).itemsize
        if offset + size > len(rest):
            return None
        array = np.frombuffer(rest, kind, rows * width, offset).reshape((rows, width) if width > 1 else rows)
        values[name] = array.astype(np.float32 if kind == "<f4" else np.int64)  # a writable copy
        offset += size
    if offset != len(rest):
        return None
    materials = tuple(
        Material(str(n), tuple(map(float, a)), tuple(map(float, d)), tuple(map(float, s)), float(h))  # type: ignore[arg-type]
        for n, a, d, s, h in found["materials"]
    )
    return Model(materials=materials, **values)


def _write(path: Path, data: bytes) -> None:
    """Writes `data` at `path` atomically (a temporary file renamed); a folder that cannot be
    written (full, read-only) is no error, and leaves no temporary file."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        file = tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False)
    except OSError:
        return
    try:
        with file:
            file.write(data)
        os.replace(file.name, path)
    except OSError:
        with suppress(OSError):
            os.unlink(file.name)

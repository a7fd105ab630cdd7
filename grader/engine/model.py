"""Reads a Wavefront OBJ model the way the course's skeleton (its Model class) does.

Each face is fan-triangulated, (0, 1, 2), (0, 2, 3), ..., and every triangle corner becomes one
drawn vertex carrying its position, its normal from the file and its face's material. This gives
the same flat vertex arrays the C++ program uploads (Patricio: 2988 triangles, 8964 vertices),
which trimesh's loader would merge and reorder, so it is read here directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grader.errors import SceneError


@dataclass(frozen=True)
class Material:
    name: str
    amb: tuple[float, float, float]
    diff: tuple[float, float, float]
    spec: tuple[float, float, float]
    shin: float


@dataclass(frozen=True)
class Model:
    """Drawn vertices of a model, one row per triangle corner."""

    positions: np.ndarray  # (n, 3) float32
    normals: np.ndarray  # (n, 3) float32
    material_index: np.ndarray  # (n,) int, into materials
    materials: tuple[Material, ...]

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    def material_arrays(self) -> dict[str, np.ndarray]:
        """Per-vertex matamb, matdiff, matspec, matshin, as the skeleton uploads them."""
        table = {
            "matamb": np.array([m.amb for m in self.materials], dtype=np.float32),
            "matdiff": np.array([m.diff for m in self.materials], dtype=np.float32),
            "matspec": np.array([m.spec for m in self.materials], dtype=np.float32),
            "matshin": np.array([m.shin for m in self.materials], dtype=np.float32),
        }
        return {name: values[self.material_index] for name, values in table.items()}


def _floats(parts: list[str], count: int, where: str) -> tuple[float, ...]:
    try:
        values = tuple(float(p) for p in parts[:count])
    except ValueError as exc:
        raise SceneError(f"{where}: expected {count} numbers") from exc
    if len(values) != count:
        raise SceneError(f"{where}: expected {count} numbers")
    return values


def read_mtl(path: Path) -> dict[str, Material]:
    materials: dict[str, Material] = {}
    current: dict[str, object] | None = None

    def close() -> None:
        if current is not None:
            materials[str(current["name"])] = Material(
                name=str(current["name"]),
                amb=current.get("Ka", (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
                diff=current.get("Kd", (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
                spec=current.get("Ks", (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
                shin=float(current.get("Ns", 0.0)),  # type: ignore[arg-type]
            )

    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        where = f"{path.name}:{number}"
        if parts[0] == "newmtl":
            close()
            current = {"name": " ".join(parts[1:])}
        elif current is not None and parts[0] in ("Ka", "Kd", "Ks"):
            current[parts[0]] = _floats(parts[1:], 3, where)
        elif current is not None and parts[0] == "Ns":
            current["Ns"] = _floats(parts[1:], 1, where)[0]
    close()
    return materials


def read_obj(path: Path) -> Model:
    """Reads an OBJ and the MTL files it names; materials missing from them get the skeleton's
    fallback (a grey diffuse)."""
    if not path.is_file():
        raise SceneError(f"model file not found: {path}")
    positions: list[tuple[float, ...]] = []
    normals: list[tuple[float, ...]] = []
    library: dict[str, Material] = {}
    material_names: list[str] = []
    material_of: dict[str, int] = {}
    corners_v: list[int] = []
    corners_n: list[int] = []
    corners_m: list[int] = []
    current = -1

    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        where = f"{path.name}:{number}"
        keyword = parts[0]
        if keyword == "v":
            positions.append(_floats(parts[1:], 3, where))
        elif keyword == "vn":
            normals.append(_floats(parts[1:], 3, where))
        elif keyword == "mtllib":
            for name in parts[1:]:
                mtl = path.parent / name
                if mtl.is_file():
                    library.update(read_mtl(mtl))
        elif keyword == "usemtl":
            name = " ".join(parts[1:])
            if name not in material_of:
                material_of[name] = len(material_names)
                material_names.append(name)
            current = material_of[name]
        elif keyword == "f":
            refs = [_face_corner(p, len(positions), len(normals), where) for p in parts[1:]]
            if len(refs) < 3:
                raise SceneError(f"{where}: a face needs at least 3 corners")
            for i in range(1, len(refs) - 1):
                for v, n in (refs[0], refs[i], refs[i + 1]):
                    corners_v.append(v)
                    corners_n.append(n)
                    corners_m.append(current)

    if not corners_v:
        raise SceneError(f"{path}: no faces")
    if min(corners_n) < 0:
        raise SceneError(f"{path}: every face corner needs a normal (v//vn)")
    fallback = Material("default", (0.0, 0.0, 0.0), (0.5, 0.5, 0.5), (0.0, 0.0, 0.0), 0.0)
    materials = tuple(library.get(name, fallback) for name in material_names) or (fallback,)
    index = np.array([max(m, 0) for m in corners_m], dtype=np.int64)
    return Model(
        positions=np.asarray(positions, dtype=np.float32)[corners_v],
        normals=np.asarray(normals, dtype=np.float32)[corners_n],
        material_index=index,
        materials=materials,
    )


def _face_corner(token: str, n_positions: int, n_normals: int, where: str) -> tuple[int, int]:
    """(position index, normal index or -1), zero-based, from 'v', 'v/vt', 'v//vn' or 'v/vt/vn'."""
    fields = token.split("/")
    try:
        v = int(fields[0])
        n = int(fields[2]) if len(fields) >= 3 and fields[2] else 0
    except ValueError as exc:
        raise SceneError(f"{where}: bad face corner {token!r}") from exc
    v = v - 1 if v > 0 else n_positions + v
    n = n - 1 if n > 0 else (n_normals + n if n < 0 else -1)
    if not 0 <= v < n_positions or n >= n_normals:
        raise SceneError(f"{where}: face corner {token!r} out of range")
    return v, n

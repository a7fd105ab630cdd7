"""What the reference model shades, read on its own: each object's vertex attributes, from the
model file (OBJ and its MTL) and the scene's numbers, as the lab's skeleton program uploads them.
None of it comes from the code that feeds GL (`grader.engine.model`, `HostState.attributes`), so
that a mistake in either shows as a disagreement between the reference shaders and this model.

The skeleton's Model class fan-triangulates each face in file order and gives every triangle
corner its position, its normal and its face's material (Ka, Kd, Ks, Ns); a material the MTL
does not define is a grey diffuse one."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grader.engine.scene import HostState, Scene

UNDEFINED_MATERIAL = {"Ka": (0.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.5), "Ks": (0.0, 0.0, 0.0), "Ns": 0.0}
"""What the skeleton gives a face whose material the MTL does not define."""


@dataclass(frozen=True)
class Figure:
    """The model's triangle corners in drawn order, in float64."""

    positions: np.ndarray  # (n, 3)
    normals: np.ndarray  # (n, 3)
    material: np.ndarray  # (n,) index into the tables, in order of first use
    ambient: np.ndarray  # (m, 3) Ka per material
    diffuse: np.ndarray  # (m, 3) Kd
    specular: np.ndarray  # (m, 3) Ks
    shininess: np.ndarray  # (m,) Ns


def figure(path: Path) -> Figure:
    """The model at `path`, read once per version of the file."""
    return _read_figure(str(path), path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=4)
def _read_figure(path: str, _version: int) -> Figure:
    model = Path(path)
    positions: list[list[float]] = []
    normals: list[list[float]] = []
    library: dict[str, dict[str, object]] = {}
    used: dict[str, int] = {}
    corners: list[tuple[int, int, int]] = []  # (position, normal, material) per triangle corner
    material = 0
    for line in model.read_text(encoding="utf-8").splitlines():
        keyword, *rest = line.split() or [""]
        if keyword == "v":
            positions.append([float(x) for x in rest[:3]])
        elif keyword == "vn":
            normals.append([float(x) for x in rest[:3]])
        elif keyword == "mtllib":
            for name in rest:
                if (model.parent / name).is_file():
                    library.update(_read_mtl(model.parent / name))
        elif keyword == "usemtl":
            material = used.setdefault(" ".join(rest), len(used))
        elif keyword == "f":
            ends = [_corner(token, len(positions), len(normals)) for token in rest]
            for second, third in zip(ends[1:-1], ends[2:], strict=True):  # a fan from the first
                corners += [(*end, material) for end in (ends[0], second, third)]
    table = [library.get(name, UNDEFINED_MATERIAL) for name in used] or [UNDEFINED_MATERIAL]
    index = np.array(corners, dtype=np.int64)
    return Figure(
        positions=np.array(positions, dtype=np.float64)[index[:, 0]],
        normals=np.array(normals, dtype=np.float64)[index[:, 1]],
        material=index[:, 2],
        ambient=np.array([m["Ka"] for m in table], dtype=np.float64),
        diffuse=np.array([m["Kd"] for m in table], dtype=np.float64),
        specular=np.array([m["Ks"] for m in table], dtype=np.float64),
        shininess=np.array([m["Ns"] for m in table], dtype=np.float64),
    )


def _corner(token: str, positions: int, normals: int) -> tuple[int, int]:
    """The zero-based position and normal of a face corner 'v//vn' or 'v/vt/vn' (negative
    indices count from the end, as OBJ says)."""
    fields = token.split("/")
    v, n = int(fields[0]), int(fields[2])
    return (v - 1 if v > 0 else positions + v), (n - 1 if n > 0 else normals + n)


def _read_mtl(path: Path) -> dict[str, dict[str, object]]:
    materials: dict[str, dict[str, object]] = {}
    current: dict[str, object] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        keyword, *rest = line.split() or [""]
        if keyword == "newmtl":
            current = materials.setdefault(" ".join(rest), dict(UNDEFINED_MATERIAL, Kd=(0.0, 0.0, 0.0)))
        elif keyword in ("Ka", "Kd", "Ks") and current:
            current[keyword] = tuple(float(x) for x in rest[:3])
        elif keyword == "Ns" and current:
            current["Ns"] = float(rest[0])
    return materials


def attributes(scene: Scene, state: HostState, obj: str) -> dict[str, np.ndarray]:
    """vertex, normal, matamb, matdiff, matspec, matshin (float64, one row per sample vertex) of
    `obj` in `state`: Patricio's distinct vertices, every vertex of the floor and the wall."""
    if obj == "room":
        parts = [attributes(scene, state, part) for part in ("floor", "wall")]
        return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    if obj == "figure":
        model = figure(scene.model_path)
        ambient = model.ambient if state.model_ambient is None else np.array(state.model_ambient)
        specular = model.specular if state.model_specular is None else np.array(state.model_specular)
        shininess = model.shininess if state.model_shininess is None else np.array(state.model_shininess)
        rows = scene.samples("figure").rows
        which = model.material[rows]
        found = {
            "vertex": model.positions[rows],
            "normal": model.normals[rows],
            "matamb": ambient[which],
            "matdiff": model.diffuse[which],
            "matspec": specular[which],
            "matshin": shininess[which],
        }
    else:
        positions = scene.floor_positions if obj == "floor" else scene.wall_positions
        count = len(positions)
        m = state.floor_wall_material
        found = {
            "vertex": np.array(positions, dtype=np.float64),
            "normal": np.tile(scene.floor_normal if obj == "floor" else scene.wall_normal, (count, 1)),
            "matamb": np.tile(m.amb, (count, 1)),
            "matdiff": np.tile(m.diff, (count, 1)),
            "matspec": np.tile(m.spec, (count, 1)),
            "matshin": np.full(count, m.shin),
        }
    if not state.figure_specular:  # the exercises before Phong draw every object without it
        found["matspec"] = np.zeros_like(found["matspec"])
    # The program uploads float32 arrays: the reference shades what the shader is given.
    return {name: array.astype(np.float32).astype(np.float64) for name, array in found.items()}

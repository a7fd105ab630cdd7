"""Build the project's own cartoon figure and write it as a Wavefront OBJ + MTL pair.

The figure is a stand-in for the course's "Patricio" model (which may not be redistributed).
It is assembled from simple shapes only: lat-long ellipsoids, capsules, an open cylinder and
boxes, giving mostly quads plus triangle fans at the poles. It stands upright along +y with its
feet at y = 0 and faces +z. Normals are analytic (smooth) for the curved shapes and flat per
face for the boxes. There is no randomness and the number formatting is fixed, so every run
writes byte-identical files.

Run from the repository root:

    .venv/bin/python scripts/make_figure.py

It writes ``scenes/model/figure.obj`` and ``scenes/model/figure.mtl`` and prints the counts.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
OUT_DIR = REPO / "scenes" / "model"
OBJ_NAME = "figure.obj"
MTL_NAME = "figure.mtl"

# name: (Kd, Ks, Ns); Ka is 0 0 0 for every material.
MATERIALS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float], float]] = {
    "Skin": ((0.79, 0.43, 0.35), (0.0, 0.0, 0.0), 0.0),
    "Pants": ((0.56, 0.68, 0.10), (0.0, 0.0, 0.0), 0.0),
    "Mouth": ((0.51, 0.03, 0.12), (0.0, 0.0, 0.0), 0.0),
    "Brows": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0),
    "Eyes": ((0.8, 0.8, 0.8), (0.5, 0.5, 0.5), 92.16),
    "Pupils": ((0.0, 0.0, 0.0), (0.5, 0.5, 0.5), 92.16),
}


@dataclass
class Part:
    """One shape: positions, normals and faces (local 0-based indices) with a material each.

    Each face is a tuple of (position index, normal index) pairs in counter-clockwise order
    seen from outside.
    """

    name: str
    positions: np.ndarray
    normals: np.ndarray
    faces: list[tuple[tuple[int, int], ...]] = field(default_factory=list)
    materials: list[str] = field(default_factory=list)


def rot_x(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def frame_from_y(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix taking local +y onto the unit vector ``axis``."""
    y = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def latlong(
    name: str,
    rings: Sequence[tuple[float, float]],
    nlon: int,
    scale: Sequence[float],
    centre: Sequence[float],
    rot: np.ndarray | None = None,
    band_materials: Sequence[str] | str = "Skin",
) -> Part:
    """A lat-long surface of revolution around local +y.

    ``rings`` lists (polar angle from +y in degrees, shift along local y) from top to bottom.
    A ring at 0 or 180 degrees is a single pole vertex joined to its neighbour ring by a
    triangle fan; all other bands are quads. Local points are ``scale * u + shift * y`` where
    ``u`` is the unit direction, and normals are ``normalize(u / scale)`` (exact for an
    ellipsoid, and for a capsule or cylinder when the scale is uniform). The shape is then
    rotated by ``rot`` and moved to ``centre``.
    """
    sc = np.asarray(scale, dtype=float)
    rmat = np.eye(3) if rot is None else rot
    phis = np.array([2.0 * math.pi * k / nlon for k in range(nlon)])
    pos: list[np.ndarray] = []
    nrm: list[np.ndarray] = []
    ring_idx: list[list[int]] = []
    for theta_deg, shift in rings:
        th = math.radians(theta_deg)
        if theta_deg in (0.0, 180.0):
            dirs = np.array([[0.0, math.cos(th), 0.0]])
        else:
            s = math.sin(th)
            dirs = np.column_stack([s * np.sin(phis), np.full(nlon, math.cos(th)), s * np.cos(phis)])
        start = len(pos)
        for u in dirs:
            p = sc * u + np.array([0.0, shift, 0.0])
            n = u / sc
            pos.append(p)
            nrm.append(n / np.linalg.norm(n))
        ring_idx.append(list(range(start, len(pos))))

    nb = len(rings) - 1
    if isinstance(band_materials, str):
        mats = [band_materials] * nb
    else:
        mats = list(band_materials)
        assert len(mats) == nb, name
    part = Part(
        name,
        np.asarray(pos) @ rmat.T + np.asarray(centre, dtype=float),
        np.asarray(nrm) @ rmat.T,
    )
    # Longitude phi grows from +z towards +x, so seen from outside at the top (+y) the ring
    # runs clockwise; faces therefore list (upper k+1, upper k, lower k, lower k+1).
    for b in range(nb):
        up, lo = ring_idx[b], ring_idx[b + 1]
        for k in range(nlon):
            k1 = (k + 1) % nlon
            if len(up) == 1:
                face = (up[0], lo[k], lo[k1])
            elif len(lo) == 1:
                face = (up[k1], up[k], lo[0])
            else:
                face = (up[k1], up[k], lo[k], lo[k1])
            part.faces.append(tuple((i, i) for i in face))
            part.materials.append(mats[b])
    return part


def sphere_rings(nlat: int) -> list[tuple[float, float]]:
    """Evenly spaced polar angles, pole to pole, with no shift."""
    return [(180.0 * i / nlat, 0.0) for i in range(nlat + 1)]


def ellipsoid(
    name: str,
    centre: Sequence[float],
    radii: Sequence[float],
    nlon: int,
    nlat: int,
    material: str,
    rot: np.ndarray | None = None,
) -> Part:
    return latlong(name, sphere_rings(nlat), nlon, radii, centre, rot, material)


def capsule(
    name: str,
    a: Sequence[float],
    b: Sequence[float],
    radius: float,
    nlon: int,
    ncap: int,
    material: str,
) -> Part:
    """A capsule from ``a`` (top, local +y end) to ``b``; ``ncap`` bands per hemisphere."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    half = float(np.linalg.norm(pa - pb)) / 2.0
    top = [(90.0 * i / ncap, half) for i in range(ncap + 1)]
    bottom = [(90.0 + 90.0 * i / ncap, -half) for i in range(ncap + 1)]
    rings = top + bottom
    return latlong(
        name,
        rings,
        nlon,
        (radius, radius, radius),
        (pa + pb) / 2.0,
        frame_from_y(pa - pb),
        material,
    )


def tube(
    name: str,
    a: Sequence[float],
    b: Sequence[float],
    radius: float,
    nlon: int,
    material: str,
) -> Part:
    """An open cylinder (side quads only) from ``a`` to ``b``; its ends are hidden inside."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    half = float(np.linalg.norm(pa - pb)) / 2.0
    rings = [(90.0, half), (90.0, -half)]
    return latlong(
        name,
        rings,
        nlon,
        (radius, radius, radius),
        (pa + pb) / 2.0,
        frame_from_y(pa - pb),
        material,
    )


def box(
    name: str,
    centre: Sequence[float],
    size: Sequence[float],
    rot: np.ndarray,
    material: str,
) -> Part:
    """A box with flat per-face normals: 8 shared corners, 6 normals, 6 quads."""
    h = np.asarray(size, dtype=float) / 2.0
    corners = np.array(
        [[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    )

    def corner(sx: int, sy: int, sz: int) -> int:
        return (sx > 0) * 4 + (sy > 0) * 2 + (sz > 0)

    # (normal, four corners counter-clockwise seen from outside)
    quads = [
        ((1, 0, 0), [(1, -1, 1), (1, -1, -1), (1, 1, -1), (1, 1, 1)]),
        ((-1, 0, 0), [(-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1)]),
        ((0, 1, 0), [(-1, 1, 1), (1, 1, 1), (1, 1, -1), (-1, 1, -1)]),
        ((0, -1, 0), [(-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1)]),
        ((0, 0, 1), [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]),
        ((0, 0, -1), [(1, -1, -1), (-1, -1, -1), (-1, 1, -1), (1, 1, -1)]),
    ]
    normals = np.array([q[0] for q in quads], dtype=float)
    part = Part(name, corners @ rot.T + np.asarray(centre, dtype=float), normals @ rot.T)
    for ni, (_, cs) in enumerate(quads):
        part.faces.append(tuple((corner(*c), ni) for c in cs))
        part.materials.append(material)
    return part


# --- the figure -----------------------------------------------------------------------------

HEAD_C = np.array([0.0, 4.6, 0.0])
HEAD_R = np.array([1.1, 1.05, 1.0])


def head_surface(x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    """Point on the front of the head at offsets (x, y) from its centre, and its normal."""
    zz = 1.0 - (x / HEAD_R[0]) ** 2 - (y / HEAD_R[1]) ** 2
    p = np.array([x, y, HEAD_R[2] * math.sqrt(zz)])
    n = p / HEAD_R**2
    return HEAD_C + p, n / np.linalg.norm(n)


# Eye: polar axis along +z. Rings at 25, 55 and 90 degrees on the front, coarser at the back
# (hidden in the head). The first band (the pole fan) is the pupil.
EYE_RINGS = [(0.0, 0.0), (25.0, 0.0), (55.0, 0.0), (90.0, 0.0), (135.0, 0.0), (180.0, 0.0)]
EYE_BANDS = ["Pupils", "Eyes", "Eyes", "Eyes", "Eyes"]
EYE_R = 0.28


def build_parts() -> list[Part]:
    parts: list[Part] = []
    parts.append(ellipsoid("head", HEAD_C, HEAD_R, 24, 16, "Skin"))
    for side, sx in (("left", -1.0), ("right", 1.0)):
        surf, _ = head_surface(sx * 0.38, 0.25)
        centre = surf - np.array([0.0, 0.0, 0.1])
        parts.append(latlong(f"eye_{side}", EYE_RINGS, 12, (EYE_R,) * 3, centre, rot_x(90.0), EYE_BANDS))
    for side, sx in (("left", -1.0), ("right", 1.0)):
        surf, n = head_surface(sx * 0.4, 0.66)
        yaw = math.degrees(math.atan2(n[0], n[2]))
        parts.append(
            box(
                f"brow_{side}",
                surf + 0.03 * n,
                (0.42, 0.07, 0.1),
                rot_y(yaw) @ rot_z(-sx * 12.0),
                "Brows",
            )
        )
    parts.append(ellipsoid("nose", HEAD_C + (0.0, -0.1, 0.95), (0.2, 0.17, 0.24), 10, 6, "Skin"))
    mouth_c, _ = head_surface(0.0, -0.55)
    parts.append(ellipsoid("mouth", mouth_c - (0.0, 0.0, 0.08), (0.42, 0.11, 0.2), 12, 6, "Mouth"))
    for side, sx in (("left", -1.0), ("right", 1.0)):
        parts.append(
            ellipsoid(f"ear_{side}", HEAD_C + (sx * 1.08, 0.0, -0.05), (0.12, 0.28, 0.2), 8, 6, "Skin")
        )
    parts.append(tube("neck", (0.0, 3.8, 0.0), (0.0, 3.15, 0.0), 0.26, 16, "Skin"))
    parts.append(ellipsoid("torso", (0.0, 2.6, 0.0), (0.7, 0.8, 0.48), 18, 12, "Skin"))
    parts.append(ellipsoid("hips", (0.0, 1.75, 0.0), (0.74, 0.48, 0.5), 18, 8, "Pants"))
    for side, sx in (("left", -1.0), ("right", 1.0)):
        parts.append(
            capsule(f"arm_{side}", (sx * 0.62, 3.05, 0.0), (sx * 1.05, 1.95, 0.1), 0.16, 12, 3, "Skin")
        )
        parts.append(ellipsoid(f"hand_{side}", (sx * 1.1, 1.75, 0.12), (0.2, 0.22, 0.2), 10, 5, "Skin"))
    for side, sx in (("left", -1.0), ("right", 1.0)):
        parts.append(
            capsule(f"leg_{side}", (sx * 0.36, 1.6, 0.0), (sx * 0.36, 0.32, 0.0), 0.2, 12, 4, "Pants")
        )
        parts.append(ellipsoid(f"foot_{side}", (sx * 0.36, 0.15, 0.14), (0.24, 0.15, 0.38), 10, 6, "Skin"))
    return parts


# --- output ---------------------------------------------------------------------------------


def fmt(values: np.ndarray) -> str:
    # round first and add 0.0 so that tiny negatives print as 0.000000, never -0.000000
    return " ".join(f"{round(float(x), 6) + 0.0:.6f}" for x in values)


def write_obj(parts: list[Part], path: Path) -> dict[str, int]:
    lines = [
        "# Cartoon figure built from simple shapes by scripts/make_figure.py (do not edit).",
        f"mtllib {MTL_NAME}",
    ]
    counts = {"v": 0, "vn": 0, "faces": 0, "quads": 0, "tris": 0, "triangles": 0}
    per_mat: dict[str, int] = {name: 0 for name in MATERIALS}
    v_off = n_off = 0
    for part in parts:
        lines.append(f"# {part.name}")
        lines.extend(f"v {fmt(p)}" for p in part.positions)
        lines.extend(f"vn {fmt(n)}" for n in part.normals)
        current = None
        for face, mat in zip(part.faces, part.materials, strict=True):
            if mat != current:
                lines.append(f"usemtl {mat}")
                current = mat
            lines.append("f " + " ".join(f"{v_off + vi + 1}//{n_off + ni + 1}" for vi, ni in face))
            counts["faces"] += 1
            counts["quads" if len(face) == 4 else "tris"] += 1
            counts["triangles"] += len(face) - 2
            per_mat[mat] += len(face) - 2
        v_off += len(part.positions)
        n_off += len(part.normals)
    counts["v"], counts["vn"] = v_off, n_off
    path.write_text("\n".join(lines) + "\n", encoding="ascii", newline="\n")
    return counts | {f"tri[{k}]": v for k, v in per_mat.items()}


def write_mtl(path: Path) -> None:
    lines = ["# Materials for figure.obj, written by scripts/make_figure.py (do not edit)."]
    for name, (kd, ks, ns) in MATERIALS.items():
        lines += [
            "",
            f"newmtl {name}",
            "Ka 0 0 0",
            "Kd " + " ".join(f"{c:g}" for c in kd),
            "Ks " + " ".join(f"{c:g}" for c in ks),
            f"Ns {ns:g}",
        ]
    path.write_text("\n".join(lines) + "\n", encoding="ascii", newline="\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT_DIR, help="folder for figure.obj and figure.mtl")
    out_dir: Path = parser.parse_args().out
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = build_parts()
    counts = write_obj(parts, out_dir / OBJ_NAME)
    write_mtl(out_dir / MTL_NAME)
    print(
        f"v {counts['v']}, vn {counts['vn']}, faces {counts['faces']} "
        f"({counts['quads']} quads, {counts['tris']} triangles)"
    )
    print(f"fan-triangulated: {counts['triangles']} triangles = {3 * counts['triangles']} drawn vertices")
    print("triangles per material: " + ", ".join(f"{name} {counts[f'tri[{name}]']}" for name in MATERIALS))


if __name__ == "__main__":
    main()

"""A numpy stand-in for the GL engine, so that grading logic can be tested without EGL.

Its programs are not GLSL: each is a `FakeShader`, the lab's reference computation (ambient +
Lambert diffuse + Phong specular per vertex in SCO, as reference_shaders/exN.vert write it) with
knobs that each change one thing, as a student's mistake would. A source text is known to the
engine by registration (`register`, or `FakeEngine.for_lab` for the reference shaders and the known
mistakes derived from them), or is itself a spec: "fake: ex2 ambient=off specular_guard=off".
Anything else fails to compile, as does the spec "fake: compile_error".
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal, get_args

import numpy as np

from grader.engine.protocol import Draw, Interface, ShaderBuildError
from grader.settings import Settings

Vec3 = tuple[float, float, float]
Ambient = Literal["matamb", "off", "light", "matdiff"]
NormalRule = Literal["normal_matrix", "model_view", "transpose", "object"]
SPEC_PREFIX = "fake:"


@dataclass(frozen=True)
class FakeShader:
    """One vertex shader as a model: exercise 2's reference with the skeleton's light unless a
    knob says otherwise. A light value given as None is the uniform the program sets."""

    specular: bool = True  # False: Lambert, ambient + diffuse (exercise 1)
    light_position: Vec3 | None = (1.0, 1.0, 1.0)  # in SCA; None: uniform posFocus
    light_color: Vec3 | None = (0.8, 0.8, 0.8)  # None: uniform colorFocus
    ambient_light: Vec3 | None = (0.2, 0.2, 0.2)  # None: uniform llumAmbient
    ambient: Ambient = "matamb"  # llumAmbient * matamb; off; llumAmbient alone; * matdiff
    normal: NormalRule = "normal_matrix"  # inverse(transpose(mat3(view*TG))); mat3(view*TG); ...
    normalize_normal: bool = True
    light_view: bool = True  # posFocus multiplied by view (False: the light follows the camera)
    normalize_light: bool = True
    diffuse_clamp: bool = True  # no diffuse where dot(L, N) <= 0
    specular_guard: bool = True  # no specular where dot(N, L) < 0
    rv_guard: bool = True  # no specular where dot(R, V) < 0 (without it, pow() of a negative: NaN)
    reflect_flipped: bool = False  # R = reflect(L, N)
    view_flipped: bool = False  # V = normalize(vertSCO.xyz)
    normalize_view: bool = True
    shininess: float | None = None  # a constant exponent instead of matshin
    swap_materials: bool = False  # diffuse with matspec, specular with matdiff
    unlit: bool = False  # the untouched skeleton: fcolor = matdiff
    reversed_matrices: bool = False  # gl_Position = TG * view * proj * vertex
    nan: bool = False  # fcolor = NaN where dot(N, L) < 0

    def interface(self) -> Interface:
        """The active attributes and uniforms, as the GLSL compiler would leave them: what the
        computation never reads is optimised away (matspec and matshin in exercise 1)."""
        lit = not self.unlit
        used = {
            "vertex": True,
            "normal": lit,
            "matamb": lit and self.ambient == "matamb",
            "matdiff": self.unlit or self.ambient == "matdiff" or not self.swap_materials or self.specular,
            "matspec": lit and (self.specular or self.swap_materials),
            "matshin": lit and self.specular,
        }
        attributes = {name: 1 if name == "matshin" else 3 for name, on in used.items() if on}
        uniforms = {"proj": 16, "view": 16, "TG": 16}
        for name, value, on in (
            ("llumAmbient", self.ambient_light, lit and self.ambient != "off"),
            ("colorFocus", self.light_color, lit),
            ("posFocus", self.light_position, lit),
        ):
            if on and value is None:
                uniforms[name] = 3
        return Interface(
            attributes=attributes,
            attribute_types=dict.fromkeys(attributes, "f"),
            uniforms=uniforms,
            uniform_arrays=dict.fromkeys(uniforms, 1),
        )

    @np.errstate(all="ignore")  # NaN and Inf are outputs, as on the GPU
    def run(self, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        """fcolor (n, 3) and gl_Position (n, 4) of every vertex, computed in float64 from the
        draw's float32 values; what the draw does not set reads 0, as in GL."""
        n = draw.vertex_count

        def attribute(name: str, k: int) -> np.ndarray:
            found = draw.attributes.get(name)
            return np.zeros((n, k)) if found is None else np.asarray(found, dtype=np.float64).reshape(n, k)

        def uniform(name: str, k: int) -> np.ndarray:
            found = draw.uniforms.get(name)
            return np.zeros(k) if found is None else np.asarray(found, dtype=np.float64).reshape(k)

        def matrix(name: str) -> np.ndarray:
            return uniform(name, 16).reshape(4, 4).T  # glm's bytes are column-major

        def light(value: Vec3 | None, name: str) -> np.ndarray:
            return uniform(name, 3) if value is None else np.array(value, dtype=np.float64)

        proj, view, tg = matrix("proj"), matrix("view"), matrix("TG")
        vertex = np.hstack([attribute("vertex", 3), np.ones((n, 1))])
        model_view = view @ tg
        vert_sco = vertex @ model_view.T
        clip = vertex @ (tg @ view @ proj).T if self.reversed_matrices else vert_sco @ proj.T
        if self.unlit:
            return attribute("matdiff", 3).astype(np.float32), clip.astype(np.float32)
        matamb, matdiff, matspec = (attribute(a, 3) for a in ("matamb", "matdiff", "matspec"))
        matshin = attribute("matshin", 1)[:, 0]
        n_sco = attribute("normal", 3) @ self._normal_matrix(model_view[:3, :3]).T
        if self.normalize_normal:
            n_sco = _normalize(n_sco)
        focus = light(self.light_position, "posFocus")
        focus_sco = view @ np.r_[focus, 1.0] if self.light_view else np.r_[focus, 1.0]
        l_sco = focus_sco[:3] - vert_sco[:, :3]
        if self.normalize_light:
            l_sco = _normalize(l_sco)
        color_focus = light(self.light_color, "colorFocus")
        ambient_light = light(self.ambient_light, "llumAmbient")
        if self.ambient == "off":
            ambient = np.zeros((n, 3))
        else:
            ambient = ambient_light * {"matamb": matamb, "light": 1.0, "matdiff": matdiff}[self.ambient]
        kd, ks = (matspec, matdiff) if self.swap_materials else (matdiff, matspec)
        ndl = _dot(l_sco, n_sco)
        lit = (ndl > 0) | (not self.diffuse_clamp)
        color = ambient + np.where(lit[:, None], color_focus * kd * ndl[:, None], 0.0)
        if self.specular:
            color = color + self._specular(n_sco, l_sco, ndl, vert_sco, ks, matshin, color_focus)
        if self.nan:
            color[ndl < 0] = np.nan
        return color.astype(np.float32), clip.astype(np.float32)

    def _normal_matrix(self, m3: np.ndarray) -> np.ndarray:
        """The matrix the normal is multiplied by, from mat3(view * TG), by the `normal` knob."""
        if self.normal == "model_view":
            return m3
        if self.normal == "transpose":
            return m3.T
        if self.normal == "object":
            return np.eye(3)
        det = np.linalg.det(m3)  # GLSL's inverse() of a singular matrix divides by 0
        return np.linalg.inv(m3.T) if det != 0 else np.full((3, 3), np.nan)

    def _specular(
        self,
        n_sco: np.ndarray,
        l_sco: np.ndarray,
        ndl: np.ndarray,
        vert_sco: np.ndarray,
        ks: np.ndarray,
        matshin: np.ndarray,
        color_focus: np.ndarray,
    ) -> np.ndarray:
        """Especular() of the handout, with its guards, under this shader's knobs."""
        incident = l_sco if self.reflect_flipped else -l_sco
        r = incident - 2.0 * _dot(n_sco, incident)[:, None] * n_sco  # GLSL reflect(I, N)
        v = vert_sco[:, :3] if self.view_flipped else -vert_sco[:, :3]
        if self.normalize_view:
            v = _normalize(v)
        rdv = _dot(r, v)
        blocked = matshin == 0
        if self.specular_guard:
            blocked |= ndl < 0
        if self.rv_guard:
            blocked |= rdv < 0
        exponent = matshin if self.shininess is None else np.full_like(matshin, self.shininess)
        # llvmpipe's pow(), exp2(y * log2(x)): NaN for a negative base, and Inf past float32's
        # range, so that matspec = 0 times it is NaN as on the GPU.
        shine = np.exp2(exponent * np.log2(rdv)).astype(np.float32).astype(np.float64)
        return np.where(blocked[:, None], 0.0, ks * color_focus * shine[:, None])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of 3-vectors."""
    found: np.ndarray = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]
    return found


def _normalize(v: np.ndarray) -> np.ndarray:
    """GLSL's normalize() per row: NaN for a zero vector, as on the GPU."""
    found: np.ndarray = v / np.sqrt(_dot(v, v))[:, None]
    return found


# What reference_shaders/exN.vert compute, as FakeShader knobs.
REFERENCES: dict[int, FakeShader] = {
    1: FakeShader(specular=False),
    2: FakeShader(),
    3: FakeShader(),
    4: FakeShader(light_position=(1.0, 0.0, 1.0)),
    5: FakeShader(light_position=None, light_color=None, ambient_light=None),
    6: FakeShader(light_position=None, light_color=None, ambient_light=None),
}

# The known mistakes of scenes/mistakes.toml as knobs on their exercise's reference, by (id, the
# text their first replacement puts in, or their shader file's name).
MISTAKES: dict[tuple[str, str], str] = {
    ("no_normal_matrix", "mat3 NormalMatrix = mat3(view * TG);"): "normal=model_view",
    ("normal_matrix_transposed", "mat3 NormalMatrix = transpose(mat3(view * TG));"): "normal=transpose",
    ("object_space_normal", "vec3 NormSCO = normalize(normal);"): "normal=object",
    ("light_not_in_sco", "vec4 focusSCO = vec4(posFocus, 1.0);"): "light_view=off",
    ("normal_not_normalized", "vec3 NormSCO = NormalMatrix * normal;"): "normalize_normal=off",
    ("light_vector_not_normalized", "vec3 L = focusSCO.xyz - vertSCO.xyz;"): "normalize_light=off",
    ("ambient_missing", "return vec3(0);"): "ambient=off",
    ("ambient_without_matamb", "return llumAmbient;"): "ambient=light",
    ("ambient_with_matdiff", "return llumAmbient * matdiff;"): "ambient=matdiff",
    ("diffuse_not_clamped", "if (true)"): "diffuse_clamp=off",
    ("materials_swapped", "colRes = colFocus * matspec * dot(L, NormSCO);"): "swap_materials=on",
    ("lambert_for_phong", ""): "specular=off",
    ("reflect_wrong_sign", "vec3 R = reflect(L, NormSCO);"): "reflect_flipped=on",
    ("view_vector_flipped", "vec3 V = normalize(vertSCO.xyz);"): "view_flipped=on",
    ("view_vector_not_normalized", "vec3 V = -vertSCO.xyz;"): "normalize_view=off",
    ("specular_without_guard", "if (matshin == 0)"): "specular_guard=off",
    ("shininess_fixed", "float shine = pow(dot(R, V), 10.0);"): "shininess=10",
    ("wrong_light_position", "vec3 posFocus = vec3(1, 1, 1);  // in SCA"): "light_position=1,1,1",
    ("light_hardcoded", "vec3 posFocus = vec3(1, 0, 1);"): "light_position=1,0,1",
    ("light_hardcoded", "vec3 posFocus = vec3(1, 1, 1);"): "light_position=1,1,1",
    ("light_color_ignored", "vec3 colorFocus = vec3(0.8, 0.8, 0.8);"): "light_color=0.8,0.8,0.8",
    ("light_color_ignored", "vec3 colorFocus = vec3(1.0);"): "light_color=1,1,1",
    ("wrong_matrix_order", "gl_Position = TG * view * proj * vec4(vertex, 1.0);"): "reversed_matrices=on",
    ("untouched_skeleton", "skeleton.vert"): "unlit=on",
}


def parse_spec(text: str) -> FakeShader:
    """The model a spec source describes: "fake: [exN] knob=value ...", exercise N's reference
    (exercise 2's by default) with the knobs changed; a value is on/off, a number, x,y,z, or
    "uniform" for a light value the program sets. "fake: compile_error", or a spec it cannot
    read, raises ShaderBuildError with a Mesa-style log, so the report's error paths run."""
    words = text.strip().removeprefix(SPEC_PREFIX).split()
    if "compile_error" in words:
        raise ShaderBuildError("compile", "0:1(1): error: syntax error, unexpected IDENTIFIER")
    shader = FakeShader()
    if words and words[0].startswith("ex") and words[0][2:].isdigit() and int(words[0][2:]) in REFERENCES:
        shader = REFERENCES[int(words.pop(0)[2:])]
    kinds = {f.name: str(f.type) for f in fields(FakeShader)}
    for word in words:
        name, _, value = word.partition("=")
        try:
            if name not in kinds or not value:
                raise ValueError("not a knob=value of FakeShader")
            shader = replace(shader, **{name: _value(kinds[name], value)})
        except ValueError as exc:
            raise ShaderBuildError("compile", f"0:1(1): error: {word!r}: {exc}") from None
    return shader


def _value(kind: str, text: str) -> Any:
    """A knob's value from its spec text, by the field's annotation."""
    if kind == "bool":
        if text not in ("on", "off"):
            raise ValueError("write on or off")
        return text == "on"
    if kind.startswith("Vec3"):
        parts = () if text == "uniform" else tuple(float(p) for p in text.split(","))
        if parts and len(parts) != 3:
            raise ValueError("write x,y,z or uniform")
        return parts or None
    if kind.startswith("float"):
        return None if text == "matshin" else float(text)
    choices = get_args(Ambient if kind == "Ambient" else NormalRule)
    if text not in choices:
        raise ValueError(f"write one of {', '.join(choices)}")
    return text


@dataclass(frozen=True, eq=False)
class FakeProgram:
    """A built fake program: its source, the key caches use (GL's own), what it reads, its model."""

    source: str
    key: str
    interface: Interface
    shader: FakeShader


class FakeEngine:
    """An Engine[FakeProgram] in numpy: no GL, no GLSL, deterministic, milliseconds per draw."""

    def __init__(
        self, size: int = 256, shaders: Mapping[str, FakeShader | ShaderBuildError] | None = None
    ) -> None:
        self.size = size
        self._known: dict[str, FakeShader | ShaderBuildError] = dict(shaders or {})
        self._programs: dict[str, FakeProgram] = {}
        self.compiled: list[str] = []  # each source built, in order (a program is built once)

    @classmethod
    def for_lab(cls, settings: Settings | None = None, size: int | None = None) -> FakeEngine:
        """An engine that knows the settings' reference shaders and the known mistakes derived
        from them (as Grader derives them) that MISTAKES describes; others stay unknown."""
        from grader.grading.exercises import load_exercises  # the engine layer needs none of grading
        from grader.grading.mistakes import load_mistakes

        settings = settings or Settings()
        engine = cls(settings.image_size if size is None else size)
        mistakes = load_mistakes(settings.scenes_dir, settings.reference_dir)
        for number, exercise in load_exercises(settings.scenes_dir, settings.reference_dir).items():
            if number not in REFERENCES:
                continue
            engine.register(exercise.reference_source, REFERENCES[number])
            for mistake in mistakes:
                which = mistake.source_file.name if mistake.source_file else mistake.replacements[0][1]
                knobs = MISTAKES.get((mistake.id, which))
                source = mistake.source_for(exercise) if knobs is not None else None
                if source is not None:
                    engine.register(source, parse_spec(f"ex{number} {knobs}"))
        return engine

    def register(self, source: str, model: FakeShader | ShaderBuildError) -> None:
        """Makes `source` build to `model`, or fail with the given error."""
        self._known[source] = model
        self._programs.pop(source, None)

    @property
    def info(self) -> dict[str, str]:
        """Stands for the driver's strings in the report, saying that no GPU drew anything."""
        return {"GL_RENDERER": "numpy fake", "GL_VERSION": "none", "GL_VENDOR": "grader.engine.fake"}

    def compile(self, source: str) -> FakeProgram:
        """The registered or spec'd model of `source`; ShaderBuildError for any other text."""
        found = self._programs.get(source)
        if found is not None:
            return found
        model = self._known.get(source)
        if model is None and source.lstrip().startswith(SPEC_PREFIX):
            model = parse_spec(source)
        if model is None:
            model = ShaderBuildError("compile", "0:1(1): error: a shader the fake engine does not know")
        if isinstance(model, ShaderBuildError):
            raise ShaderBuildError(model.stage, model.log)
        key = hashlib.blake2b(source.encode("utf-8"), digest_size=12).hexdigest()
        program = FakeProgram(source, key, model.interface(), model)
        self._programs[source] = program
        self.compiled.append(source)
        return program

    def capture(self, program: FakeProgram, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
        """fcolor (n, 3) and gl_Position (n, 4), float32, as transform feedback returns them."""
        return program.shader.run(draw)

    def render(self, program: FakeProgram, draws: Sequence[Draw], clear_color: Sequence[float]) -> np.ndarray:
        """Rasterizes the draws' triangles at pixel centres with a depth test (the first drawn
        wins a tie, as GL_LESS) and perspective-correct colours, top row first."""
        size = self.size
        image = np.tile(np.asarray(clear_color, dtype=np.float64), (size * size, 1))
        found = []
        for draw in draws:
            color, position = program.shader.run(draw)
            count = draw.vertex_count // 3 * 3
            found.append(
                _fragments(position[:count].reshape(-1, 3, 4), color[:count].reshape(-1, 3, 3), size)
            )
        if found:
            pixel, depth, color = (np.concatenate(parts) for parts in zip(*found, strict=True))
            order = np.lexsort((np.arange(len(pixel)), depth, pixel))
            first = np.diff(pixel[order], prepend=-1) != 0
            image[pixel[order][first]] = color[order][first]
        image = np.round(np.clip(np.nan_to_num(image, nan=0.0), 0.0, 1.0) * 255.0)
        return image.astype(np.uint8).reshape(size, size, 3)

    def forget(self, program: FakeProgram) -> None:
        """Drops a built program (a student's, after grading); its source stays registered."""
        if self._programs.get(program.source) is program:
            del self._programs[program.source]

    def release(self) -> None:
        """Drops every built program; there is nothing else to free."""
        self._programs.clear()


# Pixel centres tested at once: bounds the memory of a screen-filling triangle (one triangle is
# never split, so a 512 px image is about the most this fake is meant for).
_CANDIDATES = 1 << 18


@np.errstate(all="ignore")
def _fragments(clip: np.ndarray, color: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pixel index, depth, colour) of every fragment of the triangles `clip` (t, 3, 4) coloured
    `color` (t, 3, 3): the pixel centres inside each, either winding. A triangle with a vertex
    behind the eye or not finite is dropped (there is no clipping), and so is a fragment outside
    the depth range."""
    clip, color = clip.astype(np.float64), color.astype(np.float64)
    keep = (clip[..., 3] > 1e-6).all(axis=1) & np.isfinite(clip).all(axis=(1, 2))
    clip, color = clip[keep], color[keep]
    w = clip[..., 3]
    x = (clip[..., 0] / w + 1.0) * 0.5 * size
    y = (1.0 - clip[..., 1] / w) * 0.5 * size  # rows from the top
    z = clip[..., 2] / w
    c0 = np.clip(np.ceil(x.min(axis=1) - 0.5), 0, size).astype(np.int64)
    r0 = np.clip(np.ceil(y.min(axis=1) - 0.5), 0, size).astype(np.int64)
    width = np.clip(np.floor(x.max(axis=1) - 0.5), -1, size - 1).astype(np.int64) - c0 + 1
    height = np.clip(np.floor(y.max(axis=1) - 0.5), -1, size - 1).astype(np.int64) - r0 + 1
    counts = np.maximum(width, 0) * np.maximum(height, 0)
    ends = np.cumsum(counts)
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    start = 0
    while start < len(counts):
        base = ends[start - 1] if start else 0
        stop = max(int(np.searchsorted(ends, base + _CANDIDATES, side="right")), start + 1)
        tri = np.repeat(np.arange(start, stop), counts[start:stop])
        local = np.arange(len(tri)) - (ends - counts - base)[tri]
        col, row = c0[tri] + local % width[tri], r0[tri] + local // width[tri]
        tx, ty = x[tri] - (col + 0.5)[:, None], y[tri] - (row + 0.5)[:, None]  # vertices - centre
        # Barycentric weights: each sub-triangle's signed area over the whole's.
        edges = np.stack([tx[:, j] * ty[:, k] - tx[:, k] * ty[:, j] for j, k in ((1, 2), (2, 0), (0, 1))], 1)
        b = edges / edges.sum(axis=1, keepdims=True)
        depth = (b * z[tri]).sum(axis=1)
        inside = (b >= 0).all(axis=1) & (np.abs(depth) <= 1.0)
        weights = b[inside] / w[tri[inside]]
        weights /= weights.sum(axis=1, keepdims=True)
        colors = (weights[:, :, None] * color[tri[inside]]).sum(axis=1)
        out.append((row[inside] * size + col[inside], depth[inside], colors))
        start = stop
    if not out:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 3))
    return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))  # type: ignore[return-value]

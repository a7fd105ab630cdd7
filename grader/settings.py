"""Settings of a grading run, read from the environment only at the edges (CLI, service)."""

from __future__ import annotations

import dataclasses
import os
import reprlib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Self

from pydantic import AfterValidator, Field, ValidationError
from pydantic_settings import BaseSettings, EnvSettingsSource, PydanticBaseSettingsSource, SettingsConfigDict

from grader.errors import InvalidSetting
from grader.i18n import DEFAULT_LANGUAGE, LANGUAGES

PROJECT_ROOT = Path(__file__).resolve().parent.parent
"""The checkout this package runs from (its parent folder; site-packages when installed as a wheel)."""
PACKAGED_DATA = Path(__file__).resolve().parent / "_data"
"""Where a wheel carries the project's scenes/ and reference_shaders/ (setup.py copies them in)."""
DATA_ROOT = PACKAGED_DATA if (PACKAGED_DATA / "scenes").is_dir() else PROJECT_ROOT
"""The one place the data is read from: the wheel's copy when there is one, else the checkout's
top-level folders (an editable install, or PYTHONPATH=checkout as the Gradescope bundle runs)."""
DEFAULT_SCENES = DATA_ROOT / "scenes"
DEFAULT_REFERENCE_SHADERS = DATA_ROOT / "reference_shaders"
DEFAULT_SEED = 20261215
MAX_SEED = 2**63 - 1
"""The largest seed: what a job store's integer column holds, on every path alike."""
IMAGE_COMPARES = ("tolerant", "exact", "mean")


def _number(value: float) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def at_least(low: float, note: str = "") -> AfterValidator:
    """A check that a number is `low` or more; `note` follows the bound in the message (" (0: off)")."""

    def check(value: float | None) -> float | None:
        if value is not None and value < low:
            raise ValueError(f"must be at least {_number(low)}{note}, got {_number(value)}")
        return value

    return AfterValidator(check)


def _positive(value: float) -> float:
    if value <= 0:
        raise ValueError(f"must be positive, got {_number(value)}")
    return value


def between(low: int, high: int) -> AfterValidator:
    """A check that a whole number is from `low` to `high`."""

    def check(value: int) -> int:
        if not low <= value <= high:
            raise ValueError(f"must be between {low} and {high}, got {_number(value)}")
        return value

    return AfterValidator(check)


def _one_of(*choices: str) -> AfterValidator:
    def check(value: str) -> str:
        if value not in choices:
            raise ValueError(f"must be {', '.join(choices[:-1])} or {choices[-1]}, got {value!r}")
        return value

    return AfterValidator(check)


Positive = Annotated[float, AfterValidator(_positive)]

# What pydantic's own checks (types, parsing) mean, in words; a check of ours says it itself.
_MUST_BE = {
    "int_parsing": "must be a whole number",
    "int_type": "must be a whole number",
    "int_from_float": "must be a whole number",
    "float_parsing": "must be a number",
    "float_type": "must be a number",
    "finite_number": "must be a finite number",
    "bool_parsing": "must be true or false",
    "bool_type": "must be true or false",
    "string_type": "must be text",
    "path_type": "must be a path",
}


def _invalid(exc: ValidationError) -> InvalidSetting:
    """The first error: the setting, what it must be and what it was."""
    error = exc.errors(include_url=False)[0]
    name = ".".join(str(part) for part in error["loc"]) or "the settings"
    if error["type"] == "extra_forbidden":
        return InvalidSetting(name, "is not a setting")
    if error["type"] == "value_error":
        return InvalidSetting(name, str(error["ctx"]["error"]))
    what = _MUST_BE.get(error["type"]) or error["msg"].replace("Input should be", "must be")
    return InvalidSetting(name, f"{what}, got {reprlib.repr(error['input'])}")


class _Environment(EnvSettingsSource):
    """pydantic-settings' environment source over `environ` (os.environ, or a test's dict) that sees
    only the variables of the class's ENVIRONMENT fields, by their exact names."""

    def __init__(self, settings_cls: type[EnvSettings], environ: Mapping[str, str]) -> None:
        self.variables = {settings_cls.env_name(name): name for name in settings_cls.ENVIRONMENT}
        self.environ = environ
        super().__init__(settings_cls)

    def _load_env_vars(self) -> Mapping[str, str | None]:
        return {
            name if self.case_sensitive else name.lower(): value
            for name, value in self.environ.items()
            if name in self.variables and (value or not self.env_ignore_empty)
        }

    def __call__(self) -> dict[str, Any]:
        """The values found (still text), by field name."""
        return {self.variables.get(key, key): value for key, value in super().__call__().items()}


class EnvSettings(BaseSettings):
    """Base of the settings classes: frozen and validated, a bad value an `InvalidSetting` in one
    line. `Cls(...)` takes only what it is given; `Cls.from_env` also reads the GRADER_* variables of
    the fields in ENVIRONMENT (GRADER_ and the name in capitals, or the field's alias)."""

    model_config = SettingsConfigDict(
        frozen=True,
        extra="forbid",
        env_prefix="GRADER_",
        populate_by_name=True,
        use_attribute_docstrings=True,
        allow_inf_nan=False,
        protected_namespaces=(),
    )
    ENVIRONMENT: ClassVar[tuple[str, ...]] = ()

    def __init__(self, **values: Any) -> None:
        try:
            super().__init__(**values)
        except ValidationError as exc:
            raise _invalid(exc) from None

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        # `dataclasses.replace(settings, image_size=64)` works as it did when the settings were
        # frozen dataclasses: it calls the class with every field, so the copy is validated.
        shape = dataclasses.make_dataclass(
            cls.__name__, [(n, f.annotation) for n, f in cls.model_fields.items()]
        )
        cls.__dataclass_fields__ = shape.__dataclass_fields__  # type: ignore[attr-defined]

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        return (init_settings,)  # the environment is read by from_env only

    @classmethod
    def env_name(cls, field: str) -> str:
        """The environment variable `from_env` reads the field from."""
        alias = cls.model_fields[field].validation_alias
        return alias if isinstance(alias, str) else cls.model_config["env_prefix"] + field.upper()

    @classmethod
    def _from(cls, environ: Mapping[str, str] | None, given: Mapping[str, Any]) -> Self:
        """The settings of `environ`'s variables (os.environ's when None) under `given`, naming the
        variable in the error when a bad value came from one."""
        found = _Environment(cls, os.environ if environ is None else environ)()
        try:
            return cls(**{**found, **given})
        except InvalidSetting as exc:
            if exc.name in found and exc.name not in given:
                raise InvalidSetting(cls.env_name(exc.name), exc.problem) from None
            raise


def only_set(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides that are set (not None)."""
    return {k: v for k, v in overrides.items() if v is not None}


class Settings(EnvSettings):
    """How a submission is graded. Every field has a default a course can override; `Settings()`
    is the defaults, `Settings.from_env()` reads the GRADER_* variables of ENVIRONMENT."""

    ENVIRONMENT: ClassVar[tuple[str, ...]] = (
        "seed",
        "time_limit_s",
        "model_path",
        "worker_memory_mb",
        "image_size",
        "scenes_dir",
        "lang",
    )

    seed: Annotated[int, between(0, MAX_SEED)] = DEFAULT_SEED
    """Seeds the variants the student cannot predict; the same seed gives the same report."""
    time_limit_s: Annotated[Positive, Field(validation_alias="GRADER_TIME_LIMIT")] = 20.0
    """Wall-clock limit of one grading; past it the result is a timeout."""
    slow_draw_s: Positive = 0.1
    """A draw slower than this that also keeps the grading's thread busy for half as long (not a
    machine's pause) stops the grading as a timeout at once instead of at the time limit; the
    program's first draw, which pays the driver's compile, is tried twice. The reference's draw
    of Patricio takes ~0.15 ms on llvmpipe; a grading makes 20-150 of them."""
    max_source_bytes: Annotated[int, at_least(1)] = 256 * 1024
    """The largest shader source graded."""
    worker_memory_mb: Annotated[
        int | None, at_least(0, " (0: no limit)"), AfterValidator(lambda mb: mb or None)
    ] = Field(4096, validation_alias="GRADER_WORKER_MEMORY_MB")
    """Address-space limit of each grading worker (RLIMIT_AS); None (or 0) for none."""
    image_size: Annotated[int, between(8, 4096)] = 256
    """Side of the square images rendered for the image check and the difference picture."""
    msaa_samples: Annotated[int, at_least(0)] = 0
    """Multisampling of the rendered images (0: off)."""
    variant_scale: Positive = 1.0
    """Scales how many states each variant draws (at least one each)."""
    image_checks: bool = True
    """False grades from the captured samples alone: image checks are skipped and each
    exercise's other checks are scaled to its full points."""
    image_compare: Annotated[str, _one_of(*IMAGE_COMPARES)] = "tolerant"
    """How images are compared: "tolerant" (3x3 position-tolerant), "exact" (per pixel, with a
    threshold) or "mean" (mean absolute difference, as some course graders do)."""
    scenes_dir: Annotated[Path, Field(validation_alias="GRADER_SCENES")] = DEFAULT_SCENES
    """The scene, the exercises and the known mistakes (scene.toml, exercises/, mistakes.toml): a
    course's own copy, with its weights and variants, in place of the built-in one."""
    reference_dir: Path = DEFAULT_REFERENCE_SHADERS
    """The reference shaders submissions are compared with."""
    model_path: Annotated[Path | None, Field(validation_alias="GRADER_MODEL")] = None
    """An OBJ to use instead of scenes/scene.toml's model (e.g. the course's Patricio.obj)."""
    lang: Annotated[str, _one_of(*LANGUAGES)] = DEFAULT_LANGUAGE
    """The language of the feedback (en, ca or es) where the caller does not choose one; it
    changes the words, never the grades or the JSON's ids."""

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from GRADER_SEED, GRADER_TIME_LIMIT, GRADER_MODEL, GRADER_WORKER_MEMORY_MB (0:
        no limit), GRADER_IMAGE_SIZE, GRADER_SCENES and GRADER_LANG in `environ` (by default
        os.environ); explicit overrides (not None) win. A bad value is an InvalidSetting naming the
        variable."""
        return cls._from(environ, only_set(overrides))

"""Settings: `Settings()` is the defaults, `from_env` reads only the GRADER_* variables it names,
and a bad value, from a variable or the code, is one line naming it (exit 2 from the CLI)."""

from __future__ import annotations

import dataclasses
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, SHADERS
from grader import InvalidSetting, ServiceSettings, Settings, UsageError
from grader.batch import ZipLimits


def test_settings_are_the_defaults_whatever_the_environment(monkeypatch):
    monkeypatch.setenv("GRADER_SEED", "abc")
    monkeypatch.setenv("GRADER_IMAGE_SIZE", "5000")
    monkeypatch.setenv("GRADER_TOKEN", "t")
    assert Settings().seed == 20261215 and Settings().image_size == 256
    assert ServiceSettings().token is None and ServiceSettings().grading == Settings()


@pytest.mark.parametrize(
    ("variable", "text", "field", "value"),
    [
        ("GRADER_SEED", "7", "seed", 7),
        ("GRADER_TIME_LIMIT", "3.5", "time_limit_s", 3.5),
        ("GRADER_MODEL", "course/Patricio.obj", "model_path", Path("course/Patricio.obj")),
        ("GRADER_WORKER_MEMORY_MB", "512", "worker_memory_mb", 512),
        ("GRADER_WORKER_MEMORY_MB", "0", "worker_memory_mb", None),
        ("GRADER_IMAGE_SIZE", "64", "image_size", 64),
    ],
)
def test_each_grading_variable_is_read(variable, text, field, value):
    assert getattr(Settings.from_env({variable: text}), field) == value
    assert Settings.env_name(field) == variable


def test_from_env_reads_os_environ_by_default(monkeypatch):
    monkeypatch.setenv("GRADER_SEED", "42")
    assert Settings.from_env().seed == 42 and ServiceSettings.from_env().grading.seed == 42


def test_only_the_documented_variables_are_read():
    environ = {
        "GRADER_SCENES_DIR": "/elsewhere",
        "GRADER_SLOW_DRAW_S": "x",
        "GRADER_MSAA_SAMPLES": "4",
        "GRADER_IMAGE_COMPARE": "fuzzy",
        "GRADER_TIME_LIMIT_S": "1",
        "grader_seed": "1",
        "GRADER_HOST": "0.0.0.0",
        "GRADER_PORT": "1",
        "GRADER_ZIP_LIMITS": "{}",
    }
    assert Settings.from_env(environ) == Settings()
    assert ServiceSettings.from_env(environ) == ServiceSettings()


def test_overrides_win_and_none_is_no_override():
    environ = {"GRADER_SEED": "7", "GRADER_TIME_LIMIT": "3"}
    settings = Settings.from_env(environ, seed=5, time_limit_s=None, image_size=64)
    assert (settings.seed, settings.time_limit_s, settings.image_size) == (5, 3.0, 64)
    assert Settings.from_env({"GRADER_SEED": "abc"}, seed=5).seed == 5  # the bad variable is not used


@pytest.mark.parametrize(
    ("variable", "text", "message"),
    [
        ("GRADER_SEED", "abc", "GRADER_SEED must be a whole number, got 'abc'"),
        ("GRADER_SEED", "", "GRADER_SEED must be a whole number, got ''"),
        ("GRADER_SEED", "1.5", "GRADER_SEED must be a whole number, got '1.5'"),
        ("GRADER_TIME_LIMIT", "soon", "GRADER_TIME_LIMIT must be a number, got 'soon'"),
        ("GRADER_TIME_LIMIT", "-1", "GRADER_TIME_LIMIT must be positive, got -1"),
        ("GRADER_TIME_LIMIT", "nan", "GRADER_TIME_LIMIT must be a finite number, got 'nan'"),
        ("GRADER_WORKER_MEMORY_MB", "-5", "GRADER_WORKER_MEMORY_MB must be at least 0 (0: no limit), got -5"),
        ("GRADER_IMAGE_SIZE", "5000", "GRADER_IMAGE_SIZE must be between 8 and 4096, got 5000"),
    ],
)
def test_a_bad_variable_is_named_in_one_line(variable, text, message):
    with pytest.raises(InvalidSetting) as caught:
        Settings.from_env({variable: text})
    assert str(caught.value) == message and caught.value.name == variable
    with pytest.raises(InvalidSetting, match=f"^{re.escape(message)}$"):  # the service reads them too
        ServiceSettings.from_env({variable: text})


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"image_compare": "fuzzy"}, "image_compare must be tolerant, exact or mean, got 'fuzzy'"),
        ({"image_size": 5}, "image_size must be between 8 and 4096, got 5"),
        ({"variant_scale": 0}, "variant_scale must be positive, got 0"),
        ({"time_limit_s": -2.5}, "time_limit_s must be positive, got -2.5"),
        ({"seed": "x"}, "seed must be a whole number, got 'x'"),
        ({"msaa_samples": -1}, "msaa_samples must be at least 0, got -1"),
        ({"colour": 1}, "colour is not a setting"),
    ],
)
def test_a_bad_value_in_the_code_names_the_field(values, message):
    with pytest.raises(InvalidSetting) as caught:
        Settings(**values)
    assert str(caught.value) == message and isinstance(caught.value, UsageError)


def test_worker_memory_zero_means_no_limit():
    assert Settings(worker_memory_mb=0) == Settings(worker_memory_mb=None)


def test_settings_are_frozen_hashable_picklable_and_replaceable():
    settings = Settings(image_size=64, model_path=Path("ball.obj"))
    with pytest.raises(ValueError, match="frozen"):
        settings.seed = 1  # type: ignore[misc]
    copy = pickle.loads(pickle.dumps(settings))  # as a spawned worker receives it
    assert copy == settings and hash(copy) == hash(settings) and {settings: 1}[copy] == 1
    smaller = dataclasses.replace(settings, image_size=32)
    assert smaller == Settings(image_size=32, model_path=Path("ball.obj")) and settings.image_size == 64
    with pytest.raises(InvalidSetting, match="image_size must be between 8 and 4096, got 4"):
        dataclasses.replace(settings, image_size=4)  # a replaced copy is checked like a new one
    error = pickle.loads(pickle.dumps(InvalidSetting("GRADER_SEED", "must be a whole number")))
    assert str(error) == "GRADER_SEED must be a whole number"


def test_settings_fields_are_described():
    assert "same seed gives the same report" in (Settings.model_fields["seed"].description or "")
    assert all(field.description for field in Settings.model_fields.values())


def test_service_settings_read_only_the_mapping_given(monkeypatch):
    monkeypatch.setenv("GRADER_SEED", "abc")
    monkeypatch.setenv("GRADER_WORKERS", "x")
    settings = ServiceSettings.from_env(
        {"GRADER_SEED": "9", "GRADER_MAX_TASKS": "5", "GRADER_DB_URL": "sqlite://", "GRADER_QUEUE_SIZE": ""}
    )
    assert (settings.grading.seed, settings.max_tasks, settings.database_url) == (9, 5, "sqlite://")
    assert settings.queue_size == 32  # an empty service variable counts as unset
    assert ServiceSettings.from_env({}, grading=Settings(seed=3)).grading.seed == 3
    assert os.environ["GRADER_SEED"] == "abc"


@pytest.mark.parametrize(
    ("variable", "text", "message"),
    [
        ("GRADER_WORKERS", "many", "GRADER_WORKERS must be a whole number, got 'many'"),
        ("GRADER_WORKERS", "-1", "GRADER_WORKERS must be at least 0 (0: one per core), got -1"),
        ("GRADER_QUEUE_SIZE", "0", "GRADER_QUEUE_SIZE must be at least 1, got 0"),
        ("GRADER_MAX_TASKS", "1e3", "GRADER_MAX_TASKS must be a whole number, got '1e3'"),
        ("GRADER_KILL_GRACE", "-0.5", "GRADER_KILL_GRACE must be at least 0, got -0.5"),
    ],
)
def test_a_bad_service_variable_is_named_in_one_line(variable, text, message):
    with pytest.raises(InvalidSetting, match=f"^{re.escape(message)}$"):
        ServiceSettings.from_env({variable: text})


def test_service_settings_check_the_code_too():
    with pytest.raises(InvalidSetting, match="^port must be between 1 and 65535, got 0$"):
        ServiceSettings(port=0)
    with pytest.raises(InvalidSetting, match="^zip_limits must be an instance of ZipLimits"):
        ServiceSettings(zip_limits={"max_bytes": 1})
    limits = ZipLimits(max_bytes=5)
    assert ServiceSettings(zip_limits=limits).zip_limits is limits
    assert dataclasses.replace(ServiceSettings(), port=9000).port == 9000


def cli(*args: str, **environ: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("GRADER_")} | environ
    return subprocess.run(
        [sys.executable, "-m", "grader.cli", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        env=env,
    )


@pytest.mark.parametrize(
    ("args", "environ", "line"),
    [
        (
            ["grade", str(SHADERS / "correct" / "ex6_final.vert")],
            {"GRADER_SEED": "abc"},
            "grader: GRADER_SEED must be a whole number, got 'abc'",
        ),
        (
            ["exercises"],
            {"GRADER_IMAGE_SIZE": "5000"},
            "grader: GRADER_IMAGE_SIZE must be between 8 and 4096, got 5000",
        ),
        (["serve"], {"GRADER_WORKERS": "x"}, "grader: GRADER_WORKERS must be a whole number, got 'x'"),
        (["serve"], {"GRADER_TIME_LIMIT": "0"}, "grader: GRADER_TIME_LIMIT must be positive, got 0"),
    ],
)
def test_a_bad_variable_is_a_usage_error_of_one_line(args, environ, line):
    result = cli(*args, **environ)
    assert (result.returncode, result.stderr.strip().splitlines()) == (2, [line]), result.stderr

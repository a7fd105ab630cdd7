"""The reference side's cache on disk (`grader/grading/store.py`): what it gives back is exactly
what the oracle computes, an entry it cannot trust is made again, GRADER_CACHE_DIR=off turns it
off, it stays within its size, and a cold command's reports are the same with it, cold or warm,
as without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import ROOT
from grader import Settings, Widget
from grader.engine.scene import OBJECTS, HostState, Scene
from grader.grading.exercises import Exercise
from grader.grading.reference import ReferenceSide
from grader.grading.store import LightingStore, cache_dir, prune, stored_model
from grader.oracle import Lighting, evaluate

pytestmark = pytest.mark.usefixtures("no_gl")


def _same(a: Lighting, b: Lighting) -> None:
    for f in fields(Lighting):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and y.flags.c_contiguous, f.name
            assert np.array_equal(x, y, equal_nan=True), f.name
        elif f.name != "selections":
            assert x == y, f.name


def _side(scene: Scene, folder: Path) -> ReferenceSide:
    # No engine: lighting draws nothing.
    return ReferenceSide(Settings(), scene, lambda: None, LightingStore(folder, scene))  # type: ignore


def test_stored_lighting_is_what_the_oracle_computes(tmp_path, scene, exercises: dict[int, Exercise]):
    plain = ReferenceSide(Settings(), scene, lambda: None)  # type: ignore
    states = plain.states(exercises[4], Widget(), 7)[:3]
    first = _side(scene, tmp_path)
    made = {(s, obj): first.lighting(s, obj) for s in states for obj in OBJECTS}
    assert list((tmp_path / "lighting").rglob("*"))
    again = _side(scene, tmp_path)  # a new process's: from the disk
    for (state, obj), lighting in made.items():
        _same(plain.lighting(state, obj), lighting)
        _same(lighting, again.lighting(state, obj))


def test_an_entry_that_does_not_read_back_is_made_again(tmp_path, scene):
    store = LightingStore(tmp_path, scene)
    state = HostState(floor_wall_material=scene.default_floor_material)
    key = (state, "figure")
    store.save(key, evaluate(scene, state, "figure"))
    (path,) = [p for p in (tmp_path / "lighting").rglob("*") if p.is_file()]
    path.write_bytes(path.read_bytes()[:-8])  # cut short
    assert store.load(key, "figure") is None
    path.write_bytes(b"something else")
    assert store.load(key, "figure") is None
    other = replace(scene, light_color=(0.5, 0.5, 0.5))  # another scene: another key
    store.save(key, evaluate(scene, state, "figure"))
    assert LightingStore(tmp_path, other).load(key, "figure") is None
    _same(evaluate(scene, state, "figure"), store.load(key, "figure"))  # type: ignore[arg-type]


def test_the_cache_folder_and_its_off_switch(tmp_path):
    assert cache_dir({"GRADER_CACHE_DIR": str(tmp_path)}) == tmp_path
    assert cache_dir({"GRADER_CACHE_DIR": "off"}) is None
    assert cache_dir({"GRADER_CACHE_DIR": "relative/path"}) is None
    assert cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "grader"


def test_the_folder_is_pruned_oldest_first(tmp_path):
    for i in range(10):
        (tmp_path / "ab").mkdir(exist_ok=True)
        entry = tmp_path / "ab" / f"entry{i}"
        entry.write_bytes(b"x" * 100)
        os.utime(entry, (i, i))
    prune(tmp_path, 1000)  # 1,000 bytes held: within the bound, nothing goes
    assert len(list((tmp_path / "ab").iterdir())) == 10
    prune(tmp_path, 800)
    assert sorted(p.name for p in (tmp_path / "ab").iterdir()) == [f"entry{i}" for i in range(4, 10)]


def _report(path: Path, cache: str) -> dict[str, Any]:
    environment = {**os.environ, "GRADER_CACHE_DIR": cache}
    command = [sys.executable, "-m", "grader.cli", "grade", str(path), "--format", "json"]
    result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, env=environment)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for part in (data, *data.get("shaders", [])):
        part.pop("timing", None)
    return data


@pytest.mark.parametrize("path", ["examples/broken/ex2.vert", "examples/final"])
def test_reports_are_the_same_with_the_cache_cold_or_warm_and_without(tmp_path, path):
    without = _report(ROOT / path, "off")
    assert _report(ROOT / path, str(tmp_path)) == without  # cold: computed and stored
    assert _report(ROOT / path, str(tmp_path)) == without  # warm: read back


def test_a_stored_model_is_the_model_read(tmp_path, scene):
    path = scene.model_path
    first, again = stored_model(tmp_path, path), stored_model(tmp_path, path)  # made, then read back
    for model in (first, again):
        assert model.materials == scene.figure.materials
        for name in ("positions", "normals", "material_index"):
            want, got = getattr(scene.figure, name), getattr(model, name)
            assert got.dtype == want.dtype and got.flags.c_contiguous and np.array_equal(got, want), name
    (entry,) = (tmp_path / "models").iterdir()
    entry.write_bytes(entry.read_bytes()[:-4])  # cut short: read again from the OBJ
    assert np.array_equal(stored_model(tmp_path, path).positions, scene.figure.positions)

"""The exercise files are checked when loaded (grader/grading/schema.py): each mistake a teacher
can make in one is a SceneError naming the file, the key and the fix."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from conftest import ROOT
from grader.errors import SceneError
from grader.grading.exercises import load_exercises

EX4 = (ROOT / "scenes" / "exercises" / "ex4.toml").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("old", "new", "said"),
    [
        (
            'name = "default"\n',
            'name = "default"\ncuont = 3\n',
            r"variant 'default'\.cuont: remove it or check",
        ),
        ("points = 5.0", 'points = "five"', r"check 'light_position'\.points: .*number"),
        (
            "angle_y = [-80.0, 80.0]",
            "angle_y = [80.0, -80.0]",
            r"variant 'camera'\.angle_y.*: the range \[80\.0, -80\.0\] is empty",
        ),
        ('where = "all"', 'where = "everywhere"', r"check 'light_position'\.where: Input should be 'all'"),
        (
            'owns = ["position"]',
            'owns = ["positions"]',
            r"check 'position'\.owns\[0\]: Input should be 'position'",
        ),
        ("model_shininess = [3.0, 40.0]", "model_shininess = [-3.0, 40.0]", r"shininess cannot be negative"),
        ("[host]\n", "[host]\nfigure_specualr = true\n", r"host\.figure_specualr: remove it"),
    ],
)
def test_a_bad_exercise_file_says_the_file_the_key_and_the_fix(
    tmp_path: Path, old: str, new: str, said: str
) -> None:
    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    assert old in EX4
    (scenes / "exercises" / "ex4.toml").write_text(EX4.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(SceneError) as error:
        load_exercises(scenes, ROOT / "reference_shaders")
    assert str(error.value).startswith(str(scenes / "exercises" / "ex4.toml"))
    assert re.search(said, str(error.value)), str(error.value)


def test_keys_are_k_and_l_and_a_light_box_keeps_off_the_figure(tmp_path: Path) -> None:
    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    path = scenes / "exercises" / "ex6.toml"
    text = path.read_text(encoding="utf-8")
    path.write_text(
        text.replace('presses = "KKKKKKKKKKKKKKKKKKKKKKKKKKKKKK"', 'presses = "KKXL"', 1), encoding="utf-8"
    )
    with pytest.raises(SceneError, match=r"presses are the letters K and L"):
        load_exercises(scenes, ROOT / "reference_shaders")
    path.write_text(text, encoding="utf-8")
    ex5 = scenes / "exercises" / "ex5.toml"
    ex5.write_text(
        ex5.read_text(encoding="utf-8").replace(
            "light_position = [[-2.0, 2.0], [-0.8, 2.0], [-0.5, 2.0]]",
            "light_position = [[-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5]]",
            1,
        ),
        encoding="utf-8",
    )
    with pytest.raises(SceneError, match=r"variant 'lights'\.light_position: no light position in this box"):
        load_exercises(scenes, ROOT / "reference_shaders")


def test_a_concept_owned_twice_is_refused(tmp_path: Path) -> None:
    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    path = scenes / "exercises" / "ex4.toml"
    path.write_text(
        EX4.replace('owns = ["specular"]', 'owns = ["specular", "position"]', 1), encoding="utf-8"
    )
    with pytest.raises(SceneError, match=r"concept 'position' is owned by more than one check"):
        load_exercises(scenes, ROOT / "reference_shaders")


def test_a_bad_scene_or_mistakes_file_says_the_key_too(tmp_path: Path) -> None:
    from grader.engine.scene import Scene
    from grader.grading.mistakes import load_mistakes

    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "scenes", scenes)
    scene = scenes / "scene.toml"
    scene.write_text(
        scene.read_text(encoding="utf-8").replace("aspect = 1.0", "aspect = -1.0"), encoding="utf-8"
    )
    with pytest.raises(SceneError, match=r"scene\.toml: camera\.aspect: Input should be greater than 0"):
        Scene.load(scenes)
    mistakes = scenes / "mistakes.toml"
    text = mistakes.read_text(encoding="utf-8").replace(
        'title = "The ambient term is missing"', 'titel = "x"'
    )
    mistakes.write_text(text, encoding="utf-8")
    with pytest.raises(
        SceneError, match=r"mistake 'ambient_missing'\.titel: remove it or check its spelling"
    ):
        load_mistakes(scenes, ROOT / "reference_shaders")

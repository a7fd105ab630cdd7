"""Widget values: every key optional; unknown keys, wrong types and out-of-range values get a
clear error."""

from __future__ import annotations

import re

import pytest

from grader import InvalidWidget, load_widget_text, parse_widget


def test_full_widget_parses_and_round_trips():
    data = {
        "floor_wall_material": {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100},
        "key_moves": {"K": [-0.1, 0, 0], "L": [0.1, 0, 0]},
        "uniform_names": {"light_position": "posLlum", "light_color": "colLlum", "ambient_light": "amb"},
        "light_position_space": "SCO",
    }
    widget = parse_widget(data)
    assert widget.floor_wall_material.shin == 100
    assert widget.key_moves["K"] == (-0.1, 0.0, 0.0)
    assert widget.light_position_space == "SCO"
    assert parse_widget(widget.to_json()) == widget


def test_empty_widget():
    assert parse_widget({}) == parse_widget(None)


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"colour": 1}, "unknown key 'colour'"),
        ({"floor_wall_material": {"amb": [0, 0, 0.2]}}, "missing diff, spec, shin"),
        (
            {"floor_wall_material": {"amb": [0, 0], "diff": [0, 0, 1], "spec": [1, 1, 1], "shin": 1}},
            "3 numbers",
        ),
        (
            {"floor_wall_material": {"amb": [0, 0, 2], "diff": [0, 0, 1], "spec": [1, 1, 1], "shin": 1}},
            "between 0 and 1",
        ),
        (
            {"floor_wall_material": {"amb": [0, 0, "a"], "diff": [0, 0, 1], "spec": [1, 1, 1], "shin": 1}},
            "must be a number",
        ),
        (
            {"floor_wall_material": {"amb": [0, 0, 0], "diff": [0, 0, 1], "spec": [1, 1, 1], "shin": -1}},
            "between 0",
        ),
        ({"key_moves": {"K": [1, 0, 0], "J": [0, 0, 0]}}, "unknown key 'J'"),
        ({"key_moves": {"K": [True, 0, 0]}}, "must be a number"),
        ({"uniform_names": {"light_position": "pos focus"}}, "uniform name as GLSL writes it"),
        ({"light_position_space": "world"}, '"SCA" or "SCO"'),
        ([1, 2], "must be an object"),
    ],
)
def test_bad_widget_values_say_why(data, words):
    with pytest.raises(InvalidWidget, match=words):
        parse_widget(data)


def test_broken_json_says_where():
    with pytest.raises(InvalidWidget, match="not valid JSON.*line 1"):
        load_widget_text('{"key_moves": ')


MATERIAL = {"amb": [0, 0, 0.2], "diff": [0, 0, 0.8], "spec": [1, 1, 1], "shin": 100}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"colour": 1},
            "unknown key 'colour' in the widget values; allowed: floor_wall_material, key_moves, "
            "light_position_space, uniform_names",
        ),
        (
            {"floor_wall_material": {**MATERIAL, "amb": [1, 2]}},
            "floor_wall_material.amb must be a list of 3 numbers, got [1, 2]",
        ),
        (
            {"floor_wall_material": {**MATERIAL, "amb": [0, 0, 2]}},
            "floor_wall_material.amb[2] must be between 0 and 1, got 2",
        ),
        (
            {"floor_wall_material": {**MATERIAL, "shin": "100"}},
            'floor_wall_material.shin must be a number, got "100"',
        ),
        (
            {"floor_wall_material": {**MATERIAL, "gloss": 1}},
            "unknown key 'gloss' in floor_wall_material; allowed: amb, diff, shin, spec",
        ),
        ({"floor_wall_material": None}, "floor_wall_material must be an object, got null"),
        ({"key_moves": {"K": 1}}, "key_moves.K must be a list of 3 numbers, got 1"),
        ({"key_moves": {"L": [0, 11, 0]}}, "key_moves.L[1] must be between -10 and 10, got 11"),
        (
            {"uniform_names": {"light_color": "x" * 65}},
            "uniform_names.light_color must be a uniform name as GLSL writes it (posFocus, focus.pos, "
            "lights[0].pos), got ",
        ),
        (
            {"uniform_names": {"light_color": 5}},
            "uniform_names.light_color must be a uniform name as GLSL writes it (posFocus, focus.pos, "
            "lights[0].pos), got 5",
        ),
        ({"light_position_space": "world"}, 'light_position_space must be "SCA" or "SCO", got "world"'),
        ("SCA", 'the widget values must be an object, got "SCA"'),
    ],
)
def test_messages_name_the_place_and_what_it_must_be(data, message):
    with pytest.raises(InvalidWidget) as caught:
        parse_widget(data)
    assert str(caught.value).startswith(message) and "\n" not in str(caught.value)


def nested(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"key_moves": {"K": nested(5000)}}, "key_moves.K"),
        ({"key_moves": {"K": [nested(5000), 0, 0]}}, "key_moves.K[0] must be a number"),
        (nested(5000), "the widget values must be an object"),
        ({"floor_wall_material": {**MATERIAL, "shin": 10**400}}, "shin must be between 0 and 10000"),
        ({"key_moves": {"K": [-(10**400), 0, 0]}}, "key_moves.K[0] must be between -10 and 10"),
        ({"floor_wall_material": {**MATERIAL, "shin": float("nan")}}, "shin must be a number, got NaN"),
        (
            {"floor_wall_material": {**MATERIAL, "spec": [1, float("inf"), 1]}},
            "spec[1] must be between 0 and 1",
        ),
        ({"key_moves": {"K": [0, float("-inf"), 0]}}, "K[1] must be between -10 and 10, got -Infinity"),
    ],
)
def test_hostile_values_are_invalid_widgets(data, words):
    with pytest.raises(InvalidWidget, match=re.escape(words)) as caught:
        parse_widget(data)
    assert len(str(caught.value)) < 200


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[" * 5000 + "]" * 5000, "nested too deeply"),
        ('{"key_moves": {"K": ' + "[" * 5000 + "]" * 5000 + "}}", "nested too deeply"),
        (
            '{"floor_wall_material": {"amb": [0, 0, 0], "diff": [0, 0, 0], "spec": [0, 0, 0], "shin": '
            + "9" * 400
            + "}}",
            "shin must be between 0 and 10000, got 999",
        ),
        ("1" * 5000, "a number with too many digits"),
        ('{"key_moves": {"K": [NaN, 0, 0]}}', "key_moves.K[0] must be a number, got NaN"),
        ('{"key_moves": {"K": [0, Infinity, 0]}}', "key_moves.K[1] must be between -10 and 10, got Infinity"),
        ("-Infinity", "the widget values must be an object, got -Infinity"),
    ],
)
def test_hostile_json_is_an_invalid_widget(text, words):
    with pytest.raises(InvalidWidget, match=re.escape(words)):
        load_widget_text(text)


def test_keys_keep_the_order_given():
    widget = parse_widget(
        {
            "key_moves": {"L": [1, 0, 0], "K": [0, 1, 0]},
            "uniform_names": {"light_color": "c", "light_position": "p"},
        }
    )
    assert list(widget.to_json()["key_moves"]) == ["L", "K"]
    assert list(widget.uniform_names) == ["light_color", "light_position"]
    assert widget.key_moves == {"L": (1.0, 0.0, 0.0), "K": (0.0, 1.0, 0.0)}


def test_numbers_become_floats_and_null_space_means_detect():
    widget = parse_widget({"floor_wall_material": MATERIAL, "light_position_space": None})
    assert widget.floor_wall_material.amb == (0.0, 0.0, 0.2) and isinstance(
        widget.floor_wall_material.shin, float
    )
    assert widget.light_position_space is None

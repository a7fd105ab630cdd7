"""Widget values: every key optional; unknown keys, wrong types and out-of-range values get a
clear error."""

from __future__ import annotations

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
        ({"uniform_names": {"light_position": "pos focus"}}, "GLSL identifier"),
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

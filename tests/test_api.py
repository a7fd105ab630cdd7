"""The package's public face: a sorted __all__ whose every name resolves."""

from __future__ import annotations

import grader


def test_exports_are_sorted_and_resolve():
    names = list(grader.__all__)
    assert names == sorted(names, key=lambda n: (n[0].islower(), n))
    for name in names:
        assert getattr(grader, name) is not None, name

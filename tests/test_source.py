"""Source in (grader/submission/source.py): uploads that cannot be shaders are refused, and
the text of those that can is normalized. Build errors are tests/test_compile.py's."""

from __future__ import annotations

import pytest

from grader import InvalidSubmission, decode_source


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"", "empty"),
        (b"   \n\t\n", "empty"),
        (b"\x7fELF\x02\x01\x01\x00\x00\x00", "binary"),
        ("#version 330 core\n// caf\u00e9\n".encode("latin-1"), "UTF-8"),
        (b"x" * (256 * 1024 + 1), "limit"),
    ],
)
def test_uploads_that_cannot_be_shaders_are_refused(data, words):
    with pytest.raises(InvalidSubmission, match=words):
        decode_source(data, "upload.vert")


def test_utf8_with_bom_and_crlf_is_accepted():
    source = decode_source(b"\xef\xbb\xbf#version 330 core\r\nvoid main() {}\r\n")
    assert source.text.startswith("#version") and "\r" not in source.text

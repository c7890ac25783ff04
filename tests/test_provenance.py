"""The code digest: comments, docstrings and layout do not change it; code does."""

from __future__ import annotations

from harness.provenance import code_text

BEFORE = b'''"""A module."""
X = 1
"""X's docstring."""


def f(a):
    """Doc."""
    # a comment
    return a + X
'''

SAME_CODE = b'''"""The module, described again."""
X = 1


def f(a):  # another comment
    return (
        a + X
    )
'''


def test_comments_docstrings_and_layout_keep_the_code_text():
    assert code_text(BEFORE) == code_text(SAME_CODE)


def test_a_changed_expression_or_constant_changes_the_code_text():
    assert code_text(BEFORE) != code_text(BEFORE.replace(b"a + X", b"a - X"))
    assert code_text(BEFORE) != code_text(BEFORE.replace(b"X = 1", b"X = 2"))
    # A string that is a value, not a statement of its own, is code.
    assert code_text(b'X = "a"\n') != code_text(b'X = "b"\n')


def test_a_function_of_only_a_docstring_still_has_a_body():
    assert code_text(b'def f():\n    """Doc."""\n') == code_text(b"def f():\n    pass\n")

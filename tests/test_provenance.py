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


def test_declared_equivalent_scene_code_is_reused_and_nothing_else(monkeypatch):
    """A result keyed by an older scene-code digest is reused only along the declared lineage."""
    from harness import scene_lineage
    from harness.evaluation.run import same_scene_inputs

    monkeypatch.setattr(
        scene_lineage,
        "EQUIVALENT",
        {
            "c": {"same_as": "b", "change": "", "checked": ""},
            "b": {"same_as": "a", "change": "", "checked": ""},
        },
    )
    key = {"scenario": "s", "code": "c"}
    assert scene_lineage.accepted("c") == {"a", "b", "c"} and scene_lineage.accepted("b") == {"a", "b"}
    assert same_scene_inputs({"scenario": "s", "code": "a"}, key)
    assert not same_scene_inputs({"scenario": "s", "code": "z"}, key)  # undeclared code
    assert not same_scene_inputs({"scenario": "t", "code": "c"}, key)  # another scenario
    assert not same_scene_inputs(None, key)
    assert not same_scene_inputs(
        {"scenario": "s", "code": "c"}, {"scenario": "s", "code": "b"}
    )  # not forward


def test_the_lineage_is_in_no_digest(tmp_path, monkeypatch):
    from harness import provenance

    before = provenance._digest(())
    path = provenance.ROOT / provenance.LINEAGE
    text = path.read_text()
    try:
        path.write_text(text + "\nEXTRA = 1\n")
        assert provenance._digest(()) == before
    finally:
        path.write_text(text)


def test_every_declared_equivalence_says_what_changed_and_how_it_was_checked():
    import re

    from harness.scene_lineage import EQUIVALENT

    for after, entry in EQUIVALENT.items():
        assert re.fullmatch(r"[0-9a-f]{16}", after) and re.fullmatch(r"[0-9a-f]{16}", entry["same_as"])
        assert entry["change"].strip() and "harness recheck" in entry["checked"], after

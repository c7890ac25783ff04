"""The interaction keeps its labels: a small fixed list of attempts against labels made before.

``agreement_12.json`` holds the labels of ``harness.interaction.agreement.label_attempts(12)``
on world 3 (regenerated when world 3's constants were set: scenarios/base.yaml version 3, the
planner's 3 cm clearance). Speed-ups must leave
every label as it was (reasons may gain detail). A change that is meant to change outcomes (a
new world version) regenerates the file and says so:
``python -m harness bench --only agreement --n 12 --workers 1 --out tests/interaction/agreement_12.json``.
The same check at N = 300 is in results/BENCHMARKS.md (section agreement).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.interaction.agreement import _case_units, compare, label_attempts
from tests.conftest import ROOT

pytestmark = pytest.mark.sim

BASELINE = Path(__file__).with_name("agreement_12.json")


def test_case_split_is_fixed():
    assert _case_units(12) == [("push", 1, 3), ("push", 5, 3), ("pull", 1, 3), ("pull", 5, 3)]
    assert sum(c for *_, c in _case_units(301)) == 301


def test_labels_of_the_fixed_list_are_unchanged():
    before = json.loads(BASELINE.read_text())
    after = label_attempts(before["n"], workers=1, root=ROOT)
    result = compare(before, after)
    assert result["attempts"] == len(before["rows"]) == before["n"]
    assert result["only_before"] == result["only_after"] == 0
    assert result["label_differences"] == [], result["label_differences"]

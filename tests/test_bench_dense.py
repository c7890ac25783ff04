"""``harness bench --only dense``: the section's table and the command's errors."""

from __future__ import annotations

import pytest

from harness.bench import dense as bench_dense
from harness.cli.parser import build_parser
from harness.errors import HarnessError


def _result() -> dict:
    row = {"before_s": 4.0, "after_s": 2.0, "ratio": 0.5, "runs": {"before": [4.1, 3.9], "after": [2.1, 1.9]},
           "max_score_difference": 6e-8}  # fmt: skip
    return {"base": "abc1234", "repeats": 2, "rows": {"ours": {"2": row}}, "seconds": 30.0}


def test_markdown_reports_medians_runs_and_the_score_difference():
    text = bench_dense.dense_markdown(_result(), "python -m harness bench --only dense --base abc1234")
    assert text.startswith("<!-- dense:begin -->") and text.endswith("<!-- dense:end -->")
    assert "| ours | 2 | 4.0 s | 2.0 s | 0.5x | 4.1, 3.9 | 2.1, 1.9 | 6.0e-08 |" in text
    assert "commit abc1234" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bench", "--only", "dense"], "--only dense needs --base COMMIT"),
        (["bench", "--only", "dense", "--base", "HEAD", "--threads", "two"], "comma-separated integers"),
        (["bench", "--only", "dense", "--base", "HEAD", "--repeats", "0"], "--repeats 0: give at least 1"),
    ],
)
def test_bad_arguments_name_the_option_and_the_fix(argv, message):
    args = build_parser().parse_args(argv)
    with pytest.raises(HarnessError, match=message):
        args.func(args)

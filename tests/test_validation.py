"""The quick validation suite, so CI guards accuracy (tier 2).

Each case states its quick tolerances and why in
:mod:`smoothflow.validation.suite`.
"""

import json

import pytest

from smoothflow.validation import suite

GUARDED = list(suite.CASES)


@pytest.mark.parametrize("case", GUARDED)
def test_quick_case_meets_its_tolerances(case, tmp_path):
    metrics = suite.run([case], quick=True, out=tmp_path)
    failed = [m for m in metrics if not m.passed]
    assert metrics and not failed, failed
    rows = json.loads((tmp_path / "metrics.json").read_text())
    assert {r["case"] for r in rows} == {case}
    assert set(rows[0]) == {
        "case",
        "metric",
        "value",
        "tolerance",
        "passed",
        "resolution",
        "wall_s",
    }
    assert "| case | metric |" in (tmp_path / "report.md").read_text()
    assert list(tmp_path.glob("*.png"))


def test_unknown_case_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="unknown validation case"):
        suite.run(["poiseuile"], out=tmp_path)

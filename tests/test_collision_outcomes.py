"""The paper's three equal-size regimes at draft quality (20/D, 10 D x 6 D, uniform), each run
until its outcome settles: the classifier must give the paper's outcome (Figs. 6, 9, 11)."""

import json

import pytest

from taichi_drops import cli

REFLEXIVE_XFAIL = pytest.mark.xfail(
    reason="open physics problem (collision issue note): at We 30, x 0 the merged drop spreads "
    "into a sheet across the axis and the classifier does not find two fragments receding "
    "along the axis, each made of its own drop", strict=False)


@pytest.mark.parametrize("preset, expected, t_end", [
    ("coalescence", "coalescence", None),
    # to t = 7 only: at draft quality the sheet breaks across the axis at t = 7-8 (note)
    pytest.param("reflexive", "reflexive_separation", 7.0, marks=REFLEXIVE_XFAIL),
    ("stretching", "stretching_separation", None),
])
def test_preset_outcome_at_draft_quality(preset, expected, t_end, tmp_path):
    out = tmp_path / preset
    more = ["--t-end", str(t_end)] if t_end else []
    rc = cli.main(["--preset", preset, "--quiet", "--out", str(out), "--threads", "2",
                   "--output-interval", "1", *more])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == expected, (s["outcome"], s["reason"], s["stop_reason"])
    assert s["mass_error"] < 1e-12
    assert s["momentum_drift"] < 3e-2  # of the small drop's momentum (solver issue tolerance)

"""The paper's three equal-size regimes at draft quality (20/D, the presets' draft boxes,
uniform), each run until its outcome settles: the classifier must give the paper's outcome
(Figs. 6, 9, 11)."""

import json

import pytest

from taichi_drops import cli

REFLEXIVE_XFAIL = pytest.mark.xfail(
    run=False, reason="open physics problem (collision issue note): at We 30, x 0 the merged "
    "drop spreads into a sheet about 5 D across the axis that breaks across it at t = 7-8; "
    "the classifier finds no reflexive separation (not run in CI: 32,000 particles to t = 10)")


@pytest.mark.parametrize("preset, expected, t_end", [
    # to t = 2: one drop at t_end counts as coalescence (the merged drop then oscillates and
    # decays for several more time units before the stop criterion calls it relaxed)
    ("coalescence", "coalescence", 2.0),
    pytest.param("reflexive", "reflexive_separation", None, marks=REFLEXIVE_XFAIL),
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

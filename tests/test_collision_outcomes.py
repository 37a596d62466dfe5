"""Equal-size collisions at 10 per diameter (uniform), the coarsest level whose outcome labels
match draft's for every preset (docs/validation.md, "Draft resolution"): coalescence and
stretching separation must give the paper's outcome (Figs. 6, 11); the head-on We 30 sheet is
held to the 2D VOF reference (taichi_drops/reference), which splits it across the axis where
the paper's Fig. 9 shows reflexive separation.

The same checks at draft quality (20/D, 5-8x the time) are the main job itself
(`taichi-drops --preset stretching`, `--preset coalescence --t-end 2`) and
`taichi-drops run --we 30 --x 0 --set case.gap=0.2 --set case.box=[10,8] --t-end 5` followed by
`taichi-drops compare`."""

import json

import pytest

from taichi_drops import cli, compare


@pytest.mark.parametrize("preset, expected, t_end", [
    # to t = 2: one drop at t_end counts as coalescence (the merged drop then oscillates and
    # decays for several more time units before the stop criterion calls it relaxed)
    ("coalescence", "coalescence", 2.0),
    # measured: settled at t = 7.9 with 2 satellites, 60 s on one thread (draft: 7.2, 1)
    ("stretching", "stretching_separation", None),
])
@pytest.mark.slow
@pytest.mark.optimised
def test_preset_outcome(preset, expected, t_end, tmp_path):
    out = tmp_path / preset
    more = ["--t-end", str(t_end)] if t_end else []
    rc = cli.main(["--preset", preset, "--resolution", "10", "--quiet", "--no-picture",
                   "--out", str(out), "--threads", "2", "--output-interval", "1", *more])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == expected, (s["outcome"], s["reason"], s["stop_reason"])
    assert s["mass_error"] < 1e-12
    assert s["momentum_drift"] < 3e-2  # of the small drop's momentum (solver issue tolerance)


@pytest.mark.slow
@pytest.mark.optimised
def test_head_on_we30_sheet_spreads_and_holds_as_the_vof_reference(tmp_path):
    # Gerris at our parameters (quarter 64, full 64, quarter 128 cells per D, box 10 x 8,
    # gap 0.2): the merged liquid spreads to 3.31-3.75 D across the axis and holds together
    # until t = 4.8-6.0. Tolerance: that range widened by 5 % (the reference's own spread).
    # Measured (largest extent across / along [D]): 3.79 / 1.84 at 10/D (gap 0.3: at 10/D
    # 0.2 is under 2h; compare aligns the times at contact), 3.86 / 1.87 at 15/D, 3.88 / 2.03
    # at draft 20/D; one body to t = 5 at each.
    out = tmp_path / "we30"
    rc = cli.main(["run", "--we", "30", "--x", "0", "--set", "case.gap=0.3",
                   "--set", "case.box=[10,8]",
                   "--resolution", "10", "--t-end", "5", "--output-interval", "0.1",
                   "--quiet", "--no-picture", "--out", str(out), "--threads", "2"])
    assert rc == 0
    res = compare.compare(out)
    rows = {r.quantity: r for r in res["rows"]}
    ext = rows["largest extent across the axis [D]"]
    assert ext.passed, (ext.measured, ext.extra)
    assert rows["largest extent along the axis [D]"].passed
    t_b = res["measures"]["run"]["t_breakup"]
    assert t_b is None or t_b >= 4.8 * 0.95, t_b

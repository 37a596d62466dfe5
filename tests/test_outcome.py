"""Outcome analysis: Taichi fragment labelling and reduction, and the classifier, on
constructed particle sets; every preset through the command line for two steps."""

import json
import math

import numpy as np
import pytest

from taichi_drops import cli, presets
from taichi_drops.analysis.fragments import FragmentLabeler
from taichi_drops.analysis.outcome import OutcomeTracker, classify
from taichi_drops.sph.neighbors import CellGrid
from taichi_drops.state import LIQUID, ParticleState

DX = 0.05
BOX = (8.0, 5.0)
M_DROP = math.pi / 4.0


def blob(centre, radius, velocity, tag):
    """Liquid particles of one disc on a lattice of spacing DX; tag a number or a function."""
    n = int(radius / DX) + 1
    g = np.arange(-n, n + 1) * DX
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = x[np.linalg.norm(x, axis=1) < radius] + np.asarray(centre)
    tags = tag(x) if callable(tag) else np.full(len(x), tag)
    return x, np.tile(np.asarray(velocity, float), (len(x), 1)), tags


def label(*blobs):
    x = np.concatenate([b[0] for b in blobs])
    u = np.concatenate([b[1] for b in blobs])
    tag = np.concatenate([b[2] for b in blobs]).astype(np.int32)
    n = len(x)
    st = ParticleState(n + 16)
    st.load(dict(x=x % np.array(BOX), u=u, m=np.full(n, DX * DX), rho=np.ones(n),
                 rho0=np.ones(n), h=np.full(n, 1.3 * DX), phase=np.full(n, LIQUID, np.int32),
                 tag=tag))
    grid = CellGrid(st, BOX, 1.3 * DX)
    grid.rebuild()
    return FragmentLabeler(st, grid).fragments()


def test_fragment_sums_on_the_device_match_numpy():
    a = blob((1.0, 2.5), 0.5, (0.3, 0.1), lambda x: np.where(x[:, 0] < 1.0, 1, 2))
    b = blob((7.8, 2.5), 0.3, (-0.2, 0.0), 2)  # wraps across the periodic boundary
    fr = label(a, b)
    assert len(fr) == 2
    big, small = fr
    assert big.n == len(a[0]) and small.n == len(b[0])
    assert big.mass == pytest.approx(len(a[0]) * DX * DX, rel=1e-12)
    np.testing.assert_allclose(big.velocity, (0.3, 0.1), atol=1e-12)
    np.testing.assert_allclose(big.centroid, a[0].mean(0), atol=1e-12)
    d = small.centroid - b[0].mean(0)  # the blob straddles the periodic seam at x = 8
    d -= np.array(BOX) * np.round(d / np.array(BOX))
    np.testing.assert_allclose(d, 0.0, atol=1e-9)
    share = np.mean(a[2] == 1)
    assert big.composition[1] == pytest.approx(share, abs=1e-12)
    assert big.ke_internal == pytest.approx(0.0, abs=1e-12)


def test_one_blob_is_coalescence():
    fr = label(blob((4, 2.5), 0.7, (0, 0), lambda x: np.where(x[:, 0] < 4, 1, 2)))
    out = classify(fr, M_DROP, touched=True, box=BOX)
    assert out.outcome == "coalescence" and out.n_satellites == 0
    assert out.mass_exchange == pytest.approx(0.5, abs=0.05)


def test_recoil_along_the_axis_is_reflexive():
    # drop 1 came from -x: after recoil it is back on the -x side moving -x
    fr = label(blob((3, 2.5), 0.5, (-0.3, 0), 1), blob((5, 2.5), 0.5, (0.3, 0), 2))
    out = classify(fr, M_DROP, touched=True, box=BOX)
    assert out.outcome == "reflexive_separation", out.reason


def test_drops_that_kept_going_are_stretching():
    fr = label(blob((5, 2.9), 0.5, (0.3, 0.05), 1), blob((3, 2.1), 0.5, (-0.3, -0.05), 2))
    assert classify(fr, M_DROP, touched=True, box=BOX).outcome == "stretching_separation"


def test_split_across_the_axis_is_transverse_not_reflexive():
    # the 2D planar We 30 head-on outcome of the Gerris reference: two rim drops receding
    # across the axis, each half drop 1 and half drop 2
    half = lambda x: np.where(x[:, 0] < 4, 1, 2)  # noqa: E731
    fr = label(blob((4, 1.7), 0.5, (0, -0.3), half), blob((4, 3.3), 0.5, (0, 0.3), half))
    out = classify(fr, M_DROP, touched=True, box=BOX)
    assert out.outcome == "transverse_separation", out.reason


def test_mixed_fragments_apart_along_the_axis_are_unsettled():
    half = lambda x: np.where(x[:, 1] < 2.5, 1, 2)  # noqa: E731
    fr = label(blob((3, 2.5), 0.5, (-0.3, 0), half), blob((5, 2.5), 0.5, (0.3, 0), half))
    out = classify(fr, M_DROP, touched=True, box=BOX)
    assert out.outcome == "unsettled" and "along" in out.reason


@pytest.mark.slow
def test_tracker_breakup_time_is_the_first_split_into_two_main_fragments():
    half = lambda x: np.where(x[:, 0] < 4, 1, 2)  # noqa: E731
    apart = label(blob((3, 2.5), 0.5, (0.3, 0), 1), blob((5, 2.5), 0.5, (-0.3, 0), 2))
    merged = label(blob((4, 2.5), 0.7, (0, 0), half))
    shed = label(blob((4, 2.5), 0.7, (0, 0), half), blob((4, 4.2), 0.2, (0, 0.3), 1))
    split = label(blob((4, 1.7), 0.5, (0, -0.3), half), blob((4, 3.3), 0.5, (0, 0.3), half))
    tr = OutcomeTracker(M_DROP, 0.02, e_avail=0.1, l_circle=1.0, box=BOX)
    for t, fr in ((0.0, apart), (0.5, merged), (1.0, shed), (2.0, split), (3.0, merged),
                  (4.0, split)):
        tr.update(t, fr, 1.0)
        if t == 0.0:
            assert tr.t_breakup is None  # two drops before contact are not a breakup
    # the satellite holds 0.08 of the liquid (under 10 %): not a breakup; t = 2 is
    assert tr.t_breakup == 2.0


def test_chain_with_satellites_and_debris():
    parts = [blob((2, 2.5), 0.45, (-0.4, 0), 1), blob((6, 2.5), 0.45, (0.4, 0), 2)]
    parts += [blob((xc, 2.5), 0.12, (0.1 * (xc - 4), 0), 1) for xc in (3.2, 4.0, 4.8)]
    parts += [blob((xc, 4.0), 0.01, (0, 0), 2) for xc in (1.0, 7.0)]  # single particles
    fr = label(*parts)
    out = classify(fr, M_DROP, touched=True, box=BOX)
    assert out.outcome == "reflexive_separation"
    assert out.n_satellites == 3 and out.n_fragments == 5
    assert out.debris_mass == pytest.approx(2 * DX * DX)
    assert [r["role"] for r in out.table] == ["main"] * 2 + ["satellite"] * 3


def test_shattered_liquid_is_not_coalescence():
    # ten pieces of 0.1 of a drop each (the satellites preset at 10/D broke like this)
    parts = [blob((0.8 * k + 0.4, 2.5), 0.16, (0, 0.1 * (k - 4.5)), 1 + k % 2) for k in range(10)]
    fr = label(*parts)
    assert len(fr) == 10 and max(f.mass for f in fr) < 0.5 * M_DROP
    out = classify(fr, M_DROP, touched=True, box=BOX)
    assert out.outcome == "unsettled" and "shattered" in out.reason
    assert out.n_satellites == 9


def test_bouncing_and_approach():
    apart = label(blob((3, 2.5), 0.5, (-0.3, 0), 1), blob((5, 2.5), 0.5, (0.3, 0), 2))
    assert classify(apart, M_DROP, touched=False, box=BOX).outcome == "bouncing"
    coming = label(blob((3, 2.5), 0.5, (0.3, 0), 1), blob((5, 2.5), 0.5, (-0.3, 0), 2))
    out = classify(coming, M_DROP, touched=False, box=BOX)
    assert out.outcome == "unsettled" and "not receding" in out.reason


def test_tracker_settles_only_after_the_settle_time():
    fr = label(blob((3, 2.5), 0.5, (-0.3, 0), 1), blob((5, 2.5), 0.5, (0.3, 0), 2))
    merged = label(blob((4, 2.5), 0.7, (0, 0), lambda x: np.where(x[:, 0] < 4, 1, 2)))
    tr = OutcomeTracker(M_DROP, 0.02, e_avail=0.1, l_circle=1.0, box=BOX, settle_time=1.0)
    tr.update(0.0, merged, 1.0)
    assert tr.touched and not tr.settled
    tr.update(1.0, merged, 1.0)
    assert "relaxing" in tr.settled  # a relaxed circle for the settle time
    tr.update(1.5, fr, 2.0)  # a topology change restarts the clock
    assert tr.last.outcome == "reflexive_separation" and not tr.settled
    tr.update(2.6, fr, 2.0)
    assert "receding" in tr.settled


@pytest.mark.slow
@pytest.mark.parametrize("name", presets.names())
def test_every_preset_runs_two_steps(name, tmp_path):
    out = tmp_path / name
    rc = cli.main(["--preset", name, "--max-steps", "2", "--quiet", "--out", str(out),
                   "--threads", "2"])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["outer_steps"] == 2 and s["stop_reason"].startswith("max_steps")
    assert s["outcome"] in ("unsettled", "coalescence")
    rows = json.loads((out / "diagnostics.json").read_text())
    assert {"ke_liquid", "surface_energy", "gap_pressure_max", "n_liquid", "n_gas",
            "momentum_drift", "n_fragments", "power_csf", "power_viscous",
            "power_pressure"} <= set(rows[-1])

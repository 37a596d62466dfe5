"""Thin-liquid refinement (adaptivity.thin_levels): the liquid is split where it is thin and
merged back where it is thick, with mass (per drop) and momentum kept to round-off."""

import dataclasses

import numpy as np
import pytest

from taichi_drops import config
from taichi_drops.asr import Adapter
from taichi_drops.simulation import Simulation


def _sheet(**kw) -> Simulation:
    # a planar sheet 2 particles thick (H = 0.1 D at 20 per D), 24 H long, at rest
    cfg = config.make(case="sheet", sheet=(2.4, 0.1), box=(3.0, 0.8), resolution=20, we=30.0,
                      thin_levels=2, **kw)
    return Simulation(cfg)


def _totals(s: dict) -> dict:
    liq = s["phase"] == 1
    return dict(n_liquid=int(liq.sum()), mass_liquid=float(s["m"][liq].sum()),
                mass_gas=float(s["m"][~liq].sum()),
                momentum=(s["m"][:, None] * s["u"]).sum(0))


def test_a_thin_sheet_is_refined_level_by_level_with_mass_and_momentum_kept():
    sim = _sheet()
    s = sim.snapshot()
    rng = np.random.default_rng(1)
    s["u"] = rng.normal(0.0, 0.1, s["u"].shape)  # momentum to keep through the events
    sim.state.load(s)
    before = _totals(s)
    ds0 = sim.cfg.dx
    res = [sim.adapt() for _ in range(3)]
    t = sim.snapshot()
    after = _totals(t)
    # H = 2 dS_0 < 6 dS_0 (thin_across): level 2 (4 particles of a quarter mass for one),
    # one level per call, then nothing more to do
    assert [r["split"] for r in res] == [96, 192, 0], res
    assert after["n_liquid"] == 4 * before["n_liquid"]
    liq = t["phase"] == 1
    assert np.allclose(t["m"][liq], ds0 * ds0 / 4, rtol=1e-12, atol=0)
    assert np.allclose(t["h"][liq], sim.cfg.h / 2, rtol=1e-12, atol=0)
    assert abs(after["mass_liquid"] - before["mass_liquid"]) <= 1e-12 * before["mass_liquid"]
    assert after["mass_gas"] == before["mass_gas"]  # the gas is left alone (asr off)
    assert np.allclose(after["momentum"], before["momentum"], rtol=0, atol=1e-14)
    assert len(np.unique(t["pid"])) == sim.n


def test_the_sheet_thickness_is_measured_gas_to_gas():
    sim = _sheet()
    sim.adapter.resolve()
    sim.adapter._liquid_targets()
    s = sim.snapshot(("phase",))
    H = sim.adapter.thick.to_numpy()[:sim.n][s["phase"] == 1]
    # the sheet's middle (away from the two ends): 2 dS_0 to within half a spacing
    mid = H < 0.9 * sim.adapter.thin_r
    assert mid.mean() > 0.9
    assert np.median(H[mid]) == pytest.approx(0.1, abs=0.5 * sim.cfg.dx)


def test_a_drop_is_not_thin_and_a_refined_sheet_merges_back_where_thick_enough():
    drop = Simulation(config.make(case="drop", box=(3.0, 3.0), resolution=20, we=10.0,
                                  thin_levels=2))
    s = drop.snapshot()
    liq = np.flatnonzero(s["phase"] == 1)
    centre = s["x"][liq].mean(0)
    # a row of gas particles trapped inside (as the gas film at contact leaves them), 4 dS_0
    # apart: enclosed gas is no surface, so the liquid between them is not thin
    dx = drop.cfg.dx
    for y in (-2, -1, 0, 1, 2):
        for off in (-2.0, 2.0):
            p = centre + np.array([off, y]) * dx
            k = liq[np.argmin(np.linalg.norm(s["x"][liq] - p, axis=1))]
            s["phase"][k], s["tag"][k] = 0, 0
            s["rho0"][k] = s["rho"][k] = drop.cfg.rho_gas
            s["m"][k] = drop.cfg.rho_gas * dx ** 2
    drop.state.load(s)
    res = drop.adapt()
    assert res["split"] == 0 and res["merge"] == 0  # 20 particles across: not thin

    sim = _sheet()
    for _ in range(2):
        sim.adapt()
    before = _totals(sim.snapshot())
    # with 2 particles across enough, the quarter-mass particles of the 2 dS_0 sheet are a
    # level finer than H / 1.3 needs: pairs merge back to half masses
    cfg = dataclasses.replace(sim.cfg, thin_across=2.0)
    sim.cfg = cfg
    sim.adapter = Adapter(cfg, sim.state, sim.solver.grid)
    res = sim.adapt()
    t = sim.snapshot()
    after = _totals(t)
    assert res["merge"] > 0.8 * before["n_liquid"] / 2, res
    assert after["n_liquid"] == before["n_liquid"] - res["merge"]
    assert abs(after["mass_liquid"] - before["mass_liquid"]) <= 1e-12 * before["mass_liquid"]
    liq = t["phase"] == 1
    ds0 = cfg.dx
    assert np.all(np.isclose(t["m"][liq], ds0 * ds0 / 4) | np.isclose(t["m"][liq], ds0 * ds0 / 2))


def test_the_gas_round_refined_liquid_is_refined_with_it_and_merges_back():
    sim = _sheet(thin_gas=True)
    s = sim.snapshot()
    before = _totals(s)
    for _ in range(3):
        sim.adapt()
    t = sim.snapshot()
    after = _totals(t)
    ds0, m0g = sim.cfg.dx, sim.cfg.rho_gas * sim.cfg.dx ** 2
    gas = t["phase"] == 0
    level = np.round(np.log2(m0g / t["m"][gas])).astype(int)
    assert np.allclose(t["m"][gas], m0g / 2.0 ** level, rtol=1e-12, atol=0)  # exact halves
    # distance of each gas particle to the sheet (y = box/2 +- H/2; the ends aside)
    y = np.abs(t["x"][gas, 1] - 0.4) - 0.05
    mid = np.abs(t["x"][gas, 0] - 1.5) < 0.8
    gas_r = 2.0 * sim.cfg.h  # one base support
    assert np.all(level[mid & (y < 0.5 * gas_r)] == 2)  # next to the level-2 liquid
    assert np.all(level[mid & (y > 2.0 * gas_r + ds0)] == 0)  # beyond two supports
    assert np.allclose(t["h"][gas], sim.cfg.h / np.sqrt(2.0) ** level, rtol=1e-12)
    for k in ("mass_liquid", "mass_gas"):
        assert abs(after[k] - before[k]) <= 1e-12 * before[k]
    assert np.allclose(after["momentum"], before["momentum"], rtol=0, atol=1e-14)
    # the liquid thickness is read against the fine gas's own spacing: still 2 dS_0
    H = sim.adapter.thick.to_numpy()[:sim.n][t["phase"] == 1]
    assert np.median(H) == pytest.approx(0.1, abs=0.5 * ds0)

    # thick enough at 2 across: the liquid goes back to level 1, and the gas with it
    cfg = dataclasses.replace(sim.cfg, thin_across=2.0)
    sim.cfg = cfg
    sim.adapter = Adapter(cfg, sim.state, sim.solver.grid)
    res = [sim.adapt() for _ in range(2)]
    u = sim.snapshot()
    assert res[0]["merge"] > 0, res
    gas = u["phase"] == 0
    assert np.round(np.log2(m0g / u["m"][gas])).max() <= 1
    assert abs(_totals(u)["mass_gas"] - before["mass_gas"]) <= 1e-12 * before["mass_gas"]

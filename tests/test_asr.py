"""Adaptive resolution: conservation through split/merge, pool growth, eq. 19 bands, particle
count, neighbour completeness with variable h, and the analytic cases with ASR on against off.

Small versions of `taichi-drops validate asr-*`; each tolerance is the issue's.
"""

import numpy as np
import pytest

from taichi_drops import config
from taichi_drops.initial import lattice_box
from taichi_drops.simulation import Simulation
from taichi_drops.validation import asr_checks
from taichi_drops.validation.kernel_checks import _Counter


def test_split_merge_conserve_mass_and_momentum():
    rows = asr_checks.conservation(resolution=12, t_end=1.0, min_events=20, box=(3.0, 2.5))
    for r in rows:
        assert r.passed, (r.quantity, r.measured, r.extra)


def test_pool_grows_when_splits_do_not_fit():
    cfg = config.make(case="drop", box=(3.0, 2.5), resolution=12, we=10.0, asr=True)
    sim = Simulation(cfg, capacity_factor=1.0, relax_iterations=0)
    s = sim.snapshot()
    gas = s["phase"] == 0
    s["m"][gas] *= 2.5  # every gas particle now wants to split (m/m_r > 1.5)
    s["rho"][gas] *= 2.5
    sim.state.load(s)
    cap0, n0 = sim.state.capacity, sim.n
    res = sim.adapt()
    assert sim.asr_totals["grown"] == 1 and sim.state.capacity > cap0
    assert res["split"] >= gas.sum() and sim.n == n0 + res["split"] - res["merge"]
    t = sim.snapshot()
    assert len(np.unique(t["pid"])) == sim.n  # every record whole, ids unique
    assert set(s["pid"][~gas]) <= set(t["pid"])  # no liquid particle lost
    liq_old = {p: i for i, p in enumerate(s["pid"])}
    tl = t["phase"] == 1
    idx = [liq_old[p] for p in t["pid"][tl]]
    assert np.array_equal(t["x"][tl], s["x"][idx]) and np.array_equal(t["u"][tl], s["u"][idx])
    for phase in (0, 1):
        m_old, m_new = s["m"][s["phase"] == phase].sum(), t["m"][t["phase"] == phase].sum()
        assert abs(m_new - m_old) <= 1e-12 * m_old
    assert np.allclose((t["m"][:, None] * t["u"]).sum(0), (s["m"][:, None] * s["u"]).sum(0),
                       rtol=0, atol=1e-14)


def test_bands_follow_eq19(tmp_path):
    plot = tmp_path / "bands.png"
    rows = asr_checks.bands(resolution=12, t_end=0.5, plot=str(plot), box=(3.0, 2.5))
    for r in rows:
        assert r.passed, (r.quantity, r.measured, r.extra)
    assert plot.stat().st_size > 10_000


def test_particle_count_two_drop_box():
    # the paper's 30 D x 20 D box at D/40: at most 25,000 particles against 960,000 uniform
    (r,) = asr_checks.count(resolution=40, t_end=0.01)
    assert r.passed, (r.measured, r.extra)
    assert r.extra["uniform"] == 960_000 and r.measured <= 25_000


def test_neighbour_sets_complete_with_variable_h():
    cfg = config.make(case="drop", box=(3.0, 2.5), resolution=12, we=10.0, asr=True,
                      drop_velocity=(1.0, 0.0))
    sim = Simulation(cfg)
    L = np.array(lattice_box(cfg))
    for t in (0.2, 0.45):
        sim.run(t)
        sim.solver.grid.rebuild()
        c = _Counter(sim.state, sim.solver.grid)
        c.count()
        s = sim.snapshot(("x", "h"))
        d = s["x"][:, None, :] - s["x"][None, :, :]
        d -= L * np.round(d / L)
        hit = np.linalg.norm(d, axis=2) < 2 * np.maximum(s["h"][:, None], s["h"][None, :])
        assert np.array_equal(c.cnt.to_numpy()[:sim.n], hit.sum(1))
    assert s["h"].max() > 1.4 * s["h"].min()  # the check did see variable h


@pytest.mark.slow
@pytest.mark.optimised
def test_translation_with_asr_matches_uniform():
    rows = asr_checks.physics(resolution=20, cases=("translation",), quick=True)
    for r in rows:
        assert r.passed, (r.case, r.quantity, r.measured, r.tolerance, r.extra)


@pytest.mark.slow
@pytest.mark.optimised
def test_static_drop_in_banded_gas():
    rows = asr_checks.static(resolution=16, t_end=1.0, box=(3.0, 2.5))
    for r in rows:
        assert r.passed, (r.quantity, r.measured, r.extra)


@pytest.mark.slow
@pytest.mark.optimised
def test_laplace_with_asr_matches_uniform():
    # the ASR-off run is the uniform Laplace check (sigma 0.1, 20/D: jump within 10 %,
    # spurious max|u| under 0.1 of sqrt(sigma/rho R), averaged over t in [2, 3]), asserted here
    # so that the suite runs that drop once
    rows = asr_checks.physics(resolution=20, cases=("laplace",), quick=True, with_off=True)
    assert {r.case for r in rows} == {"laplace", "laplace (ASR off)", "asr-laplace"}
    for r in rows:
        assert r.passed, (r.case, r.quantity, r.measured, r.tolerance, r.extra)


@pytest.mark.slow
def test_asr_bench_times_a_collision_with_its_events(tmp_path, capsys):
    """bench --case asr --sim-time: the ASR case runs from t = 0 through the contact (gap 0.25:
    contact at t = 0.25) to t = 0.35 and reports its adaptation calls and events; small box and
    resolution (the real bench is 30 D x 20 D at D/40). Events come once the interface
    deforms: none here by t = 0.8 at 12/D, 126 splits and 72 merges to t = 1 at 20/D in 8 x 5.
    Over the same first outer steps both runs take steps of the same size (the same limits)."""
    import json

    from taichi_drops import cli

    out = tmp_path / "b.json"
    assert cli.main(["bench", "--case", "asr", "--sim-time", "0.35", "--steps", "3",
                     "--set", "numerics.resolution=12", "--set", "case.box=5,3",
                     "--set", "case.gap=0.25", "--json", str(out)]) == 0
    assert "wall per outer step, off / on" in capsys.readouterr().out  # no speed-up claimed
    res = json.loads(out.read_text())
    on, off = res["on"], res["off"]
    assert on["t_end"] == pytest.approx(0.35) and on["simulated_time"] > 0.3
    assert on["asr_events"]["calls"] > 0 and set(on["asr_events"]) >= {"split", "merge"}
    assert 0.0 < on["asr_share"] < 1.0 and on["wall_per_unit_time"] > 0
    assert off["outer_steps"] == 3 and off["asr_events"]["calls"] == 0
    assert res["window"]["outer_steps"] == 3 and res["wall_per_outer_step_ratio"] > 0
    assert res["dt_ratio_window"] == pytest.approx(1.0, abs=0.1)
    # --uniform-to-end: the uniform case over the same simulated time, like for like
    assert cli.main(["bench", "--case", "asr", "--sim-time", "0.35", "--uniform-to-end",
                     "--set", "numerics.resolution=12", "--set", "case.box=5,3",
                     "--set", "case.gap=0.25", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["uniform_to_end"] and res["off"]["t_end"] == pytest.approx(0.35)
    assert res["steps_ratio"] == pytest.approx(1.0, abs=0.15), res["steps_ratio"]
    assert res["speedup"] > 0 and "window" not in res


def test_asr_bench_uniform_to_end_needs_a_simulated_time(capsys):
    from taichi_drops import cli

    assert cli.main(["bench", "--case", "asr", "--uniform-to-end"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "uniform-to-end" in err[0] and "--sim-time" in err[0], err

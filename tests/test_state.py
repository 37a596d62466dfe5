"""The particle pool: one record per particle, reordering keeps records whole, growth keeps all."""

import numpy as np
import pytest

from taichi_drops import config, initial
from taichi_drops.solver import Solver
from taichi_drops.sph.neighbors import CellGrid
from taichi_drops.state import LIQUID, ParticleState


def _pool(extra=10):
    cfg = config.make(case="collision", box=(4.0, 3.0), resolution=10, we=30)
    arr = initial.particles(cfg)
    st = ParticleState(len(arr["x"]) + extra)
    st.load(arr)
    return cfg, arr, st


def test_sort_moves_whole_records():
    cfg, arr, st = _pool()
    grid = CellGrid(st, initial.lattice_box(cfg), cfg.h)
    grid.rebuild()
    s = st.snapshot()
    order = np.argsort(s["pid"])
    for k in ("x", "u", "m", "phase", "tag", "rho0"):
        assert np.array_equal(s[k][order], arr[k]), k
    assert not np.array_equal(s["pid"], np.arange(len(s["pid"])))  # it did reorder


def test_grow_keeps_every_particle():
    _cfg, _arr, st = _pool()
    big = st.grown(st.capacity * 2)
    assert big.capacity == st.capacity * 2 and big.n == st.n
    a, b = st.snapshot(), big.snapshot()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_capacity_is_enforced():
    _cfg, arr, st = _pool(extra=0)
    with pytest.raises(ValueError, match="capacity"):
        ParticleState(len(arr["x"]) - 1).load(arr)
    with pytest.raises(ValueError, match="shrink"):
        st.grown(st.n - 1)


def test_collision_setup_centre_of_mass_frame():
    cfg = config.make(case="collision", delta=0.5, x=0.4, we=30, box=(6.0, 4.0), resolution=20)
    arr = initial.particles(cfg)
    p = (arr["m"][:, None] * arr["u"]).sum(0)
    assert np.allclose(p, 0.0, atol=1e-3 * np.pi / 4)
    liq = arr["phase"] == 1
    # relative speed 1 between the two drops
    u1 = arr["u"][arr["tag"] == 1].mean(0)
    u2 = arr["u"][arr["tag"] == 2].mean(0)
    assert np.isclose(np.linalg.norm(u1 - u2), 1.0)
    assert liq.sum() > 0


@pytest.mark.slow
def test_reinit_gas_resets_the_gas_density_and_keeps_the_liquid_one():
    """density = reinit-gas (the uniform default): the kernel sum re-anchors the gas only; the
    liquid keeps the density its continuity equation gave it."""
    cfg = config.make(case="drop", we=10, re=1000, box=(2.0, 2.0), resolution=12)
    arrays = initial.particles(cfg)
    liq = arrays["phase"] == LIQUID
    rho = arrays["rho"].copy()
    rho *= np.where(liq, 1.01, 1.05)  # both phases off their kernel-sum density
    reference = {}
    for mode, code in (("reinit-gas", 2), ("reinit", 1)):
        st = ParticleState(len(rho))
        st.load({**arrays, "rho": rho})
        sol = Solver(config.make(cfg, density=mode), st)
        sol.grid.rebuild()
        sol.density_reinit(code)
        snap = st.snapshot(("rho", "pid"))  # the rebuild reorders the pool
        reference[mode] = snap["rho"][np.argsort(snap["pid"])]
    summed = reference["reinit"]  # both phases re-initialised
    assert np.array_equal(reference["reinit-gas"][liq], rho[liq])
    assert np.array_equal(reference["reinit-gas"][~liq], summed[~liq])
    assert np.abs(summed[~liq] / rho[~liq] - 1).max() > 0.01  # the gas did move back

"""CSF building blocks on a frozen lattice drop (R = 0.5, water/air) and the same lattice turned
inside out (a bubble): curvature and force."""

import numpy as np
import pytest

from taichi_drops import config, initial
from taichi_drops.solver import Solver
from taichi_drops.sph.surface_tension import colour_to_distance_table
from taichi_drops.state import LIQUID, ParticleState


def _lattice_drop(resolution=20, inside_out=False, **over):
    """The drop on its lattice at rest, sorted and density re-initialised: (cfg, state, solver).
    ``inside_out``: the phases swapped, a gas disc of R 0.5 in liquid (a bubble)."""
    cfg = config.make(case="drop", we=10, re=1000, box=(3.0, 3.0), resolution=resolution, **over)
    a = initial.particles(cfg)
    if inside_out:
        a = {k: np.array(v) for k, v in a.items()}
        was_liquid = a["phase"] == LIQUID
        rho_gas = a["rho0"][~was_liquid][0]
        a["phase"] = np.where(was_liquid, 0, LIQUID).astype(np.int32)
        a["tag"] = a["phase"].copy()
        a["rho0"] = np.where(was_liquid, rho_gas, 1.0)
        a["rho"], a["m"], a["p"] = a["rho0"].copy(), a["rho0"] * cfg.dx**2, np.zeros(len(a["m"]))
    st = ParticleState(len(a["x"]))
    st.load(a)
    sol = Solver(cfg, st)
    sol.grid.rebuild()
    sol.density_reinit(1)
    return cfg, st, sol


def _offsets(cfg, s):
    return s["x"] - np.array(initial.lattice_box(cfg)) / 2


def _frozen(resolution=20, **over):
    cfg, st, sol = _lattice_drop(resolution, **over)
    sol.update_outer_forces()
    s = st.snapshot()
    return cfg, s, _offsets(cfg, s)


@pytest.mark.slow
@pytest.mark.parametrize("resolution", [20, 40])
def test_interface_curvature_and_total_force(resolution):
    cfg, s, d = _frozen(resolution)
    r = np.linalg.norm(d, axis=1)
    valid = np.linalg.norm(s["n"], axis=1) > 0
    liq = valid & (s["phase"] == LIQUID)
    # curvature mapped to the interface: 1/R = 2 on the liquid side, where the force acts
    # (the staircase of the square lattice scatters it; the relaxed drop is the validate case)
    assert s["kappa"][liq].mean() == pytest.approx(2.0, rel=0.10)
    # normals point into the liquid
    assert np.mean(np.sum(s["n"][valid] * d[valid], axis=1) < 0) > 0.95
    # the total inward force is 2 pi sigma
    fr = -(s["m"][:, None] * s["f"] * d / np.maximum(r, 1e-12)[:, None]).sum(1)
    assert fr.sum() / (2 * np.pi * cfg.sigma) == pytest.approx(1.0, rel=0.10)
    # the density weighting gives the liquid almost all of it
    assert fr[s["phase"] == LIQUID].sum() / fr.sum() > 0.99


@pytest.mark.slow
@pytest.mark.parametrize("resolution", [20, 40])
def test_wider_curvature_support_halves_the_curvature_scatter(resolution):
    # physics.curvature_support: the curvature and its smoothing over 2 h instead of 1.5 h, the
    # normals as before. On the lattice drop the liquid side's kappa scatters by 0.44 (20/D)
    # and 1.07 (40/D) about 1/R = 2 at 1.5, by 0.21 and 0.50 at 2.0; the mean and the total
    # force stay (20/D: 1.97 -> 2.00, force 0.958 -> 0.965 of 2 pi sigma).
    def kappa(support):
        cfg, s, d = _frozen(resolution, curvature_support=support)
        liq = (np.linalg.norm(s["n"], axis=1) > 0) & (s["phase"] == LIQUID)
        r = np.linalg.norm(d, axis=1)
        fr = -(s["m"][:, None] * s["f"] * d / np.maximum(r, 1e-12)[:, None]).sum()
        return s["kappa"][liq], fr / (2 * np.pi * cfg.sigma)

    k15, _ = kappa(1.5)
    k20, f20 = kappa(2.0)
    assert k20.std() < 0.6 * k15.std()
    assert k20.mean() == pytest.approx(2.0, rel=0.05)
    assert f20 == pytest.approx(1.0, rel=0.05)


@pytest.mark.slow
def test_concave_interface_bubble_curvature_and_pull():
    # The film of a spreading sheet joins its thick centre through concave faces, where the
    # VOF reference's pressure is negative; the CSF must see negative curvature as well as it
    # sees positive. Bubble of R 0.5 at 20/D: liquid-side kappa -2.16 (std 0.69) against
    # exact -2 (the drop: +1.97, std 0.44); the liquid is pulled towards the bubble's centre
    # by 1.035 of 2 pi sigma (the drop: 0.958).
    cfg, s, d = _frozen(20, inside_out=True)
    r = np.linalg.norm(d, axis=1)
    valid = np.linalg.norm(s["n"], axis=1) > 0
    liq = valid & (s["phase"] == LIQUID)
    assert s["kappa"][liq].mean() == pytest.approx(-2.0, rel=0.10)
    # normals point into the liquid: away from the centre
    assert np.mean(np.sum(s["n"][valid] * d[valid], axis=1) > 0) > 0.95
    fr = -(s["m"][:, None] * s["f"] * d / np.maximum(r, 1e-12)[:, None]).sum(1)
    assert fr.sum() / (2 * np.pi * cfg.sigma) == pytest.approx(1.0, rel=0.10)
    assert fr[s["phase"] == LIQUID].sum() / fr.sum() > 0.99


def _radial_normals_divergence(operator: str, resolution: int) -> np.ndarray:
    """kappa r on the two layers beside the interface when the normals are a circle's exact
    ones (-x/|x|), over the valid-normal band the colour gradient gives (mapping off)."""
    cfg, st, sol = _lattice_drop(resolution, curvature_operator=operator,
                                 curvature_mapping=False)
    sol.term("surface_tension").colour_gradient()
    s = st.snapshot()
    d = _offsets(cfg, s)
    r = np.linalg.norm(d, axis=1)
    valid = np.linalg.norm(s["n"], axis=1) > 0
    s["n"][valid] = -d[valid] / r[valid, None]
    st.load(s)
    sol.term("surface_tension").curvature()
    near = valid & (np.abs(r - 0.5) < 1.5 * cfg.dx)
    return st.snapshot(("kappa",))["kappa"][near] * r[near]


@pytest.mark.slow
@pytest.mark.parametrize("resolution", [20, 40])
def test_corrected_divergence_is_exact_in_the_cut_off_band(resolution):
    # div(-x/|x|) = -1/r, so kappa r = 1. The valid neighbours stop across the band, and the
    # trace renormalisation reads 1.058 (20/D) and 1.056 (40/D): the Laplace jump's old +5 %.
    # The correction matrix: 1.0057 and 1.0003.
    kr = _radial_normals_divergence("corrected", resolution)
    assert abs(kr.mean() - 1.0) < 0.01 and kr.std() < 0.02
    assert _radial_normals_divergence("trace", resolution).mean() > 1.03


def test_interface_distance_sign_and_range():
    cfg, s, d = _frozen(20)
    r = np.linalg.norm(d, axis=1)
    near = s["near"] == 1
    # signed distance positive inside the liquid, roughly R - r within a particle spacing
    err = s["dist"][near] - (0.5 - r[near])
    assert np.median(np.abs(err)) < cfg.dx
    t = colour_to_distance_table()
    assert t[0] == pytest.approx(-2.0) and t[-1] == pytest.approx(2.0)
    assert np.all(np.diff(t) > 0)


def _snowman(**over):
    """Frozen lattice of two overlapping drops (R 0.5 and 0.25, centres 0.6 apart): a closed
    interface whose curvature varies, like a just-merged unequal pair."""
    cfg = config.make(case="drop", we=10, re=1000, box=(3.0, 3.0), resolution=20, **over)
    a = initial.particles(cfg)
    c = np.array(initial.lattice_box(cfg)) / 2 - [0.15, 0.0]
    liq = (np.linalg.norm(a["x"] - c, axis=1) < 0.5) | \
        (np.linalg.norm(a["x"] - c - [0.6, 0.0], axis=1) < 0.25)
    gas = a["m"][a["phase"] != LIQUID][0], a["rho0"][a["phase"] != LIQUID][0]
    a["phase"] = np.where(liq, LIQUID, 0).astype(np.int32)
    a["tag"] = liq.astype(np.int32)
    a["m"] = np.where(liq, cfg.dx**2, gas[0])
    a["rho0"] = a["rho"] = np.where(liq, 1.0, gas[1])
    st = ParticleState(len(a["x"]))
    st.load(a)
    sol = Solver(cfg, st)
    sol.grid.rebuild()
    sol.density_reinit(True)
    sol.update_outer_forces()
    s = st.snapshot()
    return cfg, (s["m"][:, None] * s["f"]).sum(0), np.abs(s["m"][:, None] * s["f"]).sum()


def test_net_csf_force_removed_where_the_curvature_varies():
    # zero in the continuum (the integral of kappa n over a closed curve); the discrete sum
    # leaves a net force along the axis, which csf_net_force = remove takes out exactly
    _, net, total = _snowman(csf_net_force="keep")
    assert abs(net[0]) > 1e-3 * total and abs(net[1]) < 1e-9 * total
    _, net, total = _snowman(csf_net_force="remove")
    assert np.abs(net).max() < 1e-12 * total


@pytest.mark.parametrize("across", [2, pytest.param(4, marks=pytest.mark.slow)])
def test_a_flat_sheet_thinner_than_the_support_has_no_curvature_with_same_face(across):
    # a frozen water sheet 0.1 D thick, `across` particles, far from its ends: a flat
    # interface, so kappa = 0 and no CSF force. With every valid neighbour in the curvature
    # the normals of the two faces flip across the film and their divergence reads as a
    # curvature of about 2 / thickness that squeezes it (Taylor-Culick rim speed 0.38 -> 0.76
    # v_TC at 2 across with same-face, docs/validation.md)
    def frozen(faces):
        cfg = config.make(case="sheet", sheet=(2.4, 0.1), we=30, box=(3.0, 0.8),
                          resolution=10 * across, curvature_faces=faces)
        st = ParticleState(len(initial.particles(cfg)["x"]))
        st.load(initial.particles(cfg))
        sol = Solver(cfg, st)
        sol.grid.rebuild()
        sol.density_reinit(1)
        sol.update_outer_forces()
        s = st.snapshot()
        flat = (s["phase"] == LIQUID) & (np.abs(s["x"][:, 0] - 1.5) < 0.5)
        return s["kappa"][flat], s["f"][flat]

    kappa, f = frozen("same-face")
    assert np.abs(kappa).max() < 1e-6 and np.abs(f).max() < 1e-6
    kappa, _ = frozen("all")
    assert np.abs(kappa).mean() > 3.0  # the false curvature: 9.0 at 2 across, 8.8 at 4


@pytest.mark.parametrize("divergence", [0.0, 0.2])
def test_the_corrected_liquid_divergence_is_exact_for_a_linear_flow_at_the_surface(divergence):
    """u = eps (x, -y) + (div/2) (x, y) over the frozen drop: the first-order corrected sum
    (liquid_divergence = corrected; corrected-interface on the interface particles only)
    gives d rho/dt = -rho div at every liquid particle, the cut-off surface rows included, to
    2e-3 of eps (what is left is the Riemann term of the gas
    neighbours, weighted by the gas impedance share Z_G / (Z_L + Z_G) = 1.2e-3; measured
    6.4e-4 and 1.2e-3); the plain SPH sum reads the stretching along the surface and misses the
    compression across (the spurious tension of a stretched film; measured error up to 0.27 and
    0.52 eps)."""
    eps = 0.3
    rates = {}
    for mode in ("plain", "corrected", "corrected-interface"):
        cfg = config.make(case="drop", we=10, re=1000, box=(3.0, 3.0), resolution=20,
                          liquid_divergence=mode, density_relaxation="none")
        arrays = initial.particles(cfg)
        d = arrays["x"] - np.array(initial.lattice_box(cfg)) / 2
        arrays["u"] = eps * d * np.array([1.0, -1.0]) + 0.5 * divergence * d
        st = ParticleState(len(arrays["x"]))
        st.load(arrays)
        sol = Solver(cfg, st)
        sol.grid.rebuild()
        sol.density_reinit(1)
        sol.density_rate(0.0, 0.0)
        s = st.snapshot()
        liq = s["phase"] == LIQUID
        rates[mode] = (s["drho"][liq] / s["rho"][liq] + divergence) / eps
        surface = np.linalg.norm(d[liq], axis=1) > 0.5 - 3 * cfg.dx
        near = s["near"][liq] != 0
    assert np.abs(rates["corrected"]).max() < 2e-3
    assert np.abs(rates["plain"][surface]).max() > 0.1  # the plain sum's error at the surface
    # corrected-interface: the corrected sum on the interface particles, the plain in the bulk
    assert near.sum() > 0 and (~near).sum() > 0
    assert np.abs(rates["corrected-interface"][near]).max() < 2e-3
    assert np.array_equal(rates["corrected-interface"][~near], rates["plain"][~near])


def test_the_liquid_divergence_needs_a_better_conditioned_set_than_the_curvature():
    """kernel.corrected_divergence accepts M where det M > cond (tr M)^2. The density term asks
    for 0.1 (eigenvalue ratio 1/8), the curvature for 0.025 (1/38); every lattice set but one
    row reads 0.21-0.25, so only disordered, nearly one-row sets fall to the zero divergence."""
    import taichi as ti

    from taichi_drops.sph.kernel import corrected_divergence
    from taichi_drops.terms import density

    @ti.kernel
    def ok(m_nn: float, cond: float) -> ti.i32:
        # N = grad u for u = (x, y) (divergence 2) seen through M = diag(1, m_nn)
        t = ti.Vector([1.0, 0.0, 0.0, m_nn, 1.0, 0.0, 0.0, m_nn])
        div, valid = corrected_divergence(t, cond)
        return ti.cast(valid and ti.abs(div - 2.0) < 1e-12, ti.i32)

    assert density.LIQUID_DIVERGENCE_CONDITION == 0.1
    assert ok(1.0 / 20, 0.025) == 1 and ok(1.0 / 20, 0.1) == 0  # ratio 0.045
    assert ok(1.0 / 6, 0.1) == 1 and ok(1.0 / 50, 0.025) == 0  # ratios 0.122 and 0.019

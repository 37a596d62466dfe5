"""Physics validation at sizes CI can afford (the full sizes run from `taichi-drops validate`).

Every tolerance is the issue's: the tests fail if the physics drifts.
"""

import math

import pytest

from taichi_drops.validation import collision, oscillation, translation


@pytest.mark.slow
@pytest.mark.optimised
def test_mode2_period_and_sigma0_control():
    res = oscillation.run(sigma=0.1, resolution=20, periods=1.6, control=True)
    period = res[0]
    assert period.passed, (period.measured, period.expected, period.extra)
    assert abs(period.rel_error) < 0.05
    control = res[-1]
    assert "control" in control.quantity and control.passed, control.note
    # the energy budget adds up: the forces' work over T/4 (summed in every kick) is the
    # kinetic energy's change within 1e-6 of the starting kinetic energy (measured 2e-15; the
    # powers sampled every 0.02 before 2026-12-22 missed it by 5 %, 14 % with csf_curvature =
    # pair)
    budget = next(r for r in res if r.quantity.startswith("energy budget"))
    assert budget.passed, (budget.measured, budget.tolerance, budget.note)
    # from a relaxed drop the CSF does the work of the surface: 0.967 of the kinetic energy's
    # change over T/4 (the rest is dissipation; 0.47 from the lattice start, docs/validation.md)
    csf = next(r for r in res if r.quantity.startswith("CSF work"))
    assert csf.measured > 0.85, (csf.measured, csf.note)


def test_oscillation_fit_recovers_a_known_signal():
    import numpy as np

    t = np.linspace(0, 10, 501)
    a = 0.05 * np.exp(-0.2 * t) * np.sin(2 * math.pi * t / 2.5)
    period, beta, n = oscillation.fit(t, a)
    assert abs(period - 2.5) < 0.01 and abs(beta - 0.2) < 0.02 and n >= 6


@pytest.mark.slow
@pytest.mark.optimised
def test_translating_drop_keeps_its_area():
    area, spike = translation.run(resolution=20, t_end=5.0)
    assert area.passed, (area.measured, area.extra)
    assert spike.passed, (spike.measured, spike.extra)


@pytest.mark.slow
@pytest.mark.optimised
def test_collision_short_stable_conservative():
    # the geometry (box 8 x 5), shortened to t = 2; in a 5 x 3 box the debris at t = 2
    # is 1.27 % with the V_j CSF weight (8 particles): debris near 1 % is a few particles
    sim, history, diag, error = collision.simulate(resolution=20, t_end=2.0, box=(8.0, 5.0))
    assert not error and sim.t == pytest.approx(2.0)
    assert history[-1]["debris_fraction"] < 0.01, history
    for r in collision.conservation_results(sim, diag):
        assert r.passed, (r.quantity, r.measured, r.tolerance)

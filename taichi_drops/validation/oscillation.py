"""Mode-2 capillary oscillation of a drop started with the velocity u = A (x, -y) (method.md §10).

omega_2^2 = 6 sigma / ((rho_L + rho_G) R^3) (2D, inviscid, two fluids); viscous decay rate
beta_2 = 4 nu / R^2 (Lamb's dissipation method in 2D). The sigma = 0 control must show no
restoring force: the anisotropy keeps its sign.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .. import config
from ..initial import lattice_box
from ..simulation import Simulation
from ..state import LIQUID
from . import Result, check
from .common import anisotropy, damped_relaxation, liquid_centroid, radial

R = 0.5
RELAX = 1.5  # the damped relaxation before the mode-2 velocity of the energy row (as Laplace's)


def period_theory(sigma: float, rho_gas: float) -> float:
    return 2 * math.pi / math.sqrt(6 * sigma / ((1.0 + rho_gas) * R**3))


def series(sigma: float, resolution: int, t_end: float, amplitude: float = 0.1,
           sample: float = 0.02, budget: dict[str, list[float]] | None = None,
           relax: float = 0.0, **overrides) -> tuple[np.ndarray, np.ndarray, Simulation]:
    """Anisotropy of the drop every ``sample`` to ``t_end``; ``budget`` (a dict) gains, at the
    same times, the kinetic energy and each force's work since the start (:meth:`Solver.works`).

    relax > 0: the drop starts at rest and relaxes, its velocities halved every ``sample``
    (the Laplace check's damped start), for ``relax``; then the mode-2 velocity is imposed on
    the liquid and the times count from there. Without it the lattice start's surface layer
    relaxes while the drop oscillates."""
    st = "csf" if sigma > 0 else "none"
    cfg = config.make(case="drop", we=1.0 / sigma if sigma > 0 else 1.0, surface_tension=st,
                      re=overrides.pop("re", 1000.0), box=overrides.pop("box", (3.0, 3.0)),
                      resolution=resolution, mode2=0.0 if relax > 0 else amplitude,
                      t_end=t_end + relax, **overrides)
    sim = Simulation(cfg)
    box = lattice_box(cfg)
    if relax > 0:
        damped_relaxation(sim, relax, sample)
        s = sim.snapshot()
        liq = s["phase"] == LIQUID
        rel, _ = radial(s, box, liquid_centroid(s, box))
        rel = rel[liq]
        s["u"] = np.zeros_like(s["u"])
        s["u"][liq] = amplitude * np.stack([rel[:, 0], -rel[:, 1]], axis=1)
        sim.state.load(s)
    t0 = sim.t
    ts = np.arange(0.0, t_end + 1e-9, sample)
    a = []
    w0 = sim.solver.works()
    for t in ts:
        sim.run(t0 + t)
        a.append(anisotropy(sim.snapshot(("x", "phase", "m")), box))
        if budget is not None:
            w = {k: v - w0[k] for k, v in sim.solver.works().items()}
            for k, v in dict(ke=sim.totals()["ke"], **w).items():
                budget.setdefault(k, []).append(v)
    return ts, np.array(a), sim


def energy_budget(ts: np.ndarray, budget: dict[str, list[float]], t_end: float
                  ) -> tuple[float, dict[str, float]]:
    """The kinetic energy's change over [0, t_end] and the work of each force over it (the
    differences of the cumulative works; the first sample precedes any step). Until
    2026-12-22 the work was the trapezoid of the powers taken at an outer step's start and
    sampled every 0.02; that missed the kinetic energy's change by 5 % (14 % with
    csf_curvature = pair) of KE_0, because within an outer step the velocity moves with the
    pressure pass, which a step-start power does not see."""
    s = np.nonzero(ts <= t_end + 1e-9)[0]
    k0, k1 = int(s[0]), int(s[-1])
    ke = np.asarray(budget["ke"])
    work = {k: float(budget[k][k1] - budget[k][k0]) for k in ("csf", "viscous", "pressure")}
    return float(ke[k1] - ke[k0]), work


def fit(ts: np.ndarray, a: np.ndarray) -> tuple[float, float, int]:
    """Period from zero crossings (linear interpolation) and decay from the peak envelope."""
    s = np.sign(a[1:])
    idx = np.nonzero(s[1:] * s[:-1] < 0)[0] + 1  # crossing between samples idx and idx+1
    tc = ts[idx] - a[idx] * (ts[idx + 1] - ts[idx]) / (a[idx + 1] - a[idx])
    # full periods between crossings of the same direction: insensitive to a constant offset
    # of the anisotropy (the lattice relaxes a little), which biases half periods
    if len(tc) >= 3:
        period = float(np.mean(tc[2:] - tc[:-2]))
    elif len(tc) == 2:
        period = 2.0 * float(tc[1] - tc[0])
    else:
        period = float("nan")
    # peaks of |a| between crossings
    bounds = np.concatenate([[0], idx, [len(a) - 1]])
    pk_t, pk_a = [], []
    for lo, hi in itertools.pairwise(bounds):
        if hi - lo > 2:
            k = lo + int(np.argmax(np.abs(a[lo:hi])))
            if lo < k < hi - 1:
                pk_t.append(ts[k])
                pk_a.append(abs(a[k]))
    beta = float(-np.polyfit(pk_t, np.log(pk_a), 1)[0]) if len(pk_t) >= 2 else float("nan")
    return period, beta, len(tc)


def run(sigma: float = 0.1, resolution: int = 20, periods: float = 3.0,
        control: bool = True, **overrides) -> list[Result]:
    cfg0 = config.make(case="drop", we=1 / sigma)
    T = period_theory(sigma, cfg0.rho_gas)
    re = overrides.get("re", 1000.0)
    budget: dict[str, list[float]] = {}
    ts, a, sim = series(sigma, resolution, periods * T, budget=budget, **overrides)
    period, beta, ncross = fit(ts, a)
    nu = 1.0 / re
    beta_visc = 4 * nu / R**2
    extra = dict(crossings=ncross, n=sim.n, wall=sim.wall, beta_measured=beta,
                 beta_viscous=beta_visc, particle_steps_per_s=sim.particle_steps_per_s)
    out = [Result("oscillation", f"mode-2 period sigma={sigma:g} N={resolution}", period, T,
                  0.05, goal=0.02, extra=extra)]
    if math.isfinite(beta):
        out.append(Result("oscillation", "decay rate / (4 nu/R^2) (reported; goal within 2x)",
                          beta / beta_visc, 1.0, math.inf, goal=1.0, extra=extra))
    # the energy budget over the first quarter period, where the kinetic energy of the
    # starting flow goes into the surface: the works must add up to the kinetic energy's
    # change (a check of the accounting: the solver sums them in every kick, so only a change
    # of velocity outside the forces can open it; 1e-6 KE_0)
    dke, work = energy_budget(ts, budget, T / 4)
    ke0 = float(budget["ke"][0])
    note = ", ".join(f"W_{k} {v:+.3g}" for k, v in work.items()) + f"; KE {ke0:.3g}"
    out.append(Result("oscillation", "energy budget: work of the forces against the kinetic "
                      "energy's change over T/4, error / KE", sum(work.values()) - dke, 0.0,
                      1e-6 * ke0, note=note, extra=dict(dke=dke, ke0=ke0, **work)))
    # and a conservative CSF does all of that work less the physical dissipation (reported).
    # Measured on a relaxed drop: from the lattice start the kinetic energy rises to 1.5-1.9
    # KE_0 by t = 0.18 while the surface layer settles (every curvature form), and the CSF's
    # share of the change reads 0.47 at the defaults, 0.97 from the relaxed start
    # (docs/validation.md, 2026-12-22, tenth session)
    relaxed: dict[str, list[float]] = {}
    tr, _, _ = series(sigma, resolution, T / 4 + 0.05, budget=relaxed, relax=RELAX,
                      **overrides)
    dke_r, work_r = energy_budget(tr, relaxed, T / 4)
    note_r = ", ".join(f"W_{k} {v:+.3g}" for k, v in work_r.items()) + \
        f"; KE {relaxed['ke'][0]:.3g}"
    out.append(Result("oscillation", "CSF work over T/4 / kinetic energy's change, from a "
                      f"relaxed drop (t = {RELAX:g}, damped) (reported; goal 1)",
                      work_r["csf"] / dke_r if dke_r else math.nan, 1.0, math.inf,
                      goal=0.1, note=note_r, extra=dict(dke=dke_r, **work_r)))
    if control:
        ts0, a0, _sim0 = series(0.0, resolution, min(periods, 1.6) * T, **overrides)
        later = ts0 > 0.1 * T
        no_cross = bool(np.all(a0[later] > 0))
        grows = bool(a0[-1] >= 0.8 * a0.max())
        out.append(check("oscillation", "sigma=0 control: no restoring force "
                         "(anisotropy keeps its sign and does not fall back)",
                         no_cross and grows, float(a0[-1] / a0.max()),
                         note=f"a(end)/a(max) = {a0[-1] / a0.max():.3f}; "
                              f"min a = {a0[later].min():.3g}"))
    return out

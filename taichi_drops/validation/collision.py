"""Head-on collision at We = 30: stability, debris and conservation (issue: solver core).

``collision``: runs to t = 6 without blow-up with under 1 % of the liquid shed as debris
(fragments of fewer than 5 particles), and reports the fragment history.
``conservation`` (also reported by ``collision``, from the same run): liquid and gas mass
exact; total momentum drift below 3e-2 of one drop's
momentum m_d U/2 (goal 1e-3; CSF is not pairwise antisymmetric).
"""

from __future__ import annotations

import math

import numpy as np

from .. import config
from ..analysis.outcome import is_debris
from ..diagnostics import Diagnostics
from ..schedule import Callback
from ..simulation import BlowUp, Simulation
from . import Result, check

DEBRIS = 5  # fragments with fewer particles are debris


def simulate(resolution: int = 20, t_end: float = 6.0, box=(8.0, 5.0), we: float = 30.0,
             sample: float = 0.5, **overrides):
    """The run with two callbacks: the diagnostics every 0.05 and the fragment history every
    ``sample``; returns the simulation, the history, the diagnostics and the blow-up (or "")."""
    cfg = config.make(case="collision", we=we, x=0.0, resolution=resolution, box=box,
                      t_end=t_end, **overrides)
    sim = Simulation(cfg)
    history, error = [], ""
    m_liq0 = sim.totals()["mass_liquid"]

    def fragments(s: Simulation) -> None:
        if s.t < sample - 1e-9:
            return
        fr = s.fragments()
        debris = sum(f.mass for f in fr if is_debris(f.size, DEBRIS))
        big = [f for f in fr if not is_debris(f.size, DEBRIS)]
        history.append(dict(t=round(s.t, 4), fragments=len(big), debris_fraction=debris / m_liq0,
                            sizes=[f.n for f in big][:6]))

    diag = Diagnostics()
    try:
        sim.run(t_end, [Callback(diag, every=0.05, at_end=True),
                        Callback(fragments, every=sample)])
    except BlowUp as e:
        error = str(e)
    return sim, history, diag, error


def run(resolution: int = 20, t_end: float = 6.0, box=(8.0, 5.0), **overrides) -> list[Result]:
    sim, history, diag, error = simulate(resolution, t_end, box, **overrides)
    reached = sim.t >= t_end - 1e-9 and not error
    last = history[-1] if history else dict(debris_fraction=math.nan)
    extra = dict(history=history, n=sim.n, wall=sim.wall, error=error,
                 particle_steps_per_s=sim.particle_steps_per_s)
    return [
        check("collision", f"We=30 head-on, N={resolution}: reaches t={t_end:g} without blow-up",
              reached, sim.t, note=error, **extra),
        Result("collision", "debris fraction (fragments < 5 particles) of the liquid mass",
               last["debris_fraction"], 0.0, 0.01, extra=dict(history=history)),
        *conservation_results(sim, diag),
    ]


def conservation_results(sim: Simulation, d: Diagnostics) -> list[Result]:
    mom = np.hypot(d.column("px") - d.column("px")[0], d.column("py") - d.column("py")[0])
    p_drop = math.pi * 0.25 * 0.5  # m_d U/2 with m_d = rho_L pi D^2/4, U = 1
    ml, mg = d.column("mass_liquid"), d.column("mass_gas")
    # exact without ASR; each split or merge adds one rounding of a mass (issue: 1e-12 with ASR)
    tol = 1e-12 if sim.cfg.asr else 1e-14
    return [
        Result("conservation", "liquid mass relative change (exact)", abs(ml[-1] - ml[0]) / ml[0],
               0.0, tol),
        Result("conservation", "gas mass relative change (round-off)",
               abs(mg[-1] - mg[0]) / mg[0], 0.0, tol),
        Result("conservation", "max momentum drift / (m_d U/2)", float(mom.max() / p_drop), 0.0,
               3e-2, goal=1e-3, extra=dict(t_end=sim.t)),
    ]


def run_conservation(resolution: int = 20, t_end: float = 6.0, box=(8.0, 5.0),
                     **overrides) -> list[Result]:
    sim, _, diag, _ = simulate(resolution, t_end, box, **overrides)
    return conservation_results(sim, diag)

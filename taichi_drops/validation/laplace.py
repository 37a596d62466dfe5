"""Laplace law: a static drop R = 0.5 in air; the pressure jump against sigma/R (method.md §10).

Both phases start on one lattice at rest; the jump builds up over about 2 time units, so the
average is taken over [t_avg, t_end]. Spurious currents are reported as the time average of
max|u| over liquid particles in units of the capillary speed sqrt(sigma/(rho_L R)).

Damped start (``damp_until``, default 1.5): switching the CSF on at p = 0 rings the drop's
acoustic breathing mode, which the weak dissipation hardly damps. Undamped, the instantaneous
jump swings with a standard deviation of 24 % (20/D) to 40 % (40/D) of sigma/R through the
averaging window, and the window mean moves by tenths of a percent with the window. Halving
every velocity each ``sample`` until ``damp_until`` relaxes the drop to its static
equilibrium (which velocity damping cannot move: it holds at u = 0); the jump and the
spurious currents are then measured undamped over [t_avg, t_end]. Measured, 20/D sigma 0.1,
t in [2, 4]: undamped +5.76 % (std 0.24), damped +5.46 % (std 0.005).
"""

from __future__ import annotations

import math

import numpy as np

from .. import config
from ..initial import lattice_box
from ..simulation import Simulation
from ..state import LIQUID
from . import Result
from .common import damped_relaxation, pressure_jump

R = 0.5


def measure(sigma: float, resolution: int, t_end: float = 6.0, t_avg: float = 2.0,
            sample: float = 0.02, damp_until: float = 1.5, **overrides) -> dict[str, float]:
    cfg = config.make(case="drop", we=1.0 / sigma, re=overrides.pop("re", 1000.0),
                      box=overrides.pop("box", (3.0, 3.0)), resolution=resolution,
                      t_end=t_end, **overrides)
    sim = Simulation(cfg)
    box = lattice_box(cfg)
    damped_relaxation(sim, min(damp_until, t_avg), sample)  # see the module docstring
    jumps, umax, urms = [], [], []
    for ts in np.arange(t_avg, t_end + 1e-9, sample):
        sim.run(ts)
        s = sim.snapshot(("x", "p", "phase", "m", "u"))
        jumps.append(pressure_jump(s, box, R, cfg.h))
        ul = np.linalg.norm(s["u"][s["phase"] == LIQUID], axis=1)
        umax.append(ul.max())
        urms.append(np.sqrt((ul**2).mean()))
    uc = np.sqrt(sigma / R)
    return dict(dp=float(np.mean(jumps)), dp_std=float(np.std(jumps)),
                u_max=float(np.mean(umax) / uc), u_rms=float(np.mean(urms) / uc),
                n=sim.n, wall=sim.wall, particle_steps_per_s=sim.particle_steps_per_s)


def run(sigma: float | None = None, resolution: int | None = None, t_end: float = 6.0,
        **overrides) -> list[Result]:
    """Full size: sigma in {1/3, 1/10, 1/30} at 20 and 40 particles per diameter."""
    sigmas = [sigma] if sigma else [1 / 3, 1 / 10, 1 / 30]
    resolutions = [resolution] if resolution else [20, 40]
    out = []
    for res in resolutions:
        for s in sigmas:
            m = measure(s, res, t_end=t_end, **overrides)
            tag = f"sigma={s:.4g} N={res}"
            tol = 0.10 if res < 40 else 0.05
            out.append(Result("laplace", f"pressure jump {tag}", m["dp"], s / R, tol, goal=0.02,
                              extra=m))
            # the issue asks max|u| < 0.1 at 20/D; at 40/D it is reported against the same line
            out.append(Result("laplace", f"spurious max|u|/sqrt(sigma/rho R) {tag}"
                              + ("" if res < 40 else " (reported)"), m["u_max"], 0.0,
                              0.1 if res < 40 else math.inf, goal=0.01, extra=m))
    return out

"""A drop moving at U = 1 through still air keeps its area (docs/method.md §10).

Area = sum of m/rho over the largest liquid fragment, so shed particles count as lost area.
"""

from __future__ import annotations

import numpy as np

from .. import config
from ..initial import lattice_box
from ..simulation import Simulation
from ..state import LIQUID
from . import Result
from .common import nearest_distance


def main_area(sim: Simulation) -> tuple[float, int]:
    """Area of the largest liquid fragment and the number of fragments."""
    frags = sim.fragments()
    return frags[0].area, len(frags)


def run(resolution: int = 20, t_end: float = 5.0, we: float = 10.0, **overrides) -> list[Result]:
    cfg = config.make(case="drop", we=we, re=overrides.pop("re", 1000.0), drop_velocity=(1.0, 0.0),
                      box=overrides.pop("box", (3.0, 3.0)), resolution=resolution, t_end=t_end,
                      **overrides)
    sim = Simulation(cfg)
    box = lattice_box(cfg)
    a0, _ = main_area(sim)
    area_exact = np.pi * 0.25
    spike = 0.0
    for ts in np.arange(0.25, t_end + 1e-9, 0.25):
        sim.run(ts)
        spike = max(spike, gas_pressure_spike(sim.snapshot(("x", "p", "phase")), box, 3 * cfg.h))
    a1, nfrag = main_area(sim)
    s = sim.snapshot(("u", "m", "phase"))
    liq = s["phase"] == LIQUID
    u_drop = float((s["m"][liq] * s["u"][liq, 0]).sum() / s["m"][liq].sum())
    extra = dict(gas_pressure_spike=spike, area_initial=a0, area_exact=area_exact,
                 fragments=nfrag, drop_speed=u_drop, n=sim.n, wall=sim.wall,
                 particle_steps_per_s=sim.particle_steps_per_s)
    asr = " ASR" if cfg.asr else ""
    return [Result("translation", f"main-drop area after t={t_end:g} / initial (N={resolution}"
                   f"{asr})", a1 / a0, 1.0, 0.02, extra=extra),
            Result("translation", f"gas pressure spike max|p - median| / rho_L U^2 beyond 3h from "
                   f"the liquid (N={resolution}{asr})", spike, 0.0, 0.05, extra=extra)]


def gas_pressure_spike(snap: dict[str, np.ndarray], box, clearance: float) -> float:
    """max |p - median p| over gas particles farther than ``clearance`` from every liquid
    particle (refinement fronts live there), in units rho_L U^2."""
    gas = snap["phase"] != LIQUID
    pg = snap["p"][gas]
    far = nearest_distance(snap["x"][gas], snap["x"][~gas], box) > clearance
    if not far.any():
        return 0.0
    return float(np.abs(pg[far] - np.median(pg[far])).max())

"""A drop moving at U = 1 through still air keeps its area (METHOD §4.4).

Area = sum of m/rho over the largest liquid fragment, so shed particles count as lost area.
"""

from __future__ import annotations

import numpy as np

from .. import config
from ..analysis.fragments import FragmentLabeler, fragments
from ..initial import lattice_box
from ..simulation import Simulation
from ..state import LIQUID
from . import Result


def main_area(sim: Simulation, labeler: FragmentLabeler, box) -> tuple[float, int]:
    """Area of the largest liquid fragment and the number of fragments."""
    sim.solver.grid.rebuild()
    labeler.label()
    frags = fragments(sim.snapshot(), box)
    return frags[0].area, len(frags)


def run(resolution: int = 20, t_end: float = 5.0, we: float = 10.0, **overrides) -> list[Result]:
    cfg = config.make(case="drop", we=we, re=overrides.pop("re", 1000.0), drop_velocity=(1.0, 0.0),
                      box=overrides.pop("box", (3.0, 3.0)), resolution=resolution, t_end=t_end,
                      **overrides)
    sim = Simulation(cfg)
    box = lattice_box(cfg)
    lab = FragmentLabeler(sim.state, sim.solver.grid)
    a0, _ = main_area(sim, lab, box)
    area_exact = np.pi * 0.25
    sim.advance(t_end)
    a1, nfrag = main_area(sim, lab, box)
    s = sim.snapshot(("u", "m", "phase"))
    liq = s["phase"] == LIQUID
    u_drop = float((s["m"][liq] * s["u"][liq, 0]).sum() / s["m"][liq].sum())
    extra = dict(area_initial=a0, area_exact=area_exact, fragments=nfrag, drop_speed=u_drop,
                 n=sim.n, wall=sim.wall, particle_steps_per_s=sim.particle_steps_per_s)
    return [Result("translation", f"main-drop area after t={t_end:g} / initial (N={resolution})",
                   a1 / a0, 1.0, 0.02, extra=extra)]

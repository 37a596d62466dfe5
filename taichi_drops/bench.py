"""Benchmark: the periodic square droplet (PySPH's ``surface_tension.square_droplet``).

A square of side D relaxes to a circle in a periodic box of side D/0.3 (PySPH: 0.3 in 1);
equal densities by default, as in PySPH's example (``--set case.rho_ratio=...`` for water/air).
The figure is particle-steps per second of the full step: one acoustic step of every
particle, with the outer-level work (sorting, density re-initialisation, surface tension,
viscosity, shift) counted in the same wall time.
"""

from __future__ import annotations

import math
import time

from . import config
from .simulation import Simulation


def square_droplet(n_target: int, steps: int = 200, **overrides) -> dict:
    side = 1.0 / 0.3
    res = max(8, round(math.sqrt(n_target) / side))
    base = dict(case="square", box=(side, side), resolution=res, we=1.0, re=100.0,
                rho_ratio=1.0, mu_ratio=1.0)
    base.update(overrides)
    cfg = config.make(**base)
    sim = Simulation(cfg)
    sim.run(1e9, max_steps=3)  # compile the kernels
    a0, t0 = sim.acoustic_steps, time.perf_counter()
    while sim.acoustic_steps - a0 < steps:
        sim.run(1e9, max_steps=1)
    import taichi as ti

    ti.sync()
    wall = time.perf_counter() - t0
    k = sim.acoustic_steps - a0
    return dict(n=sim.n, resolution=res, steps=k, outer_steps=sim.step, wall_s=wall,
                particle_steps_per_s=sim.n * k / wall)


def two_drop_box(asr: bool, outer_steps: int | None = None, resolution: int = 40,
                 box: tuple[float, float] = (30.0, 20.0), sim_time: float | None = None,
                 **overrides) -> dict:
    """Wall time per unit simulated time of the paper's two-drop box (30 D x 20 D, We 30).

    Timed either over ``outer_steps`` outer steps after the first two (kernel compilation) or,
    with ``sim_time``, from the end of those two steps to t = ``sim_time`` D/U: the approach,
    the impact (contact at t = gap) and the start of the spreading, with the splits and merges
    the moving interface brings. ``asr_share`` is the part of the timed wall time spent in
    adaptation calls; ``asr_events`` the splits and merges in the timed part.
    """
    if (outer_steps is None) == (sim_time is None):
        raise ValueError("two_drop_box: give outer_steps or sim_time, not both or neither")
    base = dict(case="collision", we=30.0, box=box, resolution=resolution, asr=asr)
    base.update(overrides)
    cfg = config.make(**base)
    t_setup = time.perf_counter()
    sim = Simulation(cfg)
    sim.run(1e9, max_steps=2)
    setup = time.perf_counter() - t_setup
    t0, s0, e0 = sim.t, sim.particle_steps, dict(sim.asr_totals)
    n0, w0 = sim.n, time.perf_counter()
    sim.run(sim_time if sim_time is not None else 1e9, max_steps=outer_steps)
    import taichi as ti

    ti.sync()
    wall = time.perf_counter() - w0
    sim_t = sim.t - t0
    events = {k: sim.asr_totals[k] - e0[k] for k in ("calls", "split", "merge", "grown")}
    return dict(asr=asr, n=sim.n, n_start=n0, outer_steps=sim.step - 2, simulated_time=sim_t,
                t_end=sim.t, wall_s=wall, wall_per_unit_time=wall / sim_t,
                asr_share=(sim.asr_totals["wall_s"] - e0["wall_s"]) / wall,
                particle_steps_per_s=(sim.particle_steps - s0) / wall, setup_s=setup,
                asr_events=events)

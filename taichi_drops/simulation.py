"""The run loop: outer steps to an end time, diagnostics on a schedule, callbacks, progress.

The physics lives in :mod:`taichi_drops.solver`; this module adds the clock and the schedule.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import initial
from .config import Config
from .solver import Solver
from .state import ParticleState


class BlowUp(RuntimeError):
    """The state became unphysical (NaN, runaway speed)."""


@dataclass
class Diagnostics:
    """Time series recorded every ``interval`` time units (one row per record)."""

    interval: float
    rows: list[dict[str, float]] = field(default_factory=list)

    def column(self, key: str) -> np.ndarray:
        return np.array([r[key] for r in self.rows])


class Simulation:
    """One run of a configuration: particles, solver, clock and diagnostics."""

    def __init__(self, cfg: Config, diag_interval: float = 0.05, capacity_factor: float = 1.25):
        self.cfg = cfg
        arrays = initial.particles(cfg)
        n = len(arrays["x"])
        self.state = ParticleState(max(n + 16, math.ceil(n * capacity_factor)))
        self.state.load(arrays)
        self.solver = Solver(cfg, self.state)
        self.t = 0.0
        self.step = 0  # outer steps
        self.acoustic_steps = 0
        self.particle_steps = 0  # sum over acoustic steps of the particle count
        self.last: dict[str, float] = {}
        self.diag = Diagnostics(diag_interval)
        self._next_diag = 0.0
        self.wall = 0.0
        self.u_blowup = 50.0  # speed bound [U]; far above any physical speed in these runs

    @property
    def n(self) -> int:
        return self.state.n

    def record(self) -> dict[str, float]:
        row = dict(t=self.t, step=self.step, n=self.n, **self.solver.totals_dict())
        row.update({k: self.last[k] for k in ("Dt", "dt", "u_max") if k in self.last})
        self.diag.rows.append(row)
        return row

    def advance(self, t_end: float, callback: Callable[[Simulation], None] | None = None,
                max_steps: int | None = None) -> None:
        """Run outer steps until ``t_end`` (or ``max_steps`` outer steps)."""
        start = time.perf_counter()
        steps = 0
        while self.t < t_end - 1e-12 and (max_steps is None or steps < max_steps):
            if self.t >= self._next_diag - 1e-12:
                self.record()
                self._next_diag += self.diag.interval
            info = self.solver.outer_step(min(t_end, self._next_diag) - self.t)
            self.t += info["Dt"]
            self.step += 1
            steps += 1
            self.acoustic_steps += info["n_acoustic"]
            self.particle_steps += info["n_acoustic"] * self.n
            self.last = info
            if not math.isfinite(info["u_max"]) or info["u_max"] > self.u_blowup:
                raise BlowUp(f"blow-up at t = {self.t:.4g} (step {self.step}): max speed "
                             f"{info['u_max']:.3g} U with {self.n} particles")
            if callback is not None:
                callback(self)
        if self.t >= t_end - 1e-12 and (not self.diag.rows or self.diag.rows[-1]["t"] < self.t):
            self.record()
        self.wall += time.perf_counter() - start

    def snapshot(self, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        return self.state.snapshot(keys)

    @property
    def particle_steps_per_s(self) -> float:
        return self.particle_steps / self.wall if self.wall > 0 else 0.0

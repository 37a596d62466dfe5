"""The run loop: outer steps to an end time, diagnostics on a schedule, callbacks, progress.

The physics lives in :mod:`taichi_drops.solver`; this module adds the clock and the schedule.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import initial
from .analysis.fragments import Fragment, FragmentLabeler
from .asr import Adapter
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

    u_blowup = 50.0  # speed bound [U]; far above any physical speed in these runs
    # |rho/rho0 - 1| bounds: the liquid stays within ~1e-2 (Mach 0.1); the gas, 800 times
    # lighter at the same sound speed, is squeezed far more in the film between the drops
    rho_dev_bound: ClassVar[dict[str, float]] = dict(liquid=0.3, gas=10.0)

    def __init__(self, cfg: Config, diag_interval: float = 0.05,
                 capacity_factor: float | None = None, relax_iterations: int = 60,
                 restore: tuple[dict[str, np.ndarray], dict] | None = None):
        """A new run of ``cfg``, or with ``restore = (pool, meta)`` (see :meth:`checkpoint`)
        the continuation of one, bit for bit."""
        self.cfg = cfg
        arrays = initial.particles(cfg) if restore is None else restore[0]
        n = len(arrays["x"])
        if capacity_factor is None:  # room for the gas refining round moving drops
            capacity_factor = 1.5 if cfg.asr else 1.25
        cap = max(n + 16, math.ceil(n * capacity_factor))
        if restore is not None:
            cap = max(cap, int(restore[1]["capacity"]))
        self.state = ParticleState(cap)
        self.state.load(arrays)
        self.solver = Solver(cfg, self.state)
        self.adapter: Adapter | None = None
        self.asr_totals = dict(calls=0, split=0, merge=0, grown=0, wall_s=0.0)
        self.asr_audit: list[list[float]] | None = None  # set to [] to audit every ASR call
        if cfg.asr:
            self.adapter = Adapter(cfg, self.state, self.solver.grid)
            if restore is None:
                self.adapter.relax(relax_iterations)
        self.t = 0.0
        self.step = 0  # outer steps
        self.acoustic_steps = 0
        self.particle_steps = 0  # sum over acoustic steps of the particle count
        self.last: dict[str, float] = {}
        self.diag = Diagnostics(diag_interval)
        self._next_diag = 0.0
        self.wall = 0.0
        if restore is not None:
            meta = restore[1]
            self.state.next_pid[None] = int(meta["next_pid"])
            for k in ("t", "step", "acoustic_steps", "particle_steps", "wall"):
                setattr(self, k, type(getattr(self, k))(meta[k]))
            self._next_diag = float(meta["next_diag"])
            self.diag.rows = list(meta["diag_rows"])
            self.asr_totals = dict(meta["asr_totals"])
            self.last = dict(meta["last"])

    def checkpoint(self) -> tuple[dict[str, np.ndarray], dict]:
        """The whole pool (every record field of the live particles) and the clocks."""
        meta = dict(t=self.t, step=self.step, acoustic_steps=self.acoustic_steps,
                    particle_steps=self.particle_steps, wall=self.wall,
                    next_diag=self._next_diag, diag_rows=self.diag.rows,
                    asr_totals=self.asr_totals, last=self.last, capacity=self.state.capacity,
                    next_pid=int(self.state.next_pid[None]))
        return self.snapshot(), meta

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
        try:
            self._advance(t_end, callback, max_steps)
        finally:
            self.wall += time.perf_counter() - start

    def _advance(self, t_end: float, callback, max_steps: int | None) -> None:
        steps = 0
        while self.t < t_end - 1e-12 and (max_steps is None or steps < max_steps):
            if self.t >= self._next_diag - 1e-12:
                self.record()
                self._next_diag += self.diag.interval
            if self.adapter is not None and self.step % self.cfg.asr_interval == 0:
                self.adapt()
            info = self.solver.outer_step(min(t_end, self._next_diag) - self.t)
            self.t += info["Dt"]
            self.step += 1
            steps += 1
            self.acoustic_steps += info["n_acoustic"]
            self.particle_steps += info["n_acoustic"] * self.n
            self.last = info
            self._check(info)
            if callback is not None:
                callback(self)
        if self.t >= t_end - 1e-12 and (not self.diag.rows or self.diag.rows[-1]["t"] < self.t):
            self.record()

    def _check(self, info: dict[str, float]) -> None:
        """Stop at once on an unphysical state: the message names time, step, quantity and
        particle count."""
        where = f"at t = {self.t:.4g} (step {self.step}) with {self.n} particles"
        if info.get("nonfinite"):
            raise BlowUp(f"blow-up {where}: {info['nonfinite']} particle(s) with a non-finite "
                         "position, velocity, density or pressure (NaN or inf)")
        bad = [k for k in ("u_max", "a_max", "f_max", "rho_dev_liquid", "rho_dev_gas") if not
               math.isfinite(info[k])]
        if bad:
            raise BlowUp(f"blow-up {where}: {bad[0]} is {info[bad[0]]}")
        if info["u_max"] > self.u_blowup:
            raise BlowUp(f"blow-up {where}: max speed {info['u_max']:.3g} U exceeds "
                         f"{self.u_blowup:g} U")
        for ph, bound in self.rho_dev_bound.items():
            if info[f"rho_dev_{ph}"] > bound:
                raise BlowUp(f"blow-up {where}: {ph} density departs from its reference by "
                             f"{info[f'rho_dev_{ph}']:.3g} (bound {bound:g})")
        if self.state.overflow[None]:
            raise BlowUp(f"particle pool overflow {where}: capacity {self.state.capacity}")

    def adapt(self) -> dict[str, int]:
        """One adaptation call; grows the pool (host re-allocation) when the splits need room."""
        before = self._audit_row() if self.asr_audit is not None else None
        t0 = time.perf_counter()
        res = self.adapter.adapt()
        if res is None:
            self.grow(math.ceil(1.25 * self.adapter.need) + 64)
            res = self.adapter.adapt()
        a = self.asr_totals
        a["calls"] += 1
        a["split"] += res["split"]
        a["merge"] += res["merge"]
        a["wall_s"] += time.perf_counter() - t0
        if before is not None:
            self.asr_audit.append(before + self._audit_row()[:4])
        return res

    def _audit_row(self) -> list[float]:
        """mass_liquid, mass_gas, P_x, P_y, sum m|u|, n (numpy sums of a snapshot, f64)."""
        s = self.snapshot(("m", "u", "phase"))
        m, u = s["m"].astype(np.float64), s["u"].astype(np.float64)
        liq = s["phase"] == 1
        p = m[:, None] * u
        return [float(m[liq].sum()), float(m[~liq].sum()), float(p[:, 0].sum()),
                float(p[:, 1].sum()), float(np.abs(p).sum()), float(len(m))]

    def labeler(self) -> FragmentLabeler:
        """The liquid-fragment labeler of the current pool (rebuilt after the pool grows)."""
        lab = getattr(self, "_labeler", None)
        if lab is None or lab.state is not self.state:
            lab = self._labeler = FragmentLabeler(self.state, self.solver.grid)
        return lab

    def fragments(self) -> list[Fragment]:
        """Liquid fragments of the current state, largest first (re-sorts the records)."""
        self.solver.grid.rebuild()
        return self.labeler().fragments()

    def grow(self, capacity: int) -> None:
        """Re-allocate the pool with room for ``capacity`` records, keeping every particle;
        the solver and adapter are rebuilt for the new fields."""
        self.state = self.state.grown(capacity)
        self.solver = Solver(self.cfg, self.state)
        if self.adapter is not None:
            self.adapter = Adapter(self.cfg, self.state, self.solver.grid)
        self.asr_totals["grown"] += 1

    def snapshot(self, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        return self.state.snapshot(keys)

    @property
    def particle_steps_per_s(self) -> float:
        return self.particle_steps / self.wall if self.wall > 0 else 0.0

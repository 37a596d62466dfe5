"""Conserved and monitored totals of a particle pool, reduced on the device, and the one
diagnostics series of a run (a callback of :meth:`Simulation.run`)."""

from __future__ import annotations

import numpy as np
import taichi as ti

from .state import LIQUID, SUM, ParticleState

KEYS = ("px", "py", "ke", "mass_liquid", "mass_gas", "area_liquid", "ke_liquid",
        "interface_length")


def cumulative_work(t, power) -> np.ndarray:
    """A force's work since the first sample at every sample: the time integral of its
    sampled power (trapezoid rule)."""
    t, p = np.asarray(t, dtype=float), np.asarray(power, dtype=float)
    return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))])


def work(t, power) -> float:
    """A force's work over all the samples (:func:`cumulative_work` at the last)."""
    return float(cumulative_work(t, power)[-1]) if len(t) else 0.0


@ti.data_oriented
class Totals:
    """Momentum, kinetic energy (all, liquid), mass per phase, liquid area and interface length
    (sum of |grad c| V over the CSF colour gradient of the last outer step)."""

    def __init__(self, state: ParticleState):
        self.state = state
        self.sums = ti.Vector.field(len(KEYS), SUM, ())  # 0-d: reduced in each thread

    @ti.kernel
    def _reduce(self):
        P = ti.static(self.state.P)
        self.sums[None] = ti.Vector.zero(SUM, ti.static(len(KEYS)))
        for i in range(self.state.n_active[None]):
            m = P[i].m
            ke = 0.5 * m * P[i].u.norm_sqr()
            v = ti.Vector([m * P[i].u[0], m * P[i].u[1], ke, 0.0, m, 0.0, 0.0,
                           P[i].gmag * m / P[i].rho])
            if P[i].phase == LIQUID:
                v[3], v[4], v[5], v[6] = m, 0.0, m / P[i].rho, ke
            self.sums[None] += ti.cast(v, SUM)

    def __call__(self) -> dict[str, float]:
        self._reduce()
        return {k: float(v) for k, v in zip(KEYS, self.sums[None], strict=True)}


class Diagnostics:
    """One row per call: time, step, particle count, the totals and the last step's Dt, dt and
    max |u|. Use as ``Callback(Diagnostics(), every=...)``."""

    name = "diagnostics"

    def __init__(self) -> None:
        self.rows: list[dict[str, float]] = []

    def __call__(self, sim) -> None:
        row = dict(t=sim.t, step=sim.step, n=sim.n, **sim.totals())
        row.update({k: sim.last[k] for k in ("Dt", "dt", "u_max") if k in sim.last})
        self.rows.append(row)

    def column(self, key: str) -> np.ndarray:
        return np.array([r[key] for r in self.rows])

    def state_dict(self) -> dict:
        return dict(rows=self.rows)

    def load_state_dict(self, d: dict) -> None:
        self.rows = list(d["rows"])

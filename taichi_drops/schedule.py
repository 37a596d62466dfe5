"""Callbacks on a schedule, for :meth:`taichi_drops.simulation.Simulation.run`.

A :class:`Callback` calls ``func(sim)`` at the loop's top (between two outer steps):

- ``every=dt``: on the time grid 0, dt, 2 dt, ... (grid points are k * dt, never accumulated);
  with ``cut=True`` the outer steps are shortened to land on each grid point, otherwise it fires
  at the first step boundary at or past it;
- ``every_steps=n``: whenever the outer step count is a multiple of n (once per count);
- neither: at every step boundary;
- ``at_end=True``: also once at the run's end time when that is off its grid.

A callback asks the loop to stop with ``sim.stop(reason)``. Its schedule position, and the state
of ``func`` if ``func`` has ``state_dict()`` / ``load_state_dict()``, go into checkpoints, so a
resumed run fires it exactly where the uninterrupted one would have.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

EPS = 1e-12  # time tolerance of a grid point [D/U]


class Callback:
    def __init__(self, func: Callable[[Any], object], every: float | None = None,
                 every_steps: int | None = None, cut: bool = True, at_end: bool = False,
                 name: str | None = None):
        if every is not None and every_steps is not None:
            raise ValueError("a callback has one schedule: every or every_steps")
        self.func, self.every, self.every_steps = func, every, every_steps
        self.cut = cut and every is not None
        self.at_end = at_end
        self.name = name or getattr(func, "name", None) or getattr(func, "__name__", "callback")
        self.last_t = -math.inf  # time of the last call
        self.last_step = -1  # outer step count at the last call

    def next_time(self) -> float:
        """The next grid point after the last call (inf without a time schedule)."""
        if self.every is None:
            return math.inf
        if self.last_t == -math.inf:
            return 0.0
        return self.every * (math.floor(self.last_t / self.every + 1e-9) + 1)

    def due(self, t: float, step: int) -> bool:
        if self.every is not None:
            return t >= self.next_time() - EPS
        if self.every_steps is not None:
            return step % self.every_steps == 0 and step != self.last_step
        return step != self.last_step

    def __call__(self, sim) -> None:
        self.last_t, self.last_step = sim.t, sim.step
        self.func(sim)

    def state_dict(self) -> dict:
        out: dict[str, Any] = dict(last_t=self.last_t, last_step=self.last_step)
        if hasattr(self.func, "state_dict"):
            out["func"] = self.func.state_dict()
        return out

    def load_state_dict(self, d: dict) -> None:
        self.last_t, self.last_step = float(d["last_t"]), int(d["last_step"])
        if "func" in d and hasattr(self.func, "load_state_dict"):
            self.func.load_state_dict(d["func"])


def horizon(callbacks: list[Callback], t_end: float) -> float:
    """The time the next outer step must not pass: t_end or a cutting callback's grid point."""
    return min([t_end] + [c.next_time() for c in callbacks if c.cut])

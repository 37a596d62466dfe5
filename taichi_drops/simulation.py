"""The run loop: the clock, outer steps to an end time, adaptation and callbacks on schedules.

:meth:`Simulation.run` is the only loop of the package. It owns the clock: each outer step it
lets the solver measure the state (:meth:`Solver.prepare`), takes the stable step it allows
(:meth:`Solver.stable_dt`), cut to land on the next grid point of a scheduled callback or the
end time, runs the solver's acoustic sub-steps, and adapts the resolution on its own step
schedule. Everything else a run does (diagnostics, outcome analysis, snapshots, checkpoints,
progress, signals, a live window) is a :class:`~taichi_drops.schedule.Callback`. The physics
lives in :mod:`taichi_drops.solver`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from . import initial, timestep
from .analysis.fragments import Fragment, FragmentLabeler
from .asr import Adapter
from .config import Config
from .diagnostics import Totals
from .schedule import EPS, Callback, horizon
from .solver import Solver
from .state import ParticleState

CLOCK = ("t", "step", "acoustic_steps", "particle_steps", "wall", "wall_steps")


class BlowUp(RuntimeError):
    """The state became unphysical (NaN, runaway speed)."""


class Simulation:
    """One run of a configuration: particles, solver and clock."""

    u_blowup = 50.0  # speed bound [U]; far above any physical speed in these runs
    # |rho/rho0 - 1| bounds: the liquid stays within ~1e-2 (Mach 0.1); the gas, 800 times
    # lighter at the same sound speed, is squeezed far more in the film between the drops
    rho_dev_bound: ClassVar[dict[str, float]] = dict(liquid=0.3, gas=10.0)

    def __init__(self, cfg: Config, capacity_factor: float | None = None,
                 relax_iterations: int = 60,
                 restore: tuple[dict[str, np.ndarray], dict] | None = None):
        """A new run of ``cfg``, or with ``restore = (pool, meta)`` (see :meth:`checkpoint`)
        the continuation of one, bit for bit."""
        t_setup = time.perf_counter()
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
        self._build()
        self.asr_audit: list[list[float]] | None = None  # set to [] to audit every ASR call
        if self.cfg.asr and restore is None:
            self.adapter.relax(relax_iterations)
        self._zero_clock()
        if restore is not None:
            meta = restore[1]
            self.state.next_pid[None] = int(meta["next_pid"])
            for k in CLOCK:
                setattr(self, k, type(getattr(self, k))(meta["clock"][k]))
            self._last_asr_step = int(meta["clock"]["last_asr_step"])
            self.asr_totals = dict(meta["asr_totals"])
            self.last = dict(meta["last"])
            self._pending = dict(meta["callbacks"])
            self.wall_callbacks = dict(meta.get("wall_callbacks", {}))
            self.solver.set_works(meta.get("work", {}))  # (older checkpoints lack it: 0)
        # where the time goes (summary.json "timings"): building the run, the first outer step
        # of this process (it compiles the step's kernels) and each callback's share of wall
        self.wall_setup = time.perf_counter() - t_setup

    # keys a run of new inputs may change and still reuse the compiled kernels (the solver takes
    # them as runtime values: Solver.set_inputs); the live window's sliders set the first three
    INPUTS = ("we", "x", "delta", "re", "oh", "description", "t_end")

    def reset(self, cfg: Config, relax_iterations: int = 60) -> bool:
        """Start a new run of ``cfg`` in this pool with the same kernels, if ``cfg`` differs
        from the current config only in :attr:`INPUTS` and its particles fit; False (nothing
        changed) otherwise. A restart of the live window takes seconds instead of a compile."""
        same = dataclasses.replace(cfg, **{k: getattr(self.cfg, k) for k in self.INPUTS})
        if same != self.cfg or (cfg.sigma > 0.0) != (self.cfg.sigma > 0.0):
            return False
        arrays = initial.particles(cfg)
        if len(arrays["x"]) > self.state.capacity:
            return False
        self.cfg = cfg
        self.state.load(arrays)
        self.solver.set_inputs(cfg)
        self.solver.set_works({})
        if self.adapter is not None:
            self.adapter.cfg = cfg
            if cfg.asr:
                self.adapter.relax(relax_iterations)
        self._zero_clock()
        return True

    def _zero_clock(self) -> None:
        self.asr_totals = dict(calls=0, split=0, merge=0, grown=0, wall_s=0.0)
        self.t = 0.0
        self.step = 0  # outer steps
        self.acoustic_steps = 0
        self.particle_steps = 0  # sum over acoustic steps of the particle count
        self.wall = 0.0  # wall time inside run() [s]
        self.wall_steps = 0.0  # of which in outer steps and adaptation
        self.last: dict[str, float] = {}  # the last outer step's facts (dt, limits, stats)
        self.stop_reason = ""
        self._running_since: float | None = None
        self._last_asr_step = -1
        self._pending: dict = {}  # callback states of a checkpoint, for the next run()
        self.wall_callbacks: dict[str, float] = {}  # wall time in each callback [s]
        self.wall_first_step: float | None = None

    def _build(self) -> None:
        """Solver, totals and adapter for the current pool."""
        self.solver = Solver(self.cfg, self.state)
        self.totals = Totals(self.state)
        adaptive = self.cfg.asr or self.cfg.thin_levels > 0
        self.adapter = Adapter(self.cfg, self.state, self.solver.grid) if adaptive else None

    def checkpoint(self, callbacks: Sequence[Callback] = ()) -> tuple[dict[str, np.ndarray],
                                                                     dict]:
        """The whole pool (every record field of the live particles), the clock and the state of
        each callback: what :meth:`__init__` needs to continue the run bit for bit."""
        clock = {k: getattr(self, k) for k in CLOCK}
        if self._running_since is not None:  # taken inside run(): count its time so far
            clock["wall"] += time.perf_counter() - self._running_since
        clock["last_asr_step"] = self._last_asr_step
        states = dict(self._pending)
        states.update({c.name: c.state_dict() for c in callbacks})
        meta = dict(clock=clock, asr_totals=self.asr_totals, last=self.last,
                    wall_callbacks=self.wall_callbacks, work=self.solver.works(),
                    capacity=self.state.capacity, next_pid=int(self.state.next_pid[None]),
                    callbacks=states)
        return self.snapshot(), meta

    @property
    def n(self) -> int:
        return self.state.n

    def adopt(self, callbacks: Sequence[Callback]) -> None:
        """Give callbacks restored from a checkpoint (matched by name) their saved state."""
        for c in callbacks:
            if c.name in self._pending:
                c.load_state_dict(self._pending.pop(c.name))

    def stop(self, reason: str) -> None:
        """Ask :meth:`run` to stop at the next step boundary (from a callback)."""
        self.stop_reason = reason

    def run(self, t_end: float, callbacks: Sequence[Callback] = (),
            max_steps: int | None = None) -> str:
        """Outer steps until ``t_end``, ``max_steps`` outer steps, or a callback's
        :meth:`stop`; returns why it stopped. At each step boundary the due callbacks run in
        list order; a callback restored from a checkpoint (matched by name) picks up its
        schedule. Raises :class:`BlowUp` on an unphysical state."""
        self.adopt(callbacks)
        self.stop_reason = ""
        start = self.step
        self._running_since = time.perf_counter()
        try:
            while True:
                for c in callbacks:
                    if c.due(self.t, self.step):
                        self._call(c)
                if self.stop_reason:
                    break
                if self.t >= t_end - EPS:
                    for c in callbacks:
                        if c.at_end and c.last_t < self.t:
                            self._call(c)
                    self.stop_reason = self.stop_reason or "t_end reached"
                    break
                if max_steps is not None and self.step - start >= max_steps:
                    self.stop_reason = f"max_steps ({max_steps}) reached"
                    break
                self._outer_step(horizon(list(callbacks), t_end) - self.t)
        finally:
            self.wall += time.perf_counter() - self._running_since
            self._running_since = None
        return self.stop_reason

    def _call(self, c: Callback) -> None:
        t0 = time.perf_counter()
        try:
            c(self)
        finally:
            self.wall_callbacks[c.name] = self.wall_callbacks.get(c.name, 0.0) + \
                time.perf_counter() - t0

    def _outer_step(self, Dt_max: float) -> None:
        """Adapt on schedule, then one outer step of at most ``Dt_max``."""
        t0 = time.perf_counter()
        if self.adapter is not None and self.step % self.cfg.asr_interval == 0 \
                and self.step != self._last_asr_step:
            self._last_asr_step = self.step
            self.adapt()
        stats = self.solver.prepare()
        self._check(stats)
        Dt, dt, lim = self.solver.stable_dt(stats)
        Dt = min(Dt, Dt_max)
        n = max(1, math.ceil(Dt / dt - 1e-9))
        dt = Dt / n
        self.solver.advance(dt, n)
        self.t += Dt
        self.step += 1
        self.acoustic_steps += n
        self.particle_steps += n * self.n
        self.last = dict(Dt=Dt, dt=dt, n_acoustic=n, **timestep.binding(lim), **stats)
        took = time.perf_counter() - t0
        self.wall_steps += took
        if self.wall_first_step is None:
            self.wall_first_step = took

    def _check(self, info: dict[str, float]) -> None:
        """Stop before the step on an unphysical state: the message names time, step, quantity
        and particle count."""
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
            lab = self._labeler = FragmentLabeler(self.state, self.solver.grid,
                                                  m_base=self.cfg.dx ** 2)  # rho_L = 1
        return lab

    def fragments(self) -> list[Fragment]:
        """Liquid fragments of the current state, largest first (re-sorts the records)."""
        self.solver.grid.rebuild()
        return self.labeler().fragments()

    def grow(self, capacity: int) -> None:
        """Re-allocate the pool with room for ``capacity`` records, keeping every particle;
        the solver, totals and adapter are rebuilt for the new fields."""
        self.state = self.state.grown(capacity)
        works = self.solver.works()
        self._build()
        self.solver.set_works(works)
        self.asr_totals["grown"] += 1

    def snapshot(self, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        return self.state.snapshot(keys)

    @property
    def particle_steps_per_s(self) -> float:
        """Particle-steps per second of the outer steps (adaptation included, callbacks not)."""
        return self.particle_steps / self.wall_steps if self.wall_steps > 0 else 0.0

"""A collision run: the simulation plus outcome analysis, diagnostics and the stop criterion.

Every ``analysis_interval`` time units the liquid fragments are labelled and reduced on the
device (analysis/fragments.py), the outcome is classified (analysis/outcome.py) and one row of
diagnostics is recorded; the run stops at ``t_end`` or, with ``stop_when_settled``, as soon as
the outcome is settled. Host glue only: no files, windows or progress bars.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict

import numpy as np

from .analysis.outcome import Outcome, OutcomeTracker
from .config import Config
from .simulation import BlowUp, Simulation

TRACKED = ("touched", "topology", "since", "e_avail", "l_circle", "deformation", "_t", "box",
           "t_breakup")


class Interrupted(Exception):
    """Raised from a step callback to stop a run between two outer steps (signals)."""


class CollisionRun:
    def __init__(self, cfg: Config, name: str = "", restore: tuple[dict, dict] | None = None,
                 **sim_kw):
        """A new run, or with ``restore = (pool, meta)`` from :meth:`checkpoint` its
        continuation."""
        self.cfg, self.name = cfg, name
        self.sim = Simulation(cfg, diag_interval=cfg.analysis_interval, restore=restore,
                              **sim_kw)
        d_l, d_s = 1.0, cfg.delta
        self.m_small = math.pi * d_s**2 / 4.0  # rho_L = 1
        self.tracker = OutcomeTracker(self.m_small, cfg.sigma, 1.0, 0.0, None,
                                      settle_time=cfg.settle_time, relax=cfg.settle_relax)
        self.l_ratio = math.sqrt(d_l**2 + d_s**2) / (d_l + d_s)  # one circle / two circles
        self.rows: list[dict] = []
        self.outcome: Outcome | None = None
        self.stop_reason = ""
        self.error = ""
        self.wall = 0.0
        self._running_since: float | None = None
        self._t0 = self.sim.solver.totals_dict()
        if restore is not None:
            m = restore[1]["collision"]
            self.rows, self._t0, self.wall = m["rows"], m["t0"], m["wall"]
            tr = self.tracker
            for k in TRACKED:
                if k in m["tracker"]:  # checkpoints older than t_breakup lack it
                    setattr(tr, k, m["tracker"][k])
            tr.topology = tuple(tr.topology) if tr.topology is not None else None
            tr.last = Outcome(**m["outcome"]) if m["outcome"] else None
            self.outcome = tr.last

    def checkpoint(self) -> tuple[dict, dict]:
        """Everything :meth:`__init__` needs to continue this run bit for bit."""
        pool, meta = self.sim.checkpoint()
        tr = self.tracker
        wall = self.wall  # a checkpoint taken mid-run counts the wall time of this run so far
        if self._running_since is not None:
            wall += time.perf_counter() - self._running_since
        meta["collision"] = dict(
            name=self.name, rows=self.rows, t0=self._t0, wall=wall,
            tracker={k: getattr(tr, k) for k in TRACKED},
            outcome=asdict(tr.last) if tr.last is not None else None)
        return pool, meta

    def _calibrate(self, tot: dict[str, float]) -> None:
        """At the first analysis the drops are still circles: the measured interface length
        (sum |grad c| V) sets the one-circle length in the same measure, and the available
        energy is the liquid's kinetic energy plus the surface energy above one circle."""
        tr = self.tracker
        tr.box = self.sim.solver.grid.box.to_numpy()
        tr.l_circle = self.l_ratio * tot["interface_length"]
        tr.e_avail = self._t0["ke_liquid"] + self.cfg.sigma * (1.0 - self.l_ratio) * \
            tot["interface_length"]

    def analyse(self) -> dict:
        sim = self.sim
        frags = sim.fragments()
        if not self.rows:  # the interface measure |grad c| of the initial state
            sim.solver.density_reinit(False)
            sim.solver.update_outer_forces()
        tot = sim.solver.totals_dict()
        if not self.rows:
            self._calibrate(tot)
        out = self.tracker.update(sim.t, frags, tot["interface_length"])
        self.outcome = out
        gap_p, gap_n = sim.labeler().gap_pressure()
        n_liq = sum(f.n for f in frags)
        t0 = self._t0
        row = dict(
            t=sim.t, step=sim.step, dt=sim.last.get("dt", math.nan),
            ke_liquid=tot["ke_liquid"], ke=tot["ke"],
            surface_energy=self.cfg.sigma * tot["interface_length"],
            deformation=self.tracker.deformation,
            mass_error_liquid=abs(tot["mass_liquid"] - t0["mass_liquid"]) / t0["mass_liquid"],
            mass_error_gas=abs(tot["mass_gas"] - t0["mass_gas"]) / t0["mass_gas"],
            momentum_x=tot["px"], momentum_y=tot["py"],
            momentum_drift=math.hypot(tot["px"] - t0["px"], tot["py"] - t0["py"]) /
            self.p_ref, n_fragments=out.n_fragments, n_satellites=out.n_satellites,
            debris_mass=out.debris_mass, outcome=out.outcome, gap_pressure_max=gap_p,
            gap_particles=gap_n, touched=self.tracker.touched, n_liquid=n_liq, n_gas=sim.n - n_liq)
        self.rows.append(row)
        return row

    def _gap_before_contact(self) -> float | None:
        """Largest gas pressure in the film between the drops while they were still apart."""
        film = [r["gap_pressure_max"] for r in self.rows
                if r["gap_particles"] and r["n_fragments"] >= 2 and not r["touched"]]
        return float(np.max(film)) if film else None

    @property
    def p_ref(self) -> float:
        """Momentum of the small drop in the centre-of-mass frame: m_s u_s."""
        ml = math.pi / 4.0
        return self.m_small * ml / (ml + self.m_small)

    def run(self, callback: Callable[[Simulation], None] | None = None,
            max_steps: int | None = None,
            on_analysis: Callable[[CollisionRun], None] | None = None) -> Outcome:
        """Advance to t_end or until settled. Analyses fall on a fixed grid of multiples of
        analysis_interval (the outer steps are cut to meet them), so a resumed run takes the
        same steps as an uninterrupted one. ``callback`` runs after every outer step and may
        raise :class:`Interrupted`; ``on_analysis`` after every analysis."""
        cfg, sim = self.cfg, self.sim
        start = sim.step
        t0 = self._running_since = time.perf_counter()
        iv = cfg.analysis_interval
        try:
            if not self.rows:
                self.analyse()
                if on_analysis is not None:
                    on_analysis(self)
            while sim.t < cfg.t_end - 1e-12:
                left = None if max_steps is None else max_steps - (sim.step - start)
                if left is not None and left <= 0:
                    self.stop_reason = f"max_steps ({max_steps}) reached"
                    break
                t_next = min(cfg.t_end, iv * (math.floor(sim.t / iv + 1e-9) + 1))
                try:
                    sim.advance(t_next, callback=callback, max_steps=left)
                except BlowUp as e:
                    self.error = str(e)
                    self.stop_reason = "blow-up"
                    break
                if sim.t < t_next - 1e-12:
                    continue  # max_steps ran out inside the interval
                self.analyse()
                if on_analysis is not None:
                    on_analysis(self)
                settled = self.tracker.settled
                if cfg.stop_when_settled and settled:
                    self.stop_reason = f"settled: {settled}"
                    break
            else:
                self.stop_reason = "t_end reached"
                if self.tracker.settled:
                    self.stop_reason += f" (settled: {self.tracker.settled})"
        finally:
            self.wall += time.perf_counter() - t0
            self._running_since = None
        return self.outcome

    def summary(self) -> dict:
        cfg, sim, out = self.cfg, self.sim, self.outcome
        rows = self.rows
        settled = bool(self.tracker.settled)
        # a single drop still oscillating at t_end counts as coalescence; anything stopped
        # early (max_steps, a signal, a blow-up) before it settled is unsettled
        at_end = self.stop_reason.startswith("t_end")
        name = out.outcome if settled or (at_end and out.outcome == "coalescence") \
            else "unsettled"
        if self.error:
            name = "unsettled"
        return dict(
            preset=self.name, description=cfg.description,
            inputs=dict(we=cfg.we, x=cfg.x, delta=cfg.delta, re=cfg.reynolds,
                        oh=cfg.oh if cfg.re == 0 else None, resolution=cfg.resolution,
                        box=list(cfg.box), asr=cfg.asr, quality=cfg.quality,
                        t_end=cfg.t_end),
            outcome=name, outcome_at_stop=out.outcome, settled=settled,
            reason=out.reason, n_fragments=out.n_fragments, n_satellites=out.n_satellites,
            debris_mass_fraction=out.debris_mass / (math.pi / 4.0 + self.m_small),
            mass_exchange=out.mass_exchange, fragments=out.table,
            touched=self.tracker.touched, t_breakup=self.tracker.t_breakup,
            mass_error=max(max(r["mass_error_liquid"], r["mass_error_gas"]) for r in rows),
            momentum_drift=max(r["momentum_drift"] for r in rows),
            gap_pressure_max=self._gap_before_contact(),
            outer_steps=sim.step, acoustic_steps=sim.acoustic_steps, t=sim.t,
            particles=sim.n, wall_s=self.wall, wall_s_solver=sim.wall,
            particle_steps_per_s=sim.particle_steps_per_s,
            stop_reason=self.stop_reason, error=self.error)

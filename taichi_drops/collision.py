"""A collision run: the simulation with its outcome analysis, which may stop it when settled.

:class:`OutcomeAnalysis` is a callback of :meth:`Simulation.run`, every ``analysis_interval``
time units and at the end: the liquid fragments are labelled and reduced on the device
(analysis/fragments.py), the outcome is classified (analysis/outcome.py) and one row of the
run's diagnostics is recorded; with ``stop_when_settled`` it stops the run as soon as the
outcome is settled. :class:`CollisionRun` puts the two together. Host glue only: no files,
windows or progress bars (those are the caller's callbacks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .analysis.outcome import Outcome, OutcomeTracker
from .config import Config
from .diagnostics import work
from .schedule import Callback
from .simulation import BlowUp, Simulation


class Interrupted(Exception):
    """Raised from a callback to stop a run between two outer steps (signals)."""


class OutcomeAnalysis:
    """Fragments, outcome and one diagnostics row per call; ``sim.stop`` once settled."""

    name = "outcome"

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.m_small = math.pi * cfg.delta**2 / 4.0  # rho_L = 1
        # one circle of the merged area over the two circles' perimeters
        self.l_ratio = math.sqrt(1.0 + cfg.delta**2) / (1.0 + cfg.delta)
        self.rows: list[dict] = []
        self.t0: dict[str, float] = {}  # totals at the start
        self.tracker: OutcomeTracker | None = None
        self.outcome: Outcome | None = None

    def _start(self, sim: Simulation, length: float) -> None:
        """At the first analysis the drops are still circles: the measured interface length
        (sum |grad c| V) sets the one-circle length in the same measure, and the available
        energy is the liquid's kinetic energy plus the surface energy above one circle."""
        sigma = self.cfg.sigma
        self.tracker = OutcomeTracker(
            self.m_small, sigma,
            e_avail=self.t0["ke_liquid"] + sigma * (1.0 - self.l_ratio) * length,
            l_circle=self.l_ratio * length, box=tuple(sim.solver.grid.box.to_numpy()),
            settle_time=self.cfg.settle_time, relax=self.cfg.settle_relax)

    def __call__(self, sim: Simulation) -> None:
        first = self.tracker is None
        if first:
            self.t0 = sim.totals()
        frags = sim.fragments()
        if first:  # the interface measure |grad c| of the initial state
            sim.solver.density_reinit(False)
            sim.solver.update_outer_forces()
        tot = sim.totals()
        if first:
            self._start(sim, tot["interface_length"])
        tr = self.tracker
        out = self.outcome = tr.update(sim.t, frags, tot["interface_length"])
        gap_p, gap_n = sim.labeler().gap_pressure()
        n_liq = sum(f.n for f in frags)
        t0 = self.t0
        self.rows.append(dict(
            t=sim.t, step=sim.step, dt=sim.last.get("dt", math.nan),
            ke_liquid=tot["ke_liquid"], ke=tot["ke"],
            surface_energy=self.cfg.sigma * tot["interface_length"],
            **{f"power_{k}": v for k, v in sim.solver.powers().items()},
            **{f"work_{k}": v for k, v in sim.solver.works().items()},
            deformation=tr.deformation,
            mass_error_liquid=abs(tot["mass_liquid"] - t0["mass_liquid"]) / t0["mass_liquid"],
            mass_error_gas=abs(tot["mass_gas"] - t0["mass_gas"]) / t0["mass_gas"],
            momentum_x=tot["px"], momentum_y=tot["py"],
            momentum_drift=math.hypot(tot["px"] - t0["px"], tot["py"] - t0["py"]) /
            self.p_ref, n_fragments=out.n_fragments, n_satellites=out.n_satellites,
            debris_mass=out.debris_mass, outcome=out.outcome, gap_pressure_max=gap_p,
            gap_particles=gap_n, touched=tr.touched, n_liquid=n_liq, n_gas=sim.n - n_liq))
        if self.cfg.stop_when_settled and tr.settled:
            sim.stop(f"settled: {tr.settled}")

    @property
    def p_ref(self) -> float:
        """Momentum of the small drop in the centre-of-mass frame: m_s u_s."""
        ml = math.pi / 4.0
        return self.m_small * ml / (ml + self.m_small)

    def state_dict(self) -> dict:
        return dict(rows=self.rows, t0=self.t0,
                    tracker=self.tracker.state_dict() if self.tracker else None)

    def load_state_dict(self, d: dict) -> None:
        self.rows, self.t0 = list(d["rows"]), dict(d["t0"])
        self.tracker = OutcomeTracker.from_state(d["tracker"]) if d["tracker"] else None
        self.outcome = self.tracker.last if self.tracker else None


class CollisionRun:
    """A collision of ``cfg`` (named ``name``, a preset or "custom"): the simulation and its
    outcome analysis; :meth:`run` takes the caller's callbacks (signals, progress, files)."""

    def __init__(self, cfg: Config, name: str = "", restore: tuple[dict, dict] | None = None,
                 reuse: Simulation | None = None, **sim_kw):
        """A new run, or with ``restore = (pool, meta)`` from :meth:`Simulation.checkpoint`
        its continuation. ``reuse``: a finished simulation whose pool and compiled kernels the
        new run takes over where they fit (:meth:`Simulation.reset`), else a new one."""
        self.cfg, self.name = cfg, name
        if reuse is not None and restore is None and reuse.reset(cfg):
            self.sim = reuse
        else:
            self.sim = Simulation(cfg, restore=restore, **sim_kw)
        self.analysis = OutcomeAnalysis(cfg)
        self.analysis_cb = Callback(self.analysis, every=cfg.analysis_interval, at_end=True)
        self.sim.adopt([self.analysis_cb])
        self.error = ""

    @property
    def rows(self) -> list[dict]:
        return self.analysis.rows

    @property
    def outcome(self) -> Outcome | None:
        return self.analysis.outcome

    @property
    def tracker(self) -> OutcomeTracker | None:
        return self.analysis.tracker

    @property
    def stop_reason(self) -> str:
        return self.sim.stop_reason

    @stop_reason.setter
    def stop_reason(self, reason: str) -> None:
        self.sim.stop_reason = reason

    def callbacks(self, before: Sequence[Callback] = (),
                  after: Sequence[Callback] = ()) -> list[Callback]:
        """The run's callback list: ``before`` (signals, progress), the analysis, ``after``
        (writers, which see the analysis of the same instant)."""
        return [*before, self.analysis_cb, *after]

    def run(self, before: Sequence[Callback] = (), after: Sequence[Callback] = (),
            max_steps: int | None = None) -> Outcome | None:
        """Advance to t_end or until settled; a blow-up ends the run with :attr:`error` set.
        Analyses fall on a fixed grid of multiples of analysis_interval (the outer steps are
        cut to meet them), so a resumed run takes the same steps as an uninterrupted one."""
        try:
            reason = self.sim.run(self.cfg.t_end, self.callbacks(before, after), max_steps)
            tr = self.tracker
            if reason.startswith("t_end") and tr is not None and tr.settled:
                self.sim.stop_reason += f" (settled: {tr.settled})"
        except BlowUp as e:
            self.error = str(e)
            self.sim.stop_reason = "blow-up"
        return self.outcome

    def _gap_before_contact(self) -> float | None:
        """Largest gas pressure in the film between the drops while they were still apart."""
        film = [r["gap_pressure_max"] for r in self.rows
                if r["gap_particles"] and r["n_fragments"] >= 2 and not r["touched"]]
        return float(np.max(film)) if film else None

    def energy_budget(self) -> dict[str, float]:
        """Work of each force over the run and the kinetic and surface energies' changes, in
        rho_L U^2 D^2: the kinetic energy changes by the works' sum (to rounding, but for the
        adaptation's merges and splits); a conservative CSF's work is minus the surface
        energy's change. The works are the solver's, summed in every kick; rows of runs before
        2026-12-22 lack them, and the trapezoid of their sampled powers stands in."""
        rows = [r for r in self.rows if "power_csf" in r]  # (rows of older runs lack them)
        if not rows:
            return {}
        keys = ("csf", "viscous", "pressure")
        if all(f"work_{k}" in r for r in (rows[0], rows[-1]) for k in keys):
            out = {f"work_{k}": rows[-1][f"work_{k}"] - rows[0][f"work_{k}"] for k in keys}
        else:
            t = [r["t"] for r in rows]
            out = {f"work_{k}": work(t, [r[f"power_{k}"] for r in rows]) for k in keys}
        out["ke_change"] = rows[-1]["ke"] - rows[0]["ke"]
        out["surface_energy_change"] = rows[-1]["surface_energy"] - rows[0]["surface_energy"]
        return out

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
            debris_mass_fraction=out.debris_mass / (math.pi / 4.0 + self.analysis.m_small),
            mass_exchange=out.mass_exchange, fragments=out.table,
            touched=self.tracker.touched, t_breakup=self.tracker.t_breakup,
            mass_error=max(max(r["mass_error_liquid"], r["mass_error_gas"]) for r in rows),
            momentum_drift=max(r["momentum_drift"] for r in rows),
            gap_pressure_max=self._gap_before_contact(),
            energy_budget=self.energy_budget(),
            outer_steps=sim.step, acoustic_steps=sim.acoustic_steps, t=sim.t,
            particles=sim.n, wall_s=sim.wall, wall_s_solver=sim.wall_steps,
            timings=dict(setup_s=sim.wall_setup, steps_s=sim.wall_steps,
                         first_step_s=sim.wall_first_step,
                         callbacks_s=dict(sorted(sim.wall_callbacks.items()))),
            particle_steps_per_s=sim.particle_steps_per_s,
            stop_reason=self.stop_reason, error=self.error)

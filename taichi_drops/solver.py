"""The step pipeline: two-phase weakly compressible SPH, top to bottom in the order it runs.

Two-level time stepping after SPHinXsys (docs/method.md §3). One *outer* step of size Dt:
  1. sort into cells (neighbour rebuild), re-initialise density (volume weighted);
  2. surface tension (colour gradient, curvature, CSF force) and viscosity, held fixed;
  3. n acoustic steps dt = Dt/n, each:  rho += dt/2 Drho; p = EOS; x += dt/2 u;
     pressure + dissipation; u += dt a; x += dt/2 u; Drho; rho += dt/2 Drho;
  4. position shift (accumulated in the last acoustic step's density-rate pass).
The physics of each pass comes from the terms the config selects (:mod:`taichi_drops.terms`:
pressure, dissipation, density, shift, surface tension, viscosity), fused into the pass's one
neighbour loop at compile time. Physics only: no files, windows or clocks.
"""


import taichi as ti

from . import terms, timestep
from .config import Config
from .initial import lattice_box
from .sph import eos
from .sph.kernel import SUPPORT, dw, dw_bar, lattice_sum_table, w, w_bar
from .sph.neighbors import CellGrid
from .state import LIQUID, SUM, ParticleState


@ti.data_oriented
class Solver:
    """Owns the kernels for one particle pool; build a new one after the pool is re-allocated."""

    def __init__(self, cfg: Config, state: ParticleState):
        self.cfg = cfg
        self.state = state
        # reach of the surface passes (normals at st_support, curvature and its smoothing at
        # curvature_support), in units of h
        self.hs = float(max(cfg.st_support, cfg.curvature_support))
        # without adaptive resolution (of the gas or of thin liquid) every particle has
        # h = cfg.h: the grid's scan and the kernel averages (eqs. 13-14) are specialised for it
        # at compile time; with it the cells stay sized for cfg.h (thin-liquid particles are
        # few, and the reach of a finer one is covered by the same cells)
        self.uniform_h = not (cfg.asr or cfg.thin_levels > 0)
        self.h = float(cfg.h)
        self.grid = CellGrid(state, lattice_box(cfg), cfg.h, cfg.skin,
                             variable_h=not self.uniform_h, blocks=cfg.asr)
        self.c = cfg.c_sound
        # the physical inputs that follow We, x and Delta are runtime values (sigma, mu_L,
        # mu_G), so a run of new inputs on the same particle layout reuses the compiled kernels
        self.inputs = ti.field(float, 3)
        self.set_inputs(cfg)
        s0 = lattice_sum_table()
        self.s0 = ti.field(float, len(s0))
        self.s0.from_numpy(s0.astype(self.s0.to_numpy().dtype))
        # the selected physics terms, and each pass's share of them with its accumulator slots
        # (the rate pass's slot 0 is the density rate, which every term of it may add to)
        self.terms = [cls(self, cfg) for cls in terms.select(cfg)]
        self.width = {}
        # (the pressure pass's terms all add to one shared force sum: no slots of their own)
        for name, first in (("outer", 0), ("rate", 1)):
            k = first
            for t in self.terms:
                if name in t.passes:
                    t.k = k
                    k += t.slots
            self.width[name] = max(k, 1)
        self.outer_terms = [t for t in self.terms if "outer" in t.passes]
        self.pressure_terms = [t for t in self.terms if "pressure" in t.passes]
        self.rate_terms = [t for t in self.terms if "rate" in t.passes]
        self.density = self.term("density")
        self.shift_c = cfg.shift
        self.stats = [ti.field(float, ()) for _ in range(10)]
        # the power sum_i m_i F_i . u_i of each force at the last outer step (the energy budget
        # of the diagnostics): the CSF and the viscous force at its start (the terms add to
        # these in their outer pass), the pressure pass (pressure and dissipation) at its end
        self.power_csf = ti.field(SUM, ())
        self.power_viscous = ti.field(SUM, ())
        self.power_pressure = ti.field(SUM, ())
        # the work of each force since the start, (csf, viscous, pressure) [rho_L U^2 D^2],
        # summed in every kick: sum_i m_i dt F_i . (u_i + u_i')/2 is the kick's kinetic energy
        # change to rounding, so the three miss the kinetic energy's change only where
        # something other than a force changes a velocity (a merge, a relaxation's damping)
        self.work = ti.Vector.field(3, SUM, ())
        self.csf = self.term("surface_tension")
        self.has_csf = self.csf is not None

    def term(self, option: str) -> terms.Term | None:
        """The selected term of config key ``option`` (None where that option selects none)."""
        return next((t for t in self.terms if t.option == option), None)

    def set_inputs(self, cfg: Config) -> None:
        """Take sigma and the viscosities of ``cfg`` (its other keys must be the compiled ones:
        :meth:`Simulation.reset` checks)."""
        self.cfg = cfg
        self.sigma = cfg.sigma
        mu_l = cfg.mu_liquid if cfg.viscosity != "none" else 0.0
        mu_g = cfg.mu_gas if cfg.viscosity != "none" else 0.0
        for k, v in enumerate((self.sigma, mu_l, mu_g)):
            self.inputs[k] = v

    # ------------------------------------------------------------------------------------
    # small helpers the terms use
    @ti.func
    def mu(self, i):
        out = self.inputs[2]
        if self.state.P[i].phase == LIQUID:
            out = self.inputs[1]
        return out

    @ti.func
    def W(self, r, i, j, scale: ti.template()):
        """Eq. (13) at smoothing lengths scale h_i, scale h_j. At uniform resolution every h is
        cfg.h and the average is W(r, scale h), with 1/h and 1/(3 pi h^2) compile-time
        constants (no division per pair)."""
        out = 0.0
        if ti.static(self.uniform_h):
            out = w(r, ti.static(scale * self.h))
        else:
            out = w_bar(r, scale * self.state.P[i].h, scale * self.state.P[j].h)
        return out

    @ti.func
    def dW(self, r, i, j, scale: ti.template()):
        """Eq. (14) at smoothing lengths scale h_i, scale h_j (specialised as :meth:`W`)."""
        out = 0.0
        if ti.static(self.uniform_h):
            out = dw(r, ti.static(scale * self.h))
        else:
            out = dw_bar(r, scale * self.state.P[i].h, scale * self.state.P[j].h)
        return out

    @ti.func
    def vol(self, i):
        return self.state.P[i].m / self.state.P[i].rho

    # ------------------------------------------------------------------------------------
    # 1. interface flag and density re-initialisation (the density term's outer level)
    @ti.kernel
    def density_reinit(self, reinit: ti.template()):
        """Interface flag (another phase in the cells within 2 hs h) and the density
        term's re-initialisation in mode ``reinit`` (0: none, 1: both phases, 2: the gas, 3:
        the gas whose neighbours all have the finest h; a run uses the config's mode)."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            P[i].near = self.grid.other_phase_near(i, self.hs)
            if ti.static(reinit):
                self.density.reinit(i, reinit)

    # ------------------------------------------------------------------------------------
    # 2. outer-level forces: surface tension and viscosity
    @ti.func
    def _t_outer(self, i, j, d, r, ret: ti.template()):
        """The outer terms' sums of i: every neighbour (self too), then those in the support."""
        P = ti.static(self.state.P)
        for t in ti.static(self.outer_terms):
            t.outer_any(i, j, d, r, ret)
        if r > 0.0 and r < SUPPORT * ti.max(P[i].h, P[j].h):
            dwr = self.dW(r, i, j, 1.0)
            grad = dwr / r * d
            for t in ti.static(self.outer_terms):
                t.outer_pair(i, j, d, r, dwr, grad, ret)

    @ti.kernel
    def outer_forces(self):
        """f_i: the sum of the outer terms' accelerations (CSF, eq. 16 third term; viscosity)."""
        P = ti.static(self.state.P)
        self.power_csf[None] = 0.0
        self.power_viscous[None] = 0.0
        for i in range(self.state.n_active[None]):
            acc = ti.Vector.zero(float, ti.static(self.width["outer"]))
            if ti.static(len(self.outer_terms) > 0):
                if P[i].near:  # curvature smoothing reaches 2 curvature_support h
                    self.grid.for_each_within(i, self.hs, self._t_outer, acc)
                else:
                    self.grid.for_each(i, self._t_outer, acc)
            P[i].f = ti.Vector([0.0, 0.0])
            for t in ti.static(self.outer_terms):
                t.outer_finish(i, acc)
        for i in range(self.state.n_active[None]):
            for t in ti.static(self.outer_terms):
                t.outer_commit(i)

    def update_outer_forces(self) -> None:
        for t in self.terms:
            t.before_outer()
        self.outer_forces()
        for t in self.terms:
            t.after_outer()

    # ------------------------------------------------------------------------------------
    # 3. acoustic level
    @ti.kernel
    def half_step_density_position(self, dt: float):
        """rho += dt/2 Drho; p = EOS(rho); x += dt/2 u."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            P[i].rho += 0.5 * dt * P[i].drho
            P[i].p = eos.pressure(P[i].rho, P[i].rho0, self.c)
            P[i].x += 0.5 * dt * P[i].u

    @ti.func
    def _t_pressure(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.state.P)
        if r > 0.0:
            dwr = self.dW(r, i, j, 1.0)
            e = d / r
            Vj = self.vol(j)
            same = P[i].phase == P[j].phase
            for t in ti.static(self.pressure_terms):
                t.pressure_pair(i, j, d, r, dwr, e, Vj, same, ret)

    @ti.kernel
    def pressure_forces(self):
        """a_i: the pressure-pass terms' force sum (pressure, dissipation) over rho_i."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            a = ti.Vector([0.0, 0.0])
            self.grid.for_each(i, self._t_pressure, a)
            P[i].a = a / P[i].rho

    @ti.kernel
    def kick_drift(self, dt: float):
        """u += dt (a + f); x += dt/2 u; the kick's work of the pressure pass and of the outer
        forces at the kick's mean velocity (exact: their sum is the kinetic energy's change)."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            um = P[i].u + 0.5 * dt * (P[i].a + P[i].f)
            w_csf = 0.0
            if ti.static(self.has_csf):
                w_csf = dt * self.csf.fs[i].dot(um)
            self.work[None] += ti.cast(P[i].m * ti.Vector([
                w_csf, dt * P[i].f.dot(um) - w_csf, dt * P[i].a.dot(um)]), SUM)
            P[i].u += dt * (P[i].a + P[i].f)
            P[i].x += 0.5 * dt * P[i].u

    @ti.func
    def _t_drho(self, i, j, d, r, ret: ti.template()):
        """ret = (Drho_i, then each rate term's own sums: the position shift's, the corrected
        liquid divergence's N and M)."""
        P = ti.static(self.state.P)
        if r > 0.0:
            dwr = self.dW(r, i, j, 1.0)
            grad = dwr / r * d
            Vj = self.vol(j)
            same = P[i].phase == P[j].phase
            for t in ti.static(self.rate_terms):
                t.rate_pair(i, j, d, r, dwr, grad, Vj, same, ret)

    @ti.kernel
    def density_rate(self, dt: float, shift_coeff: float):
        """Drho (continuity with Riemann terms), then rho += dt/2 Drho.

        With shift_coeff > 0 (last acoustic step of an outer step) the same pass also gives
        the position shift dr_i = -C h_i^2 sum_j V_j grad W_ij, applied once all sums are done.
        """
        for i in range(self.state.n_active[None]):
            s = ti.Vector.zero(float, ti.static(self.width["rate"]))
            self.grid.for_each(i, self._t_drho, s)
            for t in ti.static(self.rate_terms):
                t.rate_finish(i, s, shift_coeff)
        for i in range(self.state.n_active[None]):
            for t in ti.static(self.rate_terms):
                t.rate_apply(i, dt)

    def acoustic_step(self, dt: float, shift_coeff: float = 0.0) -> None:
        self.half_step_density_position(dt)
        self.pressure_forces()
        self.kick_drift(dt)
        self.density_rate(dt, shift_coeff)

    # ------------------------------------------------------------------------------------
    # reductions (stay on the device; a few numbers come back)
    @ti.kernel
    def _reduce_stats(self):
        P = ti.static(self.state.P)
        S = ti.static(self.stats)
        for k in ti.static(range(10)):
            S[k][None] = 0.0
        S[3][None] = 1e30
        S[8][None] = 1e30
        S[9][None] = 1e30
        self.power_pressure[None] = 0.0
        for i in range(self.state.n_active[None]):  # 0-d targets: thread-local reductions
            self.power_pressure[None] += P[i].m * P[i].a.dot(P[i].u)
            ti.atomic_max(S[0][None], P[i].u.norm())
            ti.atomic_max(S[1][None], P[i].a.norm())
            ti.atomic_max(S[2][None], P[i].f.norm())
            ti.atomic_min(S[3][None], P[i].h)
            # max reductions skip NaN: count non-finite records explicitly
            q = P[i].x.sum() + P[i].u.sum() + P[i].rho + P[i].p
            if ti.math.isnan(q) or ti.math.isinf(q):
                S[7][None] += 1.0
            ti.atomic_max(S[4][None], self.mu(i) / P[i].rho)
            dev = ti.abs(P[i].rho / P[i].rho0 - 1.0)
            if P[i].phase == LIQUID:
                ti.atomic_max(S[5][None], dev)
                ti.atomic_min(S[8][None], P[i].h)
            else:
                ti.atomic_max(S[6][None], dev)
                ti.atomic_min(S[9][None], P[i].h)

    def powers(self) -> dict[str, float]:
        """The power of each force, sum_i m_i F_i . u_i, at the last outer step: ``csf`` and
        ``viscous`` (held over the step) at its start, ``pressure`` (the pressure pass:
        pressure and numerical dissipation) at its end. The kinetic energy changes at their sum;
        a conservative CSF does the work -sigma dL/dt of the surface."""
        return dict(csf=float(self.power_csf[None]), viscous=float(self.power_viscous[None]),
                    pressure=float(self.power_pressure[None]))

    def step_stats(self) -> dict[str, float]:
        self._reduce_stats()
        s = [float(f[None]) for f in self.stats]
        return dict(u_max=s[0], a_max=s[1], f_max=s[2], h_min=s[3], nu_max=s[4],
                    rho_dev_liquid=s[5], rho_dev_gas=s[6], nonfinite=int(s[7]),
                    h_min_liquid=s[8], h_min_gas=s[9])

    # ------------------------------------------------------------------------------------
    def prepare(self) -> dict[str, float]:
        """The outer level of a step: neighbour grid, density, outer forces (viscosity, surface
        tension), then the step statistics that set the time step."""
        self.grid.rebuild()
        self.density_reinit(self.density.mode)
        self.update_outer_forces()
        return self.step_stats()

    def stable_dt(self, stats: dict[str, float]) -> tuple[float, float, dict[str, float]]:
        """Outer Dt and acoustic dt allowed by the state :meth:`prepare` measured, with every
        limit by name (:func:`timestep.limits`)."""
        return timestep.limits(self.cfg, self.sigma, self.c, stats)

    def advance(self, dt: float, n: int) -> None:
        """The acoustic level: ``n`` acoustic steps of ``dt`` after :meth:`prepare`."""
        for k in range(n):
            # 4. the position shift rides on the last acoustic step's density-rate pass
            self.acoustic_step(dt, self.shift_c if k == n - 1 else 0.0)

    WORK = ("csf", "viscous", "pressure")

    def works(self) -> dict[str, float]:
        """Each force's work since the start (:attr:`work`); ``pressure`` is the pressure
        pass's (pressure and numerical dissipation)."""
        w = self.work[None]
        return {k: float(w[i]) for i, k in enumerate(self.WORK)}

    def set_works(self, works: dict[str, float]) -> None:
        self.work[None] = [float(works.get(k, 0.0)) for k in self.WORK]

"""The step pipeline: two-phase weakly compressible SPH, top to bottom in the order it runs.

Two-level time stepping after SPHinXsys (docs/method.md §3). One *outer* step of size Dt:
  1. sort into cells (neighbour rebuild), re-initialise density (volume weighted);
  2. surface tension (colour gradient, curvature, CSF force) and viscosity, held fixed;
  3. n acoustic steps dt = Dt/n, each:  rho += dt/2 Drho; p = EOS; x += dt/2 u;
     pressure + dissipation; u += dt a; x += dt/2 u; Drho; rho += dt/2 Drho;
  4. position shift (accumulated in the last acoustic step's density-rate pass).
Physics only: no files, windows or clocks.
"""


import taichi as ti

from . import timestep
from .config import Config
from .initial import lattice_box
from .sph import continuity, eos, pressure, shift, surface_tension, viscosity
from .sph.kernel import (
    SUPPORT,
    corrected_divergence,
    dw,
    dw_bar,
    gradient_terms,
    lattice_sum_table,
    sigma0,
    w,
    w_bar,
    w_np,
)
from .sph.neighbors import CellGrid
from .state import LIQUID, ParticleState


@ti.data_oriented
class Solver:
    """Owns the kernels for one particle pool; build a new one after the pool is re-allocated."""

    def __init__(self, cfg: Config, state: ParticleState):
        self.cfg = cfg
        self.state = state
        self.hs = float(cfg.st_support)  # smoothing-length factor of the normal/curvature passes
        # without adaptive resolution (of the gas or of thin liquid) every particle has
        # h = cfg.h: the grid's scan and the kernel averages (eqs. 13-14) are specialised for it
        # at compile time; with it the cells stay sized for cfg.h (thin-liquid particles are
        # few, and the reach of a finer one is covered by the same cells)
        self.uniform_h = not (cfg.asr or cfg.thin_levels > 0)
        self.h = float(cfg.h)
        self.grid = CellGrid(state, lattice_box(cfg), cfg.h, cfg.skin,
                             variable_h=not self.uniform_h)
        self.c = cfg.c_sound
        # the physical inputs that follow We, x and Delta are runtime values (sigma, mu_L,
        # mu_G), so a run of new inputs on the same particle layout reuses the compiled kernels
        self.inputs = ti.field(float, 3)
        self.set_inputs(cfg)
        s0 = lattice_sum_table()
        self.s0 = ti.field(float, len(s0))
        self.s0.from_numpy(s0.astype(self.s0.to_numpy().dtype))
        self.riemann_p = cfg.pressure == "riemann"
        self.diss = {"riemann": 1, "monaghan": 2, "none": 0}[cfg.dissipation]
        # with ASR the kernel sum of the banded gas reflects the mix of particle sizes left by
        # splits and merges; re-initialising turns it into pressure that the position shift keeps
        # re-creating (a static drop's liquid max|u| 0.18 against 0.04 sqrt(sigma/rho R))
        # 0: continuity only; 1: re-initialise both phases; 2: the gas only, the liquid by
        # continuity. The liquid's kernel sum turns lattice disorder into pressure noise
        # (+-0.3-0.6 rho_L U^2 at c = 10 in the We 30 collision, against sigma/R ~ 0.13) that
        # tore its sheet (debris 2.5 % at t = 6, 0.8 % with 2); the gas film between the drops
        # needs the re-anchoring (continuity there: gas density 10x at contact, blow-up).
        density = cfg.density if cfg.density != "auto" else (
            "continuity" if cfg.asr else "reinit-gas")
        self.reinit = {"continuity": 0, "reinit": 1, "reinit-gas": 2, "reinit-fine-gas": 3}[density]
        # 3 (reinit-fine-gas, the default): a gas particle is re-initialised only where every
        # particle that can reach it has the finest h (hr_i = h: at uniform resolution every
        # gas particle, as 2; with ASR the finest layer round the liquid, where the gas film at
        # contact is); the mixed sizes of the coarser bands keep continuity (with ASR and
        # continuity everywhere that film threw the We 30 sheet out to 4.4 D by t = 3, VOF 3.3)
        self.h_uniform_bound = 1.0 + 1e-9
        self.relax = {"none": 0, "same-phase": 1, "all": 2}[cfg.density_relaxation]
        self.div_corrected = cfg.liquid_divergence == "corrected"
        self.st_on = cfg.surface_tension == "csf" and self.sigma > 0.0
        self.visc_on = cfg.viscosity != "none"
        self.smooth = bool(cfg.curvature_smoothing)
        self.hu_adams = cfg.st_weight == "hu-adams"
        self.mapping = bool(cfg.curvature_mapping)
        self.corrected = cfg.curvature_operator == "corrected"
        self.faces = cfg.curvature_faces == "same-face"
        self.tensile = float(cfg.tensile_control)
        # W(dx, h) of the artificial stress: the liquid keeps the finest spacing and h (ASR
        # adapts the gas only), so it is one number
        self.w_dx = float(w_np(cfg.dx, cfg.h))
        table = surface_tension.colour_to_distance_table()
        self.c2d = ti.field(float, len(table))
        self.c2d.from_numpy(table.astype(self.c2d.to_numpy().dtype))
        self.shift_c = cfg.shift
        self.shift_tangential = {"full": 0, "tangential": 1,
                                 "liquid-tangential": 2}[cfg.shift_interface]
        self.net_fix = self.st_on and cfg.csf_net_force == "remove"
        self.net = ti.field(float, 3)  # sum m f (x, y), sum m |G| (net CSF force removal)
        self.stats = [ti.field(float, ()) for _ in range(10)]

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
    # small helpers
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
    def same_face(self, i, j):
        """j has a valid normal on the same interface as i. With ``curvature_faces =
        same-face`` a neighbour whose normal points against i's (n_i . n_j <= 0) belongs to the
        other face of a sheet or ligament thinner than the support and is left out of the
        curvature and its smoothing: across such a film the normals flip, and their divergence
        is a false curvature of about 2 / thickness that squeezes the film (Taylor-Culick, 2
        particles across: |kappa| 9 on the flat sheet, 0 with same-face)."""
        nj = self.state.P[j].n
        ok = nj.norm_sqr() > 0.0
        if ti.static(self.faces):
            ok = ok and self.state.P[i].n.dot(nj) > 0.0
        return ok

    @ti.func
    def vol(self, i):
        return self.state.P[i].m / self.state.P[i].rho

    # ------------------------------------------------------------------------------------
    # 1. density re-initialisation
    @ti.func
    def _t_reinit(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.state.P)
        ret += continuity.reinit_weight(P[j].m, P[j].rho0, self.W(r, i, j, 1.0))

    @ti.kernel
    def density_reinit(self, reinit: ti.template()):
        """Interface flag (another phase in the cells within 2 st_support h) and, for
        ``reinit`` 1 (both phases), 2 (the gas only) or 3 (the gas whose neighbours all have
        the finest h), the volume-weighted density
        re-initialisation rho_i = rho0_i sum_j V0_j W_ij / sigma_0, sigma_0 the lattice sum at
        the particle's own h / sqrt(V0)."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            P[i].near = self.grid.other_phase_near(i, self.hs)
            if ti.static(reinit):
                # the sum reads m, rho0 and h only, so rho can be written in the same pass
                again = P[i].phase != LIQUID  # 2: liquid by continuity
                if ti.static(reinit == 1):
                    again = True
                elif ti.static(reinit == 3):
                    again = again and P[i].hr <= self.h_uniform_bound * self.h
                if again:
                    s = 0.0
                    self.grid.for_each(i, self._t_reinit, s)
                    ratio = P[i].h / ti.sqrt(P[i].m / P[i].rho0)
                    P[i].rho = P[i].rho0 * s / sigma0(self.s0, ratio)

    # ------------------------------------------------------------------------------------
    # 2. outer-level forces: surface tension and viscosity
    @ti.func
    def _t_colour(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.state.P)
        Vj = self.vol(j)
        wv = self.W(r, i, j, self.hs) * Vj
        ret[2] += wv * P[j].phase
        ret[3] += wv
        if P[i].phase != P[j].phase:
            g = surface_tension.colour_gradient_pair(
                self.vol(i), Vj, ti.cast(P[i].phase, float), ti.cast(P[j].phase, float),
                self.dW(r, i, j, self.hs) / r * d, self.hu_adams)
            ret[0] += g[0]
            ret[1] += g[1]

    @ti.kernel
    def colour_gradient(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            acc = ti.Vector([0.0, 0.0, 0.0, 1.0])  # G_x, G_y, sum V c W, sum V W
            acc[2] = ti.cast(P[i].phase, float)  # far from the interface: c = own colour
            if P[i].near:
                acc[2] = 0.0
                acc[3] = 0.0
                self.grid.for_each_within(i, self.hs, self._t_colour, acc)
            g = ti.Vector([acc[0], acc[1]])
            gm = g.norm()
            P[i].dist = self.hs * P[i].h * surface_tension.interface_distance(
                acc[2] / acc[3], self.c2d, self.c2d.shape[0])
            P[i].gmag = gm
            P[i].n = ti.Vector([0.0, 0.0])
            if gm > 0.01 / (self.hs * P[i].h):
                P[i].n = g / gm

    @ti.func
    def _t_curv(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.state.P)
        if r > 0.0 and self.same_face(i, j):
            grad = self.dW(r, i, j, self.hs) / r * d
            ret += surface_tension.curvature_terms(P[i].n, P[j].n, d, grad, self.vol(j))

    @ti.kernel
    def curvature(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            P[i].kappa = 0.0
            if P[i].n.norm_sqr() > 0.0:
                nd = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
                self.grid.for_each_within(i, self.hs, self._t_curv, nd)
                k, ok = surface_tension.curvature_from_terms(nd, self.corrected)
                if ok:
                    if ti.static(self.mapping):
                        k = surface_tension.to_interface(k, P[i].dist)
                    P[i].kappa = k

    @ti.func
    def _t_outer(self, i, j, d, r, ret: ti.template()):
        """Surface-tension sum, smoothed curvature and viscosity of i, in one pass.

        ret = (CSF sum x, y; viscous acceleration x, y; sum W V |G| kappa; sum W V |G|).
        """
        P = ti.static(self.state.P)
        if ti.static(self.st_on):
            if ti.static(self.smooth):
                # kappa_i <- sum_j W V_j |G_j| kappa_j / sum_j W V_j |G_j| (valid j, self too)
                if self.same_face(i, j):
                    wgt = self.W(r, i, j, self.hs) * self.vol(j) * P[j].gmag
                    ret[4] += wgt * P[j].kappa
                    ret[5] += wgt
        if r > 0.0 and r < SUPPORT * ti.max(P[i].h, P[j].h):
            dwr = self.dW(r, i, j, 1.0)
            grad = dwr / r * d
            if ti.static(self.st_on):
                if P[i].phase != P[j].phase:
                    g = surface_tension.force_pair(
                        self.vol(i), self.vol(j), ti.cast(P[i].phase, float),
                        ti.cast(P[j].phase, float), P[i].rho, P[j].rho, grad, self.hu_adams)
                    ret[0] += g[0]
                    ret[1] += g[1]
            if ti.static(self.visc_on):
                a = viscosity.morris(P[j].m, P[i].rho, P[j].rho, self.mu(i), self.mu(j),
                                     P[i].u - P[j].u, d, r, dwr, P[i].h, P[j].h)
                ret[2] += a[0]
                ret[3] += a[1]

    @ti.kernel
    def outer_forces(self):
        """f_i = sigma kappa_i / V_i * CSF sum (eq. 16, third term) + Morris viscosity."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            acc = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            if P[i].near:  # curvature smoothing reaches 2 st_support h
                self.grid.for_each_within(i, self.hs, self._t_outer, acc)
            else:
                self.grid.for_each(i, self._t_outer, acc)
            kappa = P[i].kappa
            if ti.static(self.smooth):
                kappa = 0.0
                if P[i].gmag > 0.0 and acc[5] > 0.0:
                    kappa = acc[4] / acc[5]
            P[i].aux = kappa
            st = self.inputs[0] * kappa / self.vol(i) * ti.Vector([acc[0], acc[1]])
            P[i].f = st + ti.Vector([acc[2], acc[3]])
        for i in range(self.state.n_active[None]):
            P[i].kappa = P[i].aux

    @ti.kernel
    def remove_net_force(self):
        """Remove the net CSF force: over a closed interface sigma kappa n integrates to zero
        (kappa n = dt/ds), but the discrete sum does not where the curvature varies (a merged
        drop of unequal parents drifts at 0.034 U). The viscous term conserves momentum pairwise,
        so sum m_i f_i is the CSF's net force F; particle i takes -F m_i |G_i| / sum m |G|."""
        P = ti.static(self.state.P)
        for k in range(3):
            self.net[k] = 0.0
        for i in range(self.state.n_active[None]):
            self.net[0] += P[i].m * P[i].f[0]
            self.net[1] += P[i].m * P[i].f[1]
            self.net[2] += P[i].m * P[i].gmag
        for i in range(self.state.n_active[None]):
            if self.net[2] > 0.0:
                P[i].f -= P[i].gmag / self.net[2] * ti.Vector([self.net[0], self.net[1]])

    def update_outer_forces(self) -> None:
        if self.st_on:
            self.colour_gradient()
            self.curvature()
        self.outer_forces()
        if self.net_fix:
            self.remove_net_force()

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
            Zi = P[i].rho0 * self.c
            Zj = P[j].rho0 * self.c
            same = P[i].phase == P[j].phase
            pij = pressure.pair_pressure(P[i].p, P[j].p, P[i].rho, P[j].rho, Zi, Zj, same,
                                         self.riemann_p)
            if ti.static(self.tensile > 0.0):
                if same and P[i].phase == LIQUID:
                    f = self.W(r, i, j, 1.0) / self.w_dx
                    pij += pressure.artificial_stress(P[i].p, P[j].p, f, self.tensile)
            ret -= Vj * pij * dwr * e  # times V_i / m_i = 1 / rho_i below
            uij = P[i].u - P[j].u
            if ti.static(self.diss == 1):
                ret += Vj * pressure.riemann_dissipation(Zi, Zj, same, uij.dot(e), self.c, dwr) * e
            elif ti.static(self.diss == 2):
                alpha = 0.5 * (self.cfg.alpha_liquid + self.cfg.alpha_gas)
                beta = 0.5 * (self.cfg.beta_liquid + self.cfg.beta_gas)
                if same:
                    alpha = self.cfg.alpha_gas
                    beta = self.cfg.beta_gas
                    if P[i].phase == LIQUID:
                        alpha = self.cfg.alpha_liquid
                        beta = self.cfg.beta_liquid
                pi_ij = pressure.monaghan_pi(uij, d, r, P[i].h, P[j].h, P[i].rho, P[j].rho,
                                             self.c, alpha, beta)
                # eq. (16): a_i -= m_j Pi_ij grad W; divided by 1/rho_i below
                ret -= P[i].rho * P[j].m * pi_ij * dwr * e

    @ti.kernel
    def pressure_forces(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            a = ti.Vector([0.0, 0.0])
            self.grid.for_each(i, self._t_pressure, a)
            P[i].a = a / P[i].rho

    @ti.kernel
    def kick_drift(self, dt: float):
        """u += dt (a + f); x += dt/2 u."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            P[i].u += dt * (P[i].a + P[i].f)
            P[i].x += 0.5 * dt * P[i].u

    @ti.func
    def _t_drho(self, i, j, d, r, ret: ti.template()):
        """ret = (Drho_i, sum_j V_j grad W_ij x, y[, N, M of the corrected liquid divergence]):
        the second part feeds the position shift."""
        P = ti.static(self.state.P)
        if r > 0.0:
            dwr = self.dW(r, i, j, 1.0)
            grad = dwr / r * d
            Vj = self.vol(j)
            same = P[i].phase == P[j].phase
            plain = True
            if ti.static(self.div_corrected):
                # the liquid's own velocity term with the first-order correction: exact for a
                # linear u where the interface cuts the support, so a stretched film that thins
                # reads no expansion (the gas sees the liquid through the Riemann u*: no cut)
                if same and P[i].phase == LIQUID:
                    plain = False
                    t = gradient_terms(P[i].u, P[j].u, d, grad, Vj)
                    for k in ti.static(range(8)):
                        ret[3 + k] += t[k]
            ret[0] += continuity.rate_pair(P[i].rho, Vj, P[i].u, P[j].u, P[i].p, P[j].p,
                                           P[i].rho0 * self.c, P[j].rho0 * self.c,
                                           same, plain, grad, dwr, self.relax)
            sh = shift.shift_pair(Vj, grad)
            ret[1] += sh[0]
            ret[2] += sh[1]

    @ti.kernel
    def density_rate(self, dt: float, shift_coeff: float):
        """Drho (continuity with Riemann terms), then rho += dt/2 Drho.

        With shift_coeff > 0 (last acoustic step of an outer step) the same pass also gives
        the position shift dr_i = -C h_i^2 sum_j V_j grad W_ij, applied once all sums are done.
        With ``liquid_divergence = corrected`` a liquid particle's own-phase velocity term is
        -rho_i tr(N M^-1) (:func:`kernel.corrected_divergence` of the velocity).
        """
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            s = ti.Vector.zero(float, ti.static(11 if self.div_corrected else 3))
            self.grid.for_each(i, self._t_drho, s)
            P[i].drho = s[0]
            if ti.static(self.div_corrected):
                if P[i].phase == LIQUID:
                    # where M is nearly singular (a chain one particle thick, whose strain
                    # across is not resolved) the divergence is 0, the incompressible limit
                    t = ti.Vector([s[3 + k] for k in ti.static(range(8))])
                    div, _ = corrected_divergence(t)
                    P[i].drho -= P[i].rho * div
            dr = -shift_coeff * P[i].h * P[i].h * ti.Vector([s[1], s[2]])
            if ti.static(self.shift_tangential == 1) or (
                    ti.static(self.shift_tangential == 2) and P[i].phase == LIQUID):
                n = P[i].n  # zero away from the interface
                dr -= dr.dot(n) * n  # interface particles slide along it, never across
            P[i].dr = dr
        for i in range(self.state.n_active[None]):
            P[i].rho += 0.5 * dt * P[i].drho
            P[i].x += P[i].dr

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
        for i in range(self.state.n_active[None]):  # 0-d targets: thread-local reductions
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
        self.density_reinit(self.reinit)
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

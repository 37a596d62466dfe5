"""The density update: re-initialisation at the outer level, the continuity equation (paper
eq. 15 with SPHinXsys' Riemann terms across the interface) at the acoustic level."""

import taichi as ti

from ..sph import continuity
from ..sph.kernel import corrected_divergence, gradient_terms, sigma0
from ..state import LIQUID
from . import OUTER, Term, register

# the corrected liquid divergence needs det M > 0.1 (tr M)^2 (kernel.corrected_divergence):
# at the curvature's 0.025 the draft We 53 x 0.8 run with csf_curvature = pair blew up at
# t = 7.92 (single liquid particles shed near the drops, 4-6 liquid neighbours, compressed to
# 1.17-1.31 rho_0); at 0.1 the same run settles (docs/validation.md, 2026-12-22)
LIQUID_DIVERGENCE_CONDITION = 0.1


@register
@ti.data_oriented
class Density(Term):
    """``density``: continuity everywhere, or re-initialised by kernel sum every outer step in
    both phases (reinit), in the gas (reinit-gas), or in the gas whose neighbours all have the
    finest h (reinit-fine-gas, the default); ``liquid_divergence``: the liquid's own velocity
    term plain (eq. 15) or with the first-order kernel-gradient correction (corrected)."""

    option = "density"
    choices = ("continuity", "reinit", "reinit-gas", "reinit-fine-gas", "auto")
    keys = ("density", "liquid_divergence", "density_relaxation", "c_sound")
    fields = ("x", "h", "hr", "u", "rho", "rho0", "p", "m", "phase", "near", "drho")
    level = OUTER  # re-initialisation; the continuity sum is acoustic
    passes = ("rate",)

    def __init__(self, solver, cfg):
        super().__init__(solver, cfg)
        density = cfg.density if cfg.density != "auto" else (
            "continuity" if cfg.asr else "reinit-gas")
        # with ASR the kernel sum of the banded gas reflects the mix of particle sizes left by
        # splits and merges; re-initialising turns it into pressure that the position shift
        # keeps re-creating (a static drop's liquid max|u| 0.18 against 0.04 sqrt(sigma/rho R)).
        # 0: continuity only; 1: re-initialise both phases; 2: the gas only, the liquid by
        # continuity. The liquid's kernel sum turns lattice disorder into pressure noise
        # (+-0.3-0.6 rho_L U^2 at c = 10 in the We 30 collision, against sigma/R ~ 0.13) that
        # tore its sheet (debris 2.5 % at t = 6, 0.8 % with 2); the gas film between the drops
        # needs the re-anchoring (continuity there: gas density 10x at contact, blow-up).
        # 3 (reinit-fine-gas, the default): a gas particle is re-initialised only where every
        # particle that can reach it has the finest h (hr_i = h: at uniform resolution every
        # gas particle, as 2; with ASR the finest layer round the liquid, where the gas film at
        # contact is); the mixed sizes of the coarser bands keep continuity (with ASR and
        # continuity everywhere that film threw the We 30 sheet out to 4.4 D by t = 3, VOF 3.3)
        self.mode = {"continuity": 0, "reinit": 1, "reinit-gas": 2, "reinit-fine-gas": 3}[density]
        self.h_uniform_bound = 1.0 + 1e-9
        self.relax = {"none": 0, "same-phase": 1, "all": 2}[cfg.density_relaxation]
        self.corrected = cfg.liquid_divergence in ("corrected", "corrected-interface")
        self.interface_only = cfg.liquid_divergence == "corrected-interface"
        self.slots = 8 if self.corrected else 0

    # --- outer level: re-initialisation ---------------------------------------------------
    @ti.func
    def _t_reinit(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.s.state.P)
        ret += continuity.reinit_weight(P[j].m, P[j].rho0, self.s.W(r, i, j, 1.0))

    @ti.func
    def reinit(self, i, mode: ti.template()):
        """rho_i = rho0_i sum_j V0_j W_ij / sigma_0 (volume weighted; sigma_0 the lattice sum at
        the particle's own h / sqrt(V0)) where ``mode`` (:attr:`mode` in a run) asks for it."""
        P = ti.static(self.s.state.P)
        if ti.static(mode):
            # the sum reads m, rho0 and h only, so rho can be written in the same pass
            again = P[i].phase != LIQUID  # 2: liquid by continuity
            if ti.static(mode == 1):
                again = True
            elif ti.static(mode == 3):
                again = again and P[i].hr <= self.h_uniform_bound * self.s.h
            if again:
                s = 0.0
                self.s.grid.for_each(i, self._t_reinit, s)
                ratio = P[i].h / ti.sqrt(P[i].m / P[i].rho0)
                P[i].rho = P[i].rho0 * s / sigma0(self.s.s0, ratio)

    # --- acoustic level: continuity -------------------------------------------------------
    @ti.func
    def takes_corrected(self, i):
        """Liquid particle i takes the corrected divergence (corrected-interface: only where
        it is an interface particle, another phase within the surface passes' reach)."""
        P = ti.static(self.s.state.P)
        out = P[i].phase == LIQUID
        if ti.static(self.interface_only):
            out = out and P[i].near != 0
        return out

    @ti.func
    def rate_pair(self, i, j, d, r, dwr, grad, Vj, same, ret: ti.template()):
        """ret[0] += d rho_i/dt of the pair (:func:`continuity.rate_pair`); with the corrected
        liquid divergence its own slots take the sums N, M of :func:`gradient_terms`."""
        P = ti.static(self.s.state.P)
        plain = True
        if ti.static(self.corrected):
            # the liquid's own velocity term with the first-order correction: exact for a
            # linear u where the interface cuts the support, so a stretched film that thins
            # reads no expansion (the gas sees the liquid through the Riemann u*: no cut)
            if same and self.takes_corrected(i):
                plain = False
                t = gradient_terms(P[i].u, P[j].u, d, grad, Vj)
                for k in ti.static(range(8)):
                    ret[self.k + k] += t[k]
        ret[0] += continuity.rate_pair(P[i].rho, Vj, P[i].u, P[j].u, P[i].p, P[j].p,
                                       P[i].rho0 * self.s.c, P[j].rho0 * self.s.c, same, plain,
                                       grad, dwr, self.relax)

    @ti.func
    def rate_finish(self, i, ret: ti.template(), shift_coeff):
        """drho_i; the corrected liquid divergence adds -rho_i tr(N M^-1)."""
        P = ti.static(self.s.state.P)
        P[i].drho = ret[0]
        if ti.static(self.corrected):
            if self.takes_corrected(i):
                # where M is nearly singular (a chain one particle thick, whose strain
                # across is not resolved, or a disordered set with an eigenvalue ratio under
                # 1/8) the divergence is 0, the incompressible limit
                t = ti.Vector([ret[self.k + k] for k in ti.static(range(8))])
                div, _ = corrected_divergence(t, LIQUID_DIVERGENCE_CONDITION)
                P[i].drho -= P[i].rho * div

    @ti.func
    def rate_apply(self, i, dt):
        P = ti.static(self.s.state.P)
        P[i].rho += 0.5 * dt * P[i].drho

"""The acoustic-level force: pressure (paper eq. 16, first term; Riemann across the interface)
and the numerical dissipation (Riemann, or Monaghan's artificial viscosity, eqs. 17-18)."""

import taichi as ti

from ..sph import pressure
from ..sph.kernel import w_bar, w_np
from ..state import LIQUID
from . import Term, register


@register
@ti.data_oriented
class Pressure(Term):
    """``pressure``: F_ij = -V_i V_j P_ij grad W_ij with the Riemann interface pressure
    (SPHinXsys) or the Hu-Adams inter-particle average; ``tensile_control`` > 0 adds Monaghan's
    artificial stress in liquid pairs under tension."""

    option = "pressure"
    choices = ("riemann", "hu-adams")
    keys = ("pressure", "tensile_control", "c_sound")
    fields = ("x", "h", "p", "rho", "rho0", "m", "phase", "a")
    passes = ("pressure",)

    def __init__(self, solver, cfg):
        super().__init__(solver, cfg)
        self.riemann = cfg.pressure == "riemann"
        self.tensile = float(cfg.tensile_control)
        # W(dx, h) of the artificial stress: the liquid keeps the finest spacing and h where
        # only the gas adapts (ASR), so it is one number; refined thin liquid (thin_levels)
        # takes the pair's own spacing h / h_factor
        self.w_dx = float(w_np(cfg.dx, cfg.h))
        self.h_factor = float(cfg.h_factor)

    @ti.func
    def w_spacing(self, i, j):
        """W at the pair's particle spacing: f = W(r) / W(dS) of the artificial stress."""
        out = self.w_dx
        if ti.static(not self.s.uniform_h):
            hi = self.s.state.P[i].h
            hj = self.s.state.P[j].h
            if hi != self.s.h or hj != self.s.h:
                out = w_bar(0.5 * (hi + hj) / self.h_factor, hi, hj)
        return out

    @ti.func
    def pressure_pair(self, i, j, d, r, dwr, e, Vj, same, ret: ti.template()):
        P = ti.static(self.s.state.P)
        pij = pressure.pair_pressure(P[i].p, P[j].p, P[i].rho, P[j].rho, P[i].rho0 * self.s.c,
                                     P[j].rho0 * self.s.c, same, self.riemann)
        if ti.static(self.tensile > 0.0):
            if same and P[i].phase == LIQUID:
                f = self.s.W(r, i, j, 1.0) / self.w_spacing(i, j)
                pij += pressure.artificial_stress(P[i].p, P[j].p, f, self.tensile)
        ret -= Vj * pij * dwr * e  # times V_i / m_i = 1 / rho_i in the pass


@register
@ti.data_oriented
class Dissipation(Term):
    """``dissipation``: the Riemann solver's dissipative part, or Monaghan's Pi_ij with the
    paper's alpha, beta per phase (eq. 16, second term)."""

    option = "dissipation"
    choices = ("riemann", "monaghan")
    keys = ("dissipation", "alpha_liquid", "beta_liquid", "alpha_gas", "beta_gas", "c_sound")
    fields = ("x", "h", "u", "rho", "rho0", "m", "phase", "a")
    passes = ("pressure",)

    def __init__(self, solver, cfg):
        super().__init__(solver, cfg)
        self.monaghan = cfg.dissipation == "monaghan"
        # Monaghan's alpha, beta (compile-time): liquid pairs, gas pairs, mixed pairs the mean
        self.ab_liquid = (float(cfg.alpha_liquid), float(cfg.beta_liquid))
        self.ab_gas = (float(cfg.alpha_gas), float(cfg.beta_gas))

    @ti.func
    def pressure_pair(self, i, j, d, r, dwr, e, Vj, same, ret: ti.template()):
        P = ti.static(self.s.state.P)
        c = ti.static(self.s.c)
        uij = P[i].u - P[j].u
        if ti.static(not self.monaghan):
            Zi = P[i].rho0 * c
            Zj = P[j].rho0 * c
            ret += Vj * pressure.riemann_dissipation(Zi, Zj, same, uij.dot(e), c, dwr) * e
        else:
            alpha = 0.5 * (self.ab_liquid[0] + self.ab_gas[0])
            beta = 0.5 * (self.ab_liquid[1] + self.ab_gas[1])
            if same:
                alpha = self.ab_gas[0]
                beta = self.ab_gas[1]
                if P[i].phase == LIQUID:
                    alpha = self.ab_liquid[0]
                    beta = self.ab_liquid[1]
            pi_ij = pressure.monaghan_pi(uij, d, r, P[i].h, P[j].h, P[i].rho, P[j].rho,
                                         c, alpha, beta)
            # eq. (16): a_i -= m_j Pi_ij grad W; divided by 1/rho_i in the pass
            ret -= P[i].rho * P[j].m * pi_ij * dwr * e

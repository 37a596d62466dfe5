"""Physical viscosity: Morris et al. (1997) with the harmonic-mean viscosity (paper eq. 16)."""

import taichi as ti

from ..sph import viscosity
from . import OUTER, Term, register


@register
@ti.data_oriented
class Morris(Term):
    """a_i += 4 m_j mu_i mu_j (r_ij . grad W_ij) u_ij / [rho_i rho_j (mu_i + mu_j)(r^2 + eta)],
    held fixed over the outer step (the viscosities follow Re and the phases' ratio)."""

    option = "viscosity"
    choices = ("morris",)
    keys = ("viscosity", "re", "oh", "mu_ratio")
    fields = ("x", "h", "u", "m", "rho", "phase", "f")
    level = OUTER
    passes = ("outer",)
    slots = 2

    @ti.func
    def outer_pair(self, i, j, d, r, dwr, grad, ret: ti.template()):
        P = ti.static(self.s.state.P)
        a = viscosity.morris(P[j].m, P[i].rho, P[j].rho, self.s.mu(i), self.s.mu(j),
                             P[i].u - P[j].u, d, r, dwr, P[i].h, P[j].h)
        ret[self.k] += a[0]
        ret[self.k + 1] += a[1]

    @ti.func
    def outer_finish(self, i, ret: ti.template()):
        P = ti.static(self.s.state.P)
        a = ti.Vector([ret[self.k], ret[self.k + 1]])
        P[i].f += a
        self.s.power_viscous[None] += P[i].m * a.dot(P[i].u)

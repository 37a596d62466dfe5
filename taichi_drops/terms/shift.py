"""The position shift ("transport-velocity correction", SPHinXsys; docs/method.md §8)."""

import taichi as ti

from ..config import Config
from ..sph import shift
from ..state import LIQUID
from . import Term, register


@register
@ti.data_oriented
class Shift(Term):
    """dr_i = -C h_i^2 sum_j V_j grad W_ij, once per outer step (its last acoustic step), no
    change of velocity. Interface particles keep all of it (full), slide along the interface
    (tangential; for the liquid only: liquid-tangential), or lose only the part that points into
    the other phase (own-side)."""

    option = "shift_interface"
    choices = ("full", "tangential", "liquid-tangential", "own-side")
    keys = ("shift", "shift_interface")
    fields = ("x", "h", "m", "rho", "n", "phase", "dr")
    passes = ("rate",)
    slots = 2

    @classmethod
    def wanted(cls, cfg: Config) -> bool:
        return cfg.shift > 0.0

    def __init__(self, solver, cfg):
        super().__init__(solver, cfg)
        self.mode = {"full": 0, "tangential": 1, "liquid-tangential": 2,
                     "own-side": 3}[cfg.shift_interface]

    @ti.func
    def rate_pair(self, i, j, d, r, dwr, grad, Vj, same, ret: ti.template()):
        sh = shift.shift_pair(Vj, grad)
        ret[self.k] += sh[0]
        ret[self.k + 1] += sh[1]

    @ti.func
    def rate_finish(self, i, ret: ti.template(), shift_coeff):
        P = ti.static(self.s.state.P)
        dr = -shift_coeff * P[i].h * P[i].h * ti.Vector([ret[self.k], ret[self.k + 1]])
        n = P[i].n  # zero away from the interface; points into the liquid
        if ti.static(self.mode == 1) or (ti.static(self.mode == 2) and P[i].phase == LIQUID):
            dr -= dr.dot(n) * n  # interface particles slide along it, never across
        if ti.static(self.mode == 3):
            # a liquid particle may move along +n, a gas one along -n (into its own phase, e.g.
            # into a void), neither toward the other
            side = n.dot(dr) * (2.0 * ti.cast(P[i].phase, float) - 1.0)
            if side < 0.0:
                dr -= n.dot(dr) * n
        P[i].dr = dr

    @ti.func
    def rate_apply(self, i, dt):
        P = ti.static(self.s.state.P)
        P[i].x += P[i].dr

"""CSF surface tension (paper eq. 11 and the third term of eq. 16; docs/method.md §7): the
colour-gradient and curvature passes of its own, then its share of the outer pass."""

import taichi as ti

from ..config import Config
from ..sph import surface_tension
from ..state import SUM
from . import OUTER, Term, register


@register
@ti.data_oriented
class CSF(Term):
    """f_i = sigma kappa_i / V_i * sum_j (density-weighted colour-gradient pair), kappa the
    corrected divergence of the normals, mapped to the interface and smoothed toward interface
    values; the net force over the interface is removed (``csf_net_force = remove``). With
    ``csf_curvature = pair`` each pair term carries the mean of its two (mapped, unsmoothed)
    curvatures instead (:func:`surface_tension.pair_curvature`)."""

    option = "surface_tension"
    choices = ("csf",)
    keys = ("surface_tension", "st_weight", "st_support", "curvature_support",
            "curvature_operator",
            "curvature_faces", "curvature_mapping", "csf_curvature", "csf_net_force",
            "curvature_smoothing", "we", "delta")
    fields = ("x", "h", "m", "rho", "phase", "near", "n", "gmag", "dist", "kappa", "aux", "f")
    level = OUTER
    passes = ("outer",)
    slots = 4  # CSF sum x, y; smoothing sums of W V |G| kappa and W V |G|

    @classmethod
    def wanted(cls, cfg: Config) -> bool:
        return cfg.surface_tension in cls.choices and cfg.sigma > 0.0

    def __init__(self, solver, cfg):
        super().__init__(solver, cfg)
        self.hs = float(cfg.st_support)  # the colour gradient's smoothing length / h
        self.hk = float(cfg.curvature_support)  # the curvature's and its smoothing's
        self.smooth = bool(cfg.curvature_smoothing)
        self.hu_adams = cfg.st_weight == "hu-adams"
        self.mapping = bool(cfg.curvature_mapping)
        self.pair_kappa = cfg.csf_curvature in ("pair", "pair-normal")
        self.pair_normal = cfg.csf_curvature == "pair-normal"
        if self.pair_normal:
            self.slots = 6  # and the plain colour-gradient sum x, y
        self.corrected = cfg.curvature_operator == "corrected"
        self.faces = cfg.curvature_faces == "same-face"
        self.net_fix = cfg.csf_net_force == "remove"
        table = surface_tension.colour_to_distance_table()
        self.c2d = ti.field(float, len(table))
        self.c2d.from_numpy(table.astype(self.c2d.to_numpy().dtype))
        # sum m f (x, y), sum m |G| (net CSF force removal); 0-d, so that Taichi reduces it
        # in each thread (a 1-d field's entries are global atomics: 3-5 x slower a call)
        self.net = ti.Vector.field(3, SUM, ())
        # the CSF's share of f for the outer step (the kicks' work of each force): scratch,
        # written after the step's sort, so it needs no place in the particle record
        self.fs = ti.Vector.field(2, float, solver.state.capacity)

    def before_outer(self) -> None:
        self.colour_gradient()
        self.curvature()

    def after_outer(self) -> None:
        if self.net_fix:
            self.remove_net_force()

    @ti.func
    def same_face(self, i, j):
        """j has a valid normal on the same interface as i. With ``curvature_faces =
        same-face`` a neighbour whose normal points against i's (n_i . n_j <= 0) belongs to the
        other face of a sheet or ligament thinner than the support and is left out of the
        curvature and its smoothing: across such a film the normals flip, and their divergence
        is a false curvature of about 2 / thickness that squeezes the film (Taylor-Culick, 2
        particles across: |kappa| 9 on the flat sheet, 0 with same-face)."""
        nj = self.s.state.P[j].n
        ok = nj.norm_sqr() > 0.0
        if ti.static(self.faces):
            ok = ok and self.s.state.P[i].n.dot(nj) > 0.0
        return ok

    # --- pass 1: colour gradient, normal, distance to the interface -----------------------
    @ti.func
    def _t_colour(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.s.state.P)
        Vj = self.s.vol(j)
        wv = self.s.W(r, i, j, self.hs) * Vj
        ret[2] += wv * P[j].phase
        ret[3] += wv
        if P[i].phase != P[j].phase:
            g = surface_tension.colour_gradient_pair(
                self.s.vol(i), Vj, ti.cast(P[i].phase, float), ti.cast(P[j].phase, float),
                self.s.dW(r, i, j, self.hs) / r * d, self.hu_adams)
            ret[0] += g[0]
            ret[1] += g[1]

    @ti.kernel
    def colour_gradient(self):
        P = ti.static(self.s.state.P)
        for i in range(self.s.state.n_active[None]):
            acc = ti.Vector([0.0, 0.0, 0.0, 1.0])  # G_x, G_y, sum V c W, sum V W
            acc[2] = ti.cast(P[i].phase, float)  # far from the interface: c = own colour
            if P[i].near:
                acc[2] = 0.0
                acc[3] = 0.0
                self.s.grid.for_each_within(i, self.hs, self._t_colour, acc)
            g = ti.Vector([acc[0], acc[1]])
            gm = g.norm()
            P[i].dist = self.hs * P[i].h * surface_tension.interface_distance(
                acc[2] / acc[3], self.c2d, self.c2d.shape[0])
            P[i].gmag = gm
            P[i].n = ti.Vector([0.0, 0.0])
            if gm > 0.01 / (self.hs * P[i].h):
                P[i].n = g / gm

    # --- pass 2: curvature ----------------------------------------------------------------
    @ti.func
    def _t_curv(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.s.state.P)
        if r > 0.0 and self.same_face(i, j):
            grad = self.s.dW(r, i, j, self.hk) / r * d
            ret += surface_tension.curvature_terms(P[i].n, P[j].n, d, grad, self.s.vol(j))

    @ti.kernel
    def curvature(self):
        P = ti.static(self.s.state.P)
        for i in range(self.s.state.n_active[None]):
            P[i].kappa = 0.0
            if P[i].n.norm_sqr() > 0.0:
                nd = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
                self.s.grid.for_each_within(i, self.hk, self._t_curv, nd)
                k, ok = surface_tension.curvature_from_terms(nd, self.corrected)
                if ok:
                    if ti.static(self.mapping):
                        k = surface_tension.to_interface(k, P[i].dist)
                    P[i].kappa = k

    # --- pass 3: the outer pass's share -----------------------------------------------------
    @ti.func
    def outer_any(self, i, j, d, r, ret: ti.template()):
        """kappa_i <- sum_j W V_j |G_j| kappa_j / sum_j W V_j |G_j| (valid j, self too)."""
        P = ti.static(self.s.state.P)
        if ti.static(self.smooth):
            if self.same_face(i, j):
                wgt = self.s.W(r, i, j, self.hk) * self.s.vol(j) * P[j].gmag
                ret[self.k + 2] += wgt * P[j].kappa
                ret[self.k + 3] += wgt

    @ti.func
    def outer_pair(self, i, j, d, r, dwr, grad, ret: ti.template()):
        P = ti.static(self.s.state.P)
        if P[i].phase != P[j].phase:
            g = surface_tension.force_pair(
                self.s.vol(i), self.s.vol(j), ti.cast(P[i].phase, float),
                ti.cast(P[j].phase, float), P[i].rho, P[j].rho, grad, self.hu_adams)
            gk = g
            if ti.static(self.pair_kappa):  # the curvature pass's values, before smoothing
                gk = g * surface_tension.pair_curvature(P[i].kappa, P[j].kappa,
                                                        P[j].n.norm_sqr() > 0.0)
            ret[self.k] += gk[0]
            ret[self.k + 1] += gk[1]
            if ti.static(self.pair_normal):
                ret[self.k + 4] += g[0]
                ret[self.k + 5] += g[1]

    @ti.func
    def outer_finish(self, i, ret: ti.template()):
        """f_i = sigma kappa_i / V_i * CSF sum (eq. 16, third term); the new kappa waits in aux
        until every particle has read the old one."""
        P = ti.static(self.s.state.P)
        kappa = P[i].kappa
        if ti.static(self.smooth):
            kappa = 0.0
            if P[i].gmag > 0.0 and ret[self.k + 3] > 0.0:
                kappa = ret[self.k + 2] / ret[self.k + 3]
        P[i].aux = kappa
        scale = kappa
        if ti.static(self.pair_kappa):
            scale = 1.0  # the pair terms carry their curvature
        s = ti.Vector([ret[self.k], ret[self.k + 1]])
        if ti.static(self.pair_normal):
            s = surface_tension.along(s, ti.Vector([ret[self.k + 4], ret[self.k + 5]]))
        P[i].f = self.s.inputs[0] * scale / self.s.vol(i) * s
        self.fs[i] = P[i].f
        self.s.power_csf[None] += P[i].m * P[i].f.dot(P[i].u)

    @ti.func
    def outer_commit(self, i):
        P = ti.static(self.s.state.P)
        P[i].kappa = P[i].aux

    @ti.kernel
    def remove_net_force(self):
        """Remove the net CSF force: over a closed interface sigma kappa n integrates to zero
        (kappa n = dt/ds), but the discrete sum does not where the curvature varies (a merged
        drop of unequal parents drifts at 0.034 U). The viscous term conserves momentum pairwise,
        so sum m_i f_i is the CSF's net force F; particle i takes -F m_i |G_i| / sum m |G|."""
        P = ti.static(self.s.state.P)
        self.net[None] = ti.Vector.zero(SUM, 3)
        for i in range(self.s.state.n_active[None]):
            self.net[None] += ti.cast(P[i].m * ti.Vector([P[i].f[0], P[i].f[1], P[i].gmag]),
                                      SUM)
        for i in range(self.s.state.n_active[None]):
            net = self.net[None]
            if net[2] > 0.0:
                df = ti.cast(P[i].gmag / net[2] * ti.Vector([net[0], net[1]]), float)
                P[i].f -= df
                self.fs[i] -= df
                self.s.power_csf[None] -= P[i].m * df.dot(P[i].u)


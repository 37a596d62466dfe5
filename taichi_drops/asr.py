"""Adaptive spatial resolution (SPH-ASR; paper section II.B, docs/method.md §9), in Taichi kernels.

One call of :meth:`Adapter.adapt` (every ``asr_interval`` outer steps, on a freshly sorted grid):

1. interface particles: liquid with a gas particle in the cells within its support;
2. distance d_i of every gas particle to the nearest interface particle (brute force over the
   compacted interface list; it replaces the paper's band-by-band propagation, same bands);
3. band k_i and reference spacing dS_i = min(dS_0 C_r^k, dS_max) (eq. 19), reference mass
   m_r = rho_0 dS_i^2 (eq. 20); the liquid keeps dS_0 (paper Fig. 3). The smoothing length is a
   field of the distance (:meth:`Adapter.ramp_h`, a continuous interpolation of eq. 19), so
   neighbours' h differ by a few per cent and the search reach bound hr stays local; the density
   re-initialisation divides by the lattice sum at each particle's own h/sqrt(V);
4. merge (eqs. 23-24) of mutual nearest pairs of light gas particles (m/m_r < gamma_m), at the
   centre of mass with the summed mass, momentum and volume;
5. split (eqs. 21-22) of heavy gas particles (m/m_r > gamma_s) into two daughters at
   r +/- (lambda/2) dS e, e perpendicular to the nearest same-phase neighbour; a daughter takes
   a free slot of the pool (atomic counter; the overflow flag is raised instead of writing past
   the end, and the host grows the pool first when it sees the count would not fit);
6. compaction of the pool (merged-away records removed).
Mass, momentum and volume are conserved by every event (to round-off). Physics only: no IO.

Thin liquid (``thin_levels`` > 0, with or without the gas bands): a liquid particle's reference
mass follows the local thickness H of the liquid round it, measured gas to gas: the nearest gas
particle at a, the nearest in the opposite cone (half-angle 25 degrees: a rim or a drop
thicker than the bound is not read as thin along a chord) at b, H = a + b - dS_0 (the gas
centres sit half a gas spacing outside the surfaces). Where H < N dS_l (N = ``thin_across``
particles of level l, dS_l = dS_0 / sqrt(2)^l) the particle is split, level by level up to
``thin_levels``; where even H / 1.3 needs no finer level, pairs of the same drop and level
merge back. Gas enclosed by liquid (a trapped bubble) is not counted as a surface. The liquid's
h is h_factor sqrt(m / rho_0). docs/method.md §9.1.
"""

import taichi as ti

from .bands import fine_offset
from .config import Config
from .sph import shift
from .sph.kernel import SUPPORT, dw_bar, w
from .sph.neighbors import CellGrid, min_image
from .state import GAS, LIQUID, SUM, ParticleState

NONE, SPLIT, MERGE, DEAD, DONE = 0, 1, 2, 3, 4  # values of the record's ``flag``
# thin liquid: the levels halve the mass exactly, so a merge threshold between 0.5 and 1 (the
# gas's gamma_m = 0.5 would miss an exact half) and the split threshold gamma_s suit any level
LIQUID_GAMMA_M = 0.7
IFACE_CHUNK = 32  # interface points per bounding box in the distance search
THIN_HYSTERESIS = 1.3  # merge back only where the liquid is this much thicker than needed
THIN_CONE_COS = 0.9  # cosine of the half-angle of the cone across the liquid (25 degrees)
# gas with more than this share of liquid (by volume) round it is enclosed (a bubble of a few
# particles, the remnant of the gas film at contact): it does not make the liquid round it thin
THIN_ENCLOSED = 0.8


@ti.data_oriented
class Adapter:
    def __init__(self, cfg: Config, state: ParticleState, grid: CellGrid):
        self.cfg = cfg
        self.state = state
        self.grid = grid
        self.ds0 = cfg.dx
        self.K = float(cfg.asr_k)
        self.cr = float(cfg.asr_cr)
        self.ds_max = float(cfg.asr_ds_max)
        self.offset = float(fine_offset(cfg))
        self.hf = float(cfg.h_factor)
        self.gs = float(cfg.asr_gamma_s)
        self.gm = float(cfg.asr_gamma_m)
        self.lam = float(cfg.asr_lambda)
        self.rho_g = float(cfg.rho_gas)
        self.gas_bands = bool(cfg.asr)  # off: the gas keeps dS_0 (thin-liquid refinement only)
        self.thin = int(cfg.thin_levels)
        self.thin_n = float(cfg.thin_across)
        # the gas round refined liquid refined with it (thin_gas): to the liquid's level within
        # one base support (2 h_0) of it, one level coarser within two; merged back with the
        # same 1.3 hysteresis on those distances
        self.thin_gas = bool(cfg.thin_gas) and self.thin > 0
        self.m0_gas = self.rho_g * self.ds0 * self.ds0
        self.gas_r = SUPPORT * self.hf * self.ds0
        # reach of the thickness search: H up to THIN_HYSTERESIS N dS_0, in units of the
        # finest h (the pair test of for_each_within scales with max(h_i, h_j))
        self.thin_r = (THIN_HYSTERESIS * self.thin_n + 1.0) * self.ds0
        h_finest = self.hf * self.ds0 / 2.0 ** (0.5 * self.thin)
        self.thin_scale = self.thin_r / (2.0 * h_finest)
        self.side_scale = self.hf * self.ds0 / h_finest  # reach 2 h_0: the gas round i
        self.gas_scale = 2.0 * THIN_HYSTERESIS * self.gas_r / (2.0 * h_finest)
        # hr_i bounds h_j over every j with r_ij < 2 S h_j: S = 1 + skin covers the relative
        # drift of neighbours until the next call (the surface passes reach 2 solver.hs
        # h only at the interface, where h is uniform, and the kernel tail they could miss there
        # is below 1e-3 of W(0))
        self.S = 1.0 + float(cfg.skin)
        cap = state.capacity
        self.iface = ti.Vector.field(2, float, cap)
        self.n_iface = ti.field(ti.i32, ())
        # bounding box of each run of IFACE_CHUNK interface points: the distance search skips
        # every run whose box is farther than the nearest point found (the same minimum)
        self.chunk_lo = ti.Vector.field(2, float, cap // IFACE_CHUNK + 1)
        self.chunk_hi = ti.Vector.field(2, float, cap // IFACE_CHUNK + 1)
        self.partner = ti.field(ti.i32, cap)
        self.sep = ti.Vector.field(2, float, cap)
        self.counts = ti.field(ti.i32, 4)  # splits wanted, splits done, merges, live records
        # thin liquid: the local thickness H of a liquid particle [D]; of a gas particle, the
        # liquid share (by volume) round it (enclosed gas: THIN_ENCLOSED)
        self.thick = ti.field(float, cap)
        self.ke_loss = ti.field(SUM, ())
        if self.thin_gas:  # per gas particle: the level to split to, the level to merge to
            self.gas_lv = ti.Vector.field(2, float, cap)

    # ---- eq. 19-20 in kernels -----------------------------------------------------------
    @ti.func
    def band_spacing(self, d):
        """Eq. (19): dS_k = C_r^k dS_0, k = floor(log_Cr(1 + d' (C_r - 1)/(K dS_0))), capped;
        d' = d - offset, so that band 0 is asr_fine spacings wide."""
        x = 1.0 + ti.max(d - self.offset, 0.0) * (self.cr - 1.0) / (self.K * self.ds0)
        k = ti.floor(ti.log(x) / ti.log(self.cr))
        return ti.min(self.ds0 * ti.pow(self.cr, k), self.ds_max)

    @ti.func
    def ramp_h(self, d):
        """h = h_factor max(dS_0, s(d)/sqrt(C_r)), s(d) = dS_0 + d' (C_r - 1)/K: the continuous
        interpolation of eq. 19 (s = dS_k at the inner edge of band k), taken through each band's
        geometric middle, so h/dS stays within h_factor C_r^(+-1/2)."""
        s = (self.ds0 + ti.max(d - self.offset, 0.0) * (self.cr - 1.0) / self.K) / ti.sqrt(self.cr)
        return self.hf * ti.min(ti.max(s, self.ds0), self.ds_max)

    # ---- 1-2: interface list and distance ------------------------------------------------
    @ti.kernel
    def _interface_list(self):
        P = ti.static(self.state.P)
        self.n_iface[None] = 0
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID and self.grid.other_phase_near(i, 1.0):
                k = ti.atomic_add(self.n_iface[None], 1)
                self.iface[k] = P[i].x
        n = self.n_iface[None]
        for c in range((n + IFACE_CHUNK - 1) // IFACE_CHUNK):
            lo = self.iface[c * IFACE_CHUNK]
            hi = lo
            for k in range(c * IFACE_CHUNK + 1, ti.min((c + 1) * IFACE_CHUNK, n)):
                lo = ti.min(lo, self.iface[k])
                hi = ti.max(hi, self.iface[k])
            self.chunk_lo[c] = lo
            self.chunk_hi[c] = hi

    @ti.func
    def _nearest_interface(self, x):
        """Squared distance from x to the nearest interface point (periodic box): first the
        first point of every run, then the points of the runs whose bounding box is nearer
        than the best so far (a lower bound per axis: the nearest image of the box's centre,
        less its half width). Exactly the minimum over all points, at a fraction of them."""
        n = self.n_iface[None]
        nc = (n + IFACE_CHUNK - 1) // IFACE_CHUNK
        d2 = 1e30
        for c in range(nc):
            s = min_image(x - self.iface[c * IFACE_CHUNK], self.grid.box)
            d2 = ti.min(d2, s.dot(s))
        for c in range(nc):
            half = 0.5 * (self.chunk_hi[c] - self.chunk_lo[c])
            off = min_image(x - 0.5 * (self.chunk_hi[c] + self.chunk_lo[c]), self.grid.box)
            gap = ti.max(ti.abs(off) - half, 0.0)
            if gap.dot(gap) < d2:
                for k in range(c * IFACE_CHUNK + 1, ti.min((c + 1) * IFACE_CHUNK, n)):
                    s = min_image(x - self.iface[k], self.grid.box)
                    d2 = ti.min(d2, s.dot(s))
        return d2

    @ti.kernel
    def _distance_and_bands(self):
        """Distance d to the interface (0 for liquid), then h, m_r and a first reach bound."""
        P = ti.static(self.state.P)
        big = 1e30
        g = (self.cr - 1.0) / self.K * self.hf / ti.sqrt(self.cr)  # dh/dd on the ramp
        for i in range(self.state.n_active[None]):
            d = 0.0
            if P[i].phase == GAS:
                if ti.static(self.gas_bands):
                    d = ti.sqrt(ti.min(big, self._nearest_interface(P[i].x)))
                ds = self.band_spacing(d)
                P[i].mr = self.rho_g * ds * ds
                P[i].h = self.ramp_h(d)
                if ti.static(self.thin_gas):
                    if self._refined_gas(i):
                        P[i].h = self.hf * ti.sqrt(P[i].m / P[i].rho0)
            elif ti.static(self.thin):
                P[i].mr = P[i].m  # set by _liquid_targets before a classification
                P[i].h = self.hf * ti.sqrt(P[i].m / P[i].rho0)
            else:
                P[i].mr = self.ds0 * self.ds0  # rho_L = 1
                P[i].h = self.hf * self.ds0
            # h_j <= hf dS_0 + g (d_i + 2 S h_j) for every j with r < 2 S h_j (d 1-Lipschitz)
            hb = self.hf * self.ds0 + g * d
            P[i].hr = ti.min(hb / (1.0 - 2.0 * self.S * g), self.hf * self.ds_max)

    @ti.func
    def _t_reach(self, i, j, d, r, ret: ti.template()):
        if r < 2.0 * self.S * self.state.P[j].h:
            ret = ti.max(ret, self.state.P[j].h)

    @ti.kernel
    def _tighten_reach(self):
        """hr_i = the largest h_j within 2 S h_j of i (found with the first bound)."""
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            hm = P[i].h
            self.grid.for_each_within(i, ti.static(self.S), self._t_reach, hm)
            P[i].aux = hm
        for i in range(self.state.n_active[None]):
            P[i].hr = P[i].aux

    # ---- thin liquid: thickness and reference masses ---------------------------------------
    @ti.func
    def _t_gas_side(self, i, j, d, r, ret: ti.template()):
        """ret = (distance of the nearest gas particle; sum W d, sum W r) over the gas within
        the support of dS_0 (d = x_i - x_j): the side the gas is on, smoothed over a lattice
        step of the surface."""
        if self.state.P[j].phase == GAS and self.thick[j] <= THIN_ENCLOSED:
            if r < SUPPORT * self.hf * self.ds0:
                if r < ret[0]:
                    ret[0] = r
                    ret[4] = self._gas_spacing(j)
                wgt = w(r, self.hf * self.ds0)
                ret[1] += wgt * d[0]
                ret[2] += wgt * d[1]
                ret[3] += wgt * r

    @ti.func
    def _t_gas_opposite(self, i, j, d, r, ret: ti.template()):
        """ret[0] = distance of the nearest gas particle in the cone (half-angle 25 degrees)
        round ret[1:3] (the unit vector from the gas side through i)."""
        if self.state.P[j].phase == GAS and self.thick[j] <= THIN_ENCLOSED and r < ret[0]:
            if -d[0] * ret[1] - d[1] * ret[2] > THIN_CONE_COS * r:
                ret[0] = r
                ret[3] = self._gas_spacing(j)

    @ti.func
    def _refined_gas(self, i):
        """Gas split below the base mass rho_G dS_0^2 round thin liquid (thin_gas)."""
        return self.state.P[i].m < 0.99 * self.m0_gas

    @ti.func
    def _gas_spacing(self, j):
        """The spacing of gas particle j: dS_0, or its own where the gas is refined with the
        liquid (thin_gas: the gas centres then sit half of that outside the surface)."""
        s = self.ds0
        if ti.static(self.thin_gas):
            s = ti.min(self.ds0, ti.sqrt(self.state.P[j].m / self.state.P[j].rho0))
        return s

    @ti.func
    def _t_to_gas(self, i, j, d, r, ret: ti.template()):
        """Refined liquid i (level ret) gives gas j the level it needs to split to and the
        level it may merge back to: ret, one less per gas_r (per 1.3 gas_r for the merge) of
        distance. Scattered from the few refined liquid particles, not gathered by every gas
        particle over the wide reach."""
        if self.state.P[j].phase == GAS and r < 2.0 * THIN_HYSTERESIS * self.gas_r:
            ti.atomic_max(self.gas_lv[j][0], ret - ti.floor(r / self.gas_r))
            ti.atomic_max(self.gas_lv[j][1], ret - ti.floor(r / (THIN_HYSTERESIS * self.gas_r)))

    @ti.func
    def _t_liquid_share(self, i, j, d, r, ret: ti.template()):
        """(liquid volume, volume) of the neighbours: by volume, as refined liquid particles
        are smaller and more."""
        P = ti.static(self.state.P)
        v = P[j].m / P[j].rho
        ret += ti.Vector([v * ti.cast(P[j].phase == LIQUID, float), v])

    @ti.func
    def _t_liquid_mean(self, i, j, d, r, ret: ti.template()):
        if self.state.P[j].phase == LIQUID:
            ret += ti.Vector([ti.min(self.thick[j], self.thin_r), 1.0])

    @ti.func
    def _level(self, H):
        """The thin-liquid level that puts N particles across a thickness H (0 ... thin)."""
        lv = 0
        if H < self.thin_n * self.ds0:
            lv = self.thin
            if H > 0.0:
                lv = ti.min(lv, ti.cast(ti.ceil(2.0 * ti.log(self.thin_n * self.ds0 / H)
                                                / ti.log(2.0) - 1e-9), ti.i32))
        return lv

    @ti.kernel
    def _liquid_targets(self):
        """H of every liquid particle, then its reference mass: the level H needs where the
        particle is coarser, the level H / 1.3 needs where it is finer, else its own mass.
        H is the mean over the liquid within the support of the gas-to-gas thickness (capped
        at the search reach): one particle standing out of a surface has gas on two sides,
        but its neighbours do not. Enclosed gas (THIN_ENCLOSED) is not counted."""
        P = ti.static(self.state.P)
        R = self.thin_r
        for i in range(self.state.n_active[None]):  # gas: the liquid share round it
            if P[i].phase == GAS:
                share = ti.Vector([0.0, 0.0])
                self.grid.for_each(i, self._t_liquid_share, share)
                self.thick[i] = share[0] / share[1]
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID:
                H = R
                side = ti.Vector([R, 0.0, 0.0, 0.0, self.ds0])
                self.grid.for_each_within(i, ti.static(self.side_scale), self._t_gas_side, side)
                a = side[0]
                g = ti.Vector([side[1], side[2]])
                # with no gas within the support (side[3] = 0) i is in the liquid's core, which
                # is at least two supports (5 spacings) thick: H stays R
                if side[3] > 0.0:
                    if g.norm() <= 0.1 * side[3]:
                        H = 2.0 * a - side[4]  # gas on both sides alike: i is in the middle
                    else:
                        opp = ti.Vector([R, g[0] / g.norm(), g[1] / g.norm(), self.ds0])
                        self.grid.for_each_within(i, ti.static(self.thin_scale),
                                                  self._t_gas_opposite, opp)
                        if opp[0] < R:
                            H = a + opp[0] - 0.5 * (side[4] + opp[3])
                self.thick[i] = H
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID:
                acc = ti.Vector([0.0, 0.0])
                self.grid.for_each(i, self._t_liquid_mean, acc)
                P[i].aux = acc[0] / acc[1]
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID:
                H = P[i].aux
                self.thick[i] = H
                m0 = self.ds0 * self.ds0 * P[i].rho0
                mr_split = m0 / ti.pow(2.0, ti.cast(self._level(H), float))
                mr_merge = m0 / ti.pow(2.0, ti.cast(self._level(H / THIN_HYSTERESIS), float))
                P[i].mr = P[i].m
                if P[i].m / mr_split > self.gs:
                    P[i].mr = mr_split
                elif P[i].m / mr_merge < LIQUID_GAMMA_M:
                    P[i].mr = mr_merge
        if ti.static(self.thin_gas):
            for i in range(self.state.n_active[None]):
                self.gas_lv[i] = ti.Vector([0.0, 0.0])
            for i in range(self.state.n_active[None]):
                if P[i].phase == LIQUID:
                    lv = ti.round(ti.log(P[i].rho0 * self.ds0 * self.ds0 / P[i].mr) / ti.log(2.0))
                    if lv > 0.0:
                        self.grid.for_each_within(i, ti.static(self.gas_scale), self._t_to_gas, lv)
            for i in range(self.state.n_active[None]):
                if P[i].phase == GAS:
                    band = P[i].mr  # the band's reference mass (_distance_and_bands)
                    lv = self.gas_lv[i]
                    mr_split = self.m0_gas / ti.pow(2.0, lv[0])
                    mr_merge = self.m0_gas / ti.pow(2.0, lv[1])
                    if lv[0] > 0.0 and P[i].m / mr_split > self.gs:
                        P[i].mr = mr_split
                    elif self._refined_gas(i):  # merge back or stay
                        P[i].mr = P[i].m
                        if lv[1] <= 0.0:
                            mr_merge = band
                        if P[i].m / mr_merge < LIQUID_GAMMA_M:
                            P[i].mr = mr_merge

    # ---- 3: classification -------------------------------------------------------------
    @ti.kernel
    def _classify(self):
        P = ti.static(self.state.P)
        self.counts[0] = 0
        for i in range(self.state.n_active[None]):
            P[i].flag = NONE
            if P[i].phase == GAS or ti.static(self.thin > 0):
                ratio = P[i].m / P[i].mr
                gm = self.gm
                if P[i].phase == LIQUID:
                    gm = LIQUID_GAMMA_M
                elif ti.static(self.thin_gas):
                    if self._refined_gas(i):  # exact halves merge back
                        gm = LIQUID_GAMMA_M
                if ratio > self.gs:
                    P[i].flag = SPLIT
                    ti.atomic_add(self.counts[0], 1)
                elif ratio < gm:
                    P[i].flag = MERGE

    @ti.func
    def _t_nearest(self, i, j, d, r, ret: ti.template()):
        """ret = (r, j, d_x, d_y) of the nearest eligible neighbour: same phase (and same drop
        of origin for the liquid); for a merge candidate, another merge candidate (in the
        liquid one of the same level, so that the masses stay dS_0^2 / 2^l)."""
        P = ti.static(self.state.P)
        if j != i and P[j].phase == P[i].phase and P[j].tag == P[i].tag and r < ret[0]:
            if P[i].flag != MERGE or (P[j].flag == MERGE and (
                    P[i].phase == GAS or ti.abs(P[i].m - P[j].m) < 1e-6 * P[i].m)):
                ret = ti.Vector([r, ti.cast(j, float), d[0], d[1]])

    @ti.kernel
    def _propose(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            self.partner[i] = -1
            if P[i].flag == SPLIT or P[i].flag == MERGE:
                best = ti.Vector([1e30, -1.0, 0.0, 0.0])
                self.grid.for_each(i, self._t_nearest, best)
                self.partner[i] = ti.cast(best[1], ti.i32)
                self.sep[i] = ti.Vector([best[2], best[3]])

    # ---- 4: merge (eqs. 23-24) -----------------------------------------------------------
    @ti.kernel
    def _merge(self):
        P = ti.static(self.state.P)
        self.counts[2] = 0
        for i in range(self.state.n_active[None]):
            j = self.partner[i]
            if P[i].flag == MERGE and j > i:
                if self.partner[j] == i and (P[i].m + P[j].m) / P[i].mr < self.gs:
                    mi, mj = P[i].m, P[j].m
                    m = mi + mj
                    dx = min_image(P[j].x - P[i].x, self.grid.box)
                    vol = mi / P[i].rho + mj / P[j].rho
                    du = P[i].u - P[j].u
                    self.ke_loss[None] += 0.5 * mi * mj / m * du.dot(du)
                    P[i].x = P[i].x + mj / m * dx  # eq. (24): centre of mass
                    P[i].u = (mi * P[i].u + mj * P[j].u) / m  # momentum conserved
                    P[i].drho = (mi * P[i].drho + mj * P[j].drho) / m
                    P[i].m = m  # eq. (23)
                    P[i].rho = m / vol  # volume conserved
                    P[i].flag = DONE
                    P[j].flag = DEAD
                    ti.atomic_add(self.counts[2], 1)

    # ---- 5: split (eqs. 21-22) -----------------------------------------------------------
    @ti.kernel
    def _split(self):
        P = ti.static(self.state.P)
        n = self.state.n_active[None]
        cap = self.state.capacity
        self.counts[1] = 0
        for i in range(n):
            if P[i].flag == SPLIT:
                k = ti.atomic_add(self.counts[1], 1)
                slot = n + k
                if slot < cap:
                    s = self.sep[i]
                    e = ti.Vector([1.0, 0.0])
                    if s.norm() > 0.0:
                        e = ti.Vector([-s[1], s[0]]) / s.norm()  # perpendicular to r_iq
                    if ti.static(self.thin > 0):
                        nv = P[i].n
                        if (P[i].phase == LIQUID or ti.static(self.thin_gas)) and nv.norm() > 0.5:
                            e = ti.Vector([-nv[1], nv[0]])  # along the surface, not out of it
                    ds = ti.sqrt(P[i].m / P[i].rho)
                    off = 0.5 * self.lam * ds * e  # eq. (22)
                    P[i].m *= 0.5  # eq. (21)
                    P[i].flag = DONE
                    P[slot] = P[i]
                    P[slot].x = P[i].x - off
                    P[slot].pid = self.state.next_pid[None] + k
                    P[i].x += off
                else:
                    self.state.overflow[None] = 1
        done = ti.min(self.counts[1], cap - n)
        self.state.n_active[None] = n + done
        self.state.next_pid[None] += done

    # ---- 6: compaction -------------------------------------------------------------------
    @ti.kernel
    def _compact(self):
        P = ti.static(self.state.P)
        S = ti.static(self.state.scratch)
        self.counts[3] = 0
        for i in range(self.state.n_active[None]):
            if P[i].flag != DEAD:
                k = ti.atomic_add(self.counts[3], 1)
                S[k] = P[i]
        self.state.n_active[None] = self.counts[3]
        for k in range(self.state.n_active[None]):
            P[k] = S[k]
            P[k].flag = NONE

    # ---- host driver ---------------------------------------------------------------------
    def resolve(self) -> None:
        """Steps 1-3 without events: distances, bands, h, m_r and the search reach bound."""
        self.grid.rebuild()
        if self.gas_bands:
            self._interface_list()
        self._distance_and_bands()
        self._tighten_reach()

    def adapt(self) -> dict[str, int] | None:
        """One adaptation call. Returns the event counts, or None (nothing done) when the
        splits would not fit in the pool: the caller grows it and calls again."""
        self.resolve()
        if self.thin:
            self._liquid_targets()
        self._classify()
        wanted = int(self.counts[0])
        if self.state.n + wanted > self.state.capacity:
            self.need = self.state.n + wanted
            return None
        self._propose()
        self._merge()
        self._split()
        self._compact()
        c = self.counts.to_numpy()
        self.resolve()  # new particles get their h, m_r and reach at once
        return dict(split=int(c[1]), merge=int(c[2]), n=int(c[3]))

    # ---- initial relaxation of the gas layout ----------------------------------------------
    @ti.func
    def _t_shift(self, i, j, d, r, ret: ti.template()):
        if r > 0.0:
            P = ti.static(self.state.P)
            ret += shift.shift_pair(P[j].m / P[j].rho0,
                                    dw_bar(r, P[i].h, P[j].h) / r * d)

    @ti.kernel
    def _relax_step(self, coeff: float):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            s = ti.Vector([0.0, 0.0])
            if P[i].phase == GAS:
                self.grid.for_each(i, self._t_shift, s)
            P[i].dr = -coeff * P[i].h * P[i].h * s
        for i in range(self.state.n_active[None]):
            step = P[i].dr
            lim = 0.1 * P[i].h  # keep each move small against the spacing
            if step.norm() > lim:
                step *= lim / step.norm()
            P[i].x += step

    def relax(self, iterations: int, coeff: float = 0.2) -> None:
        """Even out a freshly generated gas layout with the liquid frozen: position shifts only
        (no physics), with adaptation every few iterations."""
        for k in range(iterations):
            if k % 10 == 0:
                self.adapt()
            self.grid.rebuild()
            self._relax_step(coeff)
        self.adapt()

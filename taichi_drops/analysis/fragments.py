"""Liquid fragments: connected components of liquid particles, labelled and reduced in Taichi.

Two liquid particles are linked when closer than ``link`` times the larger of their spacings
sqrt(m/rho0). Labels propagate by min-label exchange with pointer jumping until nothing
changes; each fragment's sums (count, mass, area, first moments, momentum, kinetic energy and
mass per drop of origin) are then accumulated on the device by atomic adds into the slot of
its root, so only one short row per fragment comes back to the host.

The same pass structure gives the gas pressure in the gap between the drops (paper Fig. 7):
the largest pressure of a gas particle that has liquid of both drops within its support.
"""

from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..sph.kernel import SUPPORT
from ..sph.neighbors import CellGrid, min_image
from ..state import GAS, LIQUID, SUM, ParticleState

NSUM = 10  # count, mass, area, m dx, m dy, m ux, m uy, m |u|^2, mass of drop 1, of drop 2


@dataclass
class Fragment:
    mass: float
    area: float  # sum of m/rho [D^2]
    n: int
    centroid: np.ndarray
    velocity: np.ndarray
    composition: dict[int, float]  # drop tag -> mass fraction
    ke_internal: float = 0.0  # kinetic energy in the fragment's own frame [rho_L U^2 D^2]
    # the liquid it holds in particles of the base resolution (mass / m_base; thin-liquid
    # refinement makes particles lighter, so the debris rule counts this, not n)
    size: float = 0.0

    def row(self) -> dict:
        return dict(mass=self.mass, area=self.area, n=self.n, size=self.size,
                    centroid=self.centroid.tolist(),
                    velocity=self.velocity.tolist(), composition=self.composition,
                    ke_internal=self.ke_internal)


@ti.data_oriented
class FragmentLabeler:
    def __init__(self, state: ParticleState, grid: CellGrid, link: float = 1.5,
                 m_base: float = 0.0):
        """``m_base``: the mass of a liquid particle at the base resolution (0: sizes are
        particle counts)."""
        self.state = state
        self.m_base = float(m_base)
        self.grid = grid
        self.link = float(link)
        self.changed = ti.field(ti.i32, ())
        self.sums = ti.Vector.field(NSUM, SUM, state.capacity)
        self.gap_p = ti.field(float, ())
        self.gap_n = ti.field(ti.i32, ())

    @ti.kernel
    def _init(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            P[i].label = i if P[i].phase == LIQUID else -1

    @ti.func
    def _t_link(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.state.P)
        if P[j].phase == LIQUID:
            sp = ti.max(ti.sqrt(P[i].m / P[i].rho0), ti.sqrt(P[j].m / P[j].rho0))
            if r < self.link * sp:
                ret = ti.min(ret, P[j].label)

    @ti.kernel
    def _sweep(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID:
                lab = P[i].label
                self.grid.for_each(i, self._t_link, lab)
                lab = ti.min(lab, P[lab].label)  # pointer jump
                if lab < P[i].label:
                    P[i].label = lab
                    self.changed[None] = 1

    def label(self, max_sweeps: int = 10000) -> None:
        """Label the fragments; the grid must be current (the record order of its rebuild)."""
        self._init()
        for _ in range(max_sweeps):
            self.changed[None] = 0
            self._sweep()
            if self.changed[None] == 0:
                break

    @ti.kernel
    def _reduce(self):
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            self.sums[i] = ti.Vector.zero(float, NSUM)
        for i in range(self.state.n_active[None]):
            if P[i].phase == LIQUID:
                root = P[i].label
                m = P[i].m
                d = min_image(P[i].x - P[root].x, self.grid.box)  # offset from the root
                u = P[i].u
                t1 = ti.cast(P[i].tag == 1, float)
                t2 = ti.cast(P[i].tag == 2, float)
                self.sums[root] += ti.Vector([1.0, m, m / P[i].rho, m * d[0], m * d[1],
                                              m * u[0], m * u[1], m * u.norm_sqr(), m * t1,
                                              m * t2])

    def fragments(self) -> list["Fragment"]:
        """Label, reduce, and return the fragments, largest first (grid must be current)."""
        self.label()
        self._reduce()
        n = self.state.n
        s = self.sums.to_numpy()[:n].astype(np.float64)
        roots = np.flatnonzero(s[:, 0] > 0)
        if len(roots) == 0:
            return []
        s = s[roots]
        x0 = self.state.P.x.to_numpy()[roots].astype(np.float64)
        L = np.array([self.grid.box[0], self.grid.box[1]], dtype=float)
        mass = s[:, 1]
        cen = x0 + s[:, 3:5] / mass[:, None]
        cen -= L * np.floor(cen / L)
        vel = s[:, 5:7] / mass[:, None]
        ke_int = 0.5 * (s[:, 7] - mass * (vel**2).sum(1))
        size = mass / self.m_base if self.m_base > 0 else s[:, 0]
        out = [Fragment(float(mass[k]), float(s[k, 2]), int(s[k, 0] + 0.5), cen[k], vel[k],
                        {1: float(s[k, 8] / mass[k]), 2: float(s[k, 9] / mass[k])},
                        float(max(ke_int[k], 0.0)), float(size[k])) for k in range(len(roots))]
        return sorted(out, key=lambda f: -f.mass)

    # --------------------------------------------------------------------------------------
    @ti.func
    def _t_drops(self, i, j, d, r, ret: ti.template()):
        P = ti.static(self.state.P)
        if P[j].phase == LIQUID and r < SUPPORT * ti.max(P[i].h, P[j].h):
            if P[j].tag == 1:
                ret[0] = 1
            if P[j].tag == 2:
                ret[1] = 1

    @ti.kernel
    def _gap(self):
        P = ti.static(self.state.P)
        self.gap_p[None] = -1e30
        self.gap_n[None] = 0
        for i in range(self.state.n_active[None]):
            if P[i].phase == GAS and P[i].near:
                seen = ti.Vector([0, 0])
                self.grid.for_each(i, self._t_drops, seen)
                if seen[0] == 1 and seen[1] == 1:
                    ti.atomic_max(self.gap_p[None], P[i].p)
                    ti.atomic_add(self.gap_n[None], 1)

    def gap_pressure(self) -> tuple[float, int]:
        """Largest gas pressure among gas particles with liquid of both drops in their support
        (the film between the drops), and how many such particles there are (0: no gap)."""
        self._gap()
        n = int(self.gap_n[None])
        return (float(self.gap_p[None]) if n else float("nan")), n

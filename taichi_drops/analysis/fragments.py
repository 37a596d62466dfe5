"""Liquid fragments: connected components of liquid particles, labelled in Taichi.

Two liquid particles are linked when closer than ``link`` times the larger of their spacings
sqrt(m/rho0). Labels propagate by min-label exchange with pointer jumping until nothing
changes; per-fragment sums are then reduced on the host with numpy (no per-particle loops).
"""

from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..sph.neighbors import CellGrid
from ..state import LIQUID, ParticleState


@dataclass
class Fragment:
    mass: float
    area: float  # sum of m/rho [D^2]
    n: int
    centroid: np.ndarray
    velocity: np.ndarray
    composition: dict[int, float]  # drop tag -> mass fraction


@ti.data_oriented
class FragmentLabeler:
    def __init__(self, state: ParticleState, grid: CellGrid, link: float = 1.5):
        self.state = state
        self.grid = grid
        self.link = float(link)
        self.changed = ti.field(ti.i32, ())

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

    def label(self, max_sweeps: int = 10000) -> np.ndarray:
        """Label the fragments (grid must be current); returns the labels of live particles."""
        self._init()
        for _ in range(max_sweeps):
            self.changed[None] = 0
            self._sweep()
            if self.changed[None] == 0:
                break
        return self.state.snapshot(("label",))["label"]


def fragments(snap: dict[str, np.ndarray], box: tuple[float, float]) -> list[Fragment]:
    """Per-fragment mass, size, centroid (periodic), velocity and composition, largest first."""
    liq = snap["phase"] == LIQUID
    lab, m, x, u, tag = (snap[k][liq] for k in ("label", "m", "x", "u", "tag"))
    vol = m / snap["rho"][liq]
    roots, inv = np.unique(lab, return_inverse=True)
    L = np.asarray(box, dtype=float)
    # reference point per fragment: one of its particles; offsets use the minimum image
    first = np.zeros(len(roots), dtype=int)
    first[inv[::-1]] = np.arange(len(lab))[::-1]
    ref = x[first]
    d = x - ref[inv]
    d -= L * np.round(d / L)
    k = len(roots)
    mass = np.bincount(inv, m, k)
    area = np.bincount(inv, vol, k)
    cnt = np.bincount(inv, minlength=k)
    cen = ref + np.stack([np.bincount(inv, m * d[:, a], k) for a in (0, 1)], 1) / mass[:, None]
    cen -= L * np.floor(cen / L)
    vel = np.stack([np.bincount(inv, m * u[:, a], k) for a in (0, 1)], 1) / mass[:, None]
    tags = np.unique(tag)
    comp = {int(t): np.bincount(inv, m * (tag == t), k) / mass for t in tags}
    out = [Fragment(float(mass[f]), float(area[f]), int(cnt[f]), cen[f], vel[f],
                    {t: float(c[f]) for t, c in comp.items()}) for f in range(k)]
    return sorted(out, key=lambda f: -f.mass)

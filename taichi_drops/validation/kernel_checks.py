"""Kernel and neighbour-search properties (the building blocks, tested by their properties).

- the Yang-Liu kernel integrates to 1 in 2D (midpoint quadrature, and in Taichi);
- the symmetric gradient (eq. 14) is antisymmetric for unequal h: grad_i W_ij = -grad_j W_ji;
- the cell search finds exactly the brute-force pairs r < 2 max(h_i, h_j) in a periodic box.
"""

import numpy as np
import taichi as ti

from ..sph.kernel import dw_bar, lattice_sum, w, w_np
from ..sph.neighbors import CellGrid
from ..state import ParticleState
from . import Result


def integral_numpy(n: int = 801) -> float:
    g = np.linspace(-2.0, 2.0, n + 1)
    c = 0.5 * (g[1:] + g[:-1])
    xx, yy = np.meshgrid(c, c)
    return float(w_np(np.hypot(xx, yy), 1.0).sum() * (g[1] - g[0]) ** 2)


@ti.kernel
def _integral_taichi(n: ti.i32, h: float) -> float:
    s = 0.0
    dx = 4.0 * h / n
    for i, j in ti.ndrange(n, n):
        x = -2.0 * h + (i + 0.5) * dx
        y = -2.0 * h + (j + 0.5) * dx
        s += w(ti.sqrt(x * x + y * y), h) * dx * dx
    return s


@ti.kernel
def _antisym(xs: ti.types.ndarray(), hs: ti.types.ndarray()) -> float:
    worst = 0.0
    for k in range(xs.shape[0] - 1):
        d = ti.Vector([xs[k, 0] - xs[k + 1, 0], xs[k, 1] - xs[k + 1, 1]])
        r = d.norm()
        gij = dw_bar(r, hs[k], hs[k + 1]) / r * d
        gji = dw_bar(r, hs[k + 1], hs[k]) / r * (-d)
        ti.atomic_max(worst, (gij + gji).norm() / ti.max(gij.norm(), 1e-300))
    return worst


@ti.data_oriented
class _Counter:
    def __init__(self, state, grid):
        self.state, self.grid = state, grid
        self.cnt = ti.field(ti.i32, state.capacity)
        self.ids = ti.field(ti.i64, state.capacity)
        self.near = ti.field(ti.i32, state.capacity)

    @ti.func
    def _t(self, i, j, d, r, ret: ti.template()):
        ret += ti.Vector([1, self.state.P[j].pid], ti.i64)

    @ti.kernel
    def count(self):
        for i in range(self.state.n_active[None]):
            acc = ti.Vector([0, 0], ti.i64)
            self.grid.for_each(i, self._t, acc)
            self.cnt[i] = ti.cast(acc[0], ti.i32)
            self.ids[i] = acc[1]
            self.near[i] = self.grid.other_phase_near(i, 1.0)


def neighbour_mismatch(n: int = 3000, box=(2.0, 1.5), h0: float = 0.03, seed: int = 1,
                       bound: bool = True, spread: float = 3.0, drift: float = 0.9,
                       blocks: bool = True) -> int:
    """Particles whose cell-search partners differ from brute force (count or ids), or that
    have another phase within 2 max(h_i, h_j) without the interface flag.

    Smoothing lengths grow smoothly across the box, h = h0 (1 + spread x / Lx) (as adaptive
    resolution makes them), so cells of h0 must be scanned to each particle's reach bound hr
    (``spread=0``: uniform h, the grid's compile-time scan). ``bound=False`` sets hr = h (no
    bound on the neighbours' h): the comparison must then fail. After the rebuild every
    particle drifts by up to ``drift`` times skin h0, across the box edges too (positions are
    wrapped at rebuild only): the drift of a time step is bounded in the finest h, whatever a
    particle's own h (the speed limit; measured on the paper's two-drop box over t = 0-1: at
    most 0.144 h_min, and 0.0013 h of the coarse gas). ``blocks``: the block ordering adaptive
    resolution uses (neighbors.py; False: row-major cells, as refined thin liquid alone).
    """
    rng = np.random.default_rng(seed)
    skin = 0.1
    x = rng.random((n, 2)) * np.array(box)
    s = x[:, 0] / box[0]
    h = h0 * (1.0 + spread * np.minimum(s, 1.0 - s) * 2.0 * rng.uniform(0.9, 1.0, n))
    phase = (np.hypot(x[:, 0] - 0.5 * box[0], x[:, 1] - 0.5 * box[1]) < 0.3 * box[1])
    st = ParticleState(n)
    st.load(dict(x=x, h=h, m=np.ones(n), rho=np.ones(n), rho0=np.ones(n),
                 phase=phase.astype(np.int32)))
    grid = CellGrid(st, box, h0, skin=skin, variable_h=spread > 0.0, blocks=blocks)
    grid.rebuild()
    snap = st.snapshot(("x", "h", "pid"))
    ang = rng.random(n) * 2.0 * np.pi
    step = drift * skin * h0 * rng.random(n)
    xs = snap["x"] + step[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
    hs, pid = snap["h"], snap["pid"].astype(np.int64)
    d = xs[:, None, :] - xs[None, :, :]
    d -= np.array(box) * np.round(d / np.array(box))
    r = np.linalg.norm(d, axis=2)
    hr = hs.copy()
    if bound:  # the largest h within 2 h_j (1 + skin) of each particle
        hr = np.where(r < 2.0 * (1.0 + skin) * hs[None, :], hs[None, :], 0.0).max(1)
    st.load(dict(x=xs, h=hs, hr=hr, pid=pid.astype(np.int32), m=np.ones(n), rho=np.ones(n),
                 rho0=np.ones(n), phase=st.snapshot(("phase",))["phase"]))  # keeps the order
    c = _Counter(st, grid)
    c.count()
    hit = r < 2.0 * np.maximum(hs[:, None], hs[None, :])
    cnt_bf = hit.sum(1)
    ids_bf = (hit * pid[None, :]).sum(1)
    ph = st.snapshot(("phase",))["phase"]
    near_bf = (hit & (ph[:, None] != ph[None, :])).any(1)
    cnt = c.cnt.to_numpy()[:n]
    ids = c.ids.to_numpy()[:n]
    near = c.near.to_numpy()[:n].astype(bool)
    return int(np.sum((cnt != cnt_bf) | (ids != ids_bf) | (near_bf & ~near)))


def run(**_) -> list[Result]:
    rng = np.random.default_rng(0)
    xs = rng.random((2000, 2)) * 0.1
    hs = 0.03 + 0.03 * rng.random(2000)
    mism = neighbour_mismatch()
    return [
        Result("kernel", "integral of W (numpy quadrature)", integral_numpy(), 1.0, 1e-4),
        Result("kernel", "integral of W (Taichi quadrature)", _integral_taichi(800, 0.7), 1.0,
               1e-4),
        Result("kernel", "gradient antisymmetry |g_ij + g_ji|/|g_ij| (unequal h)",
               _antisym(xs, hs), 0.0, 1e-12),
        Result("kernel", "particles whose cell-search neighbours differ from brute force",
               float(mism), 0.0, 0.0, extra=dict(n=3000)),
        Result("kernel", "lattice kernel sum (h = 1.3 dx) vs continuous 1",
               lattice_sum(1.3), 1.0, 0.1, note="reference sigma_0 of the density re-init"),
    ]

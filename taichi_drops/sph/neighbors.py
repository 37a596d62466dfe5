"""Cell-linked neighbour search by counting sort, with variable smoothing lengths.

Every rebuild sorts the particle records by cell (whole records move, so neighbours sit close in
memory) and stores each cell's range. A pair (i, j) interacts when r < 2 max(h_i, h_j). Cells
are half a support of the finest particles wide (support = 2 h_cell (1 + skin)). Particle i
scans the cells within 2 hr_i (1 + skin), where hr_i >= h_i bounds the smoothing length of
every particle that can reach i (with adaptive resolution h varies smoothly in space, so the
bound is local: asr.py sets it; at uniform resolution hr = h and the scan is 5 x 5 cells).
A row of cells is one contiguous range of records (except where it wraps around the periodic
box). Partners are found even after each particle drifts by up to skin * h since the rebuild.
"""


import math

import taichi as ti

from ..state import ParticleState
from .kernel import SUPPORT


@ti.func
def min_image(d, box):
    """Minimum-image separation in the periodic box."""
    return d - box * ti.round(d / box)



@ti.data_oriented
class CellGrid:
    """Uniform periodic cell grid over the box ``(Lx, Ly)``, cells sized for ``h_cell`` (the
    finest smoothing length)."""

    def __init__(self, state: ParticleState, box: tuple[float, float], h_cell: float,
                 skin: float = 0.2):
        self.state = state
        self.box = ti.Vector([float(box[0]), float(box[1])])
        self.h_cell = float(h_cell)
        self.skin = float(skin)
        size = 0.5 * SUPPORT * h_cell * (1.0 + skin)
        self.nx = math.floor(box[0] / size)
        self.ny = math.floor(box[1] / size)
        if self.nx < 5 or self.ny < 5:
            raise ValueError(f"box {box} holds fewer than 5 x 5 cells of size {size:.3g}")
        self.cell_size = ti.Vector([box[0] / self.nx, box[1] / self.ny])
        ncell = self.nx * self.ny
        cap = state.capacity
        self.cell_of = ti.field(ti.i32, cap)
        self.order = ti.field(ti.i32, cap)
        self.count = ti.field(ti.i32, ncell)
        self.start = ti.field(ti.i32, ncell + 1)
        self.fill = ti.field(ti.i32, ncell)
        self.phases = ti.field(ti.i32, ncell)  # bit k set: a particle of phase k is in the cell

    @ti.func
    def cell_xy(self, x):
        c = ti.cast(ti.floor(x / self.cell_size), ti.i32)
        return ti.min(ti.max(c[0], 0), self.nx - 1), ti.min(ti.max(c[1], 0), self.ny - 1)

    @ti.kernel
    def _bin(self):
        for c in range(self.nx * self.ny):
            self.count[c] = 0
            self.phases[c] = 0
        P = ti.static(self.state.P)
        for i in range(self.state.n_active[None]):
            x = P[i].x - self.box * ti.floor(P[i].x / self.box)  # wrap into [0, L)
            P[i].x = x
            cx, cy = self.cell_xy(x)
            c = cy * self.nx + cx
            self.cell_of[i] = c
            ti.atomic_add(self.count[c], 1)
            ti.atomic_or(self.phases[c], 1 << P[i].phase)

    @ti.kernel
    def _prefix(self):
        self.start[0] = 0
        ti.loop_config(serialize=True)
        for c in range(self.nx * self.ny):
            self.start[c + 1] = self.start[c] + self.count[c]

    @ti.kernel
    def _scatter(self):
        for c in range(self.nx * self.ny):
            self.fill[c] = self.start[c]
        for i in range(self.state.n_active[None]):
            slot = ti.atomic_add(self.fill[self.cell_of[i]], 1)
            self.order[slot] = i

    def rebuild(self) -> None:
        """Wrap positions, sort the records by cell and store the cell ranges."""
        self._bin()
        self._prefix()
        self._scatter()
        self.state.gather(self.order)

    @ti.func
    def reach_cells(self, i, scale: ti.template()):
        """Cells to scan each way (x, y) for pairs with r < 2 scale max(h_i, h_j)."""
        reach = SUPPORT * scale * ti.max(self.state.P[i].h, self.state.P[i].hr) * (1.0 + self.skin)
        kx = ti.cast(ti.ceil(reach / self.cell_size[0] - 1e-6), ti.i32)
        ky = ti.cast(ti.ceil(reach / self.cell_size[1] - 1e-6), ti.i32)
        return ti.min(kx, (self.nx - 1) // 2), ti.min(ky, (self.ny - 1) // 2)

    @ti.func
    def other_phase_near(self, i, scale: ti.template()) -> ti.i32:
        """1 if a cell within the reach of scale supports of i holds another phase (a cheap
        superset of "another phase within 2 scale max(h_i, h_j)"; cell masks are set at rebuild)."""
        P = ti.static(self.state.P)
        xi = P[i].x
        cx, cy = self.cell_xy(xi - self.box * ti.floor(xi / self.box))
        kx, ky = self.reach_cells(i, scale)
        other = 1 << (1 - P[i].phase)
        hit = 0
        for ox, oy in ti.ndrange((-kx, kx + 1), (-ky, ky + 1)):
            c = ((cy + oy + self.ny) % self.ny) * self.nx + (cx + ox + self.nx) % self.nx
            if self.phases[c] & other:
                hit = 1
        return hit

    @ti.func
    def for_each(self, i, task: ti.template(), ret: ti.template()):
        """Call ``task(i, j, d, r, ret)`` for every j (self included) with r < 2 max(h_i, h_j).

        d is the minimum-image r_i - r_j and r = |d|. Positions may have drifted since the
        rebuild; the cell margin covers it.
        """
        self.for_each_within(i, 1.0, task, ret)

    @ti.func
    def for_each_within(self, i, scale: ti.template(), task: ti.template(), ret: ti.template()):
        """As :meth:`for_each` for the pairs with r < 2 scale max(h_i, h_j); ``scale`` is a
        compile-time constant."""
        P = ti.static(self.state.P)
        xi = P[i].x
        hi = P[i].h
        cx, cy = self.cell_xy(xi - self.box * ti.floor(xi / self.box))
        kx, ky = self.reach_cells(i, scale)
        inner = cx - kx >= 0 and cx + kx < self.nx
        parts = 2 * kx + 1
        if inner:
            parts = 1  # the whole row of cells is one contiguous range
        for oy in range(-ky, ky + 1):
            row = ((cy + oy + self.ny) % self.ny) * self.nx
            for part in range(parts):
                lo, hi_ = 0, 0
                if inner:
                    lo, hi_ = self.start[row + cx - kx], self.start[row + cx + kx + 1]
                else:
                    c = row + (cx + part - kx + self.nx) % self.nx
                    lo, hi_ = self.start[c], self.start[c + 1]
                for j in range(lo, hi_):
                    d = min_image(xi - P[j].x, self.box)
                    r2 = d.dot(d)
                    reach = SUPPORT * scale * ti.max(hi, P[j].h)
                    if r2 < reach * reach:  # the square root only for partners
                        task(i, j, d, ti.sqrt(r2), ret)

"""A Verlet neighbour list over one outer step, for the variable-h (adaptive) path.

Built right after each rebuild of the cell grid from the grid's own scan: every j with
r_ij < 2 max(h_i, h_j) + 2 skin h_cell, in the scan's order, with the periodic image of the
pair. The acoustic passes (pressure, density rate: about ten per outer step) then read the list
and keep the pairs with r < 2 max(h_i, h_j) at their current positions: the same partners as the
scan while no two records close in on each other by more than 2 skin h_cell since the build (an
outer step moves a record by at most cfl_outer h_min, and skin h_cell is twice that at the
defaults), in the scan's order at the build. A record that has changed cell since sums some
partners in another order than a fresh scan would, so the sums agree to round-off (measured:
the same partner counts at every acoustic pass of 30 outer steps of an ASR collision, and 1-3
records of 2,190 per pass summed in another order).

Why only there: at uniform h a row of cells is one contiguous range and candidates are cheap
(a list measured no faster, docs/validation.md); with adaptive resolution the coarse gas scans
tens of rows of the fine cells at each pass, and the list pays that once per outer step.

A record with more than ``slots`` partners keeps the cell scan (its count says so).
"""

import taichi as ti

from ..state import ParticleState
from .kernel import SUPPORT
from .neighbors import CellGrid

IMAGE_SHIFT = 27  # bits of the record index; the periodic image (3 x 3 codes) above them
INDEX_MASK = (1 << IMAGE_SHIFT) - 1


@ti.data_oriented
class NeighbourList:
    """Partners of every record within the support plus the drift margin, ``slots`` each."""

    def __init__(self, state: ParticleState, grid: CellGrid, slots: int = 96):
        if state.capacity > INDEX_MASK:
            raise ValueError(f"neighbour list: capacity {state.capacity} exceeds {INDEX_MASK}")
        self.state = state
        self.grid = grid
        self.slots = int(slots)
        self.margin = SUPPORT * grid.skin * grid.h_cell
        self.nbr = ti.field(ti.i32, (state.capacity, self.slots))
        self.count = ti.field(ti.i32, state.capacity)  # partners found (> slots: overflow)
        self.overflow = ti.field(ti.i32, ())  # records over ``slots`` at the last build
        self.most = ti.field(ti.i32, ())  # largest count at the last build

    @ti.func
    def _t_collect(self, i, j, d, r, k: ti.template()):
        """Store j with the image of the pair: (x_i - x_j) - d = box (kx, ky)."""
        if k < self.slots:
            img = ti.round(((self.state.P[i].x - self.state.P[j].x) - d) / self.grid.box)
            code = ti.cast(img[0] + 1.0, ti.i32) + 3 * ti.cast(img[1] + 1.0, ti.i32)
            self.nbr[i, k] = j | (code << IMAGE_SHIFT)
        k += 1

    @ti.kernel
    def build(self):
        """Fill the list from the grid (call right after :meth:`CellGrid.rebuild`)."""
        self.overflow[None] = 0
        self.most[None] = 0
        for i in range(self.state.n_active[None]):
            k = 0
            self.grid.for_each_within(i, 1.0, self._t_collect, k, ti.static(self.margin))
            self.count[i] = k
            ti.atomic_max(self.most[None], k)
            if k > self.slots:
                self.overflow[None] += 1

    @ti.func
    def for_each(self, i, task: ti.template(), ret: ti.template()):
        """Call ``task(i, j, d, r, ret)`` for every j (self included) with r < 2 max(h_i, h_j),
        as :meth:`CellGrid.for_each` does (the same pairs in the same order)."""
        P = ti.static(self.state.P)
        n = self.count[i]
        if n > self.slots:
            self.grid.for_each(i, task, ret)
        else:
            xi = P[i].x
            hi = P[i].h
            for k in range(n):
                e = self.nbr[i, k]
                j = e & INDEX_MASK
                code = e >> IMAGE_SHIFT
                img = ti.Vector([ti.cast(code % 3 - 1, float), ti.cast(code // 3 - 1, float)])
                d = (xi - P[j].x) - self.grid.box * img
                r2 = d.dot(d)
                reach = SUPPORT * ti.max(hi, P[j].h)
                if r2 < reach * reach:
                    task(i, j, d, ti.sqrt(r2), ret)

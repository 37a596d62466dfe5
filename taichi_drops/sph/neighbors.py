"""Cell-linked neighbour search by counting sort, with variable smoothing lengths.

Every rebuild sorts the particle records by cell (whole records move, so neighbours sit close in
memory) and stores each cell's range. A pair (i, j) interacts when r < 2 max(h_i, h_j). Cells
are half a support of the finest particles wide (support = 2 h_cell (1 + skin)). Particle i
scans the cells within 2 (hr_i + skin h_cell), where hr_i >= h_i bounds the smoothing length
of every particle that can reach i (with adaptive resolution h varies smoothly in space, so the
bound is local: asr.py sets it; at uniform resolution hr = h and the scan is 5 x 5 cells).
A row of cells is one contiguous range of records (except where it wraps around the periodic
box). Partners are found even after each particle drifts by up to skin * h_cell since the
rebuild (a time step's drift is bounded in the finest h: the speed limit).

With adaptive resolution the coarse gas particles reach over many rows of the fine cells, and a
row costs a few cache misses whatever it holds (the paper's two-drop box at D/40: 520,000 rows
and 1.43 million candidates per pass, about 50 ns a row and 4 ns a candidate, measured 30 ms
a pass). So there the cells are ordered in blocks of BLOCK x BLOCK (row-major over the blocks,
row-major inside each): a particle whose reach spans at least BLOCK_SCAN rows takes whole
blocks, one contiguous range per row of blocks, and the others take their rows of cells cut
at the block edges.
"""


import math

import taichi as ti

from ..state import ParticleState
from .kernel import SUPPORT

BLOCK = 8  # cells per side of a block (the block ordering)
BLOCK_SCAN = 4  # reach in rows from which a particle scans whole blocks


@ti.func
def min_image(d, box):
    """Minimum-image separation in the periodic box."""
    return d - box * ti.round(d / box)



@ti.data_oriented
class CellGrid:
    """Uniform periodic cell grid over the box ``(Lx, Ly)``, cells sized for ``h_cell`` (the
    finest smoothing length). With ``variable_h`` False every particle's h must be ``h_cell``:
    the scan and the candidate test use it as a compile-time constant."""

    def __init__(self, state: ParticleState, box: tuple[float, float], h_cell: float,
                 skin: float = 0.2, variable_h: bool = False, blocks: bool = False):
        self.state = state
        self.box = ti.Vector([float(box[0]), float(box[1])])
        self.h_cell = float(h_cell)
        self.skin = float(skin)
        # uniform h: the scan is a compile-time number of cells (unrolled rows: 20-25 % faster
        # per pass than a runtime reach, measured on the square-droplet bench at 50k particles)
        self.variable_h = bool(variable_h)
        self.blocks = bool(blocks) and self.variable_h  # the block ordering (module docstring)
        size = 0.5 * SUPPORT * h_cell * (1.0 + skin)
        self.nx = math.floor(box[0] / size)
        self.ny = math.floor(box[1] / size)
        if self.nx < 5 or self.ny < 5:
            raise ValueError(f"box {box} holds fewer than 5 x 5 cells of size {size:.3g}")
        self.cell_size = ti.Vector([box[0] / self.nx, box[1] / self.ny])
        self._cs = (box[0] / self.nx, box[1] / self.ny)
        ncell = self.nx * self.ny
        cap = state.capacity
        self.cell_of = ti.field(ti.i32, cap)
        self.order = ti.field(ti.i32, cap)
        self.count = ti.field(ti.i32, ncell)
        self.start = ti.field(ti.i32, ncell + 1)
        self.fill = ti.field(ti.i32, ncell)
        self.phases = ti.field(ti.i32, ncell)  # bit k set: a particle of phase k is in the cell
        # running count along each row of the cells holding phase k (variable h: interface
        # flags over large reaches in one lookup per row; a scan of every cell cost 100 ms a
        # call on the ASR two-drop box)
        self.row_count = ti.field(ti.i32, (2, self.ny, self.nx + 1)) if variable_h else None

    def static_reach(self, scale: float) -> tuple[int, int]:
        """Cells to scan each way (x, y) at uniform h = h_cell (host copy of reach_cells)."""
        reach = SUPPORT * scale * self.h_cell * (1.0 + self.skin)
        return (min(math.ceil(reach / self._cs[0] - 1e-6), (self.nx - 1) // 2),
                min(math.ceil(reach / self._cs[1] - 1e-6), (self.ny - 1) // 2))

    @ti.func
    def cell_xy(self, x):
        c = ti.cast(ti.floor(x / self.cell_size), ti.i32)
        return ti.min(ti.max(c[0], 0), self.nx - 1), ti.min(ti.max(c[1], 0), self.ny - 1)

    @ti.func
    def rank(self, cx, cy):
        """Place of cell (cx, cy) in the sort order: row-major, or in the block ordering."""
        out = cy * self.nx + cx
        if ti.static(self.blocks):
            bx, by = cx // BLOCK, cy // BLOCK
            bw = ti.min(BLOCK, self.nx - bx * BLOCK)
            out = self.block_base(bx, by) + (cy - by * BLOCK) * bw + cx - bx * BLOCK
        return out

    @ti.func
    def block_base(self, bx, by):
        """Rank of the first cell of block (bx, by); bx = number of blocks in a row gives the
        end of block row by. Every block row but the last is BLOCK cells high."""
        bh = ti.min(BLOCK, self.ny - by * BLOCK)
        return by * BLOCK * self.nx + ti.min(bx * BLOCK, self.nx) * bh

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
            c = self.rank(cx, cy)
            self.cell_of[i] = c
            ti.atomic_add(self.count[c], 1)
            ti.atomic_or(self.phases[cy * self.nx + cx], 1 << P[i].phase)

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

    @ti.kernel
    def _phase_rows(self):
        """row_count[k, y, x] = number of cells among columns 0 ... x - 1 of row y holding
        phase k."""
        for k, y in ti.ndrange(2, self.ny):
            run = 0
            self.row_count[k, y, 0] = 0
            for x in range(self.nx):
                run += (self.phases[y * self.nx + x] >> k) & 1
                self.row_count[k, y, x + 1] = run

    def rebuild(self) -> None:
        """Wrap positions, sort the records by cell and store the cell ranges."""
        self._bin()
        self._prefix()
        self._scatter()
        self.state.gather(self.order)
        if self.variable_h:
            self._phase_rows()

    @ti.func
    def _span(self, c, k, n):
        """Cells c - k ... c + k of a periodic axis of n (2k + 1 <= n) as two inclusive ranges
        (the second empty, lo > hi, unless the span wraps)."""
        a0, a1, b0, b1 = c - k, c + k, 0, -1
        if a0 < 0:
            b0, b1 = a0 + n, n - 1
            a0 = 0
        elif a1 >= n:
            b0, b1 = 0, a1 - n
            a1 = n - 1
        return a0, a1, b0, b1

    @ti.func
    def reach_cells(self, i, scale: ti.template(), absolute: ti.template() = False):
        """Cells to scan each way (x, y) for pairs with r < 2 scale max(h_i, h_j).

        The margin for the drift since the rebuild is skin times the support of i, or with
        ``absolute`` of the finest particles: a record drifts by at most cfl_outer h_min per
        outer step (speed limit), whatever its own h, so a coarse particle's margin need not
        grow with its h. The scans take the absolute margin (on the paper's two-drop box the
        coarsest gas, h = 10.7 h_min, then scans 0.72 of the area); the interface flag keeps
        the relative one."""
        hb = ti.max(self.state.P[i].h, self.state.P[i].hr)
        reach = 0.0
        if ti.static(absolute):
            reach = SUPPORT * (scale * hb + self.skin * self.h_cell)
        else:
            reach = SUPPORT * scale * hb * (1.0 + self.skin)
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
        hit = 0
        if ti.static(self.variable_h):  # one or two lookups per row of the reach
            kx, ky = self.reach_cells(i, scale)
            k = 1 - P[i].phase
            x0, x1, x2, x3 = self._span(cx, kx, self.nx)
            cnt = 0
            for oy in range(-ky, ky + 1):
                y = (cy + oy + self.ny) % self.ny
                cnt += self.row_count[k, y, x1 + 1] - self.row_count[k, y, x0]
                if x2 <= x3:
                    cnt += self.row_count[k, y, x3 + 1] - self.row_count[k, y, x2]
            hit = ti.cast(cnt > 0, ti.i32)
        else:
            kx, ky = ti.static(self.static_reach(scale))
            other = 1 << (1 - P[i].phase)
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
    def _wrap_cell(self, c, n):
        """Cell index c (one period out at most) brought into [0, n), and its period count."""
        k = 0.0
        if c < 0:
            c += n
            k = -1.0
        elif c >= n:
            c -= n
            k = 1.0
        return c, k

    @ti.func
    def _scan_row(self, i, scale: ti.template(), task: ti.template(), ret: ti.template(),
                  cx, cy, kx, oy, wrap):
        """The pairs of i in row cy + oy, columns cx - kx ... cx + kx.

        Positions are wrapped at rebuild and drift continuously after, so a record's image is
        set by its cell: d = (x_i - x_j) - box (k_cell + k_i), k_i the periods i has drifted
        out of the box. For every pair within reach (< half the box) that is the minimum
        image, to the bit (min_image computes the same product), with no division or
        rounding per candidate; the self pair gives d = 0 exactly."""
        P = ti.static(self.state.P)
        xi = P[i].x
        hi = P[i].h
        row, ky_ = self._wrap_cell(cy + oy, self.ny)
        row *= self.nx
        inner = cx - kx >= 0 and cx + kx < self.nx
        parts = 2 * kx + 1
        if inner:
            parts = 1  # the whole row of cells is one contiguous range
        for part in range(parts):
            lo, hi_, kx_ = 0, 0, 0.0
            if inner:
                lo, hi_ = self.start[row + cx - kx], self.start[row + cx + kx + 1]
            else:
                c, kc = self._wrap_cell(cx + part - kx, self.nx)
                lo, hi_, kx_ = self.start[row + c], self.start[row + c + 1], kc
            img = self.box * (ti.Vector([kx_, ky_]) + wrap)
            for j in range(lo, hi_):
                d = (xi - P[j].x) - img
                r2 = d.dot(d)
                reach = SUPPORT * scale * self.h_cell  # uniform h: j's record is read for x alone
                if ti.static(self.variable_h):
                    reach = SUPPORT * scale * ti.max(hi, P[j].h)
                if r2 < reach * reach:  # the square root only for partners
                    task(i, j, d, ti.sqrt(r2), ret)

    @ti.func
    def _scan_range(self, i, scale: ti.template(), task: ti.template(), ret: ti.template(),
                    lo, hi_, img):
        """The pairs of i among records lo ... hi_ - 1 seen through the periodic image img
        (variable h)."""
        P = ti.static(self.state.P)
        xi = P[i].x
        hi = P[i].h
        for j in range(lo, hi_):
            d = (xi - P[j].x) - img
            r2 = d.dot(d)
            reach = SUPPORT * scale * ti.max(hi, P[j].h)
            if r2 < reach * reach:
                task(i, j, d, ti.sqrt(r2), ret)

    @ti.func
    def _scan_x(self, i, scale: ti.template(), task: ti.template(), ret: ti.template(), cx, kx,
                y, by, ky_, wrap, whole: ti.template()):
        """Columns cx - kx ... cx + kx in the block ordering, cut at the periodic seam: of row
        y, one range per block the row crosses, or (``whole``) of block row by, one range of
        whole blocks."""
        xx = cx - kx
        end = cx + kx
        while xx <= end:
            xw, kx_ = self._wrap_cell(xx, self.nx)
            last, lo, hi_ = 0, 0, 0
            if ti.static(whole):
                last = ti.min(self.nx - 1, xw + end - xx)
                lo = self.start[self.block_base(xw // BLOCK, by)]
                hi_ = self.start[self.block_base(last // BLOCK + 1, by)]
            else:
                last = ti.min(ti.min((xw // BLOCK + 1) * BLOCK, self.nx) - 1, xw + end - xx)
                lo = self.start[self.rank(xw, y)]
                hi_ = self.start[self.rank(last, y) + 1]
            img = self.box * (ti.Vector([kx_, ky_]) + wrap)
            self._scan_range(i, scale, task, ret, lo, hi_, img)
            xx += last - xw + 1

    @ti.func
    def _scan_row_in_blocks(self, i, scale: ti.template(), task: ti.template(),
                            ret: ti.template(), cx, cy, kx, oy, wrap):
        """Row cy + oy, columns cx - kx ... cx + kx, in the block ordering."""
        y, ky_ = self._wrap_cell(cy + oy, self.ny)
        self._scan_x(i, scale, task, ret, cx, kx, y, 0, ky_, wrap, False)

    @ti.func
    def _scan_blocks(self, i, scale: ti.template(), task: ti.template(), ret: ti.template(),
                     cx, cy, kx, ky, wrap):
        """Every block that holds a cell of the window (cx +- kx, cy +- ky): one contiguous
        range per row of blocks (and per side of the periodic seam). A superset of the window;
        a record met twice comes through two images, at most one of them in reach (the window
        is at most half the box)."""
        yy = cy - ky
        yend = cy + ky
        while yy <= yend:
            yw, ky_ = self._wrap_cell(yy, self.ny)
            by = yw // BLOCK
            ylast = ti.min(ti.min(by * BLOCK + BLOCK, self.ny) - 1, yw + yend - yy)
            self._scan_x(i, scale, task, ret, cx, kx, yw, by, ky_, wrap, True)
            yy += ylast - yw + 1

    @ti.func
    def for_each_within(self, i, scale: ti.template(), task: ti.template(), ret: ti.template()):
        """As :meth:`for_each` for the pairs with r < 2 scale max(h_i, h_j); ``scale`` is a
        compile-time constant."""
        xi = self.state.P[i].x
        wrap = ti.floor(xi / self.box)  # periods drifted out of the box since the rebuild
        cx, cy = self.cell_xy(xi - self.box * wrap)
        if ti.static(self.variable_h):
            kx, ky = self.reach_cells(i, scale, True)
            if ti.static(self.blocks):
                if ky >= BLOCK_SCAN:
                    self._scan_blocks(i, scale, task, ret, cx, cy, kx, ky, wrap)
                else:
                    for oy in range(-ky, ky + 1):
                        self._scan_row_in_blocks(i, scale, task, ret, cx, cy, kx, oy, wrap)
            else:
                for oy in range(-ky, ky + 1):
                    self._scan_row(i, scale, task, ret, cx, cy, kx, oy, wrap)
        else:
            kx, ky = ti.static(self.static_reach(scale))
            for oy in ti.static(range(-ky, ky + 1)):
                self._scan_row(i, scale, task, ret, cx, cy, kx, oy, wrap)

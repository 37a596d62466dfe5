"""Position shift ("transport-velocity correction", SPHinXsys; docs/method.md §3).

dr_i = -C h_i^2 sum_j V_j grad W_ij, applied once per outer step with no velocity change: it
moves particles away from crowded regions and keeps the lattice regular.
"""

import taichi as ti


@ti.func
def shift_pair(Vj, grad):
    """One neighbour's part of sum_j V_j grad W_ij."""
    return Vj * grad

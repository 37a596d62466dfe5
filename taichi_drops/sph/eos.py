"""Equation of state: linear weakly compressible, one sound speed for both phases (method.md §3).

p = rho0_k c^2 (rho/rho0_k - 1), no background pressure. A background pressure makes the
lattice elastic (a sigma = 0 drop oscillates) and a per-phase sound speed either biased the
Laplace jump or drove the gas unstable (docs/method.md §4).
"""

import taichi as ti


@ti.func
def pressure(rho, rho0, c):
    """Linear EOS p = rho0 c^2 (rho/rho0 - 1) = c^2 (rho - rho0)."""
    return c * c * (rho - rho0)

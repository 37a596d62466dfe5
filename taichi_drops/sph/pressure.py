"""Pressure force and numerical dissipation (docs/method.md §3; paper eqs. 16-18).

The force on i from j is F_ij = -V_i V_j P_ij grad W_ij with P_ij from :func:`pair_pressure`;
it is antisymmetric in (i, j), so linear momentum is conserved to round-off.
"""

import taichi as ti


@ti.func
def pair_pressure(pi, pj, rhoi, rhoj, Zi, Zj, same, riemann: ti.template()):
    """P_ij of the pressure force.

    riemann (SPHinXsys): p_i + p_j within a phase, 2 p* across,
    p* = (Z_j p_i + Z_i p_j)/(Z_i + Z_j): each phase sees an acoustic Riemann interface pressure.
    hu-adams: 2 (rho_j p_i + rho_i p_j)/(rho_i + rho_j) (inter-particle-averaged pressure).
    """
    out = 0.0
    if ti.static(riemann):
        out = pi + pj
        if not same:
            out = 2.0 * (Zj * pi + Zi * pj) / (Zi + Zj)
    else:
        out = 2.0 * (rhoj * pi + rhoi * pj) / (rhoi + rhoj)
    return out


@ti.func
def riemann_dissipation(Zi, Zj, same, un, c, dwr):
    """Dissipative part of the Riemann pressure: V_i V_j Z_geo u_n min(3|u_n|/c, 1) dW/dr.

    Multiplies e_ij to give the force; u_n = u_ij . e_ij, Z_geo = 2 Z_i Z_j/(Z_i + Z_j)
    (= Z_i within a phase, where both impedances are rho0 c: no division there).
    Approaching pairs (u_n < 0) are pushed apart, separating pairs held together.
    """
    zgeo = Zi
    if not same:
        zgeo = 2.0 * Zi * Zj / (Zi + Zj)
    return zgeo * un * ti.min(3.0 * ti.abs(un) / c, 1.0) * dwr


@ti.func
def monaghan_pi(uij, d, r, hi, hj, rhoi, rhoj, c, alpha, beta):
    """Eqs. (17)-(18): Monaghan artificial viscosity Pi_ij (zero for separating pairs)."""
    out = 0.0
    vr = uij.dot(d)
    if vr < 0.0:
        hbar = 0.5 * (hi + hj)
        mu = (hi + hj) * vr / (2.0 * (r * r + 0.01 * hbar * hbar))
        out = (-alpha * 2.0 * c * mu + 2.0 * beta * mu * mu) / (rhoi + rhoj)
    return out


@ti.func
def artificial_stress(pi, pj, f, eps):
    """Monaghan (2000) / Gray, Monaghan & Swift (2001) artificial stress against the tensile
    instability, in the pressure form of the force (adds to p_i + p_j): (R_i + R_j) f^4,
    R = eps |p| where p < 0, f = W(r) / W(dx). It repels neighbours in stretched liquid, where
    particles would otherwise clump into pairs and a thin ligament tears at the particle scale."""
    ri = 0.0
    rj = 0.0
    if pi < 0.0:
        ri = -eps * pi
    if pj < 0.0:
        rj = -eps * pj
    f2 = f * f
    return (ri + rj) * f2 * f2

"""Density: volume-weighted re-initialisation and the Riemann continuity equation.

The paper's eq. (15), d rho_i/dt = sum_j m_j u_ij . grad W_ij, lets a gas particle next to water
see a rate ~1000x too large (m_j is a water mass). Within one phase the form used here equals it;
across the interface it follows SPHinXsys' multiphase scheme (docs/method.md §3).
"""

import taichi as ti


@ti.func
def reinit_weight(mj, rho0j, wij):
    """Density re-initialisation rho_i = rho0_i sum_j V0_j W_ij / sigma_0, V0_j = m_j / rho0_j.

    Weighting by the reference volume V0_j (not by V_i) keeps the sum right when neighbours
    have unequal volumes (adaptive resolution, docs/method.md §9 item 4).
    """
    return mj / rho0j * wij


@ti.func
def rate_pair(rho_i, Vj, ui, uj, pi, pj, Zi, Zj, same, plain, grad, dwr,
              relax_mode: ti.template()):
    """One neighbour's contribution to d rho_i/dt (eq. 15 within a phase; Riemann across).

    same phase:  rho_i V_j u_ij . grad W_ij
    cross phase: rho_i 2 V_j (u_i - u*) . grad W_ij, u* = (Z_i u_i + Z_j u_j)/(Z_i + Z_j)
    pressure relaxation rho_i V_j (p_i - p_j)(Z_i + Z_j)/(Z_i^2 + Z_j^2) dW/dr for
    relax_mode 2 (all pairs) or 1 (same-phase pairs only; 0: none). With ``plain`` false the
    same-phase velocity term is left out (the caller adds the corrected divergence instead,
    :func:`corrected_divergence`). Across the interface the
    pressure jump is the Laplace jump that surface tension holds, so relaxing it there works
    against the capillary force (measured: docs/validation.md).
    """
    div = 0.0
    if same:
        if plain:
            div = (ui - uj).dot(grad)
    else:
        ustar = (Zi * ui + Zj * uj) / (Zi + Zj)
        div = 2.0 * (ui - ustar).dot(grad)
    relax = 0.0
    if ti.static(relax_mode == 2) or (ti.static(relax_mode == 1) and same):
        if same:  # Z_i = Z_j = rho0 c: the factor is 1/Z_i
            relax = (pi - pj) / Zi * dwr
        else:
            relax = (pi - pj) * (Zi + Zj) / (Zi * Zi + Zj * Zj) * dwr
    return rho_i * Vj * (div + relax)


@ti.func
def divergence_terms(ui, uj, d, grad, Vj):
    """Terms of the corrected divergence: N = sum V_j (u_j - u_i) (x) grad W and
    M = sum V_j (x_j - x_i) (x) grad W, row-major, as one 8-vector (d = x_i - x_j)."""
    du = (uj - ui) * Vj
    dx = -d * Vj
    return ti.Vector([du[0] * grad[0], du[0] * grad[1], du[1] * grad[0], du[1] * grad[1],
                      dx[0] * grad[0], dx[0] * grad[1], dx[1] * grad[0], dx[1] * grad[1]])


@ti.func
def corrected_divergence(t):
    """div u_i = tr(N M^-1) from :func:`divergence_terms` (first-order kernel-gradient
    correction, Bonet & Lok 1999): exact for a linear velocity whatever the neighbour set, so a
    particle whose support the interface cuts off still reads the thinning of a stretched film,
    where the plain sum -tr N sees the stretching along it and misses the compression across
    (reads expansion; docs/validation.md). Where M is nearly singular (det M < 0.025 (tr M)^2:
    a chain one particle thick, whose strain across is not resolved) the divergence is taken as
    0, the incompressible limit. Only the liquid uses it: the gas sees the liquid through the
    Riemann velocity, so its support is never cut."""
    trm = t[4] + t[7]
    det = t[4] * t[7] - t[5] * t[6]
    out = 0.0
    if trm > 0.0 and det > 0.025 * trm * trm:
        out = (t[0] * t[7] - t[1] * t[6] - t[2] * t[5] + t[3] * t[4]) / det
    return out

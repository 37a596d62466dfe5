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
    :func:`kernel.corrected_divergence`). Across the interface the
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


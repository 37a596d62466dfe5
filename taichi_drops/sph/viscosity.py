"""Physical viscosity: Morris et al. (1997) form with the harmonic-mean viscosity (paper eq. 16)."""

import taichi as ti


@ti.func
def morris(mj, rhoi, rhoj, mui, muj, uij, d, r, dwr, hi, hj):
    """a_i += 4 m_j mu_i mu_j (r_ij . grad W_ij) u_ij / [rho_i rho_j (mu_i + mu_j)(r^2 + eta)].

    eta = 0.01 h_bar^2 keeps the term finite for very close pairs.
    """
    hbar = 0.5 * (hi + hj)
    rdw = r * dwr  # r_ij . grad W_ij
    return (4.0 * mj * mui * muj * rdw / (rhoi * rhoj * (mui + muj)
                                          * (r * r + 0.01 * hbar * hbar))) * uij

"""CSF surface tension (paper eq. 11 and the third term of eq. 16, reconstructed in METHOD §1.5).

F = sigma kappa grad c with kappa = -div(n), n = grad c / |grad c| pointing into the liquid.
Three passes over the neighbours:
  1. colour gradient G_i (normals only, volume weighted, difference form);
  2. curvature by Adami's reproducing divergence over pairs with valid normals, then smoothed
     toward interface values with |G| weights (METHOD §0.2);
  3. density-weighted force: the liquid takes almost all of it.
"""

import taichi as ti


@ti.func
def colour_gradient_pair(Vi, Vj, ci, cj, grad):
    """Pass 1 term: (1/V_i) * 1/2 (V_i^2 + V_j^2)(c_j - c_i) grad W_ij."""
    return 0.5 * (Vi * Vi + Vj * Vj) * (cj - ci) / Vi * grad


@ti.func
def curvature_terms(ni, nj, d, grad, Vj):
    """Pass 2 numerator and denominator terms of kappa_i = -2 sum (n_i - n_j).gradW V_j / sum (r_ij.gradW) V_j."""
    return (ni - nj).dot(grad) * Vj, d.dot(grad) * Vj


@ti.func
def force_pair(Vi, Vj, ci, cj, rhoi, rhoj, grad):
    """Pass 3 term (to be multiplied by sigma kappa_i / V_i): (V_i^2 + V_j^2)(c_j - c_i)/(rho_i + rho_j) grad W_ij."""
    return (Vi * Vi + Vj * Vj) * (cj - ci) / (rhoi + rhoj) * grad

"""CSF surface tension (paper eq. 11 and the third term of eq. 16, reconstructed in METHOD §1.5).

F = sigma kappa grad c with kappa = -div(n), n = grad c / |grad c| pointing into the liquid.
Three passes over the neighbours:
  1. colour gradient G_i (normals only, volume weighted, difference form);
  2. curvature by Adami's reproducing divergence over pairs with valid normals, then smoothed
     toward interface values with |G| weights (METHOD §0.2);
  3. density-weighted force: the liquid takes almost all of it.

Curvature mapped to the interface (an improvement on METHOD §0.2, measured in the issue note):
the divergence of the normal field at a particle a distance d inside the interface is the local
1/r, not the interface's 1/R, and the density-weighted force acts on the liquid side, so the
Laplace jump came out ~10 % high. kappa <- kappa / (1 + kappa d) moves each particle's value to
the interface; d comes from the Shepard-smoothed colour through the planar kernel profile.
"""

import numpy as np
import taichi as ti

from .kernel import w_np


@ti.func
def pair_weight(Vi, Vj, hu_adams: ti.template()):
    """Inter-particle volume weight of the colour-gradient and force sums.

    hu-adams: (V_i^2 + V_j^2) / (2 V_i); volume: V_j. Equal at equal volumes. With adaptive
    resolution the gas next to a drop mixes volumes (a particle keeps its mass until m/m_r
    leaves [gamma_m, gamma_s]); the Hu-Adams weight then counts a heavy neighbour
    quadratically, so the front of a moving drop, where heavier gas arrives, pulls harder than
    its back (a net CSF drag). V_j samples the gradient whatever the mix of sizes.
    """
    out = Vj
    if ti.static(hu_adams):
        out = 0.5 * (Vi * Vi + Vj * Vj) / Vi
    return out


@ti.func
def colour_gradient_pair(Vi, Vj, ci, cj, grad, hu_adams: ti.template()):
    """Pass 1 term: weight_ij (c_j - c_i) grad W_ij."""
    return pair_weight(Vi, Vj, hu_adams) * (cj - ci) * grad


@ti.func
def curvature_terms(ni, nj, d, grad, Vj):
    """Pass 2 terms of kappa_i = -2 sum (n_i - n_j).gradW V_j / sum (r_ij.gradW) V_j."""
    return (ni - nj).dot(grad) * Vj, d.dot(grad) * Vj


@ti.func
def force_pair(Vi, Vj, ci, cj, rhoi, rhoj, grad, hu_adams: ti.template()):
    """Pass 3 term, times sigma kappa_i / V_i: 2 V_i weight_ij (c_j - c_i)/(rho_i + rho_j) grad W
    (hu-adams: (V_i^2 + V_j^2)(c_j - c_i)/(rho_i + rho_j) grad W)."""
    return 2.0 * Vi * pair_weight(Vi, Vj, hu_adams) * (cj - ci) / (rhoi + rhoj) * grad


def colour_to_distance_table(n: int = 257) -> np.ndarray:
    """t(c): signed distance (in units of h, positive inside the liquid) at which the Shepard-
    smoothed colour of a planar interface equals c, on c = linspace(0, 1, n)."""
    y = np.linspace(-2.0, 2.0, 2001)
    xs = np.linspace(-2.0, 2.0, 2001)
    X, Y = np.meshgrid(xs, y)
    k1 = w_np(np.hypot(X, Y), 1.0).sum(1) * (xs[1] - xs[0])  # projected kernel
    F = np.cumsum(k1) * (y[1] - y[0])
    F = (F - F[0]) / (F[-1] - F[0])
    return np.interp(np.linspace(0.0, 1.0, n), F, y)


@ti.func
def interface_distance(cbar, table: ti.template(), n: ti.template()):
    """Linear interpolation of :func:`colour_to_distance_table` at the smoothed colour cbar."""
    c = ti.min(ti.max(cbar, 0.0), 1.0) * (n - 1)
    k = ti.min(ti.cast(ti.floor(c), ti.i32), n - 2)
    f = c - k
    return (1.0 - f) * table[k] + f * table[k + 1]


@ti.func
def to_interface(kappa, d):
    """kappa of the interface seen from a particle a signed distance d inside it: k/(1 + k d)."""
    return kappa / ti.max(1.0 + kappa * d, 0.25)


@ti.func
def placement(kappa, d):
    """Force factor r_i/R = 1 - kappa d of a particle a signed distance d inside the interface.

    The density-weighted CSF force (pass 3) lands on the liquid side, a distance d inside the
    interface, at radius r_i = R - d. A radial force F at radius r adds F/(2 pi r) to the
    pressure jump (the integral of f dr along a ray), so the same force placed at r_i instead of
    at R inflates the jump by R/r_i: +5.3 % at 20/D and +3.0 % at 40/D on a frozen lattice
    (sigma 0.1), a first-order error in h. Scaling the force by r_i/R puts it back where the
    interface is; the same factor holds on the gas side (d < 0, r_j > R).

    Off by default (config ``force_placement``): measured, it brings the static Laplace jump to
    -0.6 % (20/D, sigma 0.1) and +1.5 to +1.8 % (40/D, sigma 1/3 to 1/30), but the mode-2
    oscillation period moves from -2.5 % to +4.7 % of theory at 20/D (+5.5 % in the short CI
    version, past its 5 % tolerance): the dynamics see a force at depth d differently from the
    static balance, and this factor fixes one at the other's expense.
    """
    return ti.min(ti.max(1.0 - kappa * d, 0.5), 1.5)

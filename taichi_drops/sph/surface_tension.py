"""CSF surface tension (paper eq. 11 and the third term of eq. 16; docs/method.md §7).

F = sigma kappa grad c with kappa = -div(n), n = grad c / |grad c| pointing into the liquid.
Three passes over the neighbours:
  1. colour gradient G_i (normals only, volume weighted, difference form);
  2. curvature: the divergence of the normals over pairs with valid normals, with the full
     correction matrix (:func:`curvature_from_terms`; Adami's scalar renormalisation is the
     ``trace`` option), then smoothed toward interface values with |G| weights;
  3. density-weighted force: the liquid takes almost all of it.

Curvature mapped to the interface (measured in docs/validation.md):
the divergence of the normal field at a particle a distance d inside the interface is the local
1/r, not the interface's 1/R, and the density-weighted force acts on the liquid side, so the
Laplace jump came out ~10 % high. kappa <- kappa / (1 + kappa d) moves each particle's value to
the interface; d comes from the Shepard-smoothed colour through the planar kernel profile.

What sets the static pressure jump: the density-weighted force on a liquid particle i is
-2 sigma kappa_i V_i sum_gas V_j grad W, the cross-phase pressure term's form, so with the
particles in balance a uniform liquid pressure p_G + sigma kappa holds each one: the jump is
sigma times the curvature where the force acts. Measured on the relaxed Laplace drop: the jump
equals sigma times the force-weighted liquid curvature to 0.1-0.2 % at 10, 20 and 40/D (sigma
0.1). So the jump's bias is the curvature's, and none of it is where the force sits.
"""

import numpy as np
import taichi as ti

from .kernel import corrected_divergence, gradient_terms, w_np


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
    """Pass 2 terms: N = sum (n_j - n_i) (x) gradW V_j and M = sum (x_j - x_i) (x) gradW V_j
    (:func:`kernel.gradient_terms` of the normals)."""
    return gradient_terms(ni, nj, d, grad, Vj)


@ti.func
def curvature_from_terms(t, corrected: ti.template()):
    """kappa_i = -div n from the pass-2 sums ``t`` (N, M of :func:`curvature_terms`).

    trace (Adami et al. 2010): kappa = -2 tr N / tr M, the divergence renormalised as if the
    neighbours surrounded i isotropically. corrected: kappa = -tr(N M^-1), the gradient of n
    with the full first-order correction matrix (Bonet-Lok), exact for a linear n field
    whatever the neighbour set. Only neighbours with valid normals enter, so the set is cut off
    across the interface band: there M_rr < M_tt, and for a circle (grad n = -e_t e_t / r) the
    trace form gives 2 M_tt / (M_rr + M_tt) / r, too large. Measured on the relaxed Laplace drop
    (20/D, sigma 0.1): liquid rim layer 1.085/R against its own 1/r = 1.048/R, and the pressure
    jump equals sigma times the force-weighted curvature to 0.2 %, so this bias is the jump's.
    Where M is nearly singular (det M < 0.1 (tr M / 2)^2: a one-sided set at the band's edge)
    the trace form is kept. Returns (kappa, valid).
    """
    trn = t[0] + t[3]
    trm = t[4] + t[7]
    k = 0.0
    ok = trm > 0.0
    if ok:
        k = -2.0 * trn / trm
        if ti.static(corrected):
            div, full = corrected_divergence(t)
            if full:
                k = -div
    return k, ok


@ti.func
def force_pair(Vi, Vj, ci, cj, rhoi, rhoj, grad, hu_adams: ti.template()):
    """Pass 3 term, times sigma kappa_i / V_i: 2 V_i weight_ij (c_j - c_i)/(rho_i + rho_j) grad W
    (hu-adams: (V_i^2 + V_j^2)(c_j - c_i)/(rho_i + rho_j) grad W)."""
    return 2.0 * Vi * pair_weight(Vi, Vj, hu_adams) * (cj - ci) / (rhoi + rhoj) * grad


@ti.func
def pair_curvature(kappa_i, kappa_j, j_valid):
    """Curvature of the interface element of a cross-phase pair: (kappa_i + kappa_j)/2, the
    interface's between the two (each particle's curvature mapped to the interface), or
    kappa_i where j has no valid normal. The colour-gradient pair term sits between i and j;
    with kappa_i alone a liquid particle at the tip of a film thinner than the curvature
    support carries its own, underestimated curvature on every pair (docs/validation.md, "The
    CSF's pull")."""
    out = kappa_i
    if j_valid:
        out = 0.5 * (kappa_i + kappa_j)
    return out


@ti.func
def along(s_kappa, s):
    """csf_curvature = pair-normal: the pair-curvature sum's component along the plain sum s,
    (s_kappa . s) s / |s|^2, the particle's own CSF direction with the pairs' curvature. The
    pair sum itself has a tangential part where the curvature varies along the surface:
    with kappa_ij = kappa_i + (kappa_j - kappa_i)/2 it gains (1/2) sum (kappa_j - kappa_i)
    (c_j - c_i) grad W, a one-sided gradient of kappa along the surface, which a uniform sigma
    does not exert. Measured at rest (csf_pull, 80 per D): circle of 8 spacings 0.955 of
    2 sigma (pair 0.963, particle 0.948); stadium 2 spacings thick 0.62 (pair 0.95, particle
    0.50): most of the pair form's pull at a thin tip is that tangential part."""
    out = ti.Vector([0.0, 0.0])
    q = s.norm_sqr()
    if q > 0.0:
        out = s_kappa.dot(s) / q * s
    return out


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

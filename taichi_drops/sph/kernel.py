"""Yang-Liu kernel (paper eq. 12) and its symmetric variable-h averages (paper eqs. 13-14).

W(s, h) = 1/(3 pi h^2) * { s^3 - 6 s + 6 on [0, 1);  (2 - s)^3 on [1, 2);  0 beyond },  s = r/h.
Its second derivative is never negative and its slope at s = 0 is not zero, which keeps
close particles apart (no pairing instability).
"""

from __future__ import annotations

import math

import numpy as np
import taichi as ti

SUPPORT = 2.0  # kernel support radius in units of h


@ti.func
def _shape(s):
    """Eq. (12) without its factor 1/(3 pi h^2): the polynomial at s = r/h."""
    t = ti.max(2.0 - s, 0.0)  # both arms, then a select: no branch per pair
    return ti.select(s < 1.0, s * s * s - 6.0 * s + 6.0, t * t * t)


@ti.func
def _slope(s):
    """d/ds of :func:`_shape`."""
    t = ti.max(2.0 - s, 0.0)
    return ti.select(s < 1.0, 3.0 * s * s - 6.0, -3.0 * t * t)


@ti.func
def w(r, h):
    """Eq. (12): Yang-Liu kernel value W(r, h)."""
    return _shape(r / h) / (3.0 * math.pi * h * h)


@ti.func
def dw(r, h):
    """Eq. (12): radial derivative dW/dr of the Yang-Liu kernel."""
    return _slope(r / h) / (3.0 * math.pi * h * h * h)


@ti.func
def w_inv(r, ih):
    """Eq. (12) at 1/h = ``ih``: W(r, h) with no division (the variable-h averages below)."""
    return _shape(r * ih) * ih * ih * (1.0 / (3.0 * math.pi))


@ti.func
def dw_inv(r, ih):
    """Eq. (12): dW/dr at 1/h = ``ih``, with no division."""
    return _slope(r * ih) * ih * ih * ih * (1.0 / (3.0 * math.pi))


@ti.func
def w_bar(r, hi, hj):
    """Eq. (13): symmetric kernel average W_ij = (W(r, h_i) + W(r, h_j)) / 2 (two reciprocals
    per pair, which the compiler can hoist out of i's neighbour loop, instead of four
    divisions)."""
    ihi = 1.0 / hi
    out = w_inv(r, ihi)
    if hj != hi:
        out = 0.5 * (out + w_inv(r, 1.0 / hj))
    return out


@ti.func
def dw_bar(r, hi, hj):
    """Eq. (14): symmetric gradient average; grad_i W_ij = dw_bar * r_ij / r."""
    ihi = 1.0 / hi
    out = dw_inv(r, ihi)
    if hj != hi:
        out = 0.5 * (out + dw_inv(r, 1.0 / hj))
    return out


@ti.func
def gradient_terms(fi, fj, d, grad, Vj):
    """One neighbour's part of the first-order corrected gradient of a vector field f (Bonet &
    Lok 1999): N = sum V_j (f_j - f_i) (x) grad W and M = sum V_j (x_j - x_i) (x) grad W,
    row-major, as one 8-vector (d = x_i - x_j). grad f = N M^-1, exact for a linear f."""
    df = (fj - fi) * Vj
    dx = -d * Vj
    return ti.Vector([df[0] * grad[0], df[0] * grad[1], df[1] * grad[0], df[1] * grad[1],
                      dx[0] * grad[0], dx[0] * grad[1], dx[1] * grad[0], dx[1] * grad[1]])


@ti.func
def corrected_divergence(t, cond=0.025):
    """(tr(N M^-1), valid) from the sums of :func:`gradient_terms`: the divergence of f, valid
    where M is far from singular (det M > cond (tr M)^2; a one-sided or one-row neighbour set
    is not). For a symmetric M, det / tr^2 = l1 l2 / (l1 + l2)^2: 0.025 admits eigenvalue
    ratios down to 1/38, 0.1 down to 1/8. On a square lattice at h = 1.3 dx every neighbour set
    but one row reads 0.21-0.25 (the full support 0.25, a flat surface row 0.24, a film two rows
    thick 0.225, a lone particle on a flat surface 0.215); one row reads 0."""
    trm = t[4] + t[7]
    det = t[4] * t[7] - t[5] * t[6]
    out = 0.0
    ok = trm > 0.0 and det > cond * trm * trm
    if ok:
        out = (t[0] * t[7] - t[1] * t[6] - t[2] * t[5] + t[3] * t[4]) / det
    return out, ok


def w_np(r: np.ndarray, h: float) -> np.ndarray:
    """Host (numpy) copy of eq. (12) for tests and set-up sums."""
    s = np.asarray(r, dtype=float) / h
    v = np.where(s < 1.0, s**3 - 6.0 * s + 6.0, np.where(s < 2.0, (2.0 - s) ** 3, 0.0))
    return v / (3.0 * math.pi * h * h)


def dw_np(r: np.ndarray, h: float) -> np.ndarray:
    s = np.asarray(r, dtype=float) / h
    g = np.where(s < 1.0, 3.0 * s**2 - 6.0, np.where(s < 2.0, -3.0 * (2.0 - s) ** 2, 0.0))
    return g / (3.0 * math.pi * h**3)


def lattice_sum(h_factor: float) -> float:
    """sum_j dx^2 W(r_ij, h) on an infinite square lattice (self included), h = h_factor dx.

    The reference value sigma_0 of the density re-initialisation; scale free (independent of dx).
    """
    n = math.ceil(SUPPORT * h_factor) + 1
    ij = np.arange(-n, n + 1, dtype=float)
    xx, yy = np.meshgrid(ij, ij)
    return float(w_np(np.hypot(xx, yy), h_factor).sum())


# sigma_0 as a function of h / sqrt(V): with adaptive resolution each particle's h follows the
# local band spacing while its volume lags by up to the split/merge thresholds, so the density
# re-initialisation divides by the lattice sum of the particle's own ratio (self term included).
TABLE_LO, TABLE_STEP, TABLE_N = 0.8, 0.005, 441  # ratios 0.8 ... 3.0


def lattice_sum_table() -> np.ndarray:
    return np.array([lattice_sum(TABLE_LO + k * TABLE_STEP) for k in range(TABLE_N)])


@ti.func
def sigma0(table, ratio):
    """Linear interpolation of :func:`lattice_sum_table` at h/sqrt(V) = ``ratio`` (clamped)."""
    s = (ti.min(ti.max(ratio, TABLE_LO), TABLE_LO + (TABLE_N - 1) * TABLE_STEP) - TABLE_LO) \
        / TABLE_STEP
    k = ti.min(ti.cast(ti.floor(s), ti.i32), TABLE_N - 2)
    t = s - k
    return (1.0 - t) * table[k] + t * table[k + 1]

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
def w(r, h):
    """Eq. (12): Yang-Liu kernel value W(r, h)."""
    s = r / h
    v = 0.0
    if s < 1.0:
        v = s * s * s - 6.0 * s + 6.0
    elif s < 2.0:
        t = 2.0 - s
        v = t * t * t
    return v / (3.0 * math.pi * h * h)


@ti.func
def dw(r, h):
    """Eq. (12): radial derivative dW/dr of the Yang-Liu kernel."""
    s = r / h
    g = 0.0
    if s < 1.0:
        g = 3.0 * s * s - 6.0
    elif s < 2.0:
        t = 2.0 - s
        g = -3.0 * t * t
    return g / (3.0 * math.pi * h * h * h)


@ti.func
def w_bar(r, hi, hj):
    """Eq. (13): symmetric kernel average W_ij = (W(r, h_i) + W(r, h_j)) / 2."""
    return 0.5 * (w(r, hi) + w(r, hj))


@ti.func
def dw_bar(r, hi, hj):
    """Eq. (14): symmetric gradient average; grad_i W_ij = dw_bar * r_ij / r."""
    return 0.5 * (dw(r, hi) + dw(r, hj))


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

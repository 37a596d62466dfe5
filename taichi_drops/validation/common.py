"""Helpers shared by the validation cases: drop measures on numpy snapshots."""

from __future__ import annotations

import numpy as np

from ..state import LIQUID


def liquid_centroid(snap: dict[str, np.ndarray], box: tuple[float, float]) -> np.ndarray:
    """Mass centroid of the liquid in a periodic box (offsets from one liquid particle)."""
    liq = snap["phase"] == LIQUID
    x, m = snap["x"][liq], snap["m"][liq]
    L = np.asarray(box)
    d = x - x[0]
    d -= L * np.round(d / L)
    return x[0] + (m[:, None] * d).sum(0) / m.sum()


def radial(snap: dict[str, np.ndarray], box: tuple[float, float], centre: np.ndarray):
    """Offsets from ``centre`` (minimum image) and distances of every particle."""
    L = np.asarray(box)
    d = snap["x"] - centre
    d -= L * np.round(d / L)
    return d, np.linalg.norm(d, axis=1)


def pressure_jump(snap, box, radius: float, h: float) -> float:
    """<p> over liquid at r < R - 3h minus <p> over gas at R + 3h < r < R + 0.5 (method.md §10)."""
    c = liquid_centroid(snap, box)
    _, r = radial(snap, box, c)
    liq = snap["phase"] == LIQUID
    inner = liq & (r < radius - 3 * h)
    outer = ~liq & (r > radius + 3 * h) & (r < radius + 0.5)
    return float(snap["p"][inner].mean() - snap["p"][outer].mean())


def anisotropy(snap, box) -> float:
    """(I_xx - I_yy)/(I_xx + I_yy) of the liquid about its centroid: the mode-2 amplitude."""
    c = liquid_centroid(snap, box)
    d, _ = radial(snap, box, c)
    liq = snap["phase"] == LIQUID
    m = snap["m"][liq]
    ixx = (m * d[liq, 0] ** 2).sum()
    iyy = (m * d[liq, 1] ** 2).sum()
    return float((ixx - iyy) / (ixx + iyy))


def nearest_distance(points: np.ndarray, targets: np.ndarray, box) -> np.ndarray:
    """Distance from each point to the nearest target (minimum image), in chunks."""
    L = np.asarray(box)
    out = np.empty(len(points))
    for k in range(0, len(points), 2000):
        rel = points[k:k + 2000, None, :] - targets[None]
        rel -= L * np.round(rel / L)
        out[k:k + 2000] = np.sqrt((rel**2).sum(-1).min(1))
    return out


def damped_relaxation(sim, until: float, sample: float) -> None:
    """Run ``sim`` to ``until``, halving every velocity each ``sample``: the damped start of the
    Laplace check and of the oscillation check's relaxed drop (the drop settles to its static
    equilibrium, which velocity damping cannot move)."""
    for t in np.arange(sim.t + sample, until + 1e-9, sample):
        sim.run(t)
        sim.state.scale_velocity(0.5)

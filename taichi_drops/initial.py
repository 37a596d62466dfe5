"""Initial particle layouts (numpy only, no Taichi).

Both phases start on one square lattice of spacing dx = D/resolution filling the periodic box
(docs/method.md §3: the Laplace pressure builds up over about two time units). The centre-of-mass
frame and the drop placement follow paper eqs. 1-5 and docs/method.md §1.
"""

from __future__ import annotations

import math

import numpy as np

from .bands import band_index
from .config import Config, ConfigError
from .state import GAS, LIQUID


def lattice_box(cfg: Config) -> tuple[float, float]:
    """The box actually used: each side rounded to a whole number of lattice spacings."""
    nx = round(cfg.box[0] / cfg.dx)
    ny = round(cfg.box[1] / cfg.dx)
    return nx * cfg.dx, ny * cfg.dx


def drop_centres(cfg: Config) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """(centre, radius, velocity) of each drop for the configured case, in the box frame."""
    L = np.array(lattice_box(cfg))
    mid = 0.5 * L
    if cfg.case == "collision":
        d_l, d_s = 1.0, cfg.delta
        sep = 0.5 * (d_l + d_s) + cfg.gap  # centre distance along the axis
        X = 0.5 * cfg.x * (d_l + d_s)  # offset across it (impact parameter, eq. 4)
        m_l, m_s = d_l**2, d_s**2  # 2D masses scale as d^2
        c_l = np.array([-sep, -X]) * m_s / (m_l + m_s)
        c_s = np.array([sep, X]) * m_l / (m_l + m_s)
        # relative speed 1, zero total momentum (centre-of-mass frame)
        u_l = np.array([m_s / (m_l + m_s), 0.0])
        u_s = np.array([-m_l / (m_l + m_s), 0.0])
        drops = [(mid + c_l, 0.5 * d_l, u_l), (mid + c_s, 0.5 * d_s, u_s)]
    else:
        drops = [(mid, 0.5, np.asarray(cfg.drop_velocity, dtype=float))]
    for c, r, _ in drops:
        if np.any(c - r < 0) or np.any(c + r > L):
            raise ConfigError(f"box: {tuple(cfg.box)} is too small for the drops "
                              f"(a drop of radius {r:g} centred at {tuple(np.round(c, 3))})")
    if len(drops) == 2:
        (c1, r1, _), (c2, r2, _) = drops
        if np.linalg.norm(c1 - c2) < r1 + r2 + 2.0 * cfg.h:
            raise ConfigError(f"gap: drops overlap or touch at this resolution; need gap > "
                              f"{2 * cfg.h:.3g} D")
    return drops


def _half_sides(cfg: Config) -> np.ndarray:
    """Half sides of the square drop (side D) or of the sheet (length, thickness) [D]."""
    return 0.5 * (np.asarray(cfg.sheet) if cfg.case == "sheet" else np.ones(2))


def _lattice(L: tuple[float, float], n: tuple[int, int]) -> np.ndarray:
    gx, gy = np.meshgrid((np.arange(n[0]) + 0.5) * L[0] / n[0],
                         (np.arange(n[1]) + 0.5) * L[1] / n[1], indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def liquid_distance(cfg: Config, x: np.ndarray) -> np.ndarray:
    """Distance of points to the liquid of the initial layout (0 inside), minimum image [D]."""
    L = np.array(lattice_box(cfg))
    if cfg.case in ("square", "sheet"):
        rel = x - 0.5 * L
        rel -= L * np.round(rel / L)
        q = np.abs(rel) - _half_sides(cfg)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1)
    d = np.full(len(x), np.inf)
    for c, r, _ in drop_centres(cfg):
        rel = x - c
        rel -= L * np.round(rel / L)
        d = np.minimum(d, np.maximum(np.linalg.norm(rel, axis=1) - r, 0.0))
    return d


def gas_bands(cfg: Config, fine_gas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gas positions and masses laid out directly at the band spacing of eq. (19).

    Band 0 keeps the points of the fine lattice (continuous with the liquid); band k >= 1 is
    cut from a lattice of spacing min(C_r^k dS_0, dS_max) (adjusted to fit the periodic box).
    The seams between bands are evened out by :meth:`taichi_drops.asr.Adapter.relax`.
    """
    L = lattice_box(cfg)
    ds0, cr = cfg.dx, cfg.asr_cr

    k_cap = max(0, math.ceil(math.log(cfg.asr_ds_max / ds0) / math.log(cr) - 1e-9))
    d0 = liquid_distance(cfg, fine_gas)
    keep = band_index(cfg, d0) == 0 if k_cap > 0 else np.ones(len(fine_gas), bool)
    xs, ms = [fine_gas[keep]], [np.full(keep.sum(), cfg.rho_gas * ds0 * ds0)]
    for k in range(1, k_cap + 1):
        s = min(ds0 * cr**k, cfg.asr_ds_max)
        n = (max(1, round(L[0] / s)), max(1, round(L[1] / s)))
        p = _lattice(L, n)
        b = band_index(cfg, liquid_distance(cfg, p))
        sel = (b == k) if k < k_cap else (b >= k)
        xs.append(p[sel])
        ms.append(np.full(sel.sum(), cfg.rho_gas * L[0] / n[0] * L[1] / n[1]))
    return np.concatenate(xs), np.concatenate(ms)


def particles(cfg: Config) -> dict[str, np.ndarray]:
    """Arrays for :meth:`ParticleState.load`: x, u, m, rho, rho0, p, h, phase, tag.

    With adaptive resolution the gas is laid out at the band spacing (:func:`gas_bands`)."""
    dx = cfg.dx
    Lx, Ly = lattice_box(cfg)
    nx, ny = round(Lx / dx), round(Ly / dx)
    x = _lattice((Lx, Ly), (nx, ny))
    n = len(x)
    u = np.zeros((n, 2))
    phase = np.full(n, GAS, dtype=np.int32)
    tag = np.zeros(n, dtype=np.int32)
    if cfg.case in ("square", "sheet"):
        inside = np.all(np.abs(x - 0.5 * np.array([Lx, Ly])) < _half_sides(cfg), axis=1)
        phase[inside] = LIQUID
        tag[inside] = 1
    else:
        for k, (c, r, vel) in enumerate(drop_centres(cfg), start=1):
            inside = np.linalg.norm(x - c, axis=1) < r
            phase[inside] = LIQUID
            tag[inside] = k
            u[inside] = vel
            if cfg.case == "drop" and cfg.mode2 != 0.0:
                rel = x[inside] - c
                u[inside] += cfg.mode2 * np.stack([rel[:, 0], -rel[:, 1]], axis=1)
    if cfg.case == "collision":
        # the lattice's drop areas differ slightly from pi d^2/4: rescale the speeds so that
        # the total momentum is zero and the relative speed stays exactly 1
        m1, m2 = np.count_nonzero(tag == 1), np.count_nonzero(tag == 2)
        u[tag == 1, 0] = m2 / (m1 + m2)
        u[tag == 2, 0] = -m1 / (m1 + m2)
    rho0 = np.where(phase == LIQUID, 1.0, cfg.rho_gas)
    m = rho0 * dx * dx
    p = np.zeros(n)
    if cfg.case in ("collision", "drop") and cfg.initial_pressure == "laplace":
        # each drop at rest in its frame holds the Laplace pressure sigma / R (2D) over the
        # gas at 0: starting there, the CSF does not ring the drop's breathing mode, and the
        # first snapshot shows the pressure the run will have
        for k, (_, r, _) in enumerate(drop_centres(cfg), start=1):
            p[tag == k] = cfg.sigma / r
    rho = rho0 + p / cfg.c_sound**2  # the linear equation of state, inverted
    if cfg.asr:
        liq = phase == LIQUID
        gx_, gm_ = gas_bands(cfg, x[~liq])
        ng = len(gx_)
        x = np.concatenate([x[liq], gx_])
        u = np.concatenate([u[liq], np.zeros((ng, 2))])
        m = np.concatenate([m[liq], gm_])
        p = np.concatenate([p[liq], np.zeros(ng)])
        rho = np.concatenate([rho[liq], np.full(ng, cfg.rho_gas)])
        rho0 = np.concatenate([rho0[liq], np.full(ng, cfg.rho_gas)])
        phase = np.concatenate([phase[liq], np.full(ng, GAS, dtype=np.int32)])
        tag = np.concatenate([tag[liq], np.zeros(ng, dtype=np.int32)])
        n = len(x)
        h = cfg.h_factor * np.sqrt(m / rho0)
    else:
        h = np.full(n, cfg.h)
    return dict(x=x, u=u, m=m, rho=rho, rho0=rho0, p=p, h=h, phase=phase, tag=tag)

"""The CSF's pull on half a body at rest: 2 sigma per unit width, whatever the shape.

Cut a closed liquid body (a circle), or a sheet with rounded ends, by a line across it: the
surface-tension force on the part beyond the line is sigma times the change of the surface's
unit tangent from one crossing of the line to the other, 2 sigma for two crossings (the
divergence theorem; for the circle the same as its Laplace pressure on the chord, sigma/R x
2R). So sum_i m_i f_i over the particles beyond the line, against 2 sigma, tests the CSF's
force as a whole, the part a retracting rim or a stretched neck feels, where the Laplace jump
tests it against the pressure only (docs/validation.md, "The CSF's pull, by momentum and at
rest").

Shapes are cut from the square lattice of one start (spacing 1/resolution), every particle at
rest with its phase's reference density; the outer forces are computed once (no step):
``circle`` of radius R spacings (the line through its centre), ``stadium`` (a sheet 2R thick
with semicircular ends, the line across its middle), ``rim`` (a sheet 8 spacings thick ending
in a circular bulb of radius R). Measured at the defaults (2026-12-18): circle R = 4 / 8 / 16:
0.975 / 0.948 / 0.961; stadium R = 4 / 8: 0.919 / 0.944; rim R = 6: 0.926; and the sheets
of the draft collisions' necks, stadium R = 1 / 2 (2 and 4 spacings thick): 0.50 / 0.75 (in a
film two spacings thick each face's colour gradient integrates to 0.77 per unit length, not
0.974: the two faces' gradients cancel in part). Of the deficit,
2.6 % is the colour gradient's own integral across a flat lattice interface (0.974 per unit
length at h = 1.3 spacings); the rest is the curvature mapping's: without it the stadium's
pull is 0.984 (R = 4), the circle's 1.054 / 0.983 (R = 4 / 8).
"""

from __future__ import annotations

import math

import numpy as np

from .. import config
from ..simulation import Simulation
from ..state import GAS, LIQUID
from . import Result

SHAPES = ("circle", "stadium", "rim")


def _inside(shape: str, R: float, dx: float, half_length: float):
    """Membership test of (X, Y) about the box centre: a circle of radius R spacings, or a
    sheet along x (half-length ``half_length``) ending in circles of radius R, as thick as
    them (stadium) or 8 spacings thick (rim)."""
    r = R * dx
    if shape == "circle":
        return lambda X, Y: X**2 + Y**2 < r**2
    if shape not in SHAPES:
        raise config.ConfigError(f"shape: one of {', '.join(SHAPES)}, got {shape!r}")
    hh, L = (r if shape == "stadium" else 4 * dx), half_length
    return lambda X, Y: (((np.abs(Y) < hh) & (np.abs(X) < L))
                         | ((np.abs(X) - L) ** 2 + Y**2 < r**2))


def measure(shapes: list[tuple[str, float]], resolution: int = 80, sigma: float = 1.0 / 30.0,
            **overrides) -> list[dict]:
    """Pull / 2 sigma on the right half of each (shape, R in spacings), and the CSF-weighted
    curvature of the liquid times the body's area radius (circles: the Laplace jump's
    curvature at the start, before the drop relaxes)."""
    dx = 1.0 / resolution
    box = (2.4, 1.2)
    cfg = config.make(case="sheet", sheet=(1.0, 0.1), we=1.0 / sigma, box=box,
                      resolution=resolution, t_end=0.01, **overrides)
    sim = Simulation(cfg)
    base = sim.snapshot()
    centre = 0.5 * np.asarray(box)
    out = []
    for shape, R in shapes:
        a = {k: v.copy() for k, v in base.items()}
        X, Y = (a["x"] - centre).T
        liq = _inside(shape, R, dx, 0.4)(X, Y)
        a["phase"] = np.where(liq, LIQUID, GAS).astype(a["phase"].dtype)
        a["rho0"] = np.where(liq, 1.0, cfg.rho_gas).astype(a["rho0"].dtype)
        a["rho"] = a["rho0"].copy()
        a["m"] = a["rho0"] * dx * dx
        a["mr"] = a["m"].copy()
        a["p"] = np.zeros_like(a["p"])
        a["u"] = np.zeros_like(a["u"])
        sim.state.load(a)
        sim.solver.prepare()
        s = sim.snapshot(("x", "f", "m", "kappa", "phase"))
        right = s["x"][:, 0] > centre[0]
        mf = s["m"][:, None] * s["f"]
        pull = -mf[right, 0].sum() / (2.0 * sigma)
        lq = s["phase"] == LIQUID
        F = np.hypot(mf[:, 0], mf[:, 1])
        k_f = float((s["kappa"] * F)[lq].sum() / F[lq].sum())
        out.append(dict(shape=shape, radius_spacings=R, pull_ratio=float(pull),
                        kappa_force_weighted_r=k_f * math.sqrt(lq.sum() * dx * dx / math.pi)))
    return out


def run(**overrides) -> list[Result]:
    """Circles of 4, 8 and 16 spacings, stadiums of 4 and 8, a bulb of 6: within 10 % of
    2 sigma (the Taylor-Culick check's band), 2 % the goal. The stadiums 2 and 4 spacings thick
    (the draft collisions' necks and sheets) are reported: 0.50 and 0.75 of 2 sigma."""
    shapes = [("circle", 4), ("circle", 8), ("circle", 16), ("stadium", 4), ("stadium", 8),
              ("rim", 6), ("stadium", 1), ("stadium", 2)]
    rows = []
    for m in measure(shapes, **overrides):
        thin = m["shape"] == "stadium" and m["radius_spacings"] < 4
        rows.append(Result("csf-pull", f"CSF pull / 2 sigma, {m['shape']} R = "
                           f"{m['radius_spacings']:g} spacings" + (" (reported)" if thin else ""),
                           m["pull_ratio"], 1.0, math.inf if thin else 0.10, goal=0.02,
                           extra=m))
    return rows

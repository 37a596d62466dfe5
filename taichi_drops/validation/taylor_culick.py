"""Taylor-Culick retraction of a planar liquid sheet: the rim speed against
v = sqrt(2 sigma / (rho_L H)) (Taylor 1959, Culick 1960; in 2D planar the same law).

A water sheet of thickness H (N particles across) and length 24 H lies at rest in air (the
water/air ratio) in a periodic box with 3 H of gas above and below and 3 H beyond each end.
Both ends retract; the rim collects the liquid and, once it holds enough mass, moves at the
constant Culick speed, whatever the viscosity (the momentum balance of the rim alone sets it:
rho H v^2 = 2 sigma). Capillary time tau = sqrt(rho_L H^3 / sigma); the rim travels about
1.4 H per tau. The rim speed is the slope of a straight-line fit of the rim's centre, the
thickest place of the liquid body (both ends folded together), over t in [t_fit, t_end]
(default [3 tau, 6 tau]; 8.5 H of travel by 6 tau). The tip speed (the slope of the
half-length) is reported too: the rim's radius grows as it collects liquid, so the tip lags
the centre by dr/dt = v H / (2 pi r), 0.10-0.14 v in that window.

Defaults: H = 0.1 D (the thickness of the sheets and ligaments of the We 30-53 collisions),
sigma = 1/30 (We 30), Re from Oh = 3.7e-3 as in the collisions (mu_L = 6.8e-4; Oh_H =
mu_L / sqrt(rho_L sigma H) = 0.012), so N particles across is a resolution of 10 N per D:
N = 2 is the draft collisions' 20/D.

The rim's pull: by momentum, one end's liquid gains x-momentum at 2 sigma per unit width
(rho H v^2 = 2 sigma: the Culick balance), whatever the viscosity; in the model that force is
the CSF's (and the viscous force's, whose sum over one end is its small flux across the
centre). ``pull_ratio`` is the outer force summed over one end (half the difference of the two
halves' sums of m f_x), averaged over the samples from 0.5 tau (the square end has rounded) to
``t_meet`` (the first sample at which the liquid at the sheet's centre is thicker than 1.5 H:
the rims have met), against 2 sigma. The rim's speed goes about as the square root of the pull
averaged since the start (the rim's momentum holds its whole history). Cross-checked with a
scratch momentum balance at 8 across on the 16 H sheet (2026-12-18): over [0.5, 2.5] tau one
end's momentum grows at 0.860 of 2 sigma and the force averages 0.869 (sampled every 0.05
tau), so the SPH rim lags by the pull, not by a drag (from the gas, the shift or the
dissipation). From 2.5 tau the capillary waves ahead of the rims carry a pressure across the
centre (0.07-0.08 sigma/H at 3-3.5 tau) and the momentum alone no longer measures the pull.

Rupture: the first sample at which the liquid holds two or more fragments of 5 or more
particles of the base resolution (the sheet pinched or tore); the speed is then fitted only up
to that time and the row fails.
"""

from __future__ import annotations

import math

import numpy as np

from .. import config
from ..analysis.outcome import is_debris
from ..simulation import Simulation
from ..state import LIQUID
from . import Result


def _rim_centre(thick: np.ndarray, mid: np.ndarray, H: float) -> float:
    """Centroid of the thickness in excess of 1.2 H over the run of bins round the thickest
    one (the rim; capillary waves ahead of it stay under 1.2 H); the thickest bin if none."""
    k = int(np.argmax(thick))
    ex = np.maximum(thick - 1.2 * H, 0.0)
    if ex[k] <= 0.0:
        return float(mid[k])
    lo, hi = k, k
    while lo > 0 and ex[lo - 1] > 0.0:
        lo -= 1
    while hi < len(ex) - 1 and ex[hi + 1] > 0.0:
        hi += 1
    w = ex[lo:hi + 1]
    return float((w * mid[lo:hi + 1]).sum() / w.sum())


def measure(across: int = 8, thickness: float = 0.1, sigma: float = 1.0 / 30.0,
            t_end: float = 6.0, t_fit: float = 3.0, sample: float = 0.1,
            length: float = 24.0, gas: float = 3.0, **overrides) -> dict:
    """Times in capillary times, lengths in sheet thicknesses (``length``, ``gas``)."""
    H = float(thickness)
    resolution = across / H
    if abs(resolution - round(resolution)) > 1e-9 or across % 2:
        raise config.ConfigError(f"across: {across} particles across a sheet of {H:g} D needs an "
                                 "even number and a whole number of particles per D")
    resolution = round(resolution)
    dx = 1.0 / resolution

    def even(n_h: float) -> float:  # a box side of an even number of spacings
        return 2 * math.ceil(n_h * H / dx / 2 - 1e-9) * dx

    # at least 16 spacings across (three kernel supports: the thinnest sheets)
    box = (even(length + 2 * gas), max(even(1 + 2 * gas), 16 * dx))
    tau = math.sqrt(H**3 / sigma)
    cfg = config.make(case="sheet", sheet=(length * H, H), we=1.0 / sigma, box=box,
                      resolution=resolution, t_end=t_end * tau, **overrides)
    sim = Simulation(cfg)
    s0 = sim.snapshot(("x", "phase"))
    liq = s0["phase"] == LIQUID
    rows_across = len(np.unique(np.round(s0["x"][liq, 1] / dx, 6)))
    assert rows_across == across, (rows_across, across)
    centre = 0.5 * np.asarray(box)
    ts, half, rim_x, pull_t, t_rupture, t_meet = [], [], [], [], None, None
    for t in np.arange(0.0, t_end + 1e-9, sample):
        if t > 0:
            sim.run(t * tau)
        frags = sim.fragments()  # sets every record's fragment label
        s = sim.snapshot(("x", "f", "phase", "label", "m", "rho0"))
        liq = s["phase"] == LIQUID
        right = s["x"][:, 0] > centre[0]
        mf = s["m"] * s["f"][:, 0]
        pull_t.append(0.5 * (mf[~right].sum() - mf[right].sum()) / (2.0 * sigma))  # one end
        mid = liq & (np.abs(s["x"][:, 0] - centre[0]) < dx)  # two columns
        if t_meet is None and (s["m"][mid] / s["rho0"][mid]).sum() / (2.0 * dx) > 1.5 * H:
            t_meet = t
        labels, counts = np.unique(s["label"][liq], return_counts=True)
        body = liq & (s["label"] == labels[np.argmax(counts)])  # the largest body
        xs = s["x"][body, 0]
        ts.append(t)
        half.append(0.5 * (xs.max() - xs.min()) / H)
        # the rim's centre, both ends folded together: the thickness of one end per bin of
        # one spacing along |x - centre| (particle areas m / rho0 / dx / 2 ends: thin-liquid
        # refinement makes the areas unequal; three-bin mean)
        ax = np.abs(s["x"][body, 0] - centre[0])
        edges = np.arange(0.0, ax.max() + 2 * dx, dx)
        area = s["m"][body] / s["rho0"][body]
        thick = np.convolve(np.histogram(ax, edges, weights=area)[0] * 0.5 / dx, np.ones(3) / 3,
                            "same")
        rim_x.append(_rim_centre(thick, 0.5 * (edges[:-1] + edges[1:]), H) / H)
        if t_rupture is None and sum(1 for f in frags if not is_debris(f.size)) >= 2:
            t_rupture = t
            break
    ts_, half_ = np.array(ts), np.array(half)
    fit = ts_ >= t_fit
    tip = speed = float("nan")
    if fit.sum() >= 3:
        tip = -np.polyfit(ts_[fit], half_[fit], 1)[0] * H / tau  # H per tau -> U
        speed = -np.polyfit(ts_[fit], np.array(rim_x)[fit], 1)[0] * H / tau
    pwin = (ts_ >= 0.5 - 1e-9) & (ts_ < (t_end + 1.0 if t_meet is None else t_meet) - 1e-9)
    pull = float(np.mean(np.array(pull_t)[pwin])) if pwin.any() else float("nan")
    v_tc = math.sqrt(2.0 * sigma / H)
    return dict(speed=speed, v_tc=v_tc, ratio=speed / v_tc, tip_speed=tip,
                tip_ratio=tip / v_tc, pull_ratio=pull, t_meet=t_meet,
                t_rupture=t_rupture, tau=tau, resolution=resolution,
                n=sim.n, rim_position_h=rim_x,
                times_tau=ts_.tolist(), half_length_h=half_.tolist(), wall=sim.wall,
                particle_steps_per_s=sim.particle_steps_per_s)


def run(across: int | None = None, t_end: float | None = None, **overrides) -> list[Result]:
    """Full size: N = 2, 4, 8 and 16 particles across; pass within 10 % at 8 and 16 (the
    thinner ones are reported against the same law)."""
    out = []
    for n in [across] if across else [2, 4, 8, 16]:
        kw = dict(overrides)
        if t_end is not None:
            kw["t_end"] = t_end
        m = measure(n, **kw)
        tol = 0.10 if n >= 8 else math.inf
        note = f"ruptured at t = {m['t_rupture']:.2f} tau" if m["t_rupture"] is not None \
            else "no rupture"
        note += f"; CSF pull on one end {m['pull_ratio']:.3f} of 2 sigma"
        r = Result("taylor-culick", f"rim speed, {n} particles across"
                   + ("" if n >= 8 else " (reported)"), m["speed"], m["v_tc"], tol, note=note,
                   extra=m)
        if m["t_rupture"] is not None:
            r.passed = False
        out.append(r)
    return out

"""Adaptive-resolution checks (method.md §10): conservation, bands (eq. 19), particle count, and
the solver's analytic cases with ASR on against ASR off."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import config
from ..bands import band_spacing
from ..initial import lattice_box
from ..simulation import Simulation
from ..state import GAS, LIQUID
from . import Result, check
from .common import nearest_distance


def _translating(resolution: int, box: tuple[float, float], **overrides) -> config.Config:
    return config.make(case="drop", we=overrides.pop("we", 10.0), re=overrides.pop("re", 1000.0),
                       drop_velocity=(1.0, 0.0), box=box, resolution=resolution, asr=True,
                       **overrides)


def conservation(resolution: int = 20, t_end: float = 3.0, min_events: int = 1000,
                 **overrides) -> list[Result]:
    """A drop crossing adapting gas: mass per phase and momentum through every ASR call."""
    cfg = _translating(resolution, overrides.pop("box", (4.0, 3.0)),
                       asr_interval=overrides.pop("asr_interval", 2), **overrides)
    sim = Simulation(cfg)
    sim.asr_audit = []
    m0 = sim.totals()
    sim.run(t_end)
    m1 = sim.totals()
    audit = np.array(sim.asr_audit)  # before: m_l, m_g, Px, Py, sum m|u|, n; after: m_l .. Py
    events = sim.asr_totals["split"] + sim.asr_totals["merge"]
    err_l = abs(m1["mass_liquid"] - m0["mass_liquid"]) / m0["mass_liquid"]
    err_g = abs(m1["mass_gas"] - m0["mass_gas"]) / m0["mass_gas"]
    dp = np.hypot(audit[:, 8] - audit[:, 2], audit[:, 9] - audit[:, 3])
    dp_rel = float((dp / audit[:, 4]).max()) if len(dp) else 0.0
    extra = dict(events=events, splits=sim.asr_totals["split"], merges=sim.asr_totals["merge"],
                 asr_calls=sim.asr_totals["calls"], n_start=int(audit[0, 5]) if len(audit) else 0,
                 n_end=sim.n, mass_liquid_rel=err_l, mass_gas_rel=err_g,
                 ke_lost_in_merges=float(sim.adapter.ke_loss[None]), fp=_fp())
    return [
        Result("asr-conservation", "worst relative mass error per phase over the run",
               max(err_l, err_g), 0.0, 1e-12, extra=extra),
        Result("asr-conservation", "split/merge momentum change |dP| / sum m|u| (worst call)",
               dp_rel, 0.0, 1e-12, extra=extra),
        check("asr-conservation", f"split + merge events >= {min_events}", events >= min_events,
              float(events)),
    ]


def _fp() -> int:
    from .. import runtime

    return runtime.current().fp


def bands(resolution: int = 20, t_end: float = 1.0,
          plot: str | None = "validation-results/asr-bands.png",
          **overrides) -> list[Result]:
    """Band labelling and particle sizes against distance to the liquid, after a drop has
    crossed the gas for ``t_end``: (a) the reference spacing each particle was given,
    sqrt(m_r/rho0), against eq. 19 at an independently measured distance (numpy, nearest liquid
    particle): within one band; (b) the particle's own size sqrt(m/rho0): its mass ratio to
    eq. 19's reference mass inside the split/merge window [gamma_m, gamma_s]."""
    cfg = _translating(resolution, overrides.pop("box", (4.0, 3.0)), **overrides)
    sim = Simulation(cfg)
    sim.run(t_end)
    s = sim.snapshot(("x", "m", "mr", "rho0", "phase"))
    L = np.array(lattice_box(cfg))
    gas, liq = s["phase"] == GAS, s["phase"] == LIQUID
    d = nearest_distance(s["x"][gas], s["x"][liq], L)  # to the nearest liquid particle
    rho0 = s["rho0"][gas]
    ds = np.sqrt(s["m"][gas] / rho0)
    ds_ref = np.sqrt(s["mr"][gas] / rho0)
    eq19 = band_spacing(cfg, d)
    label_dev = np.abs(np.log(ds_ref / eq19) / np.log(cfg.asr_cr))  # in bands
    frac_label = float(np.mean(label_dev <= 1.0 + 1e-9))
    ratio = (ds / eq19) ** 2
    inside = (ratio >= cfg.asr_gamma_m) & (ratio <= cfg.asr_gamma_s)
    frac_mass = float(np.mean(inside))
    if plot:
        _plot_bands(cfg, d, ds, ds_ref, Path(plot))
    extra = dict(n_gas=int(gas.sum()), t=sim.t, plot=plot or "", mass_ratio_min=float(ratio.min()),
                 mass_ratio_max=float(ratio.max()), worst_label_bands=float(label_dev.max()),
                 splits=sim.asr_totals["split"], merges=sim.asr_totals["merge"])
    return [Result("asr-bands", "fraction of gas particles labelled within one band of eq. 19",
                   frac_label, 1.0, 0.01, extra=extra),
            Result("asr-bands", "fraction of gas particles with m / m_r(eq. 19) in "
                   f"[{cfg.asr_gamma_m:g}, {cfg.asr_gamma_s:g}]", frac_mass, 1.0, 0.05,
                   extra=extra)]


def _plot_bands(cfg: config.Config, d: np.ndarray, ds: np.ndarray, ds_ref: np.ndarray,
                path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.scatter(d, ds / cfg.dx, s=2, alpha=0.4, label="particle size sqrt(m/rho0)")
    ax.scatter(d, ds_ref / cfg.dx, s=1, alpha=0.4, c="tab:orange",
               label="assigned reference spacing")
    dd = np.linspace(0.0, d.max(), 800)
    ax.plot(dd, band_spacing(cfg, dd) / cfg.dx, "k-", lw=1.2,
            label="eq. 19 reference spacing")
    ax.set_xlabel("distance to the liquid [D]")
    ax.set_ylabel("particle spacing sqrt(m/rho0) / dS_0")
    ax.set_title(f"ASR bands: K={cfg.asr_k:g}, C_r={cfg.asr_cr:g}, dS_0=D/{cfg.resolution}")
    ax.legend(loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def count(resolution: int = 40, t_end: float = 0.05, **overrides) -> list[Result]:
    """Two D = 1 drops in the paper's 30 D x 20 D box: total particle count against uniform."""
    cfg = config.make(case="collision", we=overrides.pop("we", 30.0),
                      box=overrides.pop("box", (30.0, 20.0)), resolution=resolution, asr=True,
                      t_end=t_end, **overrides)
    sim = Simulation(cfg)
    n0 = sim.n
    sim.run(t_end)
    Lx, Ly = lattice_box(cfg)
    uniform = round(Lx * resolution) * round(Ly * resolution)
    s = sim.snapshot(("phase",))
    target = 25000 if resolution == 40 else None  # the figure; elsewhere 10x fewer
    extra = dict(n_after_setup=n0, n=sim.n, liquid=int((s["phase"] == LIQUID).sum()),
                 uniform=uniform, reduction=uniform / sim.n, t=sim.t,
                 asr=sim.asr_totals)
    bound = target or round(uniform / 10)
    return [check("asr-count", f"total particle count (uniform lattice {uniform}; target "
                  f"<= {bound})", sim.n <= bound, float(sim.n), **extra)]


def physics(resolution: int = 20, cases: tuple[str, ...] = ("laplace", "oscillation",
                                                            "translation"),
            quick: bool = False, with_off: bool = False, **overrides) -> list[Result]:
    """The solver's analytic cases with ASR on (each must pass), and the difference of every
    measured figure from ASR off, which must stay below that figure's tolerance; ``with_off``
    also returns the ASR-off rows themselves (each must pass too: the uniform check)."""
    from . import laplace, oscillation, translation

    runs = {
        "laplace": lambda **kw: laplace.run(sigma=0.1, resolution=resolution,
                                            t_end=3.0 if quick else 6.0, **kw),
        "oscillation": lambda **kw: oscillation.run(sigma=0.1, resolution=resolution,
                                                    periods=1.6 if quick else 3.0,
                                                    control=False, **kw),
        "translation": lambda **kw: translation.run(resolution=resolution,
                                                    t_end=1.5 if quick else 5.0, **kw),
    }
    overrides.pop("asr", None)
    out = []
    for name in cases:
        on = runs[name](asr=True, **overrides)
        off = runs[name](asr=False, **overrides)
        out += on
        if with_off:
            out += [Result(f"{r.case} (ASR off)", r.quantity, r.measured, r.expected,
                           r.tolerance, goal=r.goal, extra=r.extra) for r in off]
        for a, b in zip(on, off, strict=True):
            if not math.isfinite(a.tolerance):
                continue  # reported-only rows have no tolerance to compare against
            tol = a.tolerance * abs(a.expected) if a.expected != 0 else a.tolerance
            out.append(Result(f"asr-{name}", f"{a.quantity}: ASR on - off", a.measured - b.measured,
                              0.0, tol, extra=dict(on=a.measured, off=b.measured,
                                                   n_on=a.extra.get("n"), n_off=b.extra.get("n"))))
    return out


def static(resolution: int = 20, t_end: float = 2.0, **overrides) -> list[Result]:
    """A drop at rest in banded gas: the gas density stays within 3 % of its reference across
    band transitions (method.md §10: 1-3 %), and the layout is stable (few split/merge events)."""
    cfg = config.make(case="drop", we=overrides.pop("we", 10.0), re=overrides.pop("re", 1000.0),
                      box=overrides.pop("box", (3.0, 3.0)), resolution=resolution, asr=True,
                      **overrides)
    sim = Simulation(cfg)
    sim.run(t_end)
    s = sim.snapshot(("x", "rho", "rho0", "phase", "h", "m", "u"))
    L = np.array(lattice_box(cfg))
    gas = s["phase"] == GAS
    far = nearest_distance(s["x"][gas], s["x"][~gas], L) > 3 * cfg.h
    dev = s["rho"][gas][far] / s["rho0"][gas][far] - 1.0
    ratio = s["h"][gas] / np.sqrt(s["m"][gas] / s["rho0"][gas])
    events = sim.asr_totals["split"] + sim.asr_totals["merge"]
    extra = dict(rho_dev_min=float(dev.min()), rho_dev_max=float(dev.max()),
                 rho_dev_rms=float(np.sqrt((dev**2).mean())), n=sim.n, events=events,
                 h_over_sqrtV=[float(ratio.min()), float(ratio.max())],
                 gas_u_max=float(np.linalg.norm(s["u"][gas], axis=1).max()))
    return [Result("asr-static", "gas max|rho/rho0 - 1| beyond 3h from the liquid",
                   float(np.abs(dev).max()), 0.0, 0.03, extra=extra),
            Result("asr-static", "split + merge events / particles over the run (a static drop)",
                   events / sim.n, 0.0, 0.05, extra=extra)]

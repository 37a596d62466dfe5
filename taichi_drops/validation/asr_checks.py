"""Adaptive-resolution checks (METHOD §4.4): conservation, bands (eq. 19), particle count, and
the solver's analytic cases with ASR on against ASR off."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import config
from ..asr import band_spacing
from ..initial import lattice_box
from ..simulation import Simulation
from ..state import GAS, LIQUID
from . import Result, check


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
    m0 = sim.solver.totals_dict()
    sim.advance(t_end)
    m1 = sim.solver.totals_dict()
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


def bands(resolution: int = 20, t_end: float = 1.0, plot: str | None = "asr-bands.png",
          **overrides) -> list[Result]:
    """Measured spacing sqrt(m/rho0) of gas particles against distance: eq. 19 within a band."""
    cfg = _translating(resolution, overrides.pop("box", (4.0, 3.0)), **overrides)
    sim = Simulation(cfg)
    sim.advance(t_end)
    s = sim.snapshot(("x", "m", "rho0", "phase"))
    L = np.array(lattice_box(cfg))
    gas, liq = s["phase"] == GAS, s["phase"] == LIQUID
    xl = s["x"][liq]
    d = np.empty(gas.sum())
    for k0 in range(0, len(d), 2000):  # distance to the nearest liquid particle
        rel = s["x"][gas][k0:k0 + 2000, None, :] - xl[None]
        rel -= L * np.round(rel / L)
        d[k0:k0 + 2000] = np.sqrt((rel**2).sum(-1).min(1))
    ds = np.sqrt(s["m"][gas] / s["rho0"][gas])
    ref = np.array([band_spacing(cfg, v) for v in d])
    dev = np.log(ds / ref) / np.log(cfg.asr_cr)  # in bands
    edges = np.linspace(0.0, d.max(), 25)
    worst, bins = 0.0, []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (d >= a) & (d < b)
        if sel.sum() >= 5:
            med = float(np.median(dev[sel]))
            bins.append((0.5 * (a + b), med, int(sel.sum())))
            worst = max(worst, abs(med))
    frac = float(np.mean(np.abs(dev) <= 1.0))
    if plot:
        _plot_bands(cfg, d, ds, Path(plot))
    extra = dict(bins=bins, fraction_within_one_band=frac, n_gas=int(gas.sum()), t=sim.t,
                 plot=plot or "")
    return [Result("asr-bands", "worst median |log_Cr(spacing / eq. 19)| over distance bins "
                   "(bands)", worst, 0.0, 1.0, extra=extra),
            Result("asr-bands", "fraction of gas particles within one band of eq. 19", frac,
                   1.0, 0.1, extra=extra)]


def _plot_bands(cfg: config.Config, d: np.ndarray, ds: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.scatter(d, ds / cfg.dx, s=2, alpha=0.4, label="gas particles")
    dd = np.linspace(0.0, d.max(), 800)
    ax.plot(dd, [band_spacing(cfg, v) / cfg.dx for v in dd], "k-", lw=1.2,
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
    sim.advance(t_end)
    Lx, Ly = lattice_box(cfg)
    uniform = round(Lx * resolution) * round(Ly * resolution)
    s = sim.snapshot(("phase",))
    target = 25000 if resolution == 40 else None
    extra = dict(n_after_setup=n0, n=sim.n, liquid=int((s["phase"] == LIQUID).sum()),
                 uniform=uniform, reduction=uniform / sim.n, t=sim.t,
                 asr=sim.asr_totals)
    ok = sim.n <= (target if target else uniform / 38.0)
    return [check("asr-count", f"total particle count (uniform lattice {uniform}; target "
                  f"<= {target or round(uniform / 38)})", ok, float(sim.n), **extra)]

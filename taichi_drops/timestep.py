"""Time-step limits of the two-level scheme (docs/method.md §3), and which one binds."""

import math

from .config import Config

OUTER = ("speed", "force", "viscous", "capillary")


def limits(cfg: Config, sigma: float, c: float,
           stats: dict[str, float]) -> tuple[float, float, dict[str, float]]:
    """Outer Dt and acoustic dt, with every limit by name.

    outer:    Dt = cfl_outer h / max(1, |u|max, sqrt(4 h |a|max)) ("speed", "force"),
              Dt <= 0.125 h^2 / nu_max ("viscous") and 0.25 sqrt(rho_bar h^3 / (2 pi sigma))
              ("capillary", Brackbill et al., mean density);
    acoustic: dt = cfl_acoustic h / (c + |u|max) ("acoustic") and
              cfl_acoustic h_k / sqrt(2 pi sigma / (rho0_k h_k)) for each phase, h_k the
              phase's smallest h ("capillary-liquid", "capillary-gas": the gas capillary speed
              usually binds; thin-liquid refinement makes the liquid's h smaller only); with
              capillary_dt = "mean" only the outer capillary limit applies: a capillary wave
              carries the inertia of both phases, and the CSF acceleration of a gas particle
              is 2 F / (rho_i + rho_j), the liquid's, not F / rho_G.
    """
    h = stats["h_min"]
    a_max = stats["a_max"] + stats["f_max"]
    lim = {
        "speed": cfg.cfl_outer * h / max(1.0, stats["u_max"]),
        "force": cfg.cfl_outer * h / math.sqrt(4.0 * h * a_max) if a_max > 0 else math.inf,
        "viscous": 0.125 * h * h / stats["nu_max"] if stats["nu_max"] > 0 else math.inf,
    }
    if sigma > 0:
        rho_bar = 0.5 * (1.0 + cfg.rho_gas)
        lim["capillary"] = 0.25 * math.sqrt(rho_bar * h**3 / (2 * math.pi * sigma))
    lim["acoustic"] = cfg.cfl_acoustic * h / (c + stats["u_max"])
    if sigma > 0 and cfg.capillary_dt == "phases":
        for name, rho0, hk in (("capillary-liquid", 1.0, stats.get("h_min_liquid", h)),
                               ("capillary-gas", cfg.rho_gas, stats.get("h_min_gas", h))):
            lim[name] = cfg.cfl_acoustic * hk / math.sqrt(2 * math.pi * sigma / (rho0 * hk))
    Dt = min(v for k, v in lim.items() if k in OUTER)
    dt = min(v for k, v in lim.items() if k not in OUTER)
    return Dt, min(dt, Dt), lim


def binding(lim: dict[str, float]) -> dict[str, str]:
    """Names of the binding outer and acoustic limits."""
    return dict(binding_outer=min((k for k in lim if k in OUTER), key=lim.__getitem__),
                binding_acoustic=min((k for k in lim if k not in OUTER), key=lim.__getitem__))

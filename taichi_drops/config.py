"""One typed, validated configuration; presets and ``--set`` override it strictly.

Units: large-drop diameter D = relative speed U = liquid density rho_L = 1 (paper eqs. 1-5).
Every key has a documented default, unit and allowed range; unknown keys fail with a hint.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """Bad user input: the message names the field and what is allowed (one line)."""


def _f(default: Any, doc: str, lo: float | None = None, hi: float | None = None,
       choices: tuple[str, ...] | None = None, lo_open: bool = False, hi_open: bool = False):
    return field(default=default, metadata=dict(doc=doc, lo=lo, hi=hi, choices=choices,
                                                lo_open=lo_open, hi_open=hi_open))


CASES = ("collision", "drop", "square", "sheet")


def short(value: Any, n: int = 40) -> str:
    """``repr`` of a value, cut to a short prefix for error lines."""
    r = value if isinstance(value, str) and n > 40 else repr(value)
    return r if len(r) <= n else r[:n] + "..."


def printable(text: str) -> str:
    """``text`` without terminal control characters (a preset's description is printed)."""
    return "".join(c if c.isprintable() else " " for c in text)


@dataclass(frozen=True)
class Config:
    # --- case: what is simulated -----------------------------------------------------------------
    case: str = _f("collision", "initial layout: two drops, one drop, a square drop, or a "
                   "planar liquid sheet at rest with two free ends (Taylor-Culick)",
                   choices=CASES)
    description: str = _f("", "one line saying what this run shows")
    we: float = _f(30.0, "Weber number rho_L d_s u^2 / sigma (sigma = delta/we)", 0.0, 1e6,
                   lo_open=True)
    x: float = _f(0.0, "impact parameter 2X/(d_l+d_s)", 0.0, 1.0, hi_open=True)
    delta: float = _f(1.0, "size ratio d_s/d_l", 0.0, 1.0, lo_open=True)
    re: float = _f(0.0, "Reynolds number rho_L d_l u / mu_L; 0 = from oh", 0.0, 1e7)
    oh: float = _f(3.7e-3, "Ohnesorge number mu_L/sqrt(rho_L sigma d_s) used when re = 0 "
                   "(3.7e-3: a 1 mm water drop)", 0.0, 10.0, lo_open=True)
    rho_ratio: float = _f(1.2 / 998.0, "gas/liquid density ratio (water/air)", 0.0, 1.0,
                          lo_open=True)
    mu_ratio: float = _f(1.8e-5 / 1.0e-3, "gas/liquid viscosity ratio (water/air)", 0.0, 1e3,
                         lo_open=True)
    gap: float = _f(0.3, "initial gap between the drops' surfaces [D]", 0.0, 10.0)
    box: tuple[float, float] = _f((10.0, 6.0), "periodic box size (Lx, Ly) [D]; the draft "
                                  "box (config.QUALITY)")
    sheet: tuple[float, float] = _f((2.4, 0.1), "case=sheet: length along x and thickness "
                                    "across of the sheet, centred in the box [D]")
    drop_velocity: tuple[float, float] = _f((0.0, 0.0), "case=drop: drop velocity [U]")
    mode2: float = _f(0.0, "case=drop: amplitude A of the mode-2 velocity u = A (x, -y) [U/D]",
                      -10.0, 10.0)
    initial_pressure: str = _f("laplace", "the liquid's pressure at t = 0: laplace (each drop "
                               "at its equilibrium sigma / R, the density raised to match "
                               "through the equation of state) or zero (the default to "
                               "2026-12-17)", choices=("laplace", "zero"))
    t_end: float = _f(6.0, "simulated end time [D/U]", 0.0, 1e6, lo_open=True)
    # --- numerics: resolution and time stepping --------------------------------------------------
    quality: str = _f("draft", "resolution and box when not given: draft (20/D or 10 per small "
                      "diameter, 10 D x 6 D, uniform) or paper (D/40, 30 D x 20 D, ASR)",
                      choices=("draft", "paper", "custom"))
    resolution: int = _f(20, "particles per large-drop diameter", 6, 2000)
    h_factor: float = _f(1.3, "smoothing length h = h_factor * spacing", 1.0, 2.0)
    c_sound: float = _f(10.0, "sound speed, equal in both phases [U]", 1.0, 1e4)
    cfl_outer: float = _f(0.1, "outer (advection) step Dt = cfl_outer h / v_max", 0.0, 1.0,
                          lo_open=True)
    cfl_acoustic: float = _f(0.6, "acoustic step dt = cfl_acoustic h / max(c+|u|, c_capillary)",
                             0.0, 2.0, lo_open=True)
    capillary_dt: str = _f("phases", "acoustic capillary limit: phases (sqrt(2 pi sigma/"
                           "(rho0_k h)) for each phase; the gas one binds) or mean (Brackbill "
                           "et al.: only the outer limit, with the two phases' mean density; "
                           "measured: no faster in collisions, where the force limit then "
                           "binds, and momentum drift 1e-2 against 7e-6 at We 53)",
                           choices=("phases", "mean"))
    skin: float = _f(0.2, "neighbour-cell margin as a fraction of the support 2h", 0.0, 1.0)
    shift: float = _f(0.1, "position-shift coefficient: dr = -shift h^2 sum V_j grad W (0: off)",
                      0.0, 2.0)
    shift_interface: str = _f("tangential", "position shift of interface particles: full, "
                              "tangential (normal component removed), liquid-tangential "
                              "(tangential for the liquid, full for the gas), or own-side "
                              "(the normal component removed only where it points into the "
                              "other phase: a void inside the liquid can close)",
                              choices=("full", "tangential", "liquid-tangential", "own-side"))
    # --- physics: the terms, selectable by name --------------------------------------------------
    pressure: str = _f("riemann", "pressure force: Riemann interface pressure (SPHinXsys) or "
                       "Hu-Adams inter-particle-averaged pressure", choices=("riemann", "hu-adams"))
    dissipation: str = _f("riemann", "numerical dissipation: Riemann (SPHinXsys) or the "
                          "paper's Monaghan artificial viscosity (eqs. 17-18)",
                          choices=("riemann", "monaghan", "none"))
    density: str = _f("reinit-fine-gas", "density: re-initialised by kernel sum every outer "
                      "step (volume weighted) in both phases (reinit), in the gas only with the "
                      "liquid by continuity (reinit-gas), in the gas only where every neighbour "
                      "has the finest h (reinit-fine-gas, the default since 2026-12-17: with "
                      "asr the finest layer round the liquid, where the gas film at contact is, "
                      "and continuity in the coarser bands; at uniform resolution the same as "
                      "reinit-gas), or continuity only; auto: the rule to 2026-12-17, "
                      "reinit-gas at uniform resolution and continuity with asr (measured, "
                      "docs/validation.md: with asr continuity let the gas film at contact "
                      "throw the We 30 sheet out to 4.4 D by t = 3)",
                      choices=("auto", "reinit", "reinit-gas", "reinit-fine-gas", "continuity"))
    liquid_divergence: str = _f("plain", "velocity divergence in the liquid's continuity "
                                "equation: plain (the SPH sum, eq. 15) or corrected (first-order "
                                "kernel-gradient correction over liquid neighbours: exact for a "
                                "linear velocity where the support is cut by the interface, so a "
                                "stretched film that thins reads no expansion and takes no "
                                "spurious tension) or corrected-interface (corrected on the "
                                "interface particles only, plain in the bulk)",
                                choices=("plain", "corrected", "corrected-interface"))
    density_relaxation: str = _f("same-phase", "Riemann pressure relaxation in the continuity "
                                 "equation: all pairs (SPHinXsys), same-phase pairs, or none",
                                 choices=("all", "same-phase", "none"))
    viscosity: str = _f("morris", "physical viscosity", choices=("morris", "none"))
    surface_tension: str = _f("csf", "surface tension: CSF (paper eq. 11/16)",
                              choices=("csf", "none"))
    st_weight: str = _f("volume", "neighbour volume weight of the colour gradient and CSF sums: "
                        "V_j, or Hu-Adams (V_i^2 + V_j^2)/(2 V_i) (equal at equal volumes)",
                        choices=("volume", "hu-adams"))
    st_support: float = _f(1.5, "smoothing length of the colour-gradient pass (normals, "
                           "distance to the interface), in units of h (larger: smoother "
                           "normals, more neighbours; 2.0 takes stretched sheets apart)", 1.0, 2.0)
    curvature_support: float = _f(1.5, "smoothing length of the curvature pass and of the "
                                  "curvature smoothing, in units of h (the normals keep "
                                  "st_support; larger: less curvature noise, so a CSF nearer "
                                  "conservative)", 1.0, 2.0)
    curvature_operator: str = _f("corrected", "divergence of the normals: corrected (full "
                                 "correction matrix, exact for linear n) or trace (Adami's "
                                 "scalar renormalisation, biased high where the valid "
                                 "neighbours are cut off across the interface band)",
                                 choices=("corrected", "trace"))
    curvature_faces: str = _f("same-face", "neighbours of the curvature and its smoothing: "
                              "same-face (n_i . n_j > 0: the other face of a film thinner than "
                              "the support is left out; Taylor-Culick rim at 2 / 4 particles "
                              "across 0.76 / 0.91 of v_TC, 0.38 / 0.60 with all; single drops "
                              "unchanged) or all with valid normals (the default to "
                              "2026-12-16)", choices=("all", "same-face"))
    curvature_mapping: bool = _f(True, "map each particle's curvature to the interface: "
                                 "kappa/(1 + kappa d)")
    csf_curvature: str = _f("particle", "curvature of the CSF force on particle i: particle "
                            "(kappa_i times the colour-gradient sum, eq. 16) or pair (each "
                            "cross-phase pair term times (kappa_i + kappa_j)/2, the curvature "
                            "where the pair's interface element sits; at rest a sheet 2 "
                            "spacings thick pulls 0.95 of 2 sigma against 0.50) or pair-normal "
                            "(the pair sum's component along the particle's own colour-gradient "
                            "sum, without the tangential part pair's sum has where the curvature "
                            "varies along the surface)",
                            choices=("particle", "pair", "pair-normal"))
    csf_net_force: str = _f("remove", "net CSF force: remove it (spread over interface "
                            "particles by m |grad c|) or keep it; zero in the continuum, not in "
                            "the discrete sum where the curvature varies (unequal drops: "
                            "momentum drift 0.2 of the small drop's with keep)",
                            choices=("remove", "keep"))
    curvature_smoothing: bool = _f(True, "smooth curvature toward interface values (|G| weights)")
    tensile_control: float = _f(0.0, "artificial-stress coefficient eps against the tensile "
                                "instability in liquid pairs under negative pressure (Monaghan "
                                "2000: 0.2; 0: off)", 0.0, 2.0)
    alpha_liquid: float = _f(0.01, "Monaghan alpha, liquid pairs (paper)", 0.0, 10.0)
    beta_liquid: float = _f(0.0, "Monaghan beta, liquid pairs (paper)", 0.0, 10.0)
    alpha_gas: float = _f(0.1, "Monaghan alpha, gas pairs (paper)", 0.0, 10.0)
    beta_gas: float = _f(0.2, "Monaghan beta, gas pairs (paper)", 0.0, 10.0)
    # --- adaptivity: adaptive spatial resolution (paper section II.B, docs/method.md §9) ---------
    asr: bool = _f(False, "adaptive resolution in the gas (on/off; off: uniform reference)")
    asr_k: float = _f(4.0, "band width K: band k is K spacings of its own size wide (eq. 19)",
                      3.0, 50.0)
    asr_fine: float = _f(8.0, "width of the finest gas layer round the liquid, in finest spacings"
                         " (>= asr_k; eq. 19's bands start beyond it)", 0.0, 100.0)
    asr_cr: float = _f(1.2, "spacing ratio C_r of neighbouring bands (eq. 19)", 1.0, 2.0,
                       lo_open=True)
    asr_ds_max: float = _f(0.25, "coarsest gas spacing (cap on the bands) [D]", 0.0, 2.0,
                           lo_open=True)
    asr_gamma_s: float = _f(1.5, "split a gas particle when m/m_r > gamma_s (eq. 21)", 1.0, 10.0,
                            lo_open=True)
    asr_gamma_m: float = _f(0.5, "merge a gas particle when m/m_r < gamma_m (eq. 23)", 0.0, 1.0,
                            lo_open=True, hi_open=True)
    asr_lambda: float = _f(0.6, "daughter separation lambda, in parent spacings (eq. 22)", 0.0,
                           1.0, lo_open=True)
    thin_levels: int = _f(0, "refinement levels of the liquid where it is thin (each level "
                          "splits a particle in two: spacing / sqrt 2); works with asr on or "
                          "off (off: the gas stays uniform); 0: off. Experimental: in the "
                          "collisions it exposes the plain continuity's film tension "
                          "(docs/validation.md)", 0, 3)
    thin_across: float = _f(6.0, "thin liquid: refine where the local thickness (gas to gas "
                            "across the liquid) is under this many particle spacings of the "
                            "current level; merge back where it is 1.3 times thicker",
                            2.0, 20.0)
    thin_gas: bool = _f(False, "thin liquid: refine the gas round refined liquid to the same "
                        "level (within one base support of it; one level coarser within two), "
                        "so that no spacing jump sits at the interface. Experimental: "
                        "measured at draft with asr off (docs/validation.md); with asr on, "
                        "band gas lighter than dS_0^2 rho_G is treated as refined too")
    asr_interval: int = _f(10, "outer steps between adaptation calls", 1, 100000)

    # --- output: what is written and when --------------------------------------------------------
    output_interval: float = _f(0.1, "time between particle snapshots in run.h5 [D/U] (taken at "
                                "the first analysis at or after each multiple)", 0.0, 1e6,
                                lo_open=True)
    checkpoint_interval: float = _f(1.0, "time between checkpoints [D/U]", 0.0, 1e6,
                                    lo_open=True)
    # --- analysis: the outcome and when it is settled --------------------------------------------
    analysis_interval: float = _f(0.05, "time between outcome analyses and diagnostics rows "
                                  "[D/U]", 0.0, 10.0, lo_open=True)
    settle_time: float = _f(1.0, "the outcome is settled after this long without a topology "
                            "change [D/U]", 0.0, 1e3)
    settle_relax: float = _f(0.1, "coalescence is settled when the drop's deformation energy "
                             "falls below this share of the energy available at the start",
                             0.0, 1.0, lo_open=True)
    stop_when_settled: bool = _f(True, "end the run as soon as the outcome is settled")

    # --- derived numbers (units D = U = rho_L = 1) -----------------------------------------------
    @property
    def sigma(self) -> float:
        """Surface tension sigma = delta / We (We uses the small diameter, paper eq. 2)."""
        return self.delta / self.we if self.surface_tension != "none" else 0.0

    @property
    def reynolds(self) -> float:
        """Re = rho_L d_l u / mu_L, from oh when re = 0: Re = sqrt(We/delta)/Oh."""
        return self.re if self.re > 0 else math.sqrt(self.we / self.delta) / self.oh

    @property
    def mu_liquid(self) -> float:
        return 1.0 / self.reynolds

    @property
    def mu_gas(self) -> float:
        return self.mu_liquid * self.mu_ratio

    @property
    def rho_gas(self) -> float:
        return self.rho_ratio

    @property
    def dx(self) -> float:
        """Particle spacing [D]."""
        return 1.0 / self.resolution

    @property
    def h(self) -> float:
        """Smoothing length of the finest particles [D]."""
        return self.h_factor * self.dx


def _check(cfg: Config) -> None:
    for f in fields(cfg):
        md, v = f.metadata, getattr(cfg, f.name)
        if md.get("choices") and v not in md["choices"]:
            raise ConfigError(f"{f.name}: must be one of {', '.join(md['choices'])}, got "
                              f"{short(v)}")
        if isinstance(v, tuple) and not all(math.isfinite(c) for c in v):
            raise ConfigError(f"{f.name}: every number must be finite, got {v!r}")
        lo, hi = md.get("lo"), md.get("hi")
        if isinstance(v, (int, float)) and not isinstance(v, bool) and (lo is not None):
            bad_lo = v <= lo if md["lo_open"] else v < lo
            bad_hi = v >= hi if md["hi_open"] else v > hi
            if bad_lo or bad_hi or not math.isfinite(v):
                lb = "(" if md["lo_open"] else "["
                rb = ")" if md["hi_open"] else "]"
                raise ConfigError(f"{f.name}: must be in {lb}{lo:g}, {hi:g}{rb}, got {v!r}")
    bx, by = cfg.box
    if not (bx > 0 and by > 0):
        raise ConfigError(f"box: both sides must be positive, got {cfg.box!r}")
    support = 2.0 * cfg.h * max(cfg.st_support, cfg.curvature_support) * (1.0 + cfg.skin)
    if cfg.case == "collision":  # the two drops side by side, offset by X across the axis
        need_x = 1.0 + cfg.delta + cfg.gap
        need_y = 0.5 * (1.0 + cfg.delta) * (1.0 + cfg.x)
        if bx <= need_x or by <= need_y:
            raise ConfigError(f"box: {tuple(cfg.box)} is too small for the drops; need more "
                              f"than {need_x:.3g} x {need_y:.3g} D")
        if cfg.gap <= 2.0 * cfg.h:
            raise ConfigError(f"gap: drops overlap or touch at this resolution; need gap > "
                              f"{2 * cfg.h:.3g} D (2 h), got {cfg.gap:g}")
    if cfg.case == "sheet":
        ls, hs = cfg.sheet
        if not (0 < ls < bx and 0 < hs < by):
            raise ConfigError(f"sheet: length and thickness must be positive and inside the box "
                              f"{tuple(cfg.box)}, got {cfg.sheet!r}")
        if hs < 1.5 * cfg.dx:
            raise ConfigError(f"sheet: thickness {hs:g} D is under 2 particle spacings "
                              f"({cfg.dx:g} D) at this resolution")
    if cfg.asr:
        if cfg.asr_gamma_s <= 2.0 * cfg.asr_gamma_m:
            raise ConfigError(f"asr_gamma_s: must exceed 2 asr_gamma_m = {2 * cfg.asr_gamma_m:g}"
                              f" (else daughters merge again at once), got {cfg.asr_gamma_s:g}")
        if cfg.asr_fine < cfg.asr_k:
            raise ConfigError(f"asr_fine: must be at least asr_k = {cfg.asr_k:g} (band 0 of eq. 19"
                              f" is K spacings wide), got {cfg.asr_fine:g}")
        if cfg.asr_ds_max < cfg.dx:
            raise ConfigError(f"asr_ds_max: must be at least the finest spacing {cfg.dx:g} D, "
                              f"got {cfg.asr_ds_max:g}")
        per_ds = 2.0 * max(1.0, cfg.st_support, cfg.curvature_support) * cfg.h_factor \
            * (1.0 + cfg.skin)
        if min(bx, by) < 2.0 * per_ds * cfg.asr_ds_max:
            raise ConfigError(f"asr_ds_max: a coarse particle's reach {per_ds * cfg.asr_ds_max:.3g}"
                              f" D exceeds half the box {tuple(cfg.box)}; must be at most "
                              f"{min(bx, by) / (2.0 * per_ds):.3g} D")
    if min(bx, by) < 3.0 * support:
        raise ConfigError(f"box: each side must be at least 3 kernel supports ({3 * support:.3g} D)"
                          f" at this resolution, got {cfg.box!r}")


def _coerce(name: str, value: Any, default: Any) -> Any:
    """Convert a TOML or command-line value to the type of the default; errors name the field."""
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                if value.lower() in ("true", "1", "yes", "on"):
                    return True
                if value.lower() in ("false", "0", "no", "off"):
                    return False
                raise ValueError
            if isinstance(value, bool):
                return value
            raise ValueError
        if isinstance(default, tuple):
            if isinstance(value, str):
                value = [v for v in value.strip("()[] ").split(",") if v.strip()]
            out = tuple(float(v) for v in value)
            if len(out) != len(default):
                raise ValueError
            return out
        if isinstance(default, int):
            if (isinstance(value, float) and value != int(value)) or isinstance(value, bool):
                raise ValueError
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise ValueError
            return float(value)
        return str(value) if not isinstance(value, (list, dict)) else _raise()
    except (TypeError, ValueError):
        kind = type(default).__name__
        if isinstance(default, tuple):
            kind = f"a list of {len(default)} numbers"
        raise ConfigError(f"{name}: expected {kind}, got {short(value)}") from None


def _raise():
    raise ValueError


KEYS = tuple(f.name for f in fields(Config))

# The keys by what they configure (the sections of :class:`Config`). Files and ``--set`` name a
# key ``group.key``; the flat name still works with a deprecation line (the command line's).
GROUPS: dict[str, tuple[str, ...]] = {
    "case": KEYS[:KEYS.index("t_end") + 1],
    "numerics": KEYS[KEYS.index("quality"):KEYS.index("shift_interface") + 1],
    "physics": KEYS[KEYS.index("pressure"):KEYS.index("beta_gas") + 1],
    "adaptivity": KEYS[KEYS.index("asr"):KEYS.index("asr_interval") + 1],
    "output": ("output_interval", "checkpoint_interval"),
    "analysis": KEYS[KEYS.index("analysis_interval"):],
}
GROUP_OF = {k: g for g, keys in GROUPS.items() for k in keys}
assert tuple(GROUP_OF) == KEYS, "every config key in exactly one group, in the class's order"


def qualified(key: str) -> str:
    """``group.key`` of a flat key name."""
    return f"{GROUP_OF[key]}.{key}"


def resolve(name: str) -> tuple[str, bool]:
    """The flat key a user's name means (``group.key`` or the deprecated flat ``key``; "-"
    reads as "_"), and whether it was flat. Unknown names fail with a did-you-mean."""
    key = name.replace("-", "_")
    shown = name if len(name) <= 40 else name[:40] + "..."
    if "." not in key:
        if key in GROUP_OF:
            return key, True
        hint = difflib.get_close_matches(key, KEYS, n=1)
        more = f" (did you mean {qualified(hint[0])!r}?)" if hint else ""
        raise ConfigError(f"{shown}: unknown config key{more}")
    group, key = key.split(".", 1)
    if group not in GROUPS:
        hint = difflib.get_close_matches(group, GROUPS, n=1)
        more = f" (did you mean {hint[0]!r}?)" if hint else f" (groups: {', '.join(GROUPS)})"
        raise ConfigError(f"{shown}: unknown config group {short(group)}{more}")
    if key in GROUP_OF and GROUP_OF[key] != group:
        raise ConfigError(f"{shown}: {key} is in group {GROUP_OF[key]} "
                          f"(write {qualified(key)})")
    if key not in GROUPS[group]:
        hint = difflib.get_close_matches(key, GROUPS[group], n=1)
        more = f" (did you mean {group + '.' + hint[0]!r}?)" if hint else ""
        raise ConfigError(f"{shown}: unknown config key{more}")
    return key, False


def flat_note(names: list[str], where: str) -> str | None:
    """The deprecation line for flat key names given in ``where`` (``--set``, a file), or
    None when every name is qualified."""
    flat = [n for n in names if resolve(n)[1]]
    if not flat:
        return None
    pairs = ", ".join(f"{n} -> {qualified(resolve(n)[0])}" for n in flat)
    return f"note: flat config names in {where} are deprecated; write group.key ({pairs})"


def make(base: Config | None = None, **overrides: Any) -> Config:
    """A validated Config: ``base`` (default: the defaults) with ``overrides`` applied. A
    ``quality`` among the overrides brings its level's resolution, box and ASR setting
    (:data:`QUALITY`) beneath the other overrides: ``make(quality="paper")`` is the paper's
    box at D/40 with ASR. Keyword names are the flat keys (``make(we=53)``); ``group.key``
    names come through a dict (``make(**{"case.we": 53})``)."""
    base = base or Config()
    overrides = {resolve(k)[0]: v for k, v in overrides.items()}
    if "quality" in overrides:
        q = str(overrides["quality"])
        delta = overrides.get("delta", base.delta)
        try:
            keys = quality_keys(q, float(delta)) if q in QUALITY else {}
        except (TypeError, ValueError, ZeroDivisionError):
            keys = {}  # the bad delta is reported below
        overrides = {**keys, **overrides}
    try:
        clean = {k: _coerce(k, v, getattr(Config(), k)) for k, v in overrides.items()}
        cfg = replace(base, **clean)
        _check(cfg)
    except ConfigError as e:  # the checks name the flat key: the message names group.key
        key, sep, rest = str(e).partition(":")
        if sep and key in GROUP_OF:
            raise ConfigError(f"{qualified(key)}:{rest}") from None
        raise
    return cfg


QUALITY = {
    # draft: 20 per large diameter (at least 10 per small one) in a 10 D x 6 D box at uniform
    # resolution (the validated reference formulation; with ASR the paper level's thin films
    # at D/40 spray into single particles, as at uniform D/40, docs/validation.md). Measured
    # (docs/validation.md, "Draft resolution"): 10 and 15/D keep every preset's outcome label
    # but shed up to 9 % and 19 % of the liquid as debris, 20/D at most 6 %; paper: the paper's
    # D/40 finest spacing in its 30 D x 20 D box, with ASR
    "draft": dict(resolution=20, box=(10.0, 6.0), asr=False),
    "paper": dict(resolution=40, box=(30.0, 20.0), asr=True),
    "custom": {},
}


def quality_keys(quality: str, delta: float) -> dict[str, Any]:
    """Config keys that a quality level sets (anything given explicitly wins over them)."""
    if quality not in QUALITY:
        raise ConfigError(f"quality: must be one of {', '.join(QUALITY)}, got {quality!r}")
    out = dict(QUALITY[quality])
    if "resolution" in out:
        out["resolution"] = max(out["resolution"], math.ceil(10.0 / delta - 1e-9))
    return out


def read_toml(path: str | Path) -> dict[str, Any]:
    """The keys of a preset or user TOML file as written: a table ``[group]`` gives
    ``group.key`` names, a top-level key its flat (deprecated) name (checked by :func:`make`)."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: malformed TOML ({e})") from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed TOML (nested too deeply)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, dict) and k in GROUPS:
            out.update({f"{k}.{kk}": vv for kk, vv in v.items()})
        else:
            out[k] = v
    return out



def parse_set(items: list[str]) -> dict[str, str]:
    """``--set key=value`` pairs into a dict (values are coerced by :func:`make`)."""
    out = {}
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--set: expected key=value, got {short(it)}")
        k, v = it.split("=", 1)
        out[k.strip()] = v.strip()
    return out


# Keys added with a default that changes the physics: a config saved before a key existed ran
# with the value here, not with today's default (initial_pressure came on 2026-12-17; the old
# start had no pressure in the drops).
ADDED_SINCE: dict[str, Any] = {"initial_pressure": "zero"}


def saved(stored: dict[str, Any], **overrides: Any) -> Config:
    """The config a stored run (config.json, a checkpoint's or run.h5's copy) ran with: keys it
    lacks take the value they had before they existed (:data:`ADDED_SINCE`), others their
    defaults; ``overrides`` (e.g. a new t_end) come last."""
    return make(**{**{k: v for k, v in ADDED_SINCE.items() if k not in stored}, **stored,
                   **overrides})


def to_dict(cfg: Config) -> dict[str, Any]:
    return {f.name: getattr(cfg, f.name) for f in fields(cfg)}


def choices(key: str) -> tuple:
    """The values a config key with a fixed set accepts (the parser's choices come from here)."""
    return next(f.metadata["choices"] for f in fields(Config) if f.name == key)


def docs() -> list[tuple[str, Any, str]]:
    """(group.key, default, meaning) for every config key, for help texts and the README."""
    return [(qualified(f.name), f.default, f.metadata["doc"]) for f in fields(Config)]

"""A run against an independent reference (Gerris VOF, taichi_drops/reference): the same shape
measures from both (analysis/shape.py), side by side, with pass/fail rows and an overlay.

Tolerances (issue 17's acceptance), stated in each row:
  - outcome: the reference's class;
  - largest extents across and along the axis, t_breakup: inside the range the reference runs
    at these parameters span, widened by 5 % (their spread from grid and imposed symmetry is
    the reference's own uncertainty); with one reference run, within 15 % of it. Runs of one
    domain (all full, or all quarter) at several grids are a grid study, whose finest level is
    its best estimate: then within 15 % of the finest (We 53, x 0.8: 64 and 128 cells per D;
    We 30 head-on mixes quarter and full runs, so its range stands);
  - main-fragment area: within 15 % of the finest run; speed: within 0.05 U of it;
  - satellite share of the liquid: within a factor 2 of the finest run (at most 1 % where it
    has none); debris (fragments under 5 particles): at most 1 % of the liquid.
Times are aligned at contact: a run with a gap other than the reference's 0.2 D is shifted by
the difference (relative speed 1).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import reference as refs
from .analysis import shape
from .io import open_run
from .validation import Result, check

WIDEN, SINGLE_TOL, AREA_TOL, SPEED_TOL, SAT_FACTOR, DEBRIS_MAX = 0.05, 0.15, 0.15, 0.05, 2.0, 0.01


def run_series(path: str | Path) -> dict:
    """Shape series of a run folder (every snapshot) and the fragments of the last one."""
    run = open_run(path)
    cfg = run.config
    box = cfg["box"]
    dx = 1.0 / cfg["resolution"]
    box = [round(b / dx) * dx for b in box]  # the lattice box the run used
    rows, frags, film = [], [], {}
    shift = float(cfg.get("gap", refs.GAP)) - refs.GAP
    for snap in run:
        frags = shape.fragments(snap, box, m_base=dx * dx)  # rho_L = 1
        rows.append(shape.row(snap["t"] - shift, frags))
        for t in shape.FILM_TIMES:
            if abs(snap["t"] - shift - t) < 0.01:
                film[t] = shape.film_particles(snap, box)
    series = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    return dict(config=cfg, series=series, frags=frags, shift=shift, box=box, film=film,
                outcome=(run.outcome or {}).get("outcome"))


def film_rows(case: str, got: dict, ref) -> list[Result]:
    """Reported rows (head-on runs): the film's thickness along the axis at the centre, and at
    the heights shape.FILM_HEIGHTS in the note, against the finest reference's contours."""
    out = []
    for t, mine in sorted(got["film"].items()):
        if not len(ref.contour_times) or np.min(np.abs(ref.contour_times - t)) > 0.01:
            continue
        theirs = shape.film_contours(ref.contours(t))
        at = ", ".join(f"y = {y:g}: {a:.3f} against {b:.3f}"
                       for y, a, b in zip(shape.FILM_HEIGHTS, mine, theirs))
        out.append(Result(case, f"film thickness along the axis at the centre, t = {t:g} [D]",
                          mine[0], theirs[0], math.inf, note=f"reported ({at})",
                          extra=dict(heights=list(shape.FILM_HEIGHTS), run=mine,
                                     reference=theirs)))
    return out


def _range_row(case: str, q: str, measured: float | None, values: list[float | None],
               unit: str) -> Result:
    """Inside the span of the reference values widened by 5 % (one value: within 15 %)."""
    vals = [v for v in values if v is not None]
    if measured is None or not vals:
        ok = measured is None and not vals
        return check(case, q, ok, math.nan if measured is None else measured,
                     note="none in the run" if measured is None else "none in the reference",
                     reference=values)
    e = vals[0]
    if len(vals) > 1:
        lo, hi = min(vals) * (1 - WIDEN), max(vals) * (1 + WIDEN)
        note = f"reference range {min(vals):g}-{max(vals):g} {unit}, widened by 5 %"
    else:
        lo, hi = e * (1 - SINGLE_TOL), e * (1 + SINGLE_TOL)
        note = f"within 15 % of the finest reference run {unit}"
    r = Result(case, q, measured, e, max(abs(lo - e), abs(hi - e)) / abs(e), note=note,
               extra=dict(lo=lo, hi=hi, reference=values))
    r.passed = bool(lo <= measured <= hi)
    return r


def ranged(cands: list) -> list:
    """The reference runs whose values span the extents' and t_breakup's range (finest
    first): all of them where their domains differ, the finest alone where they are one grid
    study (one domain at several grids)."""
    return cands[:1] if len({r.mode for r in cands}) == 1 else cands


def compare(path: str | Path, name: str | None = None) -> dict:
    """Every comparison row of the run in ``path`` against the reference runs at its We and x
    (or the named one and its siblings)."""
    got = run_series(path)
    cfg = got["config"]
    if name is not None:
        first = refs.load(name)
        cands = refs.matching(first.we, first.x, cells=first.cells_per_d)
        cands = [first] + [r for r in cands if r.name != first.name]
    else:
        cands = refs.matching(cfg["we"], cfg["x"])
        if not cands:
            raise KeyError(f"reference: none at We {cfg['we']:g}, x {cfg['x']:g}; known: "
                           f"{', '.join(refs.names())}")
    ref = cands[0]
    case = f"vof {ref.name}"
    mine = shape.summarise(got["series"])
    theirs = [shape.summarise(r.series) for r in ranged(cands)]
    rows: list[Result] = []
    if abs(cfg["we"] - ref.we) > 1e-6 or abs(cfg["x"] - ref.x) > 1e-6 or \
            abs(cfg.get("delta", 1.0) - 1.0) > 1e-9:
        rows.append(check(case, "same We, x and Delta as the reference", False, math.nan,
                          note=f"run We {cfg['we']:g} x {cfg['x']:g}, reference We {ref.we:g} "
                          f"x {ref.x:g}, Delta 1"))
    rows.append(check(case, f"outcome {ref.outcome}", got["outcome"] == ref.outcome,
                      math.nan, note=f"run: {got['outcome']}"))
    for key, q, unit in (("max_ext_y", "largest extent across the axis", "D"),
                         ("max_ext_x", "largest extent along the axis", "D"),
                         ("t_breakup", "t_breakup (first two main fragments)", "D/U")):
        rows.append(_range_row(case, f"{q} [{unit}]", mine[key], [s[key] for s in theirs],
                               unit))
    end = shape.end_state(got["frags"])
    ref_frags = ref.fragments_end()
    rend = shape.end_state(ref_frags)
    total = sum(f["area"] for f in got["frags"]) or 1.0
    rtot = sum(f["area"] for f in ref_frags)
    t_run, t_ref = float(got["series"]["t"][-1]), float(ref.summary["t_end"])
    for k, (a, b) in enumerate(shape.pair_main(end["main"], rend["main"])):
        sa, sb = math.hypot(a["u"], a["v"]), math.hypot(b["u"], b["v"])
        rows.append(Result(case, f"main fragment {k + 1}: share of the liquid", a["area"] / total,
                           b["area"] / rtot, AREA_TOL, note="within 15 % of the finest run",
                           extra=dict(run=a, reference=b)))
        rows.append(Result(case, f"main fragment {k + 1}: speed difference [U]", abs(sa - sb),
                           0.0, SPEED_TOL, note=f"speed {sa:.3f} (t = {t_run:g}) against "
                           f"{sb:.3f} (t = {t_ref:g}); within 0.05 U",
                           extra=dict(run=sa, reference=sb)))
        rows.append(Result(case, f"main fragment {k + 1}: distance from the centre [D]",
                           math.hypot(a["cx"], a["cy"]), math.hypot(b["cx"], b["cy"]),
                           math.inf, note=f"reported (t = {t_run:g} against t = {t_ref:g})"))
    if len(end["main"]) != len(rend["main"]):
        rows.append(check(case, f"{len(rend['main'])} main fragments at the end",
                          False, len(end["main"]), note=f"run: {len(end['main'])}"))
    s, rs = end["satellite_share"], rend["satellite_share"]
    ok = (rs / SAT_FACTOR <= s <= rs * SAT_FACTOR) if rs > 0 else s <= DEBRIS_MAX
    rows.append(check(case, "satellite share of the liquid (factor 2 of the finest run)", ok,
                      s, note=f"reference {rs:.4f} ({rend['n_satellites']} satellites); run "
                      f"{end['n_satellites']} satellites", reference=rs))
    rows.append(Result(case, "debris share of the liquid (under 5 particles)",
                       end["debris_share"], 0.0, DEBRIS_MAX, note="at most 1 %"))
    if abs(cfg["x"]) < 1e-9:
        rows += film_rows(case, got, ref)
    return dict(run=str(path), reference=ref.name, references=[r.name for r in cands],
                time_shift=got["shift"], t_end_run=t_run, t_end_reference=t_ref,
                measures=dict(run=mine, reference={r.name: s for r, s in zip(cands, theirs)}),
                rows=rows, got=got, ref=ref)


def figure(res: dict, path: str | Path, n_panels: int = 8) -> Path:
    """Overlay strip: the run's liquid particles (by drop of origin) and the reference's
    T = 0.5 contour at the same times; below, the extents of the largest body over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    got, ref = res["got"], res["ref"]
    run = open_run(res["run"])
    ref_end = ref.contour_times[-1] if len(ref.contour_times) else ref.series["t"][-1]
    t_max = min(float(got["series"]["t"][-1]), float(ref_end))
    times = np.linspace(0.0, t_max, n_panels)
    snaps_t = run.times - got["shift"]
    L = np.asarray(got["box"])
    fig = plt.figure(figsize=(2.0 * n_panels, 5.6), dpi=110)
    gs = fig.add_gridspec(2, n_panels, height_ratios=[1.3, 1.0])
    span = max(max(res["measures"]["run"].get("max_ext_x") or 2.2,
                   ref.summary.get("max_ext_x_largest", 2.2)),
               max(res["measures"]["run"].get("max_ext_y") or 1.0,
                   ref.summary.get("max_ext_y_largest", 1.0)))
    half = 0.5 * min(span + 1.0, float(L.min()))
    for k, t in enumerate(times):
        ax = fig.add_subplot(gs[0, k])
        s = run.snapshot(int(np.argmin(np.abs(snaps_t - t))))
        liq = s["phase"] == 1
        p = s["x"][liq] - 0.5 * L
        ax.scatter(p[:, 0], p[:, 1], s=1.5, c=np.where(s["tag"][liq] == 1, "tab:blue",
                                                         "tab:orange"), linewidths=0)
        for c in ref.contours(t):
            ax.plot(c[:, 0], c[:, 1], "k-", lw=0.6)
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:.2f} D/U", fontsize=8)
        ax.tick_params(labelsize=6)
    ax = fig.add_subplot(gs[1, :])
    se, rs = got["series"], ref.series
    for key, col, lab in (("ext_y_largest", "tab:red", "across"),
                          ("ext_x_largest", "tab:blue", "along")):
        ax.plot(se["t"], se[key], "-", color=col, label=f"extent {lab} the axis, SPH")
        ax.plot(rs["t"], rs[key], "--", color=col, label=f"extent {lab} the axis, {ref.name}")
    for tb, ls, who in ((res["measures"]["run"]["t_breakup"], "-", "SPH"),
                        (res["measures"]["reference"][ref.name]["t_breakup"], "--", ref.name)):
        if tb is not None:
            ax.axvline(tb, color="k", ls=ls, lw=0.8, label=f"t_breakup {who} = {tb:g}")
    ax.set_xlabel("t [D/U] (aligned at contact)")
    ax.set_ylabel("extent of the largest body [D]")
    ax.legend(fontsize=7, ncol=3)
    fig.suptitle(f"{Path(res['run']).name} (particles: blue drop 1, orange drop 2) against "
                 f"Gerris VOF {ref.name} (black: T = 0.5)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)

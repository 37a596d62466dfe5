"""Ashgriz & Poo (1990) regime boundaries and the regime map (docs/method.md §10 and §1).

Reflexive separation above We_ref(x), stretching separation above We_str(x) (on its branch
that falls with x), coalescence below both; bouncing is ignored, as in the paper.

2D rescaling (docs/method.md §1): kinetic over surface energy at impact is We Delta / (8 (1+Delta)
(1+Delta^2)) in 2D and We Delta^2 / (12 (1+Delta^3)(1+Delta^2)) for spheres, so a 3D boundary
We_3D carries the same energy ratio in 2D at We_2D = We_3D * 2 Delta (1+Delta) / (3 (1+Delta^3))
(2/3 for equal drops).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

MARKERS = {  # outcome -> (marker, colour, label)
    "coalescence": ("o", "tab:blue", "coalescence"),
    "reflexive_separation": ("s", "tab:red", "reflexive separation"),
    "stretching_separation": ("^", "tab:green", "stretching separation"),
    "transverse_separation": ("v", "tab:orange", "transverse separation (across the axis)"),
    "bouncing": ("D", "tab:purple", "bouncing"),
    "unsettled": ("x", "tab:gray", "unsettled"),
    "failed": ("X", "black", "failed"),
}


REGIONS = ("coalescence", "reflexive_separation", "stretching_separation")


def we_reflexive(x, delta):
    """A&P reflexive boundary (infinite where the effective reflexive energy never suffices)."""
    x, D = np.asarray(x, float), float(delta)
    xi = 0.5 * x * (1 + D)
    e1 = 2 * (1 - xi) ** 2 * np.sqrt(np.clip(1 - xi**2, 0, None)) - 1
    e2 = 2 * (D - xi) ** 2 * np.sqrt(np.clip(D**2 - xi**2, 0, None)) - D**3
    num = 3 * (7 * (1 + D**3) ** (2 / 3) - 4 * (1 + D**2)) * D * (1 + D**3) ** 2
    den = D**6 * e1 + e2
    return np.where(den > 0, num / np.where(den > 0, den, 1), np.inf)


def we_stretching(x, delta):
    """A&P stretching boundary (use on its branch that decreases with x)."""
    x, D = np.asarray(x, float), float(delta)
    t = (1 - x) * (1 + D)
    ps = np.where(t > D, 1 - (2 * D - t) ** 2 * (D + t) / (4 * D**3),
                  t**2 * (3 * D - t) / (4 * D**3))
    pl = np.where(t > 1, 1 - (2 - t) ** 2 * (1 + t) / 4, t**2 * (3 - t) / 4)
    num = 4 * (1 + D**3) ** 2 * np.sqrt(3 * (1 + D) * (1 - x) * (D**3 * ps + pl))
    den = D**2 * ((1 + D**3) - (1 - x**2) * (ps + D**3 * pl))
    return np.where(den > 0, num / np.where(den > 0, den, 1), np.inf)


def scale_2d(delta: float) -> float:
    """We_2D / We_3D at equal kinetic-to-surface energy ratio."""
    D = float(delta)
    return 2 * D * (1 + D) / (3 * (1 + D**3))


def _str_falling(x, delta):
    """We_str where it falls with x; infinity on the rising small-x branch."""
    grid = np.linspace(0.0, 0.995, 800)
    wg = we_stretching(grid, delta)
    finite = np.isfinite(wg)
    if not finite.any():
        return np.full(np.shape(x), np.inf)
    k = int(np.argmax(np.where(finite, wg, -np.inf)))  # the peak: the falling branch starts
    x = np.asarray(x, float)
    w = we_stretching(x, delta)
    return np.where(x >= grid[k], w, np.inf)


def predict(we, x, delta, rescale: bool = False) -> np.ndarray:
    """The A&P outcome for each (We, x): reflexive, else stretching, else coalescence."""
    s = scale_2d(delta) if rescale else 1.0
    we, x = np.broadcast_arrays(np.asarray(we, float), np.asarray(x, float))
    ref = we > s * we_reflexive(x, delta)
    st = we > s * _str_falling(x, delta)
    return np.where(ref, "reflexive_separation",
                    np.where(st, "stretching_separation", "coalescence"))


def agreement(rows: Sequence[dict], delta: float, rescale: bool) -> float:
    """Share of cases whose outcome is the one the boundaries predict."""
    if not rows:
        return float("nan")
    pred = predict([r["we"] for r in rows], [r["x"] for r in rows], delta, rescale)
    return float(np.mean([r["outcome"] == p for r, p in zip(rows, pred, strict=True)]))


def vof_points(delta: float) -> list[tuple[float, float, str]]:
    """(We, x, outcome) of the 2D VOF reference runs (taichi_drops/reference) at this Delta."""
    from . import reference

    if abs(delta - 1.0) > 1e-9:  # every reference run is of equal drops
        return []
    seen = {}
    for name in reference.names():
        r = reference.load(name)
        seen.setdefault((r.we, r.x), r.outcome)
    return [(we, x, o) for (we, x), o in sorted(seen.items())]


def vof_agreement(rows: Sequence[dict], delta: float) -> tuple[float, int]:
    """Share of the cases at a reference point whose outcome is the reference's, and how many
    cases that is (None, 0 where none lies at a reference point)."""
    ref = {(round(we, 6), round(x, 6)): o for we, x, o in vof_points(delta)}
    hits = [r["outcome"] == ref[(round(r["we"], 6), round(r["x"], 6))] for r in rows
            if (round(r["we"], 6), round(r["x"], 6)) in ref]
    return (float(np.mean(hits)) if hits else None), len(hits)


def plot(rows: Sequence[dict], delta: float, path: Path, title: str = "") -> dict:
    """The regime map (PNG): one marker per case and outcome, A&P boundaries plain (solid) and
    rescaled to 2D (dashed); returns the marker counts by outcome and the agreement scores."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.5, 5.2), dpi=120)
    xs = np.linspace(0.0, 0.99, 400)
    pts = vof_points(delta)
    we_hi = max([r["we"] for r in rows] + [we for we, _, _ in pts] + [60.0]) * 1.15
    for rescale, ls in ((False, "-"), (True, "--")):
        s = scale_2d(delta) if rescale else 1.0
        tag = "A&P (3D)" if not rescale else "A&P rescaled to 2D"
        ax.plot(xs, s * we_reflexive(xs, delta), ls, color="tab:red", lw=1.3,
                label=f"{tag}: reflexive")
        ax.plot(xs, s * _str_falling(xs, delta), ls, color="tab:green", lw=1.3,
                label=f"{tag}: stretching")
    # the regions the 2D-rescaled curves predict, lightly tinted in their outcome's colour
    gx, gy = np.meshgrid(xs, np.linspace(0.0, we_hi, 300))
    region = predict(gy, gx, delta, rescale=True)
    codes = np.select([region == o for o in REGIONS], range(len(REGIONS)))
    ax.contourf(gx, gy, codes, levels=np.arange(len(REGIONS) + 1) - 0.5, alpha=0.10,
                colors=[MARKERS[o][1] for o in REGIONS], zorder=0)
    counts = {}
    for outcome, (mk, col, label) in MARKERS.items():
        sel = [r for r in rows if r["outcome"] == outcome]
        if sel:
            ax.scatter([r["x"] for r in sel], [r["we"] for r in sel], marker=mk, c=col, s=60,
                       label=f"{label} ({len(sel)})", zorder=3,
                       edgecolors="k" if mk not in "xX" else None, linewidths=0.5)
            counts[outcome] = len(sel)
    for r in rows:  # satellite count beside the marker
        if r.get("n_satellites"):
            ax.annotate(f"+{r['n_satellites']}", (r["x"], r["we"]), xytext=(5, 4),
                        textcoords="offset points", fontsize=7, zorder=4)
    for k, (we, x, o) in enumerate(pts):  # the VOF reference: large open markers
        mk, col, _ = MARKERS.get(o, MARKERS["unsettled"])
        style = dict(c=col) if mk in "xX" else dict(facecolors="none", edgecolors=col)
        ax.scatter([x], [we], marker=mk, s=260, linewidths=1.6, zorder=2, **style,
                   label="2D VOF reference (Gerris), open markers" if k == 0 else None)
    vof, n_vof = vof_agreement(rows, delta)
    scores = dict(plain=agreement(rows, delta, False), rescaled=agreement(rows, delta, True),
                  vof=vof, vof_cases=n_vof)
    ax.set_xlim(-0.03, 1.0)
    ax.set_ylim(0, we_hi)
    ax.set_xlabel("impact parameter x")
    ax.set_ylabel("Weber number We")
    vof_txt = f", {vof:.0%} of {n_vof} (2D VOF)" if n_vof else ""
    ax.set_title(title or f"regime map, Delta = {delta:g}: agreement {scores['plain']:.0%} "
                 f"(A&P), {scores['rescaled']:.0%} (rescaled to 2D){vof_txt}", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0,
              title="+N: satellites; tint: 2D-rescaled prediction", title_fontsize=6.5)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return dict(counts=counts, agreement=scores)

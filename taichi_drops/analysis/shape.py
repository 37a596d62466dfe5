"""Shape measures of the liquid, the same for an SPH snapshot and a VOF reference series.

Frame: the centre of mass at the origin (taichi-drops' box frame shifted by half the box),
the collision axis along x. Measures after the VOF post-processing of the Gerris reference
(taichi_drops/reference): a *main* fragment holds at least 10 % of the liquid; the extents of
the largest body are its bounding box across (y) and along (x) the axis, counted in whole
cells (particles: the span of their centres plus one spacing); ``t_breakup`` is the first time
after the drops merged into one main body at which two main fragments exist.
Host side, numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .outcome import MAIN_SHARE, is_debris

MIN_N = 5  # fragments of fewer particles are debris (as the outcome classifier)


def fragments(snap: dict[str, np.ndarray], box: Sequence[float],
              liquid: int = 1, m_base: float = 0.0) -> list[dict]:
    """Every liquid fragment of a snapshot (its ``fragment`` labels), largest area first:
    area (sum m/rho), n, size (the liquid in base-resolution particles of mass ``m_base``; 0:
    the count), centroid cx, cy, velocity u, v, bounding box, drop-1 share."""
    L = np.asarray(box, float)
    liq = snap["phase"] == liquid
    x, u, m = snap["x"][liq], snap["u"][liq], snap["m"][liq]
    a = m / snap["rho"][liq]
    dx = np.sqrt(a)
    tag, lab = snap["tag"][liq], snap["fragment"][liq]
    out = []
    for k in np.unique(lab):
        s = lab == k
        w = m[s] / m[s].sum()
        c0, d = _periodic_offsets(x[s], w, L)
        p = d + (c0 - 0.5 * L)
        lo = (p - 0.5 * dx[s, None]).min(0)
        hi = (p + 0.5 * dx[s, None]).max(0)
        c = w @ p
        v = w @ u[s]
        size = float(m[s].sum() / m_base) if m_base > 0 else float(s.sum())
        out.append(dict(area=float(a[s].sum()), n=int(s.sum()), size=size,
                        cx=float(c[0]), cy=float(c[1]),
                        u=float(v[0]), v=float(v[1]), xmin=float(lo[0]), xmax=float(hi[0]),
                        ymin=float(lo[1]), ymax=float(hi[1]),
                        drop1=float(w[tag[s] == 1].sum())))
    return sorted(out, key=lambda f: -f["area"])


def _periodic_offsets(x: np.ndarray, w: np.ndarray, L: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The w-weighted circular mean per axis of points x in the periodic box L, and each
    point's offset from it: a body across the periodic seam stays in one piece (any body
    shorter than the box)."""
    ang = 2.0 * np.pi * x / L
    c0 = (L / (2.0 * np.pi) * np.arctan2(w @ np.sin(ang), w @ np.cos(ang))) % L
    d = x - c0
    d -= L * np.round(d / L)
    return c0, d


def row(t: float, frags: list[dict]) -> dict:
    """One row of the series: counts and extents of the largest body."""
    total = sum(f["area"] for f in frags)
    big = frags[0] if frags else None
    return dict(t=t, n_frag=sum(1 for f in frags if not _debris(f)),
                n_main=sum(1 for f in frags if f["area"] >= MAIN_SHARE * total),
                ext_x_largest=big["xmax"] - big["xmin"] if big else 0.0,
                ext_y_largest=big["ymax"] - big["ymin"] if big else 0.0,
                area_total=total)


def summarise(series: dict[str, np.ndarray]) -> dict:
    """Largest extents (and when) after the merge and the breakup time of a series with
    columns t, n_main, ext_x_largest, ext_y_largest."""
    t, nm = np.asarray(series["t"]), np.asarray(series["n_main"])
    out: dict = dict(t_merge=None, max_ext_y=None, t_max_ext_y=None, max_ext_x=None,
                     t_max_ext_x=None, t_breakup=None)
    merged = np.nonzero(nm == 1)[0]
    if not len(merged):
        return out
    after = t >= t[merged[0]]
    out["t_merge"] = float(t[merged[0]])
    for ax in ("y", "x"):
        e = np.where(after, series[f"ext_{ax}_largest"], -1.0)
        k = int(np.argmax(e))
        out[f"max_ext_{ax}"], out[f"t_max_ext_{ax}"] = float(e[k]), float(t[k])
    split = np.nonzero(after & (nm >= 2))[0]
    out["t_breakup"] = float(t[split[0]]) if len(split) else None
    return out


FILM_HEIGHTS = (0.0, 0.5, 1.0)  # heights across the axis of the film-thickness rows [D]
FILM_TIMES = (2.0, 3.0, 4.0, 5.0)  # times of the reported film thicknesses [D/U]


def film_particles(snap: dict[str, np.ndarray], box: Sequence[float],
                   heights: Sequence[float] = FILM_HEIGHTS, liquid: int = 1) -> list[float]:
    """Thickness of the liquid along the axis (x) at each height y across it, from the
    liquid's centre of mass: the liquid area within 1.5 spacings of the line over the strip's
    width (a head-on sheet's film drains at y = 0 while its rims gather liquid further out)."""
    liq = snap["phase"] == liquid
    x, a = snap["x"][liq], snap["m"][liq] / snap["rho"][liq]
    _, d = _periodic_offsets(x, a / a.sum(), np.asarray(box, float))
    half = 1.5 * float(np.sqrt(np.median(a)))
    e = [d[:, 1] - y for y in heights]  # the strip half-open: three rows of a lattice
    return [float(a[(v >= -half) & (v < half)].sum() / (2.0 * half)) for v in e]


def film_contours(contours: list[np.ndarray],
                  heights: Sequence[float] = FILM_HEIGHTS) -> list[float]:
    """The same from closed interface polylines (x, y; the VOF's, centred): the length of the
    line y = height inside the liquid (even-odd crossings)."""
    out = []
    for y in heights:
        xs: list[float] = []
        for c in contours:
            p, q = c, np.roll(c, -1, axis=0)
            m = (p[:, 1] - y) * (q[:, 1] - y) < 0
            f = (y - p[m, 1]) / (q[m, 1] - p[m, 1])
            xs.extend(p[m, 0] + f * (q[m, 0] - p[m, 0]))
        xs.sort()
        out.append(float(np.sum(np.diff(xs)[::2])) if len(xs) % 2 == 0 else float("nan"))
    return out


def end_state(frags: list[dict]) -> dict:
    """Main fragments (the two largest, each of >= 10 % of the liquid: a binary collision
    leaves at most two main drops), satellite and debris shares of the liquid."""
    total = sum(f["area"] for f in frags) or 1.0
    main = [f for f in frags[:2] if f["area"] >= MAIN_SHARE * total]
    rest = frags[len(main):]
    sat = [f for f in rest if not _debris(f)]
    return dict(main=main, n_satellites=len(sat),
                satellite_share=sum(f["area"] for f in sat) / total,
                debris_share=sum(f["area"] for f in rest if _debris(f)) / total)


def _debris(f: dict) -> bool:
    """A particle fragment of fewer than MIN_N base-resolution particles (a VOF region, with
    no particle count, never is)."""
    return is_debris(f.get("size", f.get("n", MIN_N)), MIN_N)


def pair_main(a: list[dict], b: list[dict]) -> list[tuple[dict, dict]]:
    """Match main fragments of two states by nearest centroid direction (greedy)."""
    pairs, left = [], list(b)
    for f in a:
        if not left:
            break
        ang = np.arctan2(f["cy"], f["cx"])
        k = int(np.argmin([abs(np.angle(np.exp(1j * (ang - np.arctan2(g["cy"], g["cx"])))))
                           for g in left]))
        pairs.append((f, left.pop(k)))
    return pairs

"""Frames from particle snapshots (pure functions, no window) and videos and strips of a run.

Each particle is drawn as a disc of its own size (diameter 1.2 sqrt(m/rho), so adaptive
resolution shows), coloured by one field on a colour scale fixed for the whole run; the gas is
drawn faint or hidden; the view is framed on the liquid; a colour bar names the quantity and
its units, and the title gives the preset and the time.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import textwrap
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

FIELDS = {  # name -> (label with units, colour map)
    "velocity": ("|u|  [U]", "viridis"),
    "pressure": ("p  [rho_L U^2]", "coolwarm"),
    "phase": ("phase", "categorical"),
    "drop": ("drop of origin", "categorical"),
}
GAS_MODES = ("faint", "hide", "show")
CATEGORIES = {  # categorical fields: one (name, colour) per value 0, 1, ...
    "phase": (("gas", "#c6d3e3"), ("liquid", "tab:blue")),
    "drop": (("gas", "#c6d3e3"), ("drop 1", "tab:orange"), ("drop 2", "tab:green")),
}


def colormap(field: str):
    """The field's matplotlib colour map (a listed one, a colour per value, if categorical)."""
    import matplotlib

    if field in CATEGORIES:
        return matplotlib.colors.ListedColormap([c for _, c in CATEGORIES[field]])
    return matplotlib.colormaps[FIELDS[field][1]]


def category_limits(field: str) -> tuple[float, float]:
    """Value k of a categorical field sits in the middle of the k-th colour."""
    return -0.5, len(CATEGORIES[field]) - 0.5


def _colorbar(fig, field: str, norm, **kw) -> None:
    import matplotlib

    cb = fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=colormap(field)),
                      label=FIELDS[field][0], **kw)
    if field in CATEGORIES:
        cb.set_ticks(range(len(CATEGORIES[field])), labels=[n for n, _ in CATEGORIES[field]])


def values(snap: dict[str, np.ndarray], field: str) -> np.ndarray:
    if field == "velocity":
        return np.linalg.norm(snap["u"], axis=1)
    if field == "pressure":
        return snap["p"]
    if field == "phase":
        return snap["phase"].astype(float)
    if field == "drop":
        return snap["tag"].astype(float)
    raise ValueError(f"field: must be one of {', '.join(FIELDS)}, got {field!r}")


def run_limits(snaps: Iterable[dict], field: str, liquid_only: bool = True) -> tuple[float, float]:
    """A colour scale for a whole run: the 1st to 99th percentile of the field over all
    snapshots (liquid particles only by default, where the picture is)."""
    if field in CATEGORIES:
        return category_limits(field)
    vals = []
    for s in snaps:
        v = values(s, field)
        vals.append(v[s["phase"] == 1] if liquid_only else v)
    v = np.concatenate(vals)
    lo, hi = np.percentile(v, [1, 99]) if len(v) else (0.0, 1.0)
    if field == "velocity":
        lo = 0.0
    if field == "pressure":  # symmetric about zero: the sign of p reads at a glance
        m = max(abs(lo), abs(hi))
        lo, hi = -m, m
    return float(lo), float(hi if hi > lo else lo + 1.0)


def liquid_view(snaps: Iterable[dict], box: Sequence[float], margin: float = 0.4):
    """(x0, x1, y0, y1) framing the liquid of every snapshot, with the box's aspect kept."""
    lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
    for s in snaps:
        x = s["x"][s["phase"] == 1]
        if len(x):
            lo, hi = np.minimum(lo, x.min(0)), np.maximum(hi, x.max(0))
    if not np.all(np.isfinite(lo)):
        return 0.0, float(box[0]), 0.0, float(box[1])
    lo, hi = np.maximum(lo - margin, 0.0), np.minimum(hi + margin, box)
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def frame(snap: dict[str, np.ndarray], field: str, clim: tuple[float, float],
          view: tuple[float, float, float, float], title: str = "", size=(960, 540),
          gas: str = "faint", dpi: int = 100) -> np.ndarray:
    """An RGB image (height x width x 3, uint8) of one snapshot coloured by ``field``."""
    return panels([snap], [field], [clim], view, title, size, gas, dpi)


def panels(snaps: Sequence[dict], fields: Sequence[str], clims: Sequence[tuple[float, float]],
           view, title: str = "", size=(960, 540), gas: str = "faint", dpi: int = 100,
           boxes: list | None = None, arrows: bool = False) -> np.ndarray:
    """Side-by-side panels, one per (snapshot, field, colour limits), as one RGB image.

    ``boxes``, if a list, receives each panel's (column0, row0, column1, row1) pixel box of
    the plotted area (row 0 at the top), for mapping data coordinates to pixels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if gas not in GAS_MODES:
        raise ValueError(f"gas: must be one of {', '.join(GAS_MODES)}, got {gas!r}")
    w, h = size
    rows, cols = layout(len(fields), (view[1] - view[0]) / (view[3] - view[2]), w / h)
    if len(fields) > 1:  # several panels: fill each cell (less its colour bar and labels)
        view = widened(view, 0.8 * (w / cols) / (h / rows))
    fig, axes = plt.subplots(rows, cols, figsize=(w / dpi, h / dpi), dpi=dpi, squeeze=False)
    axes = axes.reshape(1, -1)
    for ax, snap, field, clim in zip(axes[0], snaps, fields, clims, strict=True):
        norm = _draw(ax, snap, field, clim, view, gas, arrows)
        ax.set_xlabel("x  [D]")
        ax.set_ylabel("y  [D]")
        _colorbar(fig, field, norm, ax=ax, fraction=0.046, pad=0.03)
    t = snaps[0].get("t")
    when = f"t = {t:.2f} D/U" if t is not None else ""
    # smaller in small frames and wrapped to the width (a character is about 0.75 of the font
    # size in pixels at 100 dpi), so the title and the time are never cut off
    fs = min(12.0, max(7.0, w / 60))
    text = textwrap.fill(title, max(16, int(w / (0.75 * fs)) - len(when) - 3)) if title else ""
    fig.suptitle(f"{text}   {when}".strip(), fontsize=fs)
    fig.tight_layout()
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    if boxes is not None:
        H = img.shape[0]
        for ax in axes[0]:
            b = ax.get_window_extent()
            boxes.append((b.x0, H - b.y1, b.x1, H - b.y0))
    plt.close(fig)
    return img


def layout(n: int, panel_aspect: float, frame_aspect: float) -> tuple[int, int]:
    """Rows and columns for ``n`` panels of width/height ``panel_aspect`` in a frame of
    ``frame_aspect``: side by side or stacked, whichever covers more of the frame."""
    def fill(rows: int, cols: int) -> float:
        cell = frame_aspect * rows / cols  # a cell's width/height
        return min(cell, panel_aspect) / max(cell, panel_aspect)

    return (1, n) if fill(1, n) >= fill(n, 1) else (n, 1)


def widened(view, aspect: float) -> tuple[float, float, float, float]:
    """``view`` grown about its centre (never shrunk) to width/height ``aspect``, so a panel
    of that shape is filled with the run rather than with white margins."""
    x0, x1, y0, y1 = view
    w, h = x1 - x0, y1 - y0
    if w / h < aspect:
        d = 0.5 * (aspect * h - w)
        return x0 - d, x1 + d, y0, y1
    d = 0.5 * (w / aspect - h)
    return x0, x1, y0 - d, y1 + d


def _draw(ax, snap, field, clim, view, gas, arrows: bool = False):
    """Discs of one snapshot on ``ax`` (with ``arrows``, the liquid velocity on top); returns
    the colour normalisation."""
    import matplotlib
    from matplotlib.collections import EllipseCollection

    cmap = colormap(field)
    v = values(snap, field)
    d = 1.45 * np.sqrt(snap["m"] / snap["rho"])  # over sqrt(2) spacings: a lattice has no holes
    liq = snap["phase"] == 1
    norm = matplotlib.colors.Normalize(*clim)
    layers = [(~liq, 0.12 if gas == "faint" else 1.0), (liq, 1.0)]
    if gas == "hide":
        layers = layers[1:]
    for sel, alpha in layers:
        ec = EllipseCollection(d[sel], d[sel], np.zeros(sel.sum()), units="xy",
                               offsets=snap["x"][sel], offset_transform=ax.transData,
                               cmap=cmap, norm=norm, alpha=alpha, linewidths=0)
        ec.set_array(v[sel])
        ax.add_collection(ec)
    if arrows:
        _arrows(ax, snap, view)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    return norm


def _arrows(ax, snap, view, per_side: int = 24) -> None:
    """The liquid velocity as arrows, one per cell of a per_side grid over the view (the
    particle nearest each cell centre), 1 U drawn as 0.5 D, with a key."""
    liq = snap["phase"] == 1
    x, u = snap["x"][liq], snap["u"][liq]
    inside = (x[:, 0] > view[0]) & (x[:, 0] < view[1]) & (x[:, 1] > view[2]) & (x[:, 1] < view[3])
    x, u = x[inside], u[inside]
    if not len(x):
        return
    cell = (view[1] - view[0]) / per_side
    key = np.floor((x - [view[0], view[2]]) / cell).astype(int)
    _, first = np.unique(key[:, 0] * 100000 + key[:, 1], return_index=True)
    q = ax.quiver(x[first, 0], x[first, 1], u[first, 0], u[first, 1], color="k", angles="xy",
                  scale_units="xy", scale=2.0, width=0.004, zorder=5)
    ax.quiverkey(q, 0.88, 0.06, 1.0, "1 U", labelpos="E", coordinates="axes",
                 fontproperties=dict(size=7))


def strip_image(snaps: Sequence[dict], fields: Sequence[str], clims, view, title: str = "",
                height: int = 300, gas: str = "faint", dpi: int = 100,
                arrows: bool = False, save: Path | None = None,
                columns: int = 3) -> np.ndarray | None:
    """The snapshots side by side (one row per field, one colour bar per row), like the
    paper's figure strips: an RGB image, or with ``save`` the figure written there (its
    suffix picks the format: .pdf and .svg are vector graphics). One field of more than
    ``columns`` snapshots wraps into rows of ``columns`` (six in two rows of three: a picture
    that fits a page or a README, where one row of six is a ribbon)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    aspect = (view[1] - view[0]) / (view[3] - view[2])
    wrap = len(fields) == 1 and len(snaps) > columns
    cols = columns if wrap else len(snaps)
    rows = math.ceil(len(snaps) / cols) if wrap else len(fields)
    w = (height - 45) * cols * aspect + 90  # titles take ~45 px of each row; the colour bar 90
    # the layout is made for 100 dpi; ``dpi`` scales the pixels (300: three times as many)
    fig, axes = plt.subplots(rows, cols, figsize=(w / 100, height * rows / 100), dpi=dpi,
                             squeeze=False, layout="constrained")
    for r, (field, clim) in enumerate(zip(fields, clims, strict=True)):
        cells = list(axes.flat) if wrap else list(axes[r])
        for k, snap in enumerate(snaps):
            ax = cells[k]
            norm = _draw(ax, snap, field, clim, view, gas, arrows)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(f"t = {snap.get('t', 0.0):.2f} D/U", fontsize=9)
        for ax in cells[len(snaps):]:
            ax.set_axis_off()  # the last row's empty places
        _scale_bar(cells[0], view)
        _colorbar(fig, field, norm, ax=cells, fraction=0.02 if not wrap else 0.04, pad=0.01)
    if title:
        fig.suptitle(title, fontsize=10)
    if save is not None:
        fig.savefig(save, format=Path(save).suffix[1:] or "png")
        plt.close(fig)
        return None
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img


def _scale_bar(ax, view) -> None:
    """A bar of one drop diameter (1 D, or 0.5 D in a small view) in the lower left corner."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = 1.0 if view[1] - view[0] >= 3.0 else 0.5
    ax.add_artist(AnchoredSizeBar(ax.transData, length, f"{length:g} D", "lower left",
                                  pad=0.3, borderpad=0.3, sep=2, frameon=False,
                                  size_vertical=0.02 * (view[3] - view[2]), fontproperties=dict(
                                      size=8)))


def even(img: np.ndarray) -> np.ndarray:
    """``img`` padded with white by a pixel where its height or width is odd: H.264 in mp4
    (yuv420p) needs even sizes."""
    h, w = img.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return img
    return np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), constant_values=255)


def render_run(run, fields: Sequence[str], out: Path, fps: int = 10, size=(960, 540),
               clim: tuple[float, float] | None = None, gas: str = "faint",
               strip: int = 0, title: str | None = None, arrows: bool = False,
               dpi: int = 100) -> Path:
    """A video (mp4 or gif by the suffix of ``out``) of every snapshot of ``run`` (an
    :class:`taichi_drops.io.Run`), one panel per field side by side; or with ``strip = N``
    one PNG of N evenly spaced frames in a row, like the paper's figures."""
    import imageio.v2 as imageio

    box = run.config["box"]
    snaps = list(run)
    view = liquid_view(snaps, box)
    clims = [clim or run_limits(snaps, f) for f in fields]
    title = title if title is not None else run.config.get("description") or ""
    name = run.outcome.get("preset", "") if run.outcome else ""
    title = f"{name}: {title}" if name else title
    # written in a temporary folder beside ``out`` and renamed at the end: an interrupted or
    # failed render leaves no partial file at the destination (a folder, not a name: ffmpeg
    # may still create its file after an interruption, which fails once the folder is gone)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.stem}.", dir=out.parent))
    part = tmp / out.name
    try:
        if strip:
            pick = np.linspace(0, len(snaps) - 1, strip).round().astype(int)
            frames = [snaps[k] for k in pick]
            if out.suffix in (".pdf", ".svg"):  # vector graphics straight from matplotlib
                strip_image(frames, fields, clims, view, title, size[1], gas, dpi=dpi,
                            arrows=arrows, save=part)
            else:
                imageio.imwrite(part, strip_image(frames, fields, clims, view, title, size[1],
                                                  gas, dpi=dpi, arrows=arrows))
        else:
            kw = dict(fps=fps) if out.suffix == ".mp4" else dict(duration=1.0 / fps, loop=0)
            if out.suffix == ".mp4":
                kw["macro_block_size"] = 1
            with imageio.get_writer(part, **kw) as wr:
                for s in snaps:
                    img = panels([s] * len(fields), fields, clims, view, title, size, gas,
                                 arrows=arrows)
                    wr.append_data(even(img) if out.suffix == ".mp4" else img)
        os.replace(part, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def energy_figure(diag: dict[str, np.ndarray], out: Path, title: str = "", dpi: int = 100
                  ) -> Path:
    """The run's energy budget from its diagnostics: the kinetic and surface energies over
    time, and beside them each force's work since the start,
    with the kinetic energy's change that the works add up to and minus the surface energy's
    change that a conservative CSF's work follows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .diagnostics import cumulative_work

    t = np.asarray(diag["t"], dtype=float)
    ke, se = np.asarray(diag["ke"]), np.asarray(diag["surface_energy"])
    keys = ("csf", "viscous", "pressure")
    if all(f"work_{k}" in diag for k in keys):  # the solver's, summed in every kick
        cum = {k: np.asarray(diag[f"work_{k}"]) - diag[f"work_{k}"][0] for k in keys}
    else:  # runs before 2026-12-22: the sampled powers' trapezoid
        cum = {k: cumulative_work(t, diag[f"power_{k}"]) for k in keys}
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    a.plot(t, ke, label="kinetic")
    a.plot(t, se, label="surface (sigma x sum |grad c| V)")
    a.plot(t, ke + se, "k", lw=1, label="sum")
    a.set(xlabel="t [D/U]", ylabel="energy [rho_L U^2 D^2]", title="energies")
    b.plot(t, ke - ke[0], "k", lw=2, label="kinetic energy's change")
    b.plot(t, sum(cum.values()), "k--", lw=1, label="sum of the works")
    b.plot(t, cum["csf"], label="CSF")
    b.plot(t, -(se - se[0]), ":", color="C0", label="minus the surface energy's change")
    b.plot(t, cum["viscous"], label="viscous")
    b.plot(t, cum["pressure"], label="pressure pass (incl. dissipation)")
    b.set(xlabel="t [D/U]", ylabel="work since t = 0", title="work of each force")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out

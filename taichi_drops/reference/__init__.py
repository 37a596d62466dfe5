"""Independent reference data: Gerris VOF runs at taichi-drops' parameters (gerris/README.md).

Reference frame: the centre of mass at the origin, the collision axis along x, drop 1 (the
-x one) moving +x, offset -b/2 in y; the same as taichi-drops' box frame shifted by half the
box. Times in D/U from the same start (gap 0.2 D).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parent / "gerris"
GAP = 0.2  # initial gap of every reference run [D]

# Gerris' own class names (post.py's auto_class) -> taichi-drops outcome names
_CLASSES = (("split across the axis", "transverse_separation"),
            ("stretching separation", "stretching_separation"),
            ("reflexive", "reflexive_separation"),
            ("coalescence", "coalescence"))


@dataclass(frozen=True)
class Reference:
    name: str
    path: Path

    @cached_property
    def summary(self) -> dict:
        return json.loads((self.path / "summary.json").read_text())

    @property
    def we(self) -> float:
        return float(self.summary["We"])

    @property
    def x(self) -> float:
        return float(self.summary["b"])

    @property
    def cells_per_d(self) -> int:
        return int(self.summary["CPD"])

    @property
    def mode(self) -> str:
        return str(self.summary["mode"])

    @property
    def outcome(self) -> str:
        """The class read from the shapes where it was (``class_by_eye``, with its reason in
        ``class_note``), else post.py's automatic one."""
        cls = self.summary.get("class_by_eye") or self.summary.get("auto_class", "")
        return next((o for k, o in _CLASSES if cls.startswith(k)), "unsettled")

    @cached_property
    def series(self) -> dict[str, np.ndarray]:
        """series.csv (every 0.1 D/U) as columns, continued by series_t10-14.csv if present."""
        rows: list[dict] = []
        for fn in ("series.csv", "series_t10-14.csv"):
            p = self.path / fn
            if p.exists():
                with p.open() as f:
                    more = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
                if rows:
                    more = [r for r in more if r["t"] > rows[-1]["t"] + 1e-9]
                rows += more
        return {k: np.array([r[k] for r in rows]) for k in rows[0]}

    def fragments_end(self) -> list[dict]:
        """The connected liquid regions at the last time of the main run (largest first)."""
        cols = ("id", "area", "share", "cx", "cy", "u", "v", "xmin", "xmax", "ymin", "ymax")
        out = []
        for line in (self.path / "fragments_end.txt").read_text().splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                out.append(dict(zip(cols, map(float, line.split()))))
        return sorted(out, key=lambda f: -f["area"])

    @cached_property
    def _contours(self):
        p = self.path / "contours.npz"
        return np.load(p) if p.exists() else None

    @property
    def contour_times(self) -> np.ndarray:
        return self._contours["times"] if self._contours is not None else np.zeros(0)

    def contours(self, t: float) -> list[np.ndarray]:
        """The T = 0.5 polylines (columns x, y) at the stored time nearest ``t`` (none for the
        regime-map cases, which keep only their summary and series)."""
        z = self._contours
        if z is None:
            return []
        k = int(np.argmin(np.abs(self.contour_times - t)))
        return [z[n] for n in sorted(z.files) if n.startswith(f"t{k:03d}_c")]


def names() -> list[str]:
    return sorted(p.name for p in ROOT.iterdir() if (p / "summary.json").exists())


def load(name: str) -> Reference:
    if name not in names():
        raise KeyError(f"reference: no case {name!r}; known: {', '.join(names())}")
    return Reference(name, ROOT / name)


COMPARISON_CELLS = 64  # the levels the comparisons span; coarser runs are the grid study


def matching(we: float, x: float, cells: int | None = None) -> list[Reference]:
    """The reference runs at this We and impact parameter, the finest (then full domain)
    first; empty if there is none. Without ``cells``: the comparison levels (at least
    :data:`COMPARISON_CELLS` cells per D), so the coarse runs of the grid study never widen a
    comparison range; with it: the runs at that many cells per D."""
    refs = [load(n) for n in names()]
    refs = [r for r in refs if abs(r.we - we) < 1e-6 and abs(r.x - x) < 1e-6 and
            (r.cells_per_d >= COMPARISON_CELLS if cells is None else r.cells_per_d == cells)]
    return sorted(refs, key=lambda r: (-r.cells_per_d, r.mode != "full"))

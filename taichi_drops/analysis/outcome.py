"""Outcome of a binary collision from its liquid fragments (host side, numpy only).

Frame and tags (initial.drop_centres): drop 1 (tag 1, the large one) starts on the -x side
moving +x, drop 2 on the +x side moving -x; the impact offset is across the axis (y).

Main fragments are the largest one and, if it holds at least ``major`` of the small drop's
mass, the second largest. Liquid whose largest fragment holds less than that has shattered:
``unsettled``, never coalescence. Fragments of fewer than ``min_n`` particles (of the base
resolution: :attr:`Fragment.size`) are debris
(shed single particles, reported by mass); every other fragment is a satellite.

With two main fragments A (the richer in drop 1) and B, v = u_A - u_B, s = x_A - x_B:
  - receding means s.v > 0;
  - stretching separation: A still moves in drop 1's original direction relative to B
    (v_x > 0): the drops kept going;
  - reflexive separation: the fragments recoiled along the axis (v_x < 0, |v_x| >= |v_y|) and
    each is mainly made of the drop from its side (A, on the -x side, mainly drop 1; B mainly
    drop 2);
  - both need A and B to differ in make-up (drop-1 shares at least 0.1 apart): the paper's
    stretching separation leaves "subdrops with mixed masses" (its Fig. 11), so no purity is
    asked for beyond that;
  - transverse separation: the fragments recede across the axis (|s_y| > |s_x|) and are of
    the same make-up (drop-1 shares less than 0.1 apart), each a mix of both drops. This is
    what a 2D planar head-on collision does at We 30 in the Gerris VOF reference
    (taichi_drops/reference), where the paper's Fig. 9 shows a reflexive separation; other
    splits (mixed make-up along the axis, or pure fragments across it) stay ``unsettled``;
  - bouncing: two main fragments that never touched (no fragment ever held both drops).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .fragments import Fragment

OUTCOMES = ("coalescence", "reflexive_separation", "stretching_separation",
            "transverse_separation", "bouncing", "unsettled")
SEPARATIONS = ("reflexive_separation", "stretching_separation", "transverse_separation",
               "bouncing")
MAIN_SHARE = 0.10  # t_breakup: two fragments of at least this share of the liquid (as Gerris' post)


@dataclass
class Outcome:
    outcome: str
    n_fragments: int  # main fragments and satellites (debris not counted)
    n_satellites: int
    debris_mass: float
    mass_exchange: float  # share of each main fragment's mass from the other drop (mean)
    receding: bool
    reason: str = ""
    table: list[dict] = field(default_factory=list)  # main fragments, then satellites

    @property
    def topology(self) -> tuple[int, int]:
        return (self.n_fragments - self.n_satellites, self.n_satellites)


def _offset(a: np.ndarray, b: np.ndarray, box: tuple[float, float] | None) -> np.ndarray:
    d = a - b
    if box is not None:
        L = np.asarray(box, dtype=float)
        d -= L * np.round(d / L)
    return d


def is_debris(size: float, min_n: int = 5) -> bool:
    """Fewer than ``min_n`` base-resolution particles (half a particle of slack: a size is a
    sum of masses, not a count)."""
    return size < min_n - 0.5


def classify(frags: list[Fragment], m_small: float, touched: bool,
             box: tuple[float, float] | None = None, major: float = 0.5,
             min_n: int = 5) -> Outcome:
    """Classify one instant (fragments largest first, as FragmentLabeler.fragments returns)."""
    real = [f for f in frags if not is_debris(f.size, min_n)]
    debris = float(sum(f.mass for f in frags if is_debris(f.size, min_n)))
    if not real:
        return Outcome("unsettled", 0, 0, debris, 0.0, False, "no liquid fragment")
    main = real[:1] + [f for f in real[1:2] if f.mass >= major * m_small]
    n_sat = len(real) - len(main)
    rows = [dict(role="main" if k < len(main) else "satellite", **f.row())
            for k, f in enumerate(real)]
    if main[0].mass < major * m_small:
        # many small pieces and none as large as half the small drop: not a coalescence
        return Outcome("unsettled", len(real), n_sat, debris, 0.0, False,
                       f"shattered: the largest fragment holds {main[0].mass / m_small:.2f} "
                       f"of the small drop (a main fragment needs {major:g})", rows)
    if len(main) == 1:
        f = main[0]
        exch = min(f.composition.get(1, 0.0), f.composition.get(2, 0.0))
        return Outcome("coalescence", len(real), n_sat, debris, exch, False, "", rows)
    a, b = sorted(main, key=lambda f: -f.composition.get(1, 0.0))
    v = a.velocity - b.velocity
    s = _offset(a.centroid, b.centroid, box)
    receding = bool(s @ v > 0.0)
    fa, fb = a.composition.get(1, 0.0), b.composition.get(1, 0.0)
    exch = 0.5 * ((1.0 - fa) + fb)
    out = Outcome("unsettled", len(real), n_sat, debris, exch, receding, "", rows)
    if not receding:
        out.reason = "main fragments not receding"
    elif not touched:
        out.outcome = "bouncing"
    elif fa - fb < 0.1:
        if abs(s[1]) > abs(s[0]):
            out.outcome = "transverse_separation"
        else:
            out.reason = (f"main fragments of the same make-up (drop-1 share {fa:.2f} and "
                          f"{fb:.2f}) apart along the collision axis")
    elif v[0] > 0.0:
        out.outcome = "stretching_separation"
    elif abs(v[0]) >= abs(v[1]) and fa > 0.5 and fb < 0.5:
        out.outcome = "reflexive_separation"
    else:
        out.reason = "main fragments recede across the collision axis"
    return out


def n_main(frags: list[Fragment], share: float = MAIN_SHARE) -> int:
    """Fragments holding at least ``share`` of the liquid mass (the reference's main-fragment
    count: Gerris' post-processing counts regions of at least 10 % of the liquid area)."""
    total = sum(f.mass for f in frags)
    return sum(1 for f in frags if f.mass >= share * total)


class OutcomeTracker:
    """Follows the outcome through a run and says when it is settled.

    ``t_breakup``: the first analysis after the drops touched at which two or more fragments
    each hold at least 10 % of the liquid (None while that has not happened).

    Settled: no change of topology (main fragments, satellites) for ``settle_time``, and either
    separated fragments receding, or one drop relaxing: its deformation energy (internal kinetic
    energy plus surface energy above that of one circle of the same area) below ``relax`` of the
    energy available at the start.
    """

    def __init__(self, m_small: float, sigma: float, e_avail: float, l_circle: float,
                 box: tuple[float, float], settle_time: float = 1.0, relax: float = 0.1):
        self.m_small, self.sigma, self.box = m_small, sigma, box
        self.e_avail = max(e_avail, 1e-30)
        self.l_circle = l_circle
        self.settle_time, self.relax = settle_time, relax
        self.touched = False
        self.topology: tuple[int, int] | None = None
        self.since = 0.0
        self.last: Outcome | None = None
        self.deformation = float("nan")
        self.t_breakup: float | None = None
        self.t_last = 0.0

    STATE = ("m_small", "sigma", "e_avail", "l_circle", "settle_time", "relax", "touched",
             "topology", "since", "deformation", "t_breakup", "t_last")

    def state_dict(self) -> dict:
        """Everything that follows the run, for a checkpoint (JSON-able)."""
        d = {k: getattr(self, k) for k in self.STATE}
        d["box"] = [float(v) for v in self.box]
        d["last"] = asdict(self.last) if self.last is not None else None
        return d

    @classmethod
    def from_state(cls, d: dict) -> OutcomeTracker:
        tr = cls(d["m_small"], d["sigma"], d["e_avail"], d["l_circle"], tuple(d["box"]),
                 d["settle_time"], d["relax"])
        for k in cls.STATE:
            setattr(tr, k, d[k])
        tr.topology = tuple(tr.topology) if tr.topology is not None else None
        tr.last = Outcome(**d["last"]) if d["last"] else None
        return tr

    def update(self, t: float, frags: list[Fragment], interface_length: float) -> Outcome:
        self.touched |= any(min(f.composition.get(1, 0.0), f.composition.get(2, 0.0)) > 0.01
                            for f in frags)
        out = classify(frags, self.m_small, self.touched, self.box)
        if self.touched and self.t_breakup is None and n_main(frags) >= 2:
            self.t_breakup = t
        if out.topology != self.topology:
            self.topology, self.since = out.topology, t
        ke = sum(f.ke_internal for f in frags)
        self.deformation = (ke + self.sigma * max(interface_length - self.l_circle, 0.0)) \
            / self.e_avail
        self.last = out
        self.t_last = t
        return out

    @property
    def settled(self) -> str:
        """Empty while unsettled, else the reason the outcome is settled."""
        out = self.last
        if out is None or self.t_last - self.since < self.settle_time:
            return ""
        if out.outcome == "coalescence" and self.deformation < self.relax:
            return (f"one drop relaxing: deformation energy {self.deformation:.3f} of the "
                    f"available, topology unchanged for {self.t_last - self.since:.2f} D/U")
        if out.outcome in SEPARATIONS:
            return (f"fragments receding, topology unchanged for {self.t_last - self.since:.2f} "
                    "D/U")
        return ""

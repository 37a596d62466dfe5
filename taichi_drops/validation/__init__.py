"""Validation cases against analytic values: each returns :class:`Result` rows.

Every case runs at full size from ``taichi-drops validate CASE`` and at a size CI can afford
from the tests (same code, smaller arguments).
"""

from __future__ import annotations

import importlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class Result:
    case: str
    quantity: str
    measured: float
    expected: float
    tolerance: float  # allowed |rel_error| (or absolute value where expected is 0)
    passed: bool = False
    rel_error: float = 0.0
    goal: float | None = None  # the stricter goal, reported only
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.expected != 0 and math.isfinite(self.expected):
            self.rel_error = (self.measured - self.expected) / abs(self.expected)
        else:
            self.rel_error = self.measured - self.expected
        self.passed = bool(math.isfinite(self.measured) and abs(self.rel_error) <= self.tolerance)


def check(case: str, quantity: str, ok: bool, measured: float, note: str = "",
          **extra: Any) -> Result:
    """A pass/fail row that is not a relative error (expected 1 = condition holds)."""
    r = Result(case, quantity, measured, float("nan"), 0.0, note=note, extra=extra)
    r.passed = bool(ok)
    r.rel_error = float("nan")
    return r


def save_json(results: list[Result], path: str | Path) -> None:
    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps([clean(asdict(r)) for r in results], indent=2))
    tmp.replace(path)


@dataclass(frozen=True)
class Case:
    """A validation case: where its function lives, what it checks, and which of the CLI's
    options (sigma, resolution, t_end, across) it takes; every case also takes config keys."""

    module: str
    function: str
    about: str
    options: tuple[str, ...] = ("resolution", "t_end")

    def load(self) -> Callable[..., list[Result]]:
        return getattr(importlib.import_module(f"{__name__}.{self.module}"), self.function)


CASES: dict[str, Case] = {
    "kernel": Case("kernel_checks", "run", "Yang-Liu kernel: normalisation, gradient, the "
                   "averages of eqs. 13-14", ()),
    "laplace": Case("laplace", "run", "static drop: pressure jump against sigma/R",
                    ("sigma", "resolution", "t_end")),
    "oscillation": Case("oscillation", "run", "oscillating drop: period against Rayleigh-Lamb",
                        ("sigma", "resolution")),
    "translation": Case("translation", "run", "translating drop: shape and spurious currents"),
    "conservation": Case("collision", "run_conservation", "We 30 head-on: mass and momentum"),
    "collision": Case("collision", "run", "We 30 head-on: stability, debris, conservation"),
    "taylor-culick": Case("taylor_culick", "run", "retracting sheet: rim speed against "
                          "Taylor-Culick", ("across", "t_end")),
    "csf-pull": Case("csf_pull", "run", "CSF pull on half a drop or sheet at rest: 2 sigma",
                     ()),
    "asr-conservation": Case("asr_checks", "conservation", "ASR: mass and momentum across "
                             "splits and merges"),
    "asr-bands": Case("asr_checks", "bands", "ASR: the band spacings of eq. 19"),
    "asr-count": Case("asr_checks", "count", "ASR: particle count against uniform"),
    "asr-static": Case("asr_checks", "static", "ASR: a static drop stays static"),
    "asr-physics": Case("asr_checks", "physics", "ASR: Laplace, oscillation, translation with "
                        "adaptive gas", ("resolution",)),
}


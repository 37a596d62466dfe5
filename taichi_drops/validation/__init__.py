"""Validation cases against analytic values: each returns :class:`Result` rows.

Every case runs at full size from ``taichi-drops validate CASE`` and at a size CI can afford
from the tests (same code, smaller arguments).
"""

from __future__ import annotations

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


def registry() -> dict[str, Callable[..., list[Result]]]:
    from . import (
        asr_checks,
        collision,
        kernel_checks,
        laplace,
        oscillation,
        taylor_culick,
        translation,
    )

    return {
        "kernel": kernel_checks.run,
        "laplace": laplace.run,
        "oscillation": oscillation.run,
        "translation": translation.run,
        "conservation": collision.run_conservation,
        "collision": collision.run,
        "taylor-culick": taylor_culick.run,
        "asr-conservation": asr_checks.conservation,
        "asr-bands": asr_checks.bands,
        "asr-count": asr_checks.count,
        "asr-static": asr_checks.static,
        "asr-physics": asr_checks.physics,
    }

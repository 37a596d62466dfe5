"""Physics terms: parts of the step registered by name and fused into the solver's passes.

Each term is a class that says what it is and what it needs:

- ``option`` and ``choices``: the config key that selects it and the values it implements
  (``viscosity = morris`` selects :class:`~.viscosity.Morris`);
- ``keys``: the config keys it reads (its config block);
- ``fields``: the particle-record fields it reads or writes;
- ``level``: ``outer`` (once per outer step) or ``acoustic`` (every acoustic step);
- ``passes``: the solver's neighbour passes it joins (``outer``, ``pressure``, ``rate``) and
  ``slots``: how many entries of that pass's accumulator it owns (from ``self.k`` on).

The solver keeps one neighbour loop per pass and calls, unrolled at compile time
(``ti.static``), each selected term's hooks for every pair and then for every particle, so a
new term costs no extra pass over the neighbours. The hooks (all optional) are:

- outer level: :meth:`Term.before_outer` / :meth:`Term.after_outer` (host: own kernels, e.g.
  the CSF's normal and curvature passes), :meth:`Term.reinit` (per particle, in the density
  pass), :meth:`Term.outer_any` (every neighbour, self included), :meth:`Term.outer_pair`
  (neighbours inside the support), :meth:`Term.outer_finish` and :meth:`Term.outer_commit`;
- acoustic level: :meth:`Term.pressure_pair` (adds to the force sum),
  :meth:`Term.rate_pair`, :meth:`Term.rate_finish` and :meth:`Term.rate_apply`.

Physics only: no files, windows or clocks.
"""

from typing import Any

import taichi as ti

from ..config import Config

OUTER, ACOUSTIC = "outer", "acoustic"
PASSES = ("outer", "pressure", "rate")


@ti.data_oriented
class Term:
    """Base of a physics term: every hook does nothing."""

    option: str = ""
    choices: tuple[str, ...] = ()
    keys: tuple[str, ...] = ()
    fields: tuple[str, ...] = ()
    level: str = ACOUSTIC
    passes: tuple[str, ...] = ()
    slots: int = 0

    def __init__(self, solver: Any, cfg: Config):
        self.s = solver
        self.k = 0  # first accumulator entry of this term in its pass (set by the solver)

    @classmethod
    def wanted(cls, cfg: Config) -> bool:
        """Whether ``cfg`` selects this term (its option has one of its choices)."""
        return getattr(cfg, cls.option) in cls.choices

    def before_outer(self) -> None:
        """Outer level, before the outer pass (host)."""

    def after_outer(self) -> None:
        """Outer level, after the outer pass (host)."""

    @ti.func
    def reinit(self, i, mode: ti.template()):
        pass

    @ti.func
    def outer_any(self, i, j, d, r, ret: ti.template()):
        pass

    @ti.func
    def outer_pair(self, i, j, d, r, dwr, grad, ret: ti.template()):
        pass

    @ti.func
    def outer_finish(self, i, ret: ti.template()):
        pass

    @ti.func
    def outer_commit(self, i):
        pass

    @ti.func
    def pressure_pair(self, i, j, d, r, dwr, e, Vj, same, ret: ti.template()):
        pass

    @ti.func
    def rate_pair(self, i, j, d, r, dwr, grad, Vj, same, ret: ti.template()):
        pass

    @ti.func
    def rate_finish(self, i, ret: ti.template(), shift_coeff):
        pass

    @ti.func
    def rate_apply(self, i, dt):
        pass


REGISTRY: list[type[Term]] = []


def register(cls: type[Term]) -> type[Term]:
    """Class decorator: make a term selectable by its option's value."""
    REGISTRY.append(cls)
    return cls


def select(cfg: Config) -> list[type[Term]]:
    """The registered terms ``cfg`` selects, in registration order: within one pass that is the
    order of the sums (density before shift, pressure before dissipation, CSF before viscosity,
    as the imports below give it; tests/test_terms.py pins it)."""
    from . import density, pressure, shift, surface, viscosity  # noqa: F401  (registration)
    return [cls for cls in REGISTRY if cls.wanted(cfg)]


def describe(cfg: Config) -> list[dict[str, Any]]:
    """What each selected term is and needs (for ``taichi-drops info`` and the tests)."""
    return [dict(term=cls.__name__, option=cls.option, choice=getattr(cfg, cls.option),
                 keys=list(cls.keys), fields=list(cls.fields), level=cls.level,
                 passes=list(cls.passes)) for cls in select(cfg)]

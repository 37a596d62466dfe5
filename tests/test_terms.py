"""The physics terms: registered by name, each declaring its config block and record fields."""

import pytest

from taichi_drops import config, terms
from taichi_drops.state import particle_type


def _all_terms():
    terms.select(config.make())  # imports the term modules (registration)
    return terms.REGISTRY


def test_every_term_declares_existing_config_keys_and_record_fields():
    record = set(particle_type().members)
    for cls in _all_terms():
        assert cls.option in config.KEYS, cls.__name__
        assert set(cls.keys) <= set(config.KEYS), (cls.__name__, set(cls.keys) - set(config.KEYS))
        assert set(cls.fields) <= record, (cls.__name__, set(cls.fields) - record)
        assert cls.level in (terms.OUTER, terms.ACOUSTIC)
        assert set(cls.passes) <= set(terms.PASSES) and cls.passes


@pytest.mark.parametrize("option", ["pressure", "dissipation", "density", "viscosity",
                                    "surface_tension", "shift_interface"])
def test_each_choice_of_a_physics_option_selects_at_most_one_term(option):
    """A choice either names one registered term or (none) switches the part off."""
    for choice in config.choices(option):
        cfg = config.make(**{option: choice})
        picked = [cls for cls in terms.select(cfg) if cls.option == option]
        assert len(picked) == (0 if choice == "none" else 1), (option, choice, picked)


def test_the_default_step_is_made_of_the_six_terms_and_switches_drop_them():
    names = [d["term"] for d in terms.describe(config.make())]
    assert names == ["Density", "Pressure", "Dissipation", "Shift", "CSF", "Morris"]
    off = config.make(viscosity="none", dissipation="none", shift=0.0,
                      surface_tension="none")
    assert [d["term"] for d in terms.describe(off)] == ["Density", "Pressure"]


@pytest.mark.slow
def test_the_own_side_shift_lets_the_rows_round_a_void_in_the_liquid_move_into_it():
    """A void two spacings under a drop's surface (liquid particles taken out, nothing in
    their place): the surface row between it and the gas has normals (into the liquid) from
    the gas outside. ``tangential`` removes every normal part of their shift, so the void
    cannot close; ``own-side`` keeps the part that points into the liquid, toward the void,
    and still removes any part toward the gas."""
    import numpy as np

    from taichi_drops import initial
    from taichi_drops.solver import Solver
    from taichi_drops.state import LIQUID, ParticleState

    along = {}
    for mode in ("tangential", "own-side"):
        cfg = config.make(case="drop", we=10, re=1000, box=(3.0, 3.0), resolution=20,
                          shift_interface=mode)
        arrays = initial.particles(cfg)
        d = arrays["x"] - np.array(initial.lattice_box(cfg)) / 2
        hole = np.array([0.0, 0.5 - 2.5 * cfg.dx])
        keep = ~((arrays["phase"] == LIQUID) & (np.linalg.norm(d - hole, axis=1) < 1.6 * cfg.dx))
        arrays = {k: v[keep] for k, v in arrays.items()}
        st = ParticleState(len(arrays["x"]))
        st.load(arrays)
        sol = Solver(cfg, st)
        sol.grid.rebuild()
        sol.density_reinit(1)
        sol.update_outer_forces()
        sol.density_rate(0.0, cfg.shift)
        s = st.snapshot()
        d = s["x"] - np.array(initial.lattice_box(cfg)) / 2
        dn = np.einsum("ij,ij->i", s["dr"], s["n"])
        liquid_face = (s["phase"] == LIQUID) & (np.linalg.norm(s["n"], axis=1) > 0)
        over = liquid_face & (np.linalg.norm(d - hole, axis=1) < 3.0 * cfg.dx) & (d[:, 1] > hole[1])
        assert over.sum() >= 2
        along[mode] = dn[over]
        assert dn[liquid_face].min() > -1e-15  # no liquid face particle moves toward the gas
    assert np.abs(along["tangential"]).max() < 1e-15
    assert along["own-side"].max() > 0.02 * cfg.dx  # toward the void (measured 0.063 dx)

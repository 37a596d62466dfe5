"""Taylor-Culick retraction of a planar water sheet in air (validation/taylor_culick.py): the
rim speed against sqrt(2 sigma / (rho_L H)), at sizes CI can afford."""

import pytest

from taichi_drops.validation import taylor_culick


@pytest.mark.slow
@pytest.mark.optimised
def test_rim_speed_within_10_percent_at_8_particles_across():
    # the acceptance (8 and 16 across, full size from `taichi-drops validate
    # taylor-culick`: 0.954 and 0.960 v_TC), on a shorter sheet (16 H, to 5 tau, fitted over
    # [2.5, 5]) with 2 H of gas above and below instead of 3: 0.926 v_TC with 6,400 particles
    # (0.933 with 3 H, 9,856 particles; 160 s against 198 s, one thread, beside other runs)
    m = taylor_culick.measure(8, length=16.0, t_end=5.0, t_fit=2.5, gas=2.0)
    assert m["t_rupture"] is None, m["t_rupture"]
    assert abs(m["ratio"] - 1.0) < 0.10, m["ratio"]
    # the CSF's pull on one end (the outer force summed over it, averaged from 0.5 tau until
    # the rims meet at the centre, 4.5 tau): 0.929 of 2 sigma; 0.869 over [0.5, 2.5] tau while
    # the rim is young, where a scratch momentum balance gives 0.860
    assert m["t_meet"] is not None and m["t_meet"] > 3.5, m["t_meet"]
    assert abs(m["pull_ratio"] - 1.0) < 0.10, m["pull_ratio"]


@pytest.mark.slow
@pytest.mark.optimised
def test_two_particles_across_keep_their_tension_only_without_the_false_curvature():
    # 960 particles. The film is thinner than the curvature support: with every neighbour
    # the flipped normals of its two faces read as a curvature that squeezes it, and the rim
    # retracts at 0.38 v_TC; leaving out the other face (same-face) gives 0.76
    same = taylor_culick.measure(2, curvature_faces="same-face")
    every = taylor_culick.measure(2, curvature_faces="all")
    assert same["t_rupture"] is None
    assert same["ratio"] > 0.65, same["ratio"]
    assert every["ratio"] < 0.5, every["ratio"]

"""The CSF's pull on half a body at rest against 2 sigma (validation/csf_pull.py): the force
a retracting rim or a stretched neck feels, computed once on shapes cut from the lattice."""

from taichi_drops.validation import csf_pull


def test_pull_on_half_a_drop_and_half_a_sheet_within_10_percent():
    # measured: circle R = 8 spacings 0.948, stadium (a sheet 8 spacings thick with round ends,
    # the Taylor-Culick check's rim at its start) 0.919 of 2 sigma; 10 % is that check's band
    rows = csf_pull.measure([("circle", 8), ("stadium", 4)])
    for m in rows:
        assert abs(m["pull_ratio"] - 1.0) < 0.10, m


def test_the_curvature_mapping_costs_pull_where_the_jump_gains():
    # the mapping moves each liquid particle's curvature from its own 1/r to the interface's
    # 1/R: right for the Laplace jump (sigma kappa where the force acts), short for the pull
    # (the force acts inside the surface). Without it the stadium's pull is 0.984, with it 0.919
    # (the circle's CSF-weighted curvature 1.18 / R against 1.09 / R at 4 spacings, on the
    # unrelaxed lattice circle)
    on = csf_pull.measure([("stadium", 4), ("circle", 4)])
    off = csf_pull.measure([("stadium", 4), ("circle", 4)], curvature_mapping=False)
    assert off[0]["pull_ratio"] > on[0]["pull_ratio"] + 0.03, (on[0], off[0])
    assert off[1]["kappa_force_weighted_r"] > on[1]["kappa_force_weighted_r"] + 0.03, (on, off)


def test_pair_curvature_gives_a_thin_sheet_its_pull_at_rest():
    # csf_curvature = pair: each pair term with the mean of its two curvatures. At the tip of a
    # sheet 2 spacings thick the liquid particles' own curvature is short, the gas neighbours'
    # not: 0.951 of 2 sigma against 0.499; the circle of 8 spacings 0.963 against 0.948
    default = csf_pull.measure([("stadium", 1), ("circle", 8)])
    pair = csf_pull.measure([("stadium", 1), ("circle", 8)], csf_curvature="pair")
    assert default[0]["pull_ratio"] < 0.6, default[0]
    assert abs(pair[0]["pull_ratio"] - 1.0) < 0.10, pair[0]
    assert abs(pair[1]["pull_ratio"] - 1.0) < 0.10, pair[1]


def test_pair_normal_keeps_a_round_body_s_pull_and_loses_most_of_the_thin_tip_s():
    # csf_curvature = pair-normal: the pair sum's component along the particle's own colour-
    # gradient sum. Measured: circle of 8 spacings 0.955 of 2 sigma (pair 0.963); the stadium 2
    # spacings thick 0.62 (pair 0.95, particle 0.50): most of the pair form's pull at a thin
    # tip is its tangential part
    rows = csf_pull.measure([("stadium", 1), ("circle", 8)], csf_curvature="pair-normal")
    assert abs(rows[1]["pull_ratio"] - 1.0) < 0.10, rows[1]
    assert 0.55 < rows[0]["pull_ratio"] < 0.75, rows[0]

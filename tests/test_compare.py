"""The Gerris VOF reference in the package, the shape measures, and `taichi-drops compare`."""

import json
import math

import numpy as np
import pytest

from taichi_drops import cli
from taichi_drops import reference as refs
from taichi_drops.analysis import shape


@pytest.mark.parametrize("name", refs.names())
def test_shape_summary_of_a_reference_series_reproduces_its_own_summary(name):
    # the same measures computed here from series.csv as Gerris' post-processing wrote them
    r = refs.load(name)
    s, ref = shape.summarise(r.series), r.summary
    assert s["t_breakup"] == pytest.approx(ref["t_first_two_main"], abs=1e-9)
    assert s["max_ext_y"] == pytest.approx(ref["max_ext_y_largest"], abs=1e-5)
    assert s["max_ext_x"] == pytest.approx(ref["max_ext_x_largest"], abs=1e-5)
    assert s["t_max_ext_y"] == pytest.approx(ref["t_max_ext_y"], abs=1e-9)
    # at most two main fragments by definition (post.py counts every region of >= 10 %: the
    # mirrored quarter run of We 53 head-on ends in four)
    assert len(shape.end_state(r.fragments_end())["main"]) == min(ref["n_main_end"], 2)


def test_reference_cases_and_their_outcomes():
    out = {n: refs.load(n).outcome for n in refs.names()}
    assert out["We30_x0_c128"] == "transverse_separation"
    assert out["We53_x0.8_c64"] == "stretching_separation"
    assert out["We53_x0.8_c128"] == "stretching_separation"  # by eye (class_note)
    assert refs.matching(30.0, 0.0)[0].name == "We30_x0_c128"  # finest first
    assert refs.matching(3.0, 0.0) == []
    # the grid study's coarse runs never widen a comparison range, and are reachable by level
    assert [r.cells_per_d for r in refs.matching(53.0, 0.8)] == [128, 64]
    assert [r.name for r in refs.matching(53.0, 0.8, cells=32)] == ["We53_x0.8_c32"]
    # the range rows: We 30 spans its quarter and full runs, We 53 (full at 64 and 128, a
    # grid study) takes its finest level
    from taichi_drops.compare import ranged

    assert [r.name for r in ranged(refs.matching(30.0, 0.0))] == [
        "We30_x0_c128", "We30_x0_c64_full", "We30_x0_c64"]
    assert [r.name for r in ranged(refs.matching(53.0, 0.8))] == ["We53_x0.8_c128"]
    c = refs.load("We53_x0.8_c64").contours(5.0)
    assert c and all(p.shape[1] == 2 for p in c)


def _snap(parts, box):
    """Liquid particles of discs on a lattice (spacing 0.05), with fragment labels."""
    xs, us, lab, tag = [], [], [], []
    for k, (c, r, v, t) in enumerate(parts):
        g = np.arange(-r, r + 1e-9, 0.05)
        p = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
        p = p[np.linalg.norm(p, axis=1) <= r] + c
        xs.append(p % box)
        us.append(np.tile(v, (len(p), 1)))
        lab.append(np.full(len(p), k))
        tag.append(np.full(len(p), t))
    n = sum(len(p) for p in xs)
    return dict(x=np.concatenate(xs), u=np.concatenate(us), m=np.full(n, 0.0025),
                rho=np.ones(n), phase=np.ones(n, int), tag=np.concatenate(tag),
                fragment=np.concatenate(lab))


def test_fragments_extents_centroids_and_the_periodic_seam():
    box = np.array([4.0, 4.0])
    # a disc centred on the box centre and one straddling the corner seam
    fr = shape.fragments(_snap([((2.0, 2.0), 0.5, (0.1, 0.0), 1),
                                ((0.0, 0.0), 0.3, (0.0, -0.2), 2)], box), box)
    big, small = fr
    assert big["cx"] == pytest.approx(0.0, abs=1e-12) and big["cy"] == pytest.approx(0.0, abs=1e-12)
    assert big["xmax"] - big["xmin"] == pytest.approx(1.05, abs=1e-9)  # 21 particles x 0.05
    assert abs(small["cx"]) == pytest.approx(2.0, abs=1e-9)  # one piece, at the box corner
    assert small["ymax"] - small["ymin"] == pytest.approx(0.65, abs=1e-9)
    assert small["v"] == pytest.approx(-0.2) and big["drop1"] == 1.0
    e = shape.end_state(fr)
    assert len(e["main"]) == 2 and e["satellite_share"] == 0.0
    row = shape.row(1.0, fr)
    assert row["n_main"] == 2 and row["ext_x_largest"] == pytest.approx(1.05)


def test_film_thickness_of_a_slab_from_particles_and_from_its_outline():
    # a slab 0.3 D along the axis (6 columns of 0.05) and 2 D across, centred on the box:
    # its thickness is 0.3 at y = 0 and 0.5 and nothing beyond its end at 1.0
    box = np.array([4.0, 4.0])
    gx, gy = np.arange(-0.125, 0.13, 0.05), np.arange(-0.95, 0.96, 0.05)
    p = np.stack(np.meshgrid(gx, gy, indexing="ij"), -1).reshape(-1, 2) + 2.0
    n = len(p)
    snap = dict(x=p, m=np.full(n, 0.0025), rho=np.ones(n), phase=np.ones(n, int))
    th = shape.film_particles(snap, box, heights=(0.0, 0.5, 1.2))
    assert th == pytest.approx([0.3, 0.3, 0.0], abs=1e-9)
    outline = np.array([[-0.15, -1.0], [0.15, -1.0], [0.15, 1.0], [-0.15, 1.0]])
    hole = np.array([[-0.05, 0.4], [0.05, 0.4], [0.05, 0.6], [-0.05, 0.6]])  # a bubble
    assert shape.film_contours([outline, hole], (0.0, 0.5, 1.2)) == pytest.approx([0.3, 0.2, 0])


def test_breakup_is_the_first_split_into_two_main_fragments_after_the_merge():
    s = shape.summarise(dict(t=np.arange(6.0), n_main=np.array([2, 1, 1, 2, 1, 2]),
                             ext_x_largest=np.array([1, 2, 1.5, 1, 1, 1.0]),
                             ext_y_largest=np.array([1, 1, 3, 2, 2, 1.0])))
    assert s["t_merge"] == 1.0 and s["t_breakup"] == 3.0
    assert (s["max_ext_y"], s["t_max_ext_y"]) == (3.0, 2.0)
    never = shape.summarise(dict(t=np.arange(3.0), n_main=np.array([2, 2, 2]),
                                 ext_x_largest=np.ones(3), ext_y_largest=np.ones(3)))
    assert never["t_breakup"] is None  # the drops never merged (bouncing)


def test_compare_command_on_a_short_run(tmp_path):
    out = tmp_path / "we30"
    rc = cli.main(["run", "--we", "30", "--x", "0", "--resolution", "14", "--set", "case.gap=0.2",
                   "--set", "case.box=[6,5]", "--t-end", "0.4", "--output-interval", "0.1",
                   "--quiet", "--out", str(out), "--threads", "2"])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert "t_breakup" in s and s["t_breakup"] is None  # merged, not yet split
    rc = cli.main(["compare", str(out)])
    assert rc == 1  # a run stopped at t = 0.4 is not the reference's outcome
    rows = json.loads((out / "compare.json").read_text())
    q = {r["quantity"]: r for r in rows}
    assert not q["outcome transverse_separation"]["passed"]
    ext = q["largest extent along the axis [D]"]
    # the merged drops at t <= 0.4: about 2 D along the axis, as the reference (1.91 D)
    assert ext["expected"] == pytest.approx(1.90625)
    assert math.isclose(ext["measured"], 2.0, rel_tol=0.1)
    assert not any(k.startswith("film thickness") for k in q)  # no snapshot at t = 2 to 5
    assert (out / "compare.png").stat().st_size > 10_000
    assert cli.main(["compare", str(out), "--reference", "nope"]) == 2
    assert cli.main(["compare", str(tmp_path / "missing")]) == 2

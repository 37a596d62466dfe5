"""The Python API: a run, its summary, snapshots and render, and bad input as ConfigError."""

import pytest

import taichi_drops as td


def test_run_open_and_render(tmp_path):
    run = td.run("stretching", out=tmp_path / "r", resolution=10, max_steps=2, threads=2,
                 box=(14.0, 6.0), picture=False)
    assert run.summary["outer_steps"] == 2 and run.summary["preset"] == "stretching"
    assert len(run) == 2 and run.config["resolution"] == 10
    snaps = list(run.snapshots())
    assert snaps[-1]["t"] > 0 and len(snaps[-1]["x"]) == run.summary["particles"]
    again = td.open_run(tmp_path / "r")
    assert list(again.times) == list(run.times)
    out = run.render(tmp_path / "r.png", strip=2)
    assert out.is_file() and out.stat().st_size > 1000


def test_energy_budget_adds_up_through_the_impact(tmp_path):
    """summary.json's energy budget: the forces' works (the solver's, summed in every kick)
    add up to the kinetic energy's change, through contact and merging. Measured at 10/D to
    t = 1 (the stretching preset, no adaptation): 9e-16 of the starting kinetic energy (0.195);
    tolerance 1e-9 (the diagnostics rows' sampled powers, integrated, missed it by 0.25 %
    before 2026-12-22)."""
    run = td.run("stretching", out=tmp_path / "e", resolution=10, t_end=1.0, threads=2,
                 picture=False)
    eb = run.summary["energy_budget"]
    works = eb["work_csf"] + eb["work_viscous"] + eb["work_pressure"]
    ke0 = float(run.diagnostics["ke"][0])
    assert abs(works - eb["ke_change"]) < 1e-9 * ke0, (works, eb)
    assert eb["work_viscous"] < 0.0 and eb["ke_change"] < 0.0
    from taichi_drops import cli

    png = tmp_path / "energy.png"
    assert cli.main(["render", str(tmp_path / "e"), "--energy", "-o", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_bad_input_is_a_config_error_with_the_cli_message(tmp_path):
    with pytest.raises(td.ConfigError, match="we"):
        td.run("stretching", out=tmp_path / "b", we=-1.0)
    with pytest.raises(td.ConfigError, match="unknown"):
        td.run("stretching", out=tmp_path / "b", no_such_key=1)
    assert not (tmp_path / "b").exists()


@pytest.mark.slow  # the fast tier's Dask sweep is tests/test_sweep.py's
def test_sweep_from_python_writes_the_map_and_returns_its_scores(tmp_path):
    pytest.importorskip("dask.distributed")
    res = td.sweep(tmp_path / "sw", we=[20], x=[0.0, 0.6], quality="custom", t_end=0.1,
                   workers=2, resolution=8, gap=0.4)
    m = res["1"]
    assert m["cases"] == 2 and (tmp_path / "sw" / m["file"]).is_file()
    assert set(m["agreement"]) == {"plain", "rescaled", "vof", "vof_cases"}
    again = td.sweep(tmp_path / "sw", we=[20], x=[0.0, 0.6], quality="custom", t_end=0.1,
                     workers=1, resolution=8, gap=0.4)  # finished cases are not rerun
    assert again == res
    with pytest.raises(td.ConfigError, match="we"):
        td.sweep(tmp_path / "bad", we=[-1], x=[0.0])

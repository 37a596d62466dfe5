"""Sweeps: Ashgriz-Poo boundaries against docs/method.md §10, a tiny sweep on a local Dask cluster,
resume after a kill, and the regime-map plot."""

import json
import os
import signal
import subprocess
import sys
import time

import imageio.v3 as iio
import matplotlib.colors as mcolors
import numpy as np
import pytest

from taichi_drops import cli, regime

REF = {  # docs/method.md §10 reference values (x: We)
    (1.0, "ref"): {0.0: 18.67, 0.1: 30.51, 0.2: 73.47},
    (1.0, "str"): {0.2: 167.8, 0.3: 71.64, 0.4: 37.92, 0.5: 22.17, 0.6: 13.42, 0.7: 7.93,
                   0.8: 4.15},
    (0.75, "ref"): {0.0: 19.73, 0.1: 33.88, 0.2: 97.85},
    (0.75, "str"): {0.2: 206.2, 0.3: 83.88, 0.4: 41.50, 0.5: 23.10, 0.6: 13.53, 0.7: 7.82,
                    0.8: 4.04},
    (0.5, "ref"): {0.0: 34.72, 0.1: 75.56},
    (0.5, "str"): {0.3: 181.7, 0.4: 93.24, 0.5: 42.66, 0.6: 21.37, 0.7: 11.16, 0.8: 5.45},
}


@pytest.mark.parametrize("key", list(REF), ids=[f"{d}-{k}" for d, k in REF])
def test_boundaries_match_the_reference_values(key):
    delta, kind = key
    fn = regime.we_reflexive if kind == "ref" else regime.we_stretching
    for x, we in REF[key].items():
        assert float(fn(x, delta)) == pytest.approx(we, rel=2e-3, abs=0.01), (x, we)
    assert np.isinf(regime.we_reflexive(0.3, 1.0))  # beyond the asymptote x* = 0.278
    assert regime.scale_2d(1.0) == pytest.approx(2 / 3)


def test_predict_and_agreement():
    rows = [dict(we=30, x=0.0, outcome="reflexive_separation"),
            dict(we=53, x=0.8, outcome="stretching_separation"),
            dict(we=10, x=0.5, outcome="coalescence"),
            dict(we=15, x=0.0, outcome="reflexive_separation")]  # below 18.67; above 2/3 of it
    assert regime.agreement(rows, 1.0, rescale=False) == pytest.approx(0.75)
    assert regime.agreement(rows, 1.0, rescale=True) == pytest.approx(1.0)


def test_agreement_with_the_vof_reference_where_it_has_the_case():
    rows = [dict(we=30, x=0.0, outcome="transverse_separation"),  # the reference's outcome
            dict(we=53, x=0.8, outcome="coalescence"),  # the reference: stretching
            dict(we=10, x=0.5, outcome="coalescence")]  # no reference run here
    assert regime.vof_agreement(rows, 1.0) == (0.5, 2)
    assert regime.vof_agreement(rows, 0.5) == (None, 0)  # every reference is of equal drops


def test_plot_holds_the_markers(tmp_path):
    rows = [dict(we=we, x=x, outcome=o) for we, x, o in
            [(30, 0, "reflexive_separation"), (53, 0.8, "stretching_separation"),
             (10, 0.5, "coalescence"), (3, 0, "coalescence"), (80, 0.4, "unsettled")]]
    res = regime.plot(rows, 1.0, tmp_path / "m.png")
    assert res["counts"] == {"coalescence": 2, "reflexive_separation": 1,
                             "stretching_separation": 1, "unsettled": 1}
    img = iio.imread(tmp_path / "m.png")[..., :3].astype(int)
    for colour in ("tab:blue", "tab:red", "tab:green"):  # marker (and curve) colours drawn
        rgb = np.array(mcolors.to_rgb(colour)) * 255
        assert (np.abs(img - rgb).sum(-1) < 30).sum() > 20, colour


SWEEP = ["sweep", "--we", "20,60", "--x", "0,0.6", "--quality", "custom", "--t-end", "0.15",
         "--set", "numerics.resolution=8", "--set", "case.gap=0.4", "--quiet"]


def test_tiny_sweep_on_a_local_dask_cluster(tmp_path, capfd):
    out = tmp_path / "sw"
    rc = cli.main([*SWEEP, "--out", str(out), "--workers", "2"])
    assert rc == 0
    err = capfd.readouterr().err
    assert "Warning" not in err and "HTTP server" not in err, err[-2000:]
    rows = json.loads((out / "results.json").read_text())
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    assert {(r["we"], r["x"]) for r in rows} == {(20, 0), (20, 0.6), (60, 0), (60, 0.6)}
    assert (out / "results.csv").read_text().count("\n") == 5
    m = json.loads((out / "regime-map.json").read_text())["1"]
    assert m["cases"] == 4
    assert set(m["agreement"]) == {"plain", "rescaled", "vof", "vof_cases"}
    assert (out / "regime-map.png").is_file()
    assert cli.main(["regime-map", str(out)]) == 0  # redraw without rerunning


@pytest.mark.slow
def test_killed_sweep_resumes_without_rerunning_finished_cases(tmp_path):
    out = tmp_path / "sw"
    args = [sys.executable, "-m", "taichi_drops", *SWEEP, "--we", "20,40", "--x", "0",
            "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    t0 = time.time()
    while not list((out / "cases").glob("*/result.json")):
        assert proc.poll() is None and time.time() - t0 < 300
        time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    first = {p.parent.name: p.read_bytes() for p in (out / "cases").glob("*/result.json")}
    assert len(first) == 1  # killed while the second case ran
    p = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert f"{len(first)} already finished" in p.stderr
    for name, data in first.items():  # finished cases were not run again
        assert (out / "cases" / name / "result.json").read_bytes() == data
    assert len(json.loads((out / "results.json").read_text())) == 2


@pytest.mark.slow
def test_interrupted_case_resumes_from_its_checkpoint(tmp_path):
    from taichi_drops import config, presets
    from taichi_drops import sweeps as sweep

    d = tmp_path / "cases" / sweep.case_name(20, 0, 1)
    base = ["--preset", "stretching", "--we", "20", "--x", "0", "--quality", "custom",
            "--t-end", "0.15", "--set", "numerics.resolution=8", "--set", "case.gap=0.4"]
    # a case stopped early (as by a killed sweep) leaves a checkpoint of its config
    assert cli.main(["run", *base, "--out", str(d / "run"), "--quiet", "--max-steps", "3"]) == 0
    t_cut = json.loads((d / "run" / "summary.json").read_text())["t"]
    cfg = presets.load("stretching", we=20, x=0, quality="custom", t_end=0.15, resolution=8,
                       gap=0.4)
    spec = dict(we=20, x=0, delta=1, preset="stretching", quality="custom", t_end=0.15,
                sets=["numerics.resolution=8", "case.gap=0.4"], threads=1, arch="cpu", dir=str(d),
                config=config.to_dict(cfg))
    row = sweep.run_case(spec)
    assert row["status"] == "ok" and row["resumed"], row
    assert 0 < t_cut < 0.15 and row["t"] >= 0.15 - 1e-9
    # a different config in the folder is not resumed but run afresh
    other = presets.load("stretching", we=30, x=0, quality="custom", resolution=8, gap=0.4)
    assert not sweep._resumable(d / "run", config.to_dict(other))


@pytest.mark.slow
def test_stopping_a_sweep_stops_its_cases_and_a_rerun_resumes_or_reruns_what_changed(tmp_path):
    from taichi_drops import sweeps as sweep

    out = tmp_path / "sw"
    base = [sys.executable, "-m", "taichi_drops", "sweep", "--we", "20", "--x", "0",
            "--quality", "custom", "--set", "numerics.resolution=8", "--set", "case.gap=0.4",
            "--set", "analysis.stop_when_settled=false",
            "--set", "output.checkpoint_interval=0.05", "--quiet",
            "--out", str(out), "--workers", "1"]
    args = [*base, "--t-end", "0.6"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    t0 = time.time()
    while not list((out / "cases").glob("*/run/checkpoint.h5")):
        assert proc.poll() is None and time.time() - t0 < 300, proc.communicate()
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)  # the sweep's process only, not its group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    specs = [dict(dir=str(d)) for d in (out / "cases").iterdir()]
    assert sweep.stop_cases(specs) == []  # no case process is left writing
    assert not list((out / "cases").glob("*/result.json"))  # an interrupted case is no result
    p = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = json.loads((out / "results.json").read_text())
    assert len(rows) == 1 and rows[0]["resumed"], rows
    # other settings: the old results are stale and the cases run again
    p = subprocess.run([*base, "--t-end", "0.3"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "0 already finished" in p.stderr and "1 with results of other settings" in p.stderr
    assert all(r["t"] == pytest.approx(0.3, abs=1e-6)
               for r in json.loads((out / "results.json").read_text()))


def test_without_dask_the_sweep_names_the_extra_to_install(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    rc = cli.main(["sweep", "--we", "5", "--x", "0", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "pip install 'taichi-drops[sweep]'" in err[0]
    assert not (tmp_path / "s").exists()

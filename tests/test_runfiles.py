"""Run data: HDF5 + XDMF round trip (meshio as the independent reader), resume equivalence,
signals, kill -9 recovery, blow-up and write failures, and the bad-input table."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np
import pytest

from taichi_drops import cli, io
from taichi_drops.simulation import Simulation

SMALL = ["--preset", "stretching", "--resolution", "10", "--quiet"]


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "taichi_drops", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_round_trip_hdf5_xdmf_and_reader(tmp_path, monkeypatch):
    out = tmp_path / "r"
    rc = cli.main([*SMALL, "--t-end", "0.3", "--output-interval", "0.1", "--out", str(out),
                   "--threads", "2"])
    assert rc == 0
    run = io.open_run(out)
    assert run.config["we"] == 53.0 and run.code_version
    np.testing.assert_allclose(run.times, [0.0, 0.1, 0.2, 0.3], atol=1e-9)
    assert run.outcome["outcome"] in ("unsettled", "coalescence")
    assert len(run.diagnostics["t"]) == len(json.loads((out / "diagnostics.json").read_text()))
    snaps = list(run)
    with meshio.xdmf.TimeSeriesReader(str(out / "run.xmf")) as r:
        r.read_points_cells()
        assert r.num_steps == len(snaps)
        for k, s in enumerate(snaps):
            t, pd, _ = r.read_data(k)
            assert t == pytest.approx(s["t"])
            for key in ("x", "u", "p", "rho", "m", "h", "phase", "tag", "fragment", "pid"):
                np.testing.assert_array_equal(pd[key], s[key])
    monkeypatch.chdir(out)  # the XDMF's data paths work from inside the run folder too
    with meshio.xdmf.TimeSeriesReader("run.xmf") as r:
        r.read_points_cells()
        t, pd, _ = r.read_data(len(snaps) - 1)
        np.testing.assert_array_equal(pd["p"], snaps[-1]["p"])
    monkeypatch.chdir(tmp_path)
    liquid = snaps[-1]["phase"] == 1
    assert (snaps[-1]["fragment"][liquid] >= 0).all()
    assert (snaps[-1]["fragment"][~liquid] == -1).all()
    # the first snapshot holds the drops' Laplace pressure sigma / R (R = 0.5), the gas 0
    p0, ph0 = snaps[0]["p"], snaps[0]["phase"]
    np.testing.assert_allclose(p0[ph0 == 1], 2.0 / 53.0, rtol=1e-9)
    assert (p0[ph0 == 0] == 0).all()
    # where the time went: the steps and every callback inside the run's wall time
    t = run.summary["timings"]
    assert 0 < t["first_step_s"] <= t["steps_s"] < run.summary["wall_s"]
    assert {"outcome", "files"} <= set(t["callbacks_s"])
    assert t["steps_s"] + sum(t["callbacks_s"].values()) <= run.summary["wall_s"] * 1.01


@pytest.mark.slow
def test_resume_matches_the_uninterrupted_run(tmp_path):
    """Serial f64: the resumed run takes the same steps; diagnostics equal to round-off."""
    a, b = tmp_path / "a", tmp_path / "b"
    common = [*SMALL, "--threads", "1", "--checkpoint-interval", "0.1"]
    assert _cli(*common, "--t-end", "0.3", "--out", str(a)).returncode == 0
    assert _cli(*common, "--t-end", "0.15", "--out", str(b)).returncode == 0
    p = _cli("resume", str(b), "--t-end", "0.3", "--quiet", "--threads", "1")
    assert p.returncode == 0, p.stderr
    da = json.loads((a / "diagnostics.json").read_text())
    db = json.loads((b / "diagnostics.json").read_text())
    assert [r["t"] for r in da] == pytest.approx([r["t"] for r in db], abs=1e-12)
    for key in ("ke_liquid", "surface_energy", "momentum_x", "deformation", "power_csf",
                "power_pressure"):
        np.testing.assert_allclose([r[key] for r in db], [r[key] for r in da], rtol=1e-12,
                                   atol=1e-15, err_msg=key)
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    assert sa["outcome"] == sb["outcome"] and sa["outer_steps"] == sb["outer_steps"]
    ra, rb = io.open_run(a), io.open_run(b)
    # b also holds the final state of its first leg (t = 0.15)
    assert set(np.round(ra.times, 9)) <= set(np.round(rb.times, 9))
    np.testing.assert_allclose(ra.snapshot(len(ra) - 1)["x"], rb.snapshot(len(rb) - 1)["x"],
                               rtol=0, atol=1e-12)


OLD = Path(__file__).parent / "data" / "checkpoint-v0"


@pytest.mark.slow
def test_a_checkpoint_from_before_the_callback_loop_resumes(tmp_path):
    """tests/data/checkpoint-v0: a run stopped at t = 0.2 by the code of 2026-12-16 (clock and
    outcome tracker as flat keys). Resumed to 0.25 it ends where a fresh run of the same config
    ends, to round-off (the time grids of both codes agree to t = 0.25)."""
    a, b = tmp_path / "a", shutil.copytree(OLD, tmp_path / "b")
    cfg = json.loads((OLD / "config.json").read_text())
    p = _cli("resume", str(b), "--t-end", "0.25", "--quiet", "--threads", "1")
    assert p.returncode == 0, p.stderr
    p = _cli("--preset", "stretching", "--resolution", str(cfg["resolution"]), "--set",
             "case.box=3.5,2", "--set", "case.gap=0.5", "--set", "output.checkpoint_interval=0.1",
             "--set", "case.initial_pressure=zero", "--t-end",  # the start of the code of then
             "0.25", "--quiet", "--threads", "1", "--out", str(a))
    assert p.returncode == 0, p.stderr
    ra, rb = io.open_run(a), io.open_run(b)
    assert list(ra.times) == list(rb.times)
    # bit for bit until 2026-12-17; since then sigma and the viscosities are runtime values of
    # the solver (a live restart reuses the kernels) and the old leg's arithmetic differs:
    # measured max |dx| 1.7e-8 at t = 0.1 (b: the old code's snapshot), 4.4e-8 at 0.25, |du| 2.8e-7
    # (not traced further); a resume that went wrong differs by orders of magnitude more
    for k, tol in (("x", 1e-6), ("u", 1e-5), ("rho", 1e-6)):
        np.testing.assert_allclose(ra.snapshot(len(ra) - 1)[k], rb.snapshot(len(rb) - 1)[k],
                                   rtol=0, atol=tol, err_msg=k)
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    assert sa["outer_steps"] == sb["outer_steps"] and sa["outcome"] == sb["outcome"]
    # the old run is still labelled with the start it had (its config.json has no such key)
    assert io.open_run(b).config["initial_pressure"] == "zero"


def _start(out: Path):
    return subprocess.Popen([sys.executable, "-m", "taichi_drops", *SMALL, "--t-end", "50",
                             "--set", "analysis.stop_when_settled=false",
                             "--output-interval", "0.05",
                             "--checkpoint-interval", "0.05", "--threads", "1", "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for(path: Path, proc, timeout=300.0):
    t0 = time.time()
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.5)


def _wait_for_rewrite(path: Path, proc, timeout=300.0):
    """Until ``path`` exists and has been replaced once: the run is past its first steps,
    whose kernels compile for longer than the signal grace time (a signal inside such a step
    ends the run writing nothing, by design; test_a_signal_inside_a_long_first_step_...)."""
    _wait_for(path, proc, timeout)
    first, t0 = path.stat().st_ino, time.time()
    while path.stat().st_ino == first:
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.2)


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143),
                                         (signal.SIGHUP, 129)])
def test_signal_writes_a_checkpoint_and_says_how_to_resume(tmp_path, sig, status):
    out = tmp_path / "s"
    proc = _start(out)
    _wait_for_rewrite(out / "checkpoint.h5", proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    assert f"taichi-drops resume {out}" in err and "Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["stop_reason"].startswith("interrupted")
    _, meta = io.read_checkpoint(out / "checkpoint.h5")
    assert meta["clock"]["t"] == pytest.approx(s["t"])
    p = _cli("resume", str(out), "--t-end", f"{s['t'] + 0.1:.6f}", "--quiet", "--threads", "1")
    assert p.returncode == 0, p.stderr


def test_a_signal_inside_a_long_first_step_is_honoured_within_seconds(tmp_path):
    """The first steps compile kernels for many seconds: a signal then stops the run within
    the grace time (2 s) plus a kernel's compile, writing nothing half-done."""
    out = tmp_path / "g"
    proc = _start(out)
    _wait_for(out / "config.json", proc)
    time.sleep(0.3)
    t0 = time.time()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    waited = time.time() - t0
    assert proc.returncode == 143, err
    assert waited < 6.0, waited
    assert "Traceback" not in err and ("inside a step" in err or "checkpoint written" in err)
    assert not list(out.rglob("*.tmp"))
    if (out / "checkpoint.h5").exists():
        io.read_checkpoint(out / "checkpoint.h5")


@pytest.mark.slow
def test_kill_9_keeps_the_flushed_snapshots_and_resume_continues(tmp_path):
    out = tmp_path / "k"
    proc = _start(out)
    _wait_for(out / "checkpoint.h5", proc)
    time.sleep(3.0)
    proc.kill()
    proc.communicate()
    run = io.open_run(out)
    assert len(run) >= 2
    for k in range(len(run)):
        assert len(run.snapshot(k)["x"]) > 0
    _, meta = io.read_checkpoint(out / "checkpoint.h5")
    p = _cli("resume", str(out), "--t-end", f"{meta['clock']['t'] + 0.1:.6f}", "--quiet",
             "--threads", "1")
    assert p.returncode == 0, p.stderr
    run = io.open_run(out)
    assert run.times[-1] == pytest.approx(meta["clock"]["t"] + 0.1, abs=1e-6)
    assert np.all(np.diff(run.times) > 0)  # snapshots after the checkpoint were replaced
    # a checkpoint taken mid-run carries the wall time so far; the summary adds the resume's
    assert meta["clock"]["wall"] > 0.0
    s = json.loads((out / "summary.json").read_text())
    assert s["wall_s"] > meta["clock"]["wall"]


@pytest.mark.slow
def test_blow_up_stops_names_the_quantity_and_keeps_the_checkpoint(tmp_path, monkeypatch,
                                                                    capsys):
    out = tmp_path / "b"
    # a speed bound the run exceeds once t > 0.12 (drops move at 0.5 U), after a checkpoint
    monkeypatch.setattr(Simulation, "u_blowup", property(lambda s: 50.0 if s.t < 0.12 else 0.3))
    rc = cli.main([*SMALL, "--t-end", "5", "--checkpoint-interval", "0.05", "--out", str(out),
                   "--threads", "2"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "blow-up at t = " in err and "max speed" in err and "particles" in err
    s = json.loads((out / "summary.json").read_text())
    assert s["stop_reason"] == "blow-up" and s["outcome"] == "unsettled"
    _, meta = io.read_checkpoint(out / "checkpoint.h5")
    assert meta["clock"]["t"] < s["t"]  # the last good state, not the blown-up one


def test_failed_checkpoint_write_keeps_the_previous_one(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.h5"
    io.write_checkpoint(path, dict(x=np.ones((4, 2))), dict(t=1.0))
    before = path.read_bytes()

    def fail(*a, **k):  # the temporary file is created, then the disk is full
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io.os, "write", fail)
    with pytest.raises(io.RunFileError, match="previous checkpoint is kept"):
        io.write_checkpoint(path, dict(x=np.zeros((4, 2))), dict(t=2.0))
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert not (tmp_path / "checkpoint.h5.tmp").exists()
    assert io.read_checkpoint(path)[1]["t"] == 1.0


def test_unwritable_output_is_one_clear_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc = cli.main([*SMALL, "--max-steps", "1", "--out", str(blocker / "sub"), "--threads", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc != 0 and len(err) == 1 and "error" in err[0]


# --- bad input: one line naming the field, status 2, nothing left behind --------------------
def _toml(tmp_path, text):
    p = tmp_path / "case.toml"
    p.write_text(text)
    return str(p)


BAD = [
    (["--preset", "nope"], "unknown preset"),
    (["--set", "sigmaa=1"], "unknown config key"),
    (["--set", "resolutoin=20"], "did you mean 'numerics.resolution'"),
    (["--set", "numerics.resolution=many"], "resolution:"),
    (["--we", "0"], "we:"),
    (["--we", "-3"], "we:"),
    (["--x", "1.0"], "x:"),
    (["--x", "-0.1"], "x:"),
    (["--delta", "0"], "delta:"),
    (["--delta", "1.5"], "delta:"),
    (["--resolution", "3"], "resolution:"),
    (["--t-end", "-1"], "t_end:"),
    (["--re", "-5"], "re:"),
    (["--set", "case.gap=-1"], "gap:"),
    (["--set", "case.x=nan"], "x:"),
    (["--set", "case.box=0.5,0.5"], "box:"),
    (["--set", "case.box=1.5,1.5"], "box:"),
    (["--set", "case.box=3"], "box:"),
    (["--set", "physics.pressure=magic"], "pressure:"),
    (["--set", "adaptivity.asr=maybe"], "asr:"),
    (["--set", "t_end"], "--set:"),
    (["--output-interval", "0"], "output_interval:"),
    (["--checkpoint-interval", "-1"], "checkpoint_interval:"),
    (["--max-steps", "0"], "max-steps:"),
    (["--threads", "0"], "threads:"),
    (["--quality", "best"], "--quality"),
    (["--preset", "TOML:we = 'fast'"], "we:"),
    (["--preset", "TOML:speed = 3"], "unknown config key"),
    (["--preset", "TOML:we = = 3"], "malformed TOML"),
    (["--preset", "missing.toml"], "no such file"),
]


@pytest.mark.parametrize("args, needle", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_table(args, needle, tmp_path, capsys):
    args = [_toml(tmp_path, a[5:]) if a.startswith("TOML:") else a for a in args]
    if "--preset" not in args:
        args = ["--preset", "stretching", *args]
    out = tmp_path / "o"
    rc = cli.main([*args, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1 and needle in err[0], err
    assert not out.exists()


def _ckpt_case(tmp_path, kind):
    d = tmp_path / "run"
    if kind == "no folder":
        return d, "no run folder"
    d.mkdir()
    if kind == "no checkpoint":
        return d, "no checkpoint"
    (d / "checkpoint.h5").write_bytes(b"not an hdf5 file")
    return d, "corrupt"


@pytest.mark.parametrize("kind", ["no folder", "no checkpoint", "corrupt"])
def test_bad_resume(kind, tmp_path, capsys):
    d, needle = _ckpt_case(tmp_path, kind)
    rc = cli.main(["resume", str(d), "--quiet", "--threads", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    if d.exists():  # nothing written beside what was there
        assert sorted(os.listdir(d)) == (["checkpoint.h5"] if kind == "corrupt" else [])


@pytest.mark.slow
def test_output_folder_with_a_different_run_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main([*SMALL, "--max-steps", "1", "--out", str(out), "--threads", "2"]) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    rc = cli.main([*SMALL, "--we", "20", "--max-steps", "1", "--out", str(out), "--threads", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "different run" in err[0]
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before  # nothing touched
    assert cli.main([*SMALL, "--we", "20", "--max-steps", "1", "--out", str(out), "--threads",
                     "2", "--overwrite"]) == 0


PV_SCRIPT = """
import sys
from paraview.simple import XDMFReader
r = XDMFReader(FileNames=[sys.argv[1]])
r.UpdatePipelineInformation()
for t in r.TimestepValues:
    r.UpdatePipeline(t)
    print(t, r.GetDataInformation().GetNumberOfPoints(), sorted(r.PointData.keys()))
"""


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("pvbatch") is None, reason="needs ParaView (pvbatch)")
def test_paraview_opens_the_run_as_a_time_series(tmp_path):
    out = tmp_path / "pv"
    assert cli.main([*SMALL, "--t-end", "0.2", "--output-interval", "0.1", "--out", str(out),
                     "--threads", "2"]) == 0
    script = tmp_path / "pv.py"
    script.write_text(PV_SCRIPT)
    for cwd, arg in ((tmp_path, str(out / "run.xmf")), (out, "run.xmf")):  # inside the folder
        p = subprocess.run(["pvbatch", str(script), arg], cwd=cwd, capture_output=True,
                           text=True, timeout=300)
        rows = [ln.split(" ", 2) for ln in p.stdout.splitlines() if ln[:1].isdigit()]
        assert p.returncode == 0 and len(rows) == 3, p.stderr[-1000:]
        assert all(int(r[1]) == len(io.open_run(out).snapshot(0)["x"]) for r in rows)
        assert all("'p'" in r[2] and "'u'" in r[2] and "'fragment'" in r[2] for r in rows)

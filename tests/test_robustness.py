"""Run data that nothing destroys: a second writer, kill -9 and a full disk at chosen writes
(strace fault injection), planted symbolic links, NaN in the state."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

from taichi_drops import cli, config, io
from taichi_drops.simulation import BlowUp, Simulation

SMALL = ["--preset", "stretching", "--resolution", "10", "--quiet"]
SHORT = [*SMALL, "--t-end", "0.3", "--output-interval", "0.05", "--checkpoint-interval", "0.05"]
ONE, TWO = ["--threads", "1"], ["--threads", "2"]  # a subprocess; this process (conftest)
STRACE = shutil.which("strace")
if STRACE and subprocess.run([STRACE, "-o", os.devnull, "true"]).returncode != 0:
    STRACE = None  # present but not allowed to trace here (no ptrace in the container)


def _run(*args, prefix=(), timeout=600):
    return subprocess.run([*prefix, sys.executable, "-m", "taichi_drops", *args],
                          capture_output=True, text=True, timeout=timeout)


def _readable(out: Path) -> io.Run:
    """Every snapshot of the run reads back whole."""
    run = io.open_run(out)
    assert not run.dropped
    for k in range(len(run)):
        s = run.snapshot(k)
        assert len(s["x"]) == len(s["phase"]) > 0
    return run


@pytest.mark.slow
def test_a_second_run_into_a_busy_folder_is_refused_and_touches_nothing(tmp_path, capsys):
    out = tmp_path / "busy"
    proc = subprocess.Popen([sys.executable, "-m", "taichi_drops", *SMALL, "--t-end", "50",
                             "--set", "analysis.stop_when_settled=false",
                             "--checkpoint-interval", "0.05",
                             "--threads", "1", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not (out / "checkpoint.h5").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < 300
        time.sleep(0.5)
    ckpt = (out / "checkpoint.h5").stat().st_ino
    capsys.readouterr()
    rc = cli.main([*SMALL, "--t-end", "50", "--set", "analysis.stop_when_settled=false",
                   "--checkpoint-interval", "0.05", *TWO, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "another taichi-drops process" in err[0] and f"pid {proc.pid}" in err[0]
    assert (out / "checkpoint.h5").exists()  # the first run's files are still there
    t0 = time.time()  # the first run goes on writing: its next checkpoint replaces the file
    while (out / "checkpoint.h5").stat().st_ino == ckpt:
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < 300
        time.sleep(0.5)
    # a signal then stops it with SIGTERM's status, at a step boundary (checkpoint written) or,
    # if a step outlasts the grace time (a kernel compiling on a slow machine), at once
    proc.send_signal(signal.SIGTERM)
    _, e = proc.communicate(timeout=120)
    assert proc.returncode == 143, e
    assert len(_readable(out)) >= 2


@pytest.mark.slow
@pytest.mark.skipif(STRACE is None, reason="needs strace, allowed to trace")
@pytest.mark.parametrize("when", [3, 8, 14, 21, 30, 38, 47, 55])
def test_kill_9_at_a_chosen_write_leaves_a_readable_run_and_resume_continues(tmp_path, when):
    """The run makes about 60 write calls in all (files are built in memory and written by
    write(2); HDF5 itself writes none): kill it at the when-th."""
    out = tmp_path / "k"
    p = _run(*SHORT, *ONE, "--out", str(out), prefix=(STRACE, "-f", "-o", os.devnull, "-e",
                                                 "trace=write", "-e",
                                                 f"inject=write:signal=KILL:when={when}"))
    assert p.returncode != 0  # it was killed
    if (out / "run.h5").exists():
        _readable(out)
    if (out / "checkpoint.h5").exists():
        r = _run("resume", str(out), "--t-end", "0.35", "--quiet", "--threads", "1")
        assert r.returncode == 0, r.stderr
        run = _readable(out)
        assert run.times[-1] == pytest.approx(0.35, abs=1e-6)
        assert np.all(np.diff(run.times) > 0)


@pytest.fixture
def small_disk(tmp_path):
    """A tmpfs of a few MiB (root only; skipped elsewhere)."""
    mounts = []

    def make(size: str) -> Path:
        d = tmp_path / f"disk-{size}"
        d.mkdir()
        if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}",
                                                "tmpfs", str(d)]).returncode != 0:
            pytest.skip("mounting a small tmpfs needs root")
        mounts.append(d)
        return d

    yield make
    for d in mounts:
        subprocess.run(["umount", "-l", str(d)])


# the fast tier keeps one disk size (the cheapest); the full tier all three
@pytest.mark.parametrize("size", [pytest.param("1m", marks=pytest.mark.slow),
                                  pytest.param("2m", marks=pytest.mark.slow), "5m"])
def test_a_full_disk_is_one_line_exit_1_and_keeps_what_was_written(small_disk, size):
    out = small_disk(size) / "run"
    p = _run(*SHORT, *ONE, "--out", str(out))
    err = [ln for ln in p.stderr.strip().splitlines() if ln]
    assert p.returncode == 1, p.stderr
    assert len(err) == 1 and err[0].startswith("taichi-drops: error:"), p.stderr
    assert "No space left on device" in err[0]
    if (out / "run.h5").exists():
        _readable(out)
    assert not list(out.rglob("*.tmp"))  # no half-written temporary file is left


@pytest.mark.slow
def test_planted_symbolic_links_are_replaced_not_followed(tmp_path):
    out = tmp_path / "links"
    (out / "snapshots").mkdir(parents=True)
    targets = {}
    for name in ("run.h5", "run.xmf.tmp", "checkpoint.h5.tmp", "run.h5.tmp", "config.json.tmp",
                 "snapshots/000000.h5.tmp", "snapshots/000001.h5"):
        t = tmp_path / ("precious-" + name.replace("/", "-"))
        t.write_text("keep me")
        (out / name).symlink_to(t)
        targets[name] = t
    assert cli.main([*SHORT, *TWO, "--t-end", "0.1", "--out", str(out), "--overwrite"]) == 0
    for t in targets.values():
        assert t.read_text() == "keep me"
    assert not (out / "run.h5").is_symlink()
    assert len(_readable(out)) >= 2


def test_a_symlinked_snapshot_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (out / "snapshots").symlink_to(tmp_path / "elsewhere")
    rc = cli.main([*SHORT, *TWO, "--t-end", "0.1", "--out", str(out), "--overwrite"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "not a plain folder" in err[0]
    assert not list((tmp_path / "elsewhere").iterdir())


@pytest.mark.slow
def test_a_damaged_snapshot_is_left_out_and_named(tmp_path):
    out = tmp_path / "d"
    assert cli.main([*SHORT, *TWO, "--t-end", "0.15", "--out", str(out)]) == 0
    n = len(io.open_run(out))
    victim = sorted((out / "snapshots").glob("*.h5"))[1]
    victim.write_bytes(victim.read_bytes()[:200])  # a truncated file
    run = io.open_run(out)
    assert len(run) == n - 1 and run.dropped == [victim.stem]
    assert len(run.snapshot(0)["x"]) > 0


@pytest.mark.slow
@pytest.mark.parametrize("field", ["u", "x", "rho"])
def test_a_nan_is_a_blow_up_with_a_named_cause(field):
    cfg = config.make(case="drop", resolution=10, box=(3.0, 3.0))
    sim = Simulation(cfg)
    sim.run(1e-3)
    rec = sim.state.P.to_numpy()
    i = int(np.flatnonzero(rec["phase"][:sim.n] == 1)[0])  # a liquid particle (the gas's
    rec[field][i] = np.nan  # density is re-initialised from its neighbours every step)
    sim.state.P.from_numpy(rec)
    with pytest.raises(BlowUp, match="non-finite"):
        sim.run(2e-2)


def test_resume_takes_over_a_single_file_run_of_the_old_layout(tmp_path):
    """Folders written before the index layout keep every snapshot: resume splits them out."""
    import h5py

    out = tmp_path / "old"
    out.mkdir()
    n = 5
    with h5py.File(out / "run.h5", "w") as f:
        f.attrs.update(config="{}", code_version="0.old", created="2026-12-15T00:00:00")
        for k, t in enumerate((0.0, 0.1)):
            g = f.create_group(f"snapshots/{k:06d}")
            g.attrs.update(t=t, step=k, n=n)
            for name in ("x", "u"):
                g.create_dataset(name, data=np.full((n, 2), float(k)))
            for name in ("p", "rho", "m", "h"):
                g.create_dataset(name, data=np.full(n, float(k)))
            for name in ("phase", "tag", "fragment", "pid", "index"):
                g.create_dataset(name, data=np.arange(n, dtype=np.int32))
    w = io.RunWriter(out / "run.h5", {}, resume=True)
    assert [e.name for e in w.entries] == ["000000", "000001"] and not w.recovered
    run = io.open_run(out)
    assert list(run.times) == [0.0, 0.1] and run.code_version == "0.old"
    assert run.snapshot(1)["x"][0, 0] == 1.0
    assert (out / "snapshots" / "000001.h5").is_file()


@pytest.mark.parametrize("args, needle", [
    (["--resolution", "2000"], "resolution/box:"),
    (["--set", "case.box=1e5,1e5"], "resolution/box:"),
    (["--max-memory", "0.1"], "allowed by --max-memory"),
])
def test_a_run_too_big_for_memory_is_refused_before_allocating(tmp_path, capsys, args, needle):
    out = tmp_path / "big"
    rc = cli.main([*SMALL, *args, *TWO, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0] and "GiB" in err[0], err
    assert not out.exists()


def test_memory_estimate_counts_the_particle_record():
    from taichi_drops import memory
    from taichi_drops.state import particle_type

    members = particle_type().members.values()
    ints = sum(1 for t in members if t == ti.i32)
    reals = sum(getattr(t, "n", 1) for t in members if t != ti.i32)
    assert (reals, ints) == (memory.REAL_FIELDS, memory.INT_FIELDS)


def test_memory_estimate_errs_high_but_not_absurdly():
    from taichi_drops import memory

    # measured peak resident sets (module docstring): 349 / 485 MiB at 8,400 / 134,400
    for n, rss in ((8400, 349), (134400, 485)):
        est = memory.needed(n, 64, 1.25) / 2**20
        assert rss <= est <= 2.0 * rss


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("ck") / "run"
    assert cli.main([*SHORT, *TWO, "--t-end", "0.1", "--out", str(out)]) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_resume_refuses_a_checkpoint_of_another_config(finished, tmp_path, capsys):
    import json

    d = _copy(finished, tmp_path / "c")
    cfg = json.loads((d / "config.json").read_text())
    cfg["we"] = 20.0
    (d / "config.json").write_text(json.dumps(cfg))
    rc = cli.main(["resume", str(d), "--t-end", "0.2", "--quiet", *TWO])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "'we'" in err[0] and "another run" in err[0], err


@pytest.mark.parametrize("damage, needle", [
    ("drop field", "wrong particle fields"),
    ("short field", "has shape"),
    ("drop meta", "not a taichi-drops checkpoint"),
])
def test_resume_refuses_a_structurally_wrong_checkpoint(finished, tmp_path, capsys, damage,
                                                        needle):
    import json

    import h5py

    d = _copy(finished, tmp_path / "c")
    with h5py.File(d / "checkpoint.h5", "a") as f:
        if damage == "drop field":
            del f["pool/kappa"]
        elif damage == "short field":
            v = f["pool/rho"][()]
            del f["pool/rho"]
            f["pool/rho"] = v[:-3]
        else:
            meta = json.loads(f.attrs["meta"])
            del meta["next_pid"]
            f.attrs["meta"] = json.dumps(meta)
    rc = cli.main(["resume", str(d), "--t-end", "0.2", "--quiet", *TWO])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0], err


def test_resume_of_an_intact_folder_still_works(finished, tmp_path):
    d = _copy(finished, tmp_path / "c")
    assert cli.main(["resume", str(d), "--t-end", "0.15", "--quiet", *TWO]) == 0
    assert io.open_run(d).times[-1] == pytest.approx(0.15, abs=1e-6)


def _bad(tmp: Path, finished: Path, case: str) -> list[str]:
    if case == "render no field":
        return ["render", str(finished), "--field", ""]
    if case == "render malformed":
        d = _copy(finished, tmp / "m")
        import h5py

        with h5py.File(sorted((d / "snapshots").glob("*.h5"))[0], "a") as f:
            del f["phase"]
        return ["render", str(d), "-o", str(tmp / "m.png"), "--strip", "2"]
    blocker = tmp / "a-file"  # an output "folder" that is a file
    blocker.write_text("")
    if case == "render output":
        return ["render", str(finished), "-o", str(blocker / "x.mp4")]
    if case == "box inf":
        return [*SMALL, "--set", "case.box=inf,5", "--out", str(tmp / "o")]
    if case == "nested toml":
        f = tmp / "deep.toml"
        f.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
        return ["run", "--preset", str(f), "--out", str(tmp / "o")]
    if case == "scheduler":
        return ["sweep", "--we", "20", "--x", "0", "--scheduler", "tcp://no such host:::",
                "--out", str(tmp / "sw"), "--quiet"]
    if case == "sweep t-end 0":
        return ["sweep", "--we", "20", "--x", "0", "--t-end", "0", "--out", str(tmp / "sw")]
    if case == "threads":
        return [*SMALL, "--threads", "100000", "--out", str(tmp / "o")]
    if case == "sigma inf":
        return ["validate", "laplace", "--sigma", "inf", *TWO, "--json", str(tmp / "v.json")]
    if case == "json path":
        return ["validate", "kernel", *TWO, "--json", str(blocker / "sub" / "v.json")]
    if case == "long value":
        return [*SMALL, "--set", "case.we=" + "9" * 5000, "--out", str(tmp / "o")]
    if case == "bench reference":
        bad = tmp / "probe.py"
        bad.write_text("raise SystemExit('broken probe')\n")
        return ["bench", "--sizes", "1000", "--steps", "10", "--reference", str(bad), *TWO]
    if case == "folder with files":
        (tmp / "o").mkdir()
        (tmp / "o" / "notes.txt").write_text("mine")
        return [*SMALL, *TWO, "--out", str(tmp / "o")]
    raise AssertionError(case)


@pytest.mark.parametrize("case, needle", [
    ("render no field", "field:"), ("render malformed", "is malformed"),
    ("render output", "output: cannot write"), ("box inf", "box: every number must be finite"),
    ("nested toml", "malformed TOML"), ("scheduler", "scheduler:"),
    ("sweep t-end 0", "t-end:"), ("threads", "threads: must be in [1,"),
    ("sigma inf", "sigma: must be a finite number"), ("json path", "json: cannot write"),
    ("long value", "we:"), ("folder with files", "holds files but no taichi-drops run"),
    ("bench reference", "did not print the probe's JSON line"),
])
def test_bad_input_is_one_short_line_and_exit_2(finished, tmp_path, capsys, case, needle):
    args = _bad(tmp_path, finished, case)
    capsys.readouterr()
    rc = cli.main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    assert "Traceback" not in err[0] and len(err[0]) < 500
    if case == "folder with files":
        assert (tmp_path / "o" / "notes.txt").read_text() == "mine"
        assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["notes.txt"]


def test_regime_map_says_which_result_files_it_skipped(tmp_path, capsys):
    d = tmp_path / "sw" / "cases" / "a"
    d.mkdir(parents=True)
    (d / "result.json").write_text("[1, 2]")
    rc = cli.main(["regime-map", str(tmp_path / "sw")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "skipped 1 unreadable or malformed" in err[0] and "no finished" in err[1]


def test_an_interrupted_render_leaves_no_partial_file(finished, tmp_path, monkeypatch):
    from taichi_drops import render

    real, calls = render.panels, []

    def stop_after_one(*a, **k):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(render, "panels", stop_after_one)
    out = tmp_path / "movie.mp4"
    assert cli.main(["render", str(finished), "-o", str(out)]) == 130
    assert not out.exists() and not list(tmp_path.glob(".movie*"))


def test_control_characters_are_stripped_from_descriptions():
    assert config.printable("red\x1b[31m alarm\x07 ok") == "red [31m alarm  ok"

"""Parameter sweeps on dask.distributed: one ``taichi-drops run`` process per case.

Each case runs in its own folder ``DIR/cases/<name>`` and is finished when its
``result.json`` exists (written atomically, last): rerunning the sweep skips finished cases,
resumes interrupted ones from their checkpoint (when it holds the same config) and reruns
failed or missing ones. A failed case records its error and never stops the others.
The results table (``results.csv``, ``results.json``) and the regime map (``regime-map.png``,
``regime-map.json``) are rewritten at the end.
"""

from __future__ import annotations

import csv
import importlib.util
import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .config import ConfigError, short
from .io import atomic_write_text

STOPPED = (129, 130, 143, -signal.SIGTERM, -signal.SIGINT, -signal.SIGHUP)  # a case's exit
STOP = ".stopping"  # in the sweep folder while a stopped sweep waits for its cases
COLUMNS = ("name", "we", "x", "delta", "outcome", "n_satellites", "n_fragments", "t",
           "wall_s", "status", "error", "path")


def parse_values(text: str, name: str, lo: float, hi: float, lo_open=False,
                 hi_open=False) -> list[float]:
    """``3,10,20`` or ``start:stop:count`` (count evenly spaced values, both ends included)."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            vals = list(np.linspace(float(a), float(b), int(n)))
            if int(n) < 1:
                raise ValueError
        else:
            vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"{name}: expected a list like 3,10,20 or a range start:stop:count, "
                          f"got {text!r}") from None
    if not vals:
        raise ConfigError(f"{name}: no values in {text!r}")
    for v in vals:
        bad = (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
        if bad or not np.isfinite(v):
            raise ConfigError(f"{name}: each value must be in {'(' if lo_open else '['}{lo:g}, "
                              f"{hi:g}{')' if hi_open else ']'}, got {v:g}")
    return [round(v, 6) for v in vals]


def case_name(we: float, x: float, delta: float) -> str:
    return f"we{we:g}_x{x:g}_d{delta:g}"


def run_case(spec: dict) -> dict:
    """Run one case in a subprocess (fresh Taichi runtime); returns its result row."""
    d = Path(spec["dir"])
    if (d.parent.parent / STOP).exists():  # the sweep is stopping: do not start
        return dict(name=d.name, we=spec["we"], x=spec["x"], delta=spec["delta"], path=str(d),
                    wall_s=0.0, resumed=False, status="interrupted", outcome=None, error="")
    d.mkdir(parents=True, exist_ok=True)
    runtime = ["--quiet", "--threads", str(spec["threads"]), "--arch", spec["arch"]]
    fresh = [sys.executable, "-m", "taichi_drops", "run", "--preset", spec["preset"],
             "--we", str(spec["we"]), "--x", str(spec["x"]), "--delta", str(spec["delta"]),
             "--quality", spec["quality"], "--out", str(d / "run"), "--overwrite", *runtime,
             *itertools.chain.from_iterable(("--set", s) for s in spec["sets"])]
    if spec.get("t_end"):
        fresh += ["--t-end", str(spec["t_end"])]
    resumed = _resumable(d / "run", spec.get("config"))
    t0 = time.perf_counter()
    if resumed:  # an interrupted case (a sweep stopped mid-run) continues from its checkpoint
        p = subprocess.run([sys.executable, "-m", "taichi_drops", "resume", str(d / "run"),
                            *runtime], capture_output=True, text=True)
        resumed = p.returncode != 2  # 2: the checkpoint is unreadable; start afresh
    if not resumed:
        p = subprocess.run(fresh, capture_output=True, text=True)
    row = dict(name=d.name, we=spec["we"], x=spec["x"], delta=spec["delta"], path=str(d),
               wall_s=time.perf_counter() - t0, resumed=resumed)
    if p.returncode in STOPPED:  # the sweep was stopped: the case's checkpoint is its state
        row.update(status="interrupted", outcome=None, error=f"exit {p.returncode}")
        return row  # no result.json: the next sweep resumes the case
    summary = d / "run" / "summary.json"
    if p.returncode == 0 and summary.is_file():
        s = json.loads(summary.read_text())
        row.update(outcome=s["outcome"], n_satellites=s["n_satellites"],
                   n_fragments=s["n_fragments"], t=s["t"], status="ok", error="",
                   wall_s=s.get("wall_s", row["wall_s"]))  # the run's own, over every part
    else:
        tail = (p.stderr.strip().splitlines() or ["no output"])[-1]
        row.update(outcome="failed", n_satellites=None, n_fragments=None, t=None,
                   status="failed", error=f"exit {p.returncode}: {tail}")
    atomic_write_text(d / "result.json", json.dumps(row, indent=2))
    return row


def finished(spec: dict, rows: dict[str, dict]) -> bool:
    """The case has a result of this very config (a result of other settings is stale)."""
    from .io import holds_run

    r = rows.get(Path(spec["dir"]).name)
    return r is not None and r.get("status") == "ok" and holds_run(Path(spec["dir"]) / "run",
                                                                 spec["config"])


def stop_cases(specs: list[dict], sig: int = signal.SIGTERM) -> list[int]:
    """Send ``sig`` to every case process still writing its folder (the holder of the
    folder's lock); they checkpoint and exit. Returns the pids signalled."""
    from .io import lock_holder

    pids = []
    for spec in specs:
        pid = lock_holder(Path(spec["dir"]) / "run")
        if pid is not None:
            try:
                os.kill(pid, sig)
                pids.append(pid)
            except OSError:
                pass
    return pids


def check_address(address: str) -> None:
    """A Dask scheduler address such as tcp://host:8786, or ConfigError."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    try:
        parse_host_port(parse_address(address)[1])
    except (ValueError, TypeError) as e:
        raise ConfigError(f"scheduler: {short(address)} is not an address "
                          f"({short(str(e), 80)}); expected one like tcp://host:8786") from None


def run_cases(todo: list[dict], scheduler: str | None, workers: int, quiet: bool) -> int:
    """Run the cases on the Dask cluster at ``scheduler``, or on a local one of ``workers``
    single-threaded worker processes, with a progress bar over cases. SIGINT, SIGTERM and
    SIGHUP stop the running cases (they write their checkpoints) and the cases not started;
    returns the signal that stopped the sweep, or 0."""
    from dask.distributed import Client, LocalCluster, as_completed

    from .progress import bar

    if scheduler:
        try:
            client, cluster = Client(scheduler, timeout="10s"), None
        except (OSError, ValueError, TypeError) as e:  # TimeoutError is an OSError
            raise ConfigError(f"scheduler: cannot reach {short(scheduler)} "
                              f"({type(e).__name__}: {short(str(e), 80)}); expected"
                              " an address like tcp://host:8786") from None
    else:
        # the scheduler's HTTP server (and the dashboard, where bokeh is installed) on a free
        # local port: a fixed 8787 already taken made Dask warn on the terminal
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0")
        client = Client(cluster)
        if importlib.util.find_spec("bokeh") is not None and not quiet:
            print(f"sweep: Dask dashboard at {client.dashboard_link}", file=sys.stderr)
    failed = 0
    got: list[int] = []
    stop = Path(todo[0]["dir"]).parent.parent / STOP
    stop.unlink(missing_ok=True)

    def on_signal(signum, frame):  # stop the cases too, then wait for their checkpoints
        got.append(signum)
        stop.touch()  # cases not yet started return at once
        stop_cases(todo)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM,
                                                   signal.SIGHUP)}
    try:
        futures = client.map(run_case, todo, pure=False)
        with bar("cases {task.completed}/{task.total}", disable=quiet) as prog:
            task = prog.add_task("sweep", total=len(todo), info="")
            stopped = 0  # the bar counts cases that ended, not those a signal stopped
            for k, fut in enumerate(as_completed(futures), start=1):
                if got:
                    stop_cases(todo)  # a case that started as the signal came
                try:
                    row = fut.result()
                except Exception as e:  # a worker died: the case counts as failed
                    row = dict(status="failed", name="?", error=str(e))
                failed += row["status"] not in ("ok", "interrupted")
                stopped += row["status"] == "interrupted"
                running = min(len(todo) - k, len(client.nthreads()))
                prog.update(task, completed=k - stopped,
                            info=f"{row['name']}: {row.get('outcome')} | running {running}, "
                            f"failed {failed}, stopped {stopped}")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        for s, h in old.items():
            signal.signal(s, h)
        stop.unlink(missing_ok=True)
    return got[0] if got else 0


def _resumable(run: Path, cfg: dict | None) -> bool:
    """The case folder holds a checkpoint of this very config."""
    from .io import holds_run

    return cfg is not None and (run / "checkpoint.h5").is_file() and holds_run(run, cfg)


ROW_KEYS = {"name": str, "we": (int, float), "x": (int, float), "delta": (int, float),
            "status": str, "wall_s": (int, float)}


def load_rows(root: Path, skipped: list[str] | None = None) -> list[dict]:
    """The cases' result rows; unreadable or malformed ones are left out (and their paths
    added to ``skipped``)."""
    rows = []
    for f in sorted((root / "cases").glob("*/result.json")):
        try:
            r = json.loads(f.read_text())
            if not isinstance(r, dict) or not all(isinstance(r.get(k), t)
                                                  for k, t in ROW_KEYS.items()):
                raise ValueError
            rows.append(r)
        except (OSError, ValueError):
            if skipped is not None:
                skipped.append(str(f))
    return rows


def write_table(root: Path, rows: list[dict]) -> None:
    rows = sorted(rows, key=lambda r: (r["delta"], r["x"], r["we"]))
    atomic_write_text(root / "results.json", json.dumps(rows, indent=2))
    tmp = root / "results.csv.tmp"
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, root / "results.csv")


def draw_maps(root: Path, rows: list[dict]) -> dict:
    """One regime map per size ratio; scores saved to regime-map.json."""
    from . import regime

    out = {}
    for delta in sorted({r["delta"] for r in rows}):
        sel = [r for r in rows if r["delta"] == delta]
        name = "regime-map.png" if len({r["delta"] for r in rows}) == 1 else \
            f"regime-map-d{delta:g}.png"
        res = regime.plot(sel, delta, root / name)
        out[f"{delta:g}"] = dict(file=name, cases=len(sel), **res)
    atomic_write_text(root / "regime-map.json", json.dumps(out, indent=2))
    return out

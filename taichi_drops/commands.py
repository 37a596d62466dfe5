"""Implementations of the CLI commands (host glue: runtime, progress, files)."""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import config as config_mod
from . import memory
from .config import ConfigError


def writable(out: Path, what: str = "output") -> None:
    """Check an output path before the work: it is not a folder, and its folder exists (or
    can be made: the nearest existing one above it) and may be written."""
    if out.is_dir():
        raise ConfigError(f"{what}: {out} is a folder")
    folder = out.absolute().parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise ConfigError(f"{what}: cannot write {out} ({folder} is not a writable folder)")


def _init(args: argparse.Namespace):
    from . import runtime  # imports Taichi (its banner): only once the input is checked

    _flat_names_note(args)
    return runtime.init(args.arch, args.fp, args.threads)


def _flat_names_note(args: argparse.Namespace) -> None:
    """Once the input is accepted: one line naming the flat config names given in --set or in
    the preset file, with their group.key spelling (the flat names are deprecated)."""
    from . import presets

    notes = [config_mod.flat_note(list(config_mod.parse_set(getattr(args, "set", []))), "--set")]
    preset = getattr(args, "preset", None)
    if preset:
        notes.append(config_mod.flat_note(list(config_mod.read_toml(presets.path_of(preset))),
                                          Path(preset).name))
    for note in filter(None, notes):
        print(note, file=sys.stderr)


def _overrides(args: argparse.Namespace) -> dict[str, str]:
    """``--set`` pairs plus ``--asr on|off``."""
    over = config_mod.parse_set(args.set)
    if args.asr is not None:
        over["asr"] = args.asr
    return over


# config keys that `run` takes as options of their own (the rest come with --set)
RUN_KEYS = ("we", "x", "delta", "re", "resolution", "t_end", "quality", "output_interval",
            "checkpoint_interval")


# ---------------------------------------------------------------------------------------------
def run(args: argparse.Namespace) -> int:
    from . import presets

    over = {k: getattr(args, k) for k in RUN_KEYS if getattr(args, k) is not None}
    over.update(_overrides(args))
    over.update(getattr(args, "settings", {}))  # typed config keys from the Python API
    preset, name = args.preset, Path(args.preset or "stretching").stem
    custom = {k: over[k] for k in ("we", "x", "delta") if k in over}
    if preset is None and custom:  # a case of the user's own, not the default preset's
        name = "custom-" + "-".join(f"{k}{v:g}" for k, v in custom.items())
        over.setdefault("description", "custom case: " + ", ".join(
            f"{k} {v:g}" for k, v in custom.items()) + " (other settings: the stretching preset)")
    cfg = presets.load(preset or "stretching", **over)
    if args.max_steps is not None and args.max_steps < 1:
        raise ConfigError(f"max-steps: must be >= 1, got {args.max_steps}")
    if args.video:
        from .render import FIELDS

        bad = [f for f in args.video.split(",") if f.strip() not in FIELDS]
        if bad:
            raise ConfigError(f"video: fields must be among {', '.join(FIELDS)}, got {bad[0]!r}")
    out = args.run_dir = Path(args.out or Path("runs") / name)  # read back by the Python API
    from .io import check_out_dir

    check_out_dir(out, config_mod.to_dict(cfg), args.overwrite)
    memory.check_cfg(cfg, args.fp, args.max_memory)
    rt = _init(args)

    if args.gui:
        from . import live

        reason = live.why_not()
        if not reason:
            from .collision import CollisionRun

            def new_run(c, prev):
                return CollisionRun(c, name, reuse=prev.sim if prev else None)

            frames = live.run_live(cfg, name, new_run, max_frames=args.max_steps,
                                   shots=Path("."))
            print(f"{name}: live window closed after {frames} frames")
            return 0
        args.video = args.video or "velocity"
        print(f"taichi-drops: no live window: {reason}; writing {out}/video.mp4 instead",
              file=sys.stderr)

    from .collision import CollisionRun

    job = CollisionRun(cfg, name)
    if not args.quiet:
        what = config_mod.printable(cfg.description) or cfg.case
        print(f"taichi-drops: {name}: {what} | We {cfg.we:g}, x {cfg.x:g}, "
              f"Delta {cfg.delta:g}, Re {cfg.reynolds:.0f}, {cfg.resolution}/D "
              f"({cfg.quality}), box {cfg.box[0]:g} x {cfg.box[1]:g} D, ASR "
              f"{'on' if cfg.asr else 'off'}, {job.sim.n} particles, {rt.arch} fp{rt.fp}",
              file=sys.stderr)
    return _drive(job, out, args, resume=False)


def resume(args: argparse.Namespace) -> int:
    from .driver import load_checkpoint

    if args.t_end is not None and args.t_end <= 0:
        raise ConfigError(f"t-end: must be > 0, got {args.t_end}")
    _init(args)
    over = {"t_end": args.t_end} if args.t_end is not None else {}
    job = load_checkpoint(Path(args.dir), args.max_memory, args.fp, **over)
    if not args.quiet:
        print(f"taichi-drops: resuming {job.name} in {args.dir} at t = {job.sim.t:.4g} D/U "
              f"(step {job.sim.step}), t_end {job.cfg.t_end:g}", file=sys.stderr)
    return _drive(job, Path(args.dir), args, resume=True)


def render(args: argparse.Namespace) -> int:
    from . import io
    from .render import FIELDS, render_run

    fields = [f.strip() for f in args.field.split(",") if f.strip()]
    if not fields:
        raise ConfigError(f"field: give one or more of {', '.join(FIELDS)}")
    for f in fields:
        if f not in FIELDS:
            raise ConfigError(f"field: must be one of {', '.join(FIELDS)}, got {f!r}")
    if not 1 <= args.fps <= 60:
        raise ConfigError(f"fps: must be in [1, 60], got {args.fps}")
    try:
        size = tuple(int(v) for v in args.size.lower().split("x"))
        assert len(size) == 2 and 64 <= min(size) and max(size) <= 8192
    except (ValueError, AssertionError):
        raise ConfigError(f"size: expected WxH with 64 to 8192 pixels, got {args.size!r}") \
            from None
    clim = None
    if args.clim:
        try:
            clim = tuple(float(v) for v in args.clim.split(","))
            assert len(clim) == 2 and clim[1] > clim[0]
        except (ValueError, AssertionError):
            raise ConfigError(f"clim: expected LO,HI with HI > LO, got {args.clim!r}") from None
    if not 50 <= args.dpi <= 600:
        raise ConfigError(f"dpi: must be in [50, 600], got {args.dpi}")
    if args.strip and not 2 <= args.strip <= 20:
        raise ConfigError(f"strip: must be in [2, 20], got {args.strip}")
    try:
        run = io.open_run(args.run)
    except OSError as e:
        raise ConfigError(str(e)) from None
    if run.dropped:
        print(f"taichi-drops: render: left out {len(run.dropped)} damaged snapshot(s): "
              f"{', '.join(run.dropped[:5])}", file=sys.stderr)
    if args.energy:
        return _energy_figure(run, args)
    if len(run) == 0:
        raise ConfigError(f"run: {run.path} holds no snapshots")
    default = f"strip-{'-'.join(fields)}.png" if args.strip else f"movie-{'-'.join(fields)}.mp4"
    out = Path(args.output) if args.output else run.path.parent / default
    allowed = (".png", ".pdf", ".svg") if args.strip else (".mp4", ".gif")
    if out.suffix not in allowed:
        raise ConfigError(f"output: must end in {' or '.join(allowed)}, got {out.name!r}")
    writable(out)
    try:
        render_run(run, fields, out, fps=args.fps, size=size, clim=clim, gas=args.gas,
                   strip=args.strip, arrows=args.arrows, dpi=args.dpi)
    except (KeyError, ValueError, TypeError, IndexError) as e:  # a malformed run file
        raise ConfigError(f"run: {run.path} is malformed ({type(e).__name__}: "
                          f"{config_mod.short(str(e), 80)})") from None
    odd = out.suffix == ".mp4" and any(v % 2 for v in size)
    pad = "; padded to even sizes by a white pixel for H.264" if odd else ""
    print(f"{out} ({len(run)} snapshots{'' if not args.strip else f', {args.strip} in a strip'}"
          f"{pad})")
    return 0


def _energy_figure(run, args: argparse.Namespace) -> int:
    from .render import energy_figure

    out = Path(args.output) if args.output else run.path.parent / "energy.png"
    if out.suffix not in (".png", ".pdf", ".svg"):
        raise ConfigError(f"output: must end in .png, .pdf or .svg, got {out.name!r}")
    need = ("t", "ke", "surface_energy", "power_csf", "power_viscous", "power_pressure")
    if any(k not in run.diagnostics for k in need) or len(run.diagnostics["t"]) < 2:
        raise ConfigError(f"run: {run.path} has no energy budget in its diagnostics (runs "
                          "since 2026-12-18 have one)")
    writable(out)
    energy_figure(run.diagnostics, out, title=str(run.path.parent.name), dpi=args.dpi)
    print(f"{out} (energy budget, {len(run.diagnostics['t'])} rows)")
    return 0


def sweep(args: argparse.Namespace) -> int:
    import importlib.util

    from . import presets
    from . import sweeps as sw

    if importlib.util.find_spec("distributed") is None:
        raise ConfigError("sweep: needs dask.distributed, which this install lacks; install it "
                          "with: pip install 'taichi-drops[sweep]'")
    wes = sw.parse_values(args.we, "we", 0.0, 1e6, lo_open=True)
    xs = sw.parse_values(args.x, "x", 0.0, 1.0, hi_open=True)
    deltas = sw.parse_values(args.delta, "delta", 0.0, 1.0, lo_open=True)
    if args.t_end is not None and not (0 < args.t_end < math.inf):
        raise ConfigError(f"t-end: must be a finite number > 0, got {args.t_end}")
    if args.scheduler:
        sw.check_address(args.scheduler)
    cores = os.cpu_count() or 1
    if not 1 <= args.threads_per_case <= cores:
        raise ConfigError(f"threads-per-case: must be in [1, {cores}] on this machine, got "
                          f"{args.threads_per_case}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"workers: must be >= 1, got {args.workers}")
    sets = list(args.set)
    over = config_mod.parse_set(sets)
    root = Path(args.out)
    specs = []
    for we, x, delta in itertools.product(wes, xs, deltas):
        cfg = presets.load(args.preset, we=we, x=x, delta=delta, quality=args.quality,
                           **({"t_end": args.t_end} if args.t_end else {}), **over)  # check first
        specs.append(dict(we=we, x=x, delta=delta, preset=args.preset, quality=args.quality,
                          config=config_mod.to_dict(cfg),
                          t_end=args.t_end, sets=sets, threads=args.threads_per_case,
                          arch=args.arch, dir=str(root / "cases" / sw.case_name(we, x, delta))))
    _flat_names_note(args)
    root.mkdir(parents=True, exist_ok=True)
    rows = {r["name"]: r for r in sw.load_rows(root)}
    todo = [s for s in specs if not sw.finished(s, rows)]
    stale = sum(Path(s["dir"]).name in rows for s in todo)
    print(f"sweep: {len(specs)} cases, {len(specs) - len(todo)} already finished, "
          f"{len(todo)} to run" + (f" ({stale} with results of other settings, run again)"
                                   if stale else ""), file=sys.stderr)
    if todo:
        workers = args.workers or max(1, (os.cpu_count() or 1) // args.threads_per_case)
        if args.arch in ("cuda", "auto") and args.workers is None:
            workers = min(workers, 2)  # cases share one GPU: two at a time keep it busy
        stopped = sw.run_cases(todo, args.scheduler, workers, args.quiet)
        if stopped:
            from .driver import SIGNAL_STATUS

            print(f"sweep: stopped by {signal.Signals(stopped).name}; running cases wrote "
                  f"their checkpoints; continue with the same command", file=sys.stderr)
            return SIGNAL_STATUS.get(stopped, 143)
    rows = [r for r in sw.load_rows(root) if r["name"] in {Path(s["dir"]).name for s in specs}]
    return _finish_sweep(root, rows)


def _finish_sweep(root: Path, rows: list[dict]) -> int:
    from . import sweeps as sw

    sw.write_table(root, rows)
    maps = sw.draw_maps(root, rows) if rows else {}
    failed = sum(r["status"] != "ok" for r in rows)
    wall = sum(r["wall_s"] for r in rows)
    for d, m in maps.items():
        a = m["agreement"]
        vof = (f", with the 2D VOF reference {a['vof']:.0%} of {a['vof_cases']} cases"
               if a.get("vof_cases") else "")
        print(f"Delta {d}: {m['cases']} cases, agreement with Ashgriz-Poo {a['plain']:.0%}, "
              f"with the boundaries rescaled to 2D {a['rescaled']:.0%}{vof}; map "
              f"{root / m['file']}")
    print(f"{len(rows)} cases ({failed} failed), case wall time {wall:.0f} s in all; table "
          f"{root / 'results.csv'}")
    return 0 if not failed else 1


def regime_map(args: argparse.Namespace) -> int:
    from . import sweeps as sw

    root = Path(args.dir)
    skipped: list[str] = []
    rows = sw.load_rows(root, skipped)
    if skipped:
        print(f"regime-map: skipped {len(skipped)} unreadable or malformed result file(s): "
              f"{', '.join(skipped[:3])}{' ...' if len(skipped) > 3 else ''}", file=sys.stderr)
    if not rows:
        raise ConfigError(f"dir: no finished cases under {root / 'cases'}")
    return _finish_sweep(root, rows)


def _drive(job, out: Path, args: argparse.Namespace, resume: bool) -> int:
    """Run ``job`` writing ``out``; signals leave a checkpoint and a resume hint."""
    from .driver import RunOutput

    files = RunOutput(out, job, resume=resume)
    for note in files.writer.recovered:
        print(f"taichi-drops: resume: dropped {note}", file=sys.stderr)
    try:
        return _drive_files(job, out, args, files)
    finally:
        files.release()


def _drive_files(job, out: Path, args: argparse.Namespace, files) -> int:
    from .collision import Interrupted
    from .driver import SIGNAL_STATUS, stop_on_signals

    status = 0
    t_start = time.perf_counter()
    with stop_on_signals(folder=out) as check:
        try:
            _run_with_progress(job, getattr(args, "max_steps", None), args.quiet, check,
                               files.callback)
        except Interrupted as e:
            job.stop_reason = f"interrupted ({e})"
            files.checkpoint()
            status = SIGNAL_STATUS[check.got[0]]
            print(f"taichi-drops: interrupted by {e} at t = {job.sim.t:.4g} D/U; checkpoint "
                  f"written; continue with: taichi-drops resume {out}", file=sys.stderr)
    summary = job.summary()
    if job.error:  # keep the last good checkpoint: nothing is written over it
        summary["checkpoint"] = str(out / "checkpoint.h5")
    elif status == 0:
        files.checkpoint()
    files.finish(summary)
    t_pictures = time.perf_counter()
    if not status and (getattr(args, "video", None) or args.picture):
        from . import io
        from .render import render_run

        run = io.open_run(out)
        if args.picture and len(run) >= 2:  # the first look at a run: six snapshots of |u|,
            # two rows of three at 360 px each (about 2200 x 720 px)
            path = render_run(run, ["velocity"], out / "strip.png", strip=min(6, len(run)),
                              size=(960, 360))
            print(f"picture: {path}")
        if getattr(args, "video", None):
            fields = [f.strip() for f in args.video.split(",") if f.strip()]
            path = render_run(run, fields, out / "video.mp4")
            print(f"video: {path}")
    if status:
        return status
    sat = f", {summary['n_satellites']} satellite(s)" if summary["n_satellites"] else ""
    print(f"{job.name}: {summary['outcome']}{sat} at t = {job.sim.t:.3f} D/U "
          f"({summary['stop_reason']}); {summary['wall_s']:.0f} s, "
          f"{summary['particle_steps_per_s']:.3g} particle-steps/s; results in {out}/")
    if not args.quiet:
        print(time_line(summary["timings"], t_pictures - t_start,
                        time.perf_counter() - t_pictures))
    if job.error:
        print(f"taichi-drops: {job.error}; the last good checkpoint is kept", file=sys.stderr)
        return 1
    return 0


def time_line(t: dict, loop_s: float, pictures_s: float) -> str:
    """Where a run's time went, from summary.json's ``timings`` and the two host phases."""
    cb = t["callbacks_s"]
    named = ", ".join(f"{k} {v:.1f}" for k, v in sorted(cb.items(), key=lambda kv: -kv[1])
                      if v >= 0.05)
    first = t["first_step_s"] or 0.0
    return (f"time [s]: setup {t['setup_s']:.1f}; outer steps {t['steps_s']:.1f} (the first "
            f"{first:.1f}, with the kernels' compile); callbacks: {named}; this process's run "
            f"loop and files {loop_s:.1f}; pictures {pictures_s:.1f}")


def _run_with_progress(job, max_steps: int | None, quiet: bool, check, files) -> None:
    from .schedule import Callback

    signals = Callback(check, name="signals")
    if quiet:
        job.run([signals], [files], max_steps=max_steps)
        return
    from .progress import bar

    sim, t_end = job.sim, job.cfg.t_end
    t0, s0 = time.perf_counter(), sim.particle_steps
    with bar("t {task.completed:.3f}/{task.total:.2f} D/U") as prog:
        task = prog.add_task("run", total=t_end, info="")

        def progress(s) -> None:
            if not s.last:
                return
            out = job.outcome.outcome if job.outcome else ""
            rate = (s.particle_steps - s0) / max(time.perf_counter() - t0, 1e-9)
            info = (f"dt {s.last['dt']:.2e} ({s.last['binding_acoustic']}) | N {s.n} | "
                    f"{rate:.3g} p-steps/s | {out}")
            prog.update(task, completed=s.t, info=info)

        job.run([signals, Callback(progress, every_steps=5)], [files], max_steps=max_steps)
        prog.update(task, completed=t_end if job.stop_reason.startswith("settled") else sim.t)


def _write_json(path: Path, data) -> None:  # validation and bench results
    from .io import atomic_write_text

    atomic_write_text(path, json.dumps(data, indent=2, default=float))


# ---------------------------------------------------------------------------------------------
def validate(args: argparse.Namespace) -> int:
    from .validation import CASES, save_json

    # "collision" reports the conservation rows of its own run, so "all" skips "conservation"
    cases = [c for c in CASES if c != "conservation"] if args.case == "all" else [args.case]
    for c in cases:
        if c not in CASES:
            raise ConfigError(f"case: unknown validation case {c!r}; choose one of "
                              f"{', '.join(CASES)} or all")
    over = _overrides(args)
    if over:
        config_mod.make(**over)  # validate the keys before any run
    for k in ("sigma", "resolution", "t_end", "across"):
        v = getattr(args, k)
        if v is not None and not (0 < v < math.inf):
            raise ConfigError(f"{k.replace('_', '-')}: must be a finite number > 0, got {v}")
    path = Path(args.json or Path("validation-results") / f"{args.case}.json")
    writable(path, "json")
    _init(args)
    results = []
    for c in cases:
        case = CASES[c]
        kw = {k: getattr(args, k) for k in case.options if getattr(args, k) is not None}
        results += case.load()(**kw, **over)
    _print_table(results)
    save_json(results, path)
    print(f"results written to {path}")
    return 0 if all(r.passed for r in results) else 1


def compare(args: argparse.Namespace) -> int:
    from . import compare as cmp
    from .validation import save_json

    folder = Path(args.run)
    folder = folder.parent if folder.suffix == ".h5" else folder
    if not (folder / "run.h5").exists():
        raise ConfigError(f"run: no run.h5 in {folder}")
    for opt, default in (("json", "compare.json"), ("figure", "compare.png")):
        writable(Path(getattr(args, opt) or folder / default), opt)
    try:
        res = cmp.compare(folder, args.reference)
    except KeyError as e:
        raise ConfigError(str(e.args[0])) from None
    print(f"{folder} against {', '.join(res['references'])} (finest first); time shift "
          f"{res['time_shift']:+g} D/U; run to t = {res['t_end_run']:g}, reference to "
          f"t = {res['t_end_reference']:g}")
    _print_table(res["rows"])
    path = Path(args.json or folder / "compare.json")
    save_json(res["rows"], path)
    fig = cmp.figure(res, args.figure or folder / "compare.png")
    print(f"rows written to {path}, overlay to {fig}")
    return 0 if all(r.passed for r in res["rows"]) else 1


def _print_table(results) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title="taichi-drops validation")
    for col in ("case", "quantity", "measured", "expected", "rel. error", "tolerance", "passed"):
        t.add_column(col)
    for r in results:
        fmt = lambda v: "" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4g}"  # noqa: E731
        t.add_row(r.case, r.quantity, fmt(r.measured), fmt(r.expected), fmt(r.rel_error),
                  fmt(r.tolerance), "yes" if r.passed else "NO")
    Console(width=max(Console().width, 150)).print(t)


# ---------------------------------------------------------------------------------------------
def bench(args: argparse.Namespace) -> int:
    if args.json:
        writable(Path(args.json), "json")
    if args.case == "asr":
        return _bench_asr(args)
    from .bench import square_droplet

    args.steps = 200 if args.steps is None else args.steps
    try:
        sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    except ValueError:
        raise ConfigError(f"sizes: expected comma-separated integers, got {args.sizes!r}") from None
    if not sizes or min(sizes) < 1000:
        raise ConfigError(f"sizes: each size must be >= 1000 particles, got {args.sizes!r}")
    if args.steps < 10:
        raise ConfigError(f"steps: must be >= 10, got {args.steps}")
    if args.reference and not Path(args.reference).is_file():
        raise ConfigError(f"reference: no such file {args.reference!r}")
    if args.pysph and not Path(args.pysph).is_file():
        raise ConfigError(f"pysph: no such interpreter {args.pysph!r}")
    over = _overrides(args)
    rt = _init(args)
    ref = None
    if args.reference:  # first: a script that fails says so before the long part
        cmd = [sys.executable, args.reference, "--n", str(max(sizes) // 2), "--steps", "200",
               "--threads", str(rt.threads), "--fp", str(rt.fp), "--arch", rt.arch]
        done = subprocess.run(cmd, capture_output=True, text=True)
        try:
            ref = json.loads((done.stdout.strip().splitlines() or [""])[-1])
            float(ref["particle_steps_per_s"])
        except (ValueError, KeyError, TypeError):
            tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise ConfigError(f"reference: {args.reference} did not print the probe's JSON line "
                              f"(exit {done.returncode}: {config_mod.short(tail, 80)})") from None
    rows = [square_droplet(n, args.steps, **over) for n in sizes]
    peer = [_pysph(args.pysph, n, rt.threads) for n in sizes] if args.pysph else None
    print(f"{'particles':>10} {'acoustic steps':>15} {'wall s':>8} {'particle-steps/s':>17}"
          + ("  ratio to probe" if ref else "") + ("  PySPH p-steps/s (N)  ratio" if peer else ""))
    for k, row in enumerate(rows):
        line = (f"{row['n']:>10} {row['steps']:>15} {row['wall_s']:>8.2f} "
                f"{row['particle_steps_per_s']:>17.4g}")
        if ref:
            row["ratio_to_probe"] = row["particle_steps_per_s"] / ref["particle_steps_per_s"]
            line += f"  {row['ratio_to_probe']:15.3f}"
        if peer:
            row["pysph"] = peer[k]
            row["ratio_to_pysph"] = row["particle_steps_per_s"] / peer[k]["particle_steps_per_s"]
            line += (f"  {peer[k]['particle_steps_per_s']:.4g} ({peer[k]['n']})"
                     f"  {row['ratio_to_pysph']:.2f}")
        print(line)
    if ref:
        print(f"probe ({ref['N']} particles): {ref['particle_steps_per_s']:.4g} particle-steps/s")
    res = dict(arch=rt.arch, fp=rt.fp, threads=rt.threads, rows=rows, probe=ref)
    if args.json:
        _write_json(Path(args.json), res)
    return 0


def _bench_asr(args: argparse.Namespace) -> int:
    """ASR on over a real collision (to --sim-time, impact included) against uniform timed over
    --steps outer steps and scaled per unit simulated time (its cost per unit time is the same
    before and across the impact), or with --uniform-to-end over the same simulated time; with
    --sim-time alone also the wall per outer step and the step sizes of both over the same
    first steps."""
    from .bench import two_drop_box

    steps = 20 if args.steps is None else args.steps
    if steps < 2:
        raise ConfigError(f"steps: must be >= 2 for --case asr, got {steps}")
    if args.sim_time is not None and not 0.0 < args.sim_time <= 20.0:
        raise ConfigError(f"sim-time: must be in (0, 20] D/U, got {args.sim_time:g}")
    to_end = args.uniform_to_end
    if to_end and args.sim_time is None:
        raise ConfigError("uniform-to-end: needs --sim-time (the simulated time of both runs)")
    over = _overrides(args)
    over.pop("asr", None)
    if over:
        config_mod.make(**over)
    rt = _init(args)
    on = two_drop_box(True, None if args.sim_time else steps, sim_time=args.sim_time, **over)
    off = two_drop_box(False, None if to_end else steps, sim_time=args.sim_time if to_end else None,
                       **over)
    print(f"{'ASR':>4} {'particles':>16} {'outer steps':>12} {'sim. time':>10} {'wall s':>8} "
          f"{'wall s per D/U':>15} {'ASR share':>10} {'particle-steps/s':>17}")
    for row in (on, off):
        count = f"{row['n_start']}->{row['n']}" if row["asr"] else str(row["n"])
        print(f"{'on' if row['asr'] else 'off':>4} {count:>16} {row['outer_steps']:>12} "
              f"{row['simulated_time']:>10.4g} {row['wall_s']:>8.2f} "
              f"{row['wall_per_unit_time']:>15.4g} {row['asr_share']:>10.2%} "
              f"{row['particle_steps_per_s']:>17.4g}")
    ev = on["asr_events"]
    print(f"ASR events in the timed part: {ev['split']} splits, {ev['merge']} merges in "
          f"{ev['calls']} calls; t = {on['t_end']:.3g} D/U at the end")
    speedup = off["wall_per_unit_time"] / on["wall_per_unit_time"]
    print(f"speed-up (wall time per unit simulated time, off / on): {speedup:.1f}x; "
          f"particles {off['n']} / {on['n']} = {off['n'] / on['n']:.1f}x")
    extra = {}
    if to_end:
        # both over the same simulated time: the speed-up above is like for like; the two
        # runs' step counts say how alike their steps were
        ratio = off["outer_steps"] / on["outer_steps"]
        print(f"both to t = {args.sim_time:g}: outer steps on {on['outer_steps']}, off "
              f"{off['outer_steps']} (ratio {ratio:.3f})")
        extra = dict(uniform_to_end=True, steps_ratio=ratio)
    elif args.sim_time:
        # the uniform run is timed before the impact, where its steps are longer than over a
        # window with the impact in it; both runs take their steps from the same limits (the
        # finest h, the largest speed and force), so over the same first steps their step
        # sizes must agree. The ratio per outer step is not a speed-up: an outer step before
        # the impact holds about twice the acoustic steps of one across it (measured with
        # --uniform-to-end: the uniform wall per D/U is the same over both windows)
        window = two_drop_box(True, steps, **over)
        per_step = (off["wall_s"] / off["outer_steps"]) / (on["wall_s"] / on["outer_steps"])
        dt_ratio = window["simulated_time"] / off["simulated_time"]
        print(f"the first {steps} outer steps: ASR on {window['simulated_time']:.4g} D/U, off "
              f"{off['simulated_time']:.4g} D/U (ratio {dt_ratio:.3f}); wall per outer step, "
              f"off / on: {per_step:.1f} (not a speed-up: outer steps across the impact hold "
              f"about half the acoustic steps of those before it; use --uniform-to-end)")
        extra = dict(window=window, dt_ratio_window=dt_ratio, wall_per_outer_step_ratio=per_step)
    if args.json:
        _write_json(Path(args.json), dict(arch=rt.arch, fp=rt.fp, threads=rt.threads, on=on,
                                          off=off, speedup=speedup, **extra))
    return 0


def _pysph(python: str, n: int, threads: int) -> dict:
    """PySPH's square droplet at about n particles, OpenMP on ``threads`` threads."""
    import os
    import tempfile

    script = Path(__file__).with_name("bench_pysph.py")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    done = subprocess.run([python, str(script), "--n", str(n), "--steps", "100", "--openmp"],
                          capture_output=True, text=True, env=env, cwd=tempfile.gettempdir())
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise ConfigError(f"pysph: the PySPH run failed ({tail})")
    return json.loads(done.stdout.strip().splitlines()[-1])

"""The files of a collision run and their schedule: snapshots, checkpoints, signals.

Output folder:
  config.json       the validated config (written first; identifies the run)
  run.h5 / run.xmf  index of the snapshots, diagnostics, outcome (io.py)
  snapshots/        one file per snapshot, every output_interval
  .lock             held (flock) by the process writing the folder
  checkpoint.h5     every checkpoint_interval and on SIGINT/SIGTERM/SIGHUP (atomic)
  diagnostics.json  the diagnostics time series
  summary.json      inputs, outcome, fragments, errors, timings (written last)
"""

from __future__ import annotations

import json
import math
import os
import signal
from contextlib import contextmanager
from pathlib import Path

from . import config as config_mod
from . import memory
from .collision import CollisionRun, Interrupted
from .config import ConfigError
from .io import (
    SNAPSHOTS,
    FolderLock,
    RunWriter,
    atomic_write_text,
    peek_checkpoint,
    read_checkpoint,
    write_checkpoint,
)
from .schedule import Callback
from .simulation import CLOCK
from .state import particle_type

SIGNAL_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


class RunOutput:
    """The files of a run. :attr:`callback` runs at each analysis instant (after the analysis):
    a snapshot at the first one at or after each multiple of output_interval, a checkpoint at
    the first one at or after each multiple of checkpoint_interval."""

    name = "files"

    def __init__(self, out: Path, job: CollisionRun, resume: bool = False):
        self.out, self.job = out, job
        cfg = job.cfg
        out.mkdir(parents=True, exist_ok=True)
        self.lock = FolderLock(out)  # before anything in the folder is touched
        try:
            self._prepare(resume)
        except BaseException:
            self.lock.release()
            raise
        self.last_out, self.last_ckpt = -1, 0  # no checkpoint at t = 0
        self.callback = Callback(self, every=cfg.analysis_interval, at_end=True)
        job.sim.adopt([self.callback])

    def state_dict(self) -> dict:
        return dict(last_out=self.last_out, last_ckpt=self.last_ckpt)

    def load_state_dict(self, d: dict) -> None:
        self.last_out, self.last_ckpt = int(d["last_out"]), int(d["last_ckpt"])

    def _prepare(self, resume: bool) -> None:
        out = self.out
        self.cfg_dict = config_mod.to_dict(self.job.cfg)
        if not resume:
            for stale in ("checkpoint.h5", "summary.json", "diagnostics.json"):
                (out / stale).unlink(missing_ok=True)
            atomic_write_text(out / "config.json", json.dumps(self.cfg_dict, indent=2))
        self.writer = RunWriter(out / "run.h5", self.cfg_dict, resume=resume)
        if resume:
            self.writer.drop_after(self.job.sim.t)

    def release(self) -> None:
        self.lock.release()

    def __call__(self, sim) -> None:
        t, cfg = sim.t, self.job.cfg
        k = math.floor(t / cfg.output_interval + 1e-9)
        if k > self.last_out:
            self.last_out = k
            self.snapshot()
        k = math.floor(t / cfg.checkpoint_interval + 1e-9)
        if k > self.last_ckpt:
            self.last_ckpt = k
            self.checkpoint()

    def snapshot(self) -> None:
        s = self.job.sim.snapshot()
        self.writer.snapshot(self.job.sim.t, self.job.sim.step, s)

    def checkpoint(self) -> None:
        pool, meta = self.job.sim.checkpoint(self.job.callbacks(after=[self.callback]))
        meta["name"] = self.job.name
        meta["config"] = self.cfg_dict
        write_checkpoint(self.out / "checkpoint.h5", pool, meta)
        self.writer.diagnostics(self.job.rows)

    def finish(self, summary: dict) -> None:
        if self.job.sim.t > self.writer.last_t + 1e-12:
            self.snapshot()  # the final state
        self.writer.diagnostics(self.job.rows)
        self.writer.finish(summary)
        atomic_write_text(self.out / "diagnostics.json", _dumps(self.job.rows))
        atomic_write_text(self.out / "summary.json", _dumps(summary))
        self.release()


def _dumps(obj) -> str:
    return json.dumps(obj, indent=2, default=float)


META_KEYS = ("clock", "asr_totals", "last", "capacity", "next_pid", "callbacks", "name",
             "config")
CLOCK_KEYS = (*CLOCK, "last_asr_step")
RESUME_MAY_CHANGE = ("t_end",)


def upgrade_meta(meta: dict) -> dict:
    """A checkpoint written before the run loop took callbacks (to 2026-12-16, keys t, step,
    ..., collision) in today's layout; any other is returned as it is."""
    if "clock" in meta or "collision" not in meta or "config" not in meta:
        return meta
    try:
        cfg = config_mod.saved(meta["config"])
        c, tr = meta["collision"], dict(meta["collision"]["tracker"])
        rows = c["rows"]
        t = float(meta["t"])
        tracker = dict(m_small=math.pi * cfg.delta**2 / 4.0, sigma=cfg.sigma,
                       settle_time=cfg.settle_time, relax=cfg.settle_relax,
                       t_breakup=tr.get("t_breakup"), last=c["outcome"], t_last=tr["_t"],
                       **{k: tr[k] for k in ("touched", "topology", "since", "e_avail",
                                             "l_circle", "deformation", "box")})
        last = dict(last_t=rows[-1]["t"], last_step=rows[-1]["step"]) if rows else \
            dict(last_t=-math.inf, last_step=-1)
        files = dict(last_out=math.floor(t / cfg.output_interval + 1e-9),
                     last_ckpt=math.floor(t / cfg.checkpoint_interval + 1e-9))
        return dict(
            clock=dict(t=t, step=meta["step"], acoustic_steps=meta["acoustic_steps"],
                       particle_steps=meta["particle_steps"], wall=c["wall"],
                       wall_steps=meta["wall"], last_asr_step=-1),
            asr_totals=meta["asr_totals"], last=meta["last"], capacity=meta["capacity"],
            next_pid=meta["next_pid"], name=c["name"], config=meta["config"],
            callbacks=dict(outcome=dict(last, func=dict(rows=rows, t0=c["t0"],
                                                        tracker=tracker if rows else None)),
                           files=dict(last, func=files)))
    except (KeyError, TypeError, ValueError, IndexError):
        return meta  # load_checkpoint names what is missing


def load_checkpoint(out: Path, max_memory_gib: float | None = None, fp: int = 64,
                    **overrides) -> CollisionRun:
    """The run in ``out`` restored from its checkpoint (config keys in ``overrides`` change,
    e.g. t_end). Nothing read is trusted: the checkpoint must hold every record field with
    consistent shapes and the clocks, its config must be the folder's ``config.json`` (but for
    :data:`RESUME_MAY_CHANGE`), and its pool must fit in memory; otherwise ConfigError."""
    if not out.is_dir():
        raise ConfigError(f"resume: no run folder {out}")
    path = out / "checkpoint.h5"
    try:
        n, meta = peek_checkpoint(path)
    except OSError as e:
        raise ConfigError(str(e)) from None
    meta = upgrade_meta(meta)
    missing = [k for k in META_KEYS if k not in meta] or [
        f"clock.{k}" for k in CLOCK_KEYS if k not in meta.get("clock", {})]
    if missing or not isinstance(meta.get("capacity"), int):
        raise ConfigError(f"checkpoint: {path} is not a taichi-drops checkpoint (no "
                          f"{(missing or ['capacity'])[0]!r})")
    memory.check(max(n, meta["capacity"]), fp, max_memory_gib, "checkpoint", 1.0)
    try:
        pool, meta = read_checkpoint(path)
        meta = upgrade_meta(meta)
    except OSError as e:
        raise ConfigError(str(e)) from None
    members = particle_type().members
    if set(pool) != set(members):
        odd = sorted(set(members).symmetric_difference(pool))[0]
        raise ConfigError(f"checkpoint: {path} has the wrong particle fields ({odd!r})")
    shape = {k: (n, t.n) if hasattr(t, "n") else (n,) for k, t in members.items()}
    bad = [k for k, v in pool.items() if v.shape != shape[k]]
    if bad:
        raise ConfigError(f"checkpoint: {path}: field {bad[0]!r} has shape "
                          f"{pool[bad[0]].shape}, expected {shape[bad[0]]}")
    try:
        cfg = config_mod.saved(meta["config"], **overrides)
        ckpt = config_mod.to_dict(config_mod.saved(meta["config"]))
        folder = config_mod.to_dict(config_mod.saved(
            json.loads((out / "config.json").read_text())))
    except OSError as e:
        raise ConfigError(f"resume: cannot read {out / 'config.json'} ({e.strerror})") from None
    except (ValueError, TypeError) as e:  # ConfigError is a ValueError
        raise ConfigError(f"checkpoint: its config is not valid ({e})") from None
    diff = [k for k in ckpt if k not in RESUME_MAY_CHANGE and ckpt[k] != folder.get(k)]
    if diff:
        k = diff[0]
        raise ConfigError(f"resume: the checkpoint's config differs from {out / 'config.json'} "
                          f"in {k!r} ({ckpt[k]!r} against {folder.get(k)!r}); it belongs to "
                          "another run")
    return CollisionRun(cfg, meta["name"], restore=(pool, meta))


@contextmanager
def stop_on_signals(grace: float = 2.0, folder: Path | None = None):
    """SIGINT, SIGTERM and SIGHUP set a flag; ``check`` (a step callback) then raises
    Interrupted at the next step boundary, where a checkpoint can be written. A step that has
    not ended ``grace`` seconds after the signal (the first steps compile kernels for many
    seconds; a large pool's step takes long) is abandoned: the process exits at once with the
    signal's status, writing nothing (the state in memory is between two consistent ones; every
    file in ``folder`` is whole by construction, the last checkpoint stands), so a signal is
    honoured within about ``grace`` seconds however long the step."""
    got: list[int] = []

    def handler(signum, frame):
        got.append(signum)
        if len(got) == 1:
            signal.setitimer(signal.ITIMER_REAL, grace)

    def expired(signum, frame):
        kept = "no checkpoint had been written yet"
        if folder is not None:
            for tmp in [*folder.glob("*.tmp"), *(folder / SNAPSHOTS).glob("*.tmp")]:
                tmp.unlink(missing_ok=True)  # a write this process had begun
            if (folder / "checkpoint.h5").exists():
                kept = f"the last checkpoint is kept; continue with: taichi-drops resume {folder}"
        os.write(2, f"taichi-drops: interrupted by {signal.Signals(got[0]).name} inside a step: "
                    f"nothing written; {kept}\n".encode())
        os._exit(SIGNAL_STATUS[got[0]])

    old = {s: signal.signal(s, handler) for s in SIGNAL_STATUS}
    old[signal.SIGALRM] = signal.signal(signal.SIGALRM, expired)

    def check(_sim=None) -> None:
        if got:
            signal.setitimer(signal.ITIMER_REAL, 0)  # at a boundary: a checkpoint may follow
            raise Interrupted(signal.Signals(got[0]).name)

    check.got = got
    try:
        yield check
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        for s, h in old.items():
            signal.signal(s, h)

"""The Python API: what the command line does, as functions.

    import taichi_drops as td
    run = td.run("stretching", out="runs/s", resolution=10, t_end=2.0)
    print(run.summary["outcome"], len(run))
    run.render("s.mp4", fields=("velocity", "pressure"))
    td.open_run("runs/s").snapshot(-1)["x"]

:func:`run` and :func:`sweep` fill in the same options the command line parses and call the
same command functions, so a script and ``taichi-drops`` behave alike: bad input raises
:class:`~taichi_drops.config.ConfigError` with the same one-line message.
"""

from __future__ import annotations

import argparse
import contextlib
import io as _io
from pathlib import Path
from typing import Any

from .config import ConfigError
from .io import Run, open_run

__all__ = ["ConfigError", "Run", "open_run", "run", "sweep"]

RUN_OPTIONS = dict(threads=None, arch="cpu", fp=64, max_memory=None, quiet=True, max_steps=None,
                   picture=True, video=None, overwrite=False, gui=False)


def run(preset: str | None = None, out: str | Path | None = None, *, verbose: bool = False,
        **settings: Any) -> Run:
    """Run a collision and return it opened for reading (``.summary``, snapshots, ``.render``).

    ``preset``: a preset name or TOML file (None: the stretching preset, labelled custom where
    ``we``, ``x`` or ``delta`` are given); ``out``: the run folder (default runs/NAME). Keyword
    settings are config keys (``taichi-drops presets --keys``: ``we=30, resolution=10,
    box=(10, 8)``) or run options: ``threads``, ``arch``, ``fp``, ``max_memory``,
    ``max_steps``, ``picture``, ``video``, ``overwrite`` (as on the command line). ``verbose``
    shows the progress bar and the command's messages."""
    from . import commands

    opts = {k: settings.pop(k, v) for k, v in RUN_OPTIONS.items()}
    opts["quiet"] = not verbose
    cli_keys = commands.RUN_KEYS
    ns = argparse.Namespace(preset=preset, out=None if out is None else str(out), set=[],
                            asr=None, settings={k: v for k, v in settings.items()
                                                if k not in cli_keys},
                            **{k: settings.get(k) for k in cli_keys}, **opts)
    with _quiet(not verbose):
        commands.run(ns)
    return open_run(ns.run_dir)


def sweep(out: str | Path, we, x, delta=(1.0,), *, preset: str = "stretching",
          quality: str = "draft", t_end: float | None = None, workers: int | None = None,
          threads_per_case: int = 1, scheduler: str | None = None, verbose: bool = False,
          **settings: Any) -> dict:
    """A resumable sweep over the products of ``we``, ``x`` and ``delta`` (sequences) into
    ``out``; returns the regime-map summary (``out/regime-map.json``: outcome counts and the
    agreement with Ashgriz-Poo and with the 2D VOF reference)."""
    import json

    from . import commands

    fmt = lambda v: ",".join(f"{float(a):g}" for a in v)  # noqa: E731
    ns = argparse.Namespace(we=fmt(we), x=fmt(x), delta=fmt(delta), quality=quality,
                            preset=preset, t_end=t_end, out=str(out), scheduler=scheduler,
                            workers=workers, threads_per_case=threads_per_case, arch="cpu",
                            quiet=not verbose,
                            set=[f"{k}={_text(v)}" for k, v in settings.items()])
    with _quiet(not verbose):
        commands.sweep(ns)
    return json.loads((Path(out) / "regime-map.json").read_text())


def _text(v: Any) -> str:
    return ",".join(f"{a:g}" for a in v) if isinstance(v, (tuple, list)) else str(v)


@contextlib.contextmanager
def _quiet(on: bool):
    if not on:
        yield
        return
    with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
        yield

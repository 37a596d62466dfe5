"""Run files: one HDF5 file per run with an XDMF sidecar for ParaView, and checkpoints.

``run.h5``
  attrs: ``config`` (JSON of the validated config), ``code_version``, ``created``, and at the
  end ``outcome`` (JSON of summary.json);
  ``snapshots/NNNNNN`` groups (attrs t, step, n) holding one dataset per particle field:
  x (n x 2), u (n x 2), p, rho, m, h, phase, tag, fragment (liquid fragment label, -1 in the
  gas), pid; particle counts differ between snapshots (adaptive resolution splits and merges);
  ``diagnostics`` group: one dataset per column of the diagnostics time series.
Every snapshot is flushed when written, so after a kill the file holds every snapshot written
before it. ``run.xmf`` (XDMF 3, a temporal collection of polyvertex grids) is rewritten
atomically after each snapshot.

``checkpoint.h5``: everything needed to continue (the whole particle pool, the clocks, the
diagnostics and the outcome tracker), written to a temporary file and renamed over the old
one, so the previous checkpoint survives any failure while writing.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from . import __version__
from .config import ConfigError

FIELDS = ("x", "u", "p", "rho", "m", "h", "phase", "tag", "label", "pid")
NAMES = {"label": "fragment"}  # record field -> name in the file


class RunFileError(OSError):
    """A run or checkpoint file cannot be written or read (the message says which and why)."""


def _json(obj: Any) -> str:
    return json.dumps(obj, default=lambda v: v.tolist() if hasattr(v, "tolist") else float(v))


class RunWriter:
    """Appends snapshots and diagnostics to ``run.h5`` and keeps ``run.xmf`` current."""

    def __init__(self, path: str | Path, config: dict, resume: bool = False):
        self.path = Path(path)
        self.xmf = self.path.with_suffix(".xmf")
        try:
            if resume and self.path.exists():
                self.f = h5py.File(self.path, "a")
            else:
                self.f = h5py.File(self.path, "w")
                self.f.attrs["config"] = _json(config)
                self.f.attrs["code_version"] = __version__
                self.f.attrs["created"] = time.strftime("%Y-%m-%dT%H:%M:%S")
                self.f.create_group("snapshots")
                self.f.flush()
        except OSError as e:
            raise RunFileError(f"output: cannot write {self.path} ({e})") from None

    def snapshot(self, t: float, step: int, arrays: dict[str, np.ndarray]) -> None:
        g = self.f["snapshots"]
        name = f"{max((int(k) for k in g), default=-1) + 1:06d}"
        try:
            s = g.create_group(name)
            s.attrs.update(t=float(t), step=int(step), n=len(arrays["x"]))
            for k in FIELDS:
                s.create_dataset(NAMES.get(k, k), data=arrays[k])
            s.create_dataset("index", data=np.arange(len(arrays["x"]), dtype=np.int32))
            self.f.flush()
            self._write_xmf()
        except OSError as e:
            raise RunFileError(f"output: cannot write a snapshot to {self.path} ({e})") from None

    @property
    def last_t(self) -> float:
        g = self.f["snapshots"]
        return max((float(s.attrs["t"]) for s in g.values()), default=-math.inf)

    def drop_after(self, t: float) -> None:
        """Remove snapshots later than ``t`` (a resumed run writes them again)."""
        g = self.f["snapshots"]
        for name in [n for n, s in g.items() if float(s.attrs["t"]) > t + 1e-12]:
            del g[name]
        self.f.flush()
        self._write_xmf()

    def diagnostics(self, rows: list[dict]) -> None:
        if "diagnostics" in self.f:
            del self.f["diagnostics"]
        g = self.f.create_group("diagnostics")
        for k in rows[0] if rows else ():
            v = [r[k] for r in rows]
            g.create_dataset(k, data=np.array(v, dtype=h5py.string_dtype()) if isinstance(
                v[0], str) else np.asarray(v, dtype=float))
        self.f.flush()

    def finish(self, summary: dict) -> None:
        self.f.attrs["outcome"] = _json(summary)
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.close()

    def _write_xmf(self) -> None:
        h5 = self.path.name
        grids = []
        for name, s in self.f["snapshots"].items():
            n = int(s.attrs["n"])
            at = []
            for k in FIELDS:  # x again as an attribute: readers that take one geometry
                # for the whole series (meshio) still get every snapshot's positions
                key = NAMES.get(k, k)
                vec = s[key].ndim == 2
                typ = "NumberType=\"Int\" Precision=\"4\"" if s[key].dtype.kind == "i" else \
                    f"NumberType=\"Float\" Precision=\"{s[key].dtype.itemsize}\""
                dims = f"{n} 2" if vec else f"{n}"
                at.append(f'<Attribute Name="{key}" AttributeType='
                          f'"{"Vector" if vec else "Scalar"}" Center="Node"><DataItem '
                          f'Dimensions="{dims}" {typ} Format="HDF">{h5}:/snapshots/{name}/{key}'
                          f"</DataItem></Attribute>")
            xt = f'NumberType="Float" Precision="{s["x"].dtype.itemsize}"'
            grids.append(
                f'<Grid Name="t{name}" GridType="Uniform"><Time Value="{s.attrs["t"]:.9g}"/>'
                f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" '
                f'NodesPerElement="1"><DataItem Dimensions="{n}" NumberType="Int" Precision="4" '
                f'Format="HDF">{h5}:/snapshots/{name}/index</DataItem></Topology>'
                f'<Geometry GeometryType="XY"><DataItem Dimensions="{n} 2" {xt} Format="HDF">'
                f"{h5}:/snapshots/{name}/x</DataItem></Geometry>{''.join(at)}</Grid>")
        text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0"><Domain><Grid Name="particles" '
                'GridType="Collection" CollectionType="Temporal">\n' + "\n".join(grids) +
                "\n</Grid></Domain></Xdmf>\n")
        atomic_write_text(self.xmf, text)


def holds_run(out: Path, cfg_dict: dict) -> bool:
    """``out/config.json`` is this config. The stored one is read through ``config.make``,
    so keys added since it was written take their defaults."""
    from . import config

    try:
        old = config.to_dict(config.make(**json.loads((out / "config.json").read_text())))
    except (OSError, ValueError):  # ConfigError is a ValueError
        return False
    return json.loads(json.dumps(old)) == json.loads(json.dumps(cfg_dict))


def check_out_dir(out: Path, cfg_dict: dict, overwrite: bool) -> None:
    """Refuse a folder that holds a different run (unless ``overwrite``) or is not a folder."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out: {out} exists and is not a folder")
    if (out / "config.json").is_file() and not overwrite:
        if not holds_run(out, cfg_dict):
            raise ConfigError(f"out: {out} already holds a different run; choose another "
                              "--out, pass --overwrite, or continue it with 'taichi-drops "
                              "resume'")


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise RunFileError(f"output: cannot write {path} ({e.strerror or e})") from None


# ---------------------------------------------------------------------------------------------
@dataclass
class Run:
    """A run file opened for reading: config, snapshots (numpy arrays), diagnostics, outcome."""

    path: Path
    config: dict
    code_version: str
    times: np.ndarray
    diagnostics: dict[str, np.ndarray]
    outcome: dict | None

    def __len__(self) -> int:
        return len(self.times)

    def snapshot(self, k: int) -> dict[str, np.ndarray]:
        with h5py.File(self.path, "r") as f:
            g = f["snapshots"][sorted(f["snapshots"])[k]]
            out = {key: g[key][()] for key in g}
            out["t"] = float(g.attrs["t"])
            return out

    def __iter__(self):
        for k in range(len(self)):
            yield self.snapshot(k)


def open_run(path: str | Path) -> Run:
    """Open ``run.h5`` (or the folder holding it) for reading."""
    p = Path(path)
    if p.is_dir():
        p = p / "run.h5"
    try:
        with h5py.File(p, "r") as f:
            names = sorted(f["snapshots"])
            times = np.array([f["snapshots"][n].attrs["t"] for n in names])
            diag = {k: f["diagnostics"][k][()] for k in f["diagnostics"]} \
                if "diagnostics" in f else {}
            outcome = json.loads(f.attrs["outcome"]) if "outcome" in f.attrs else None
            return Run(p, json.loads(f.attrs["config"]), str(f.attrs["code_version"]), times,
                       diag, outcome)
    except (OSError, KeyError) as e:
        raise RunFileError(f"run: cannot read {p} ({e})") from None


# ---------------------------------------------------------------------------------------------
def write_checkpoint(path: str | Path, pool: dict[str, np.ndarray], meta: dict) -> None:
    """Write the whole pool and ``meta`` (JSON-able) to ``path`` atomically."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["meta"] = _json(meta)
            f.attrs["code_version"] = __version__
            g = f.create_group("pool")
            for k, v in pool.items():
                g.create_dataset(k, data=v)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise RunFileError(f"checkpoint: cannot write {path} ({e}); the previous checkpoint "
                           "is kept") from None


def read_checkpoint(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"checkpoint: no checkpoint at {path}")
    try:
        with h5py.File(path, "r") as f:
            meta = json.loads(f.attrs["meta"])
            pool = {k: f["pool"][k][()] for k in f["pool"]}
    except (OSError, KeyError, ValueError) as e:
        raise RunFileError(f"checkpoint: {path} is corrupt or unreadable ({e})") from None
    return pool, meta

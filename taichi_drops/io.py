"""Run files: a run index with one file per snapshot, an XDMF sidecar for ParaView, and
checkpoints. Every file is written under a temporary name and renamed into place, so a kill at
any moment (or a full disk) leaves each file either as it was or complete.

``snapshots/NNNNNN.h5``
  one snapshot (attrs t, step, n): one dataset per particle field, x (n x 2), u (n x 2), p,
  rho, m, h, phase, tag, fragment (liquid fragment label, -1 in the gas), pid, index; particle
  counts differ between snapshots (adaptive resolution splits and merges).
``run.h5``
  the index, rewritten whole after each snapshot: attrs ``config`` (JSON of the validated
  config), ``code_version``, ``created``, and at the end ``outcome`` (JSON of summary.json);
  ``snapshots/NNNNNN`` external links to the snapshot files (h5py and ParaView follow them:
  ``f["snapshots"]["000003"]["x"]`` reads as before); ``diagnostics`` group: one dataset per
  column of the diagnostics time series.
``run.xmf`` (XDMF 3, a temporal collection of polyvertex grids) points at the snapshot files.
A snapshot file that is missing or damaged is skipped by the reader, which says so.

``checkpoint.h5``: everything needed to continue (the whole particle pool, the clocks, the
diagnostics and the outcome tracker), written the same way, so the previous checkpoint
survives any failure while writing.

No file is opened through a symbolic link: temporary names are created afresh (O_EXCL,
O_NOFOLLOW) and renamed over the final name, which replaces a link, never its target.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import re
import time
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from . import __version__
from .config import ConfigError

FIELDS = ("x", "u", "p", "rho", "m", "h", "phase", "tag", "label", "pid")
NAMES = {"label": "fragment"}  # record field -> name in the file
SNAPSHOTS = "snapshots"  # folder of the snapshot files, beside run.h5
_SNAP = re.compile(r"^\d{6}\.h5$")


class RunFileError(OSError):
    """A run or checkpoint file cannot be written or read (the message says which and why)."""


def _json(obj: Any) -> str:
    return json.dumps(obj, default=lambda v: v.tolist() if hasattr(v, "tolist") else float(v))


def _what(e: BaseException) -> str:
    """The cause in a few words, on one line (HDF5's messages span lines and name the C
    call; the system's reason is inside them)."""
    if getattr(e, "strerror", None):
        return e.strerror
    msg = str(e)
    m = re.search(r"error message = '([^']+)'", msg)
    if m:
        return m.group(1)
    return msg.strip().splitlines()[0][:200] if msg.strip() else type(e).__name__


def write_bytes(path: Path, data: bytes, what: str) -> None:
    """Write ``data`` to a fresh temporary file, sync it and rename it over ``path``; on any
    failure the temporary file is removed and ``path`` is as it was."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        # whatever is at the temporary name (a stale file, a planted link) is removed, and
        # O_EXCL | O_NOFOLLOW refuse anything that appears in between
        if os.path.lexists(tmp):
            os.unlink(tmp)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException as e:  # a full disk, or a signal's grace time running out
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise RunFileError(f"{what}: cannot write {path} ({_what(e)})") from None
        raise


def write_h5(path: Path, fill, what: str) -> None:
    """Write an HDF5 file atomically: ``fill(f)`` builds it in memory (so HDF5 itself never
    meets a failing disk: a full one made h5py crash while closing), then
    :func:`write_bytes`."""
    buf = BytesIO()
    with h5py.File(buf, "w") as f:
        fill(f)
    write_bytes(path, buf.getvalue(), what)


@dataclass
class _Entry:
    name: str
    t: float
    n: int
    types: dict[str, tuple[str, int, int]]  # dataset -> (kind, itemsize, ndim)


class RunWriter:
    """Adds snapshots and diagnostics to a run folder and keeps ``run.h5`` and ``run.xmf``
    current (module docstring)."""

    def __init__(self, path: str | Path, config: dict, resume: bool = False):
        self.path = Path(path)
        self.dir = self.path.parent / SNAPSHOTS
        self.xmf = self.path.with_suffix(".xmf")
        self.attrs = dict(config=_json(config), code_version=__version__,
                          created=time.strftime("%Y-%m-%dT%H:%M:%S"))
        self.entries: list[_Entry] = []
        self.rows: list[dict] = []
        self.outcome: str | None = None
        self.recovered: list[str] = []  # what resume found damaged and dropped
        if self.dir.is_symlink() or (self.dir.exists() and not self.dir.is_dir()):
            raise RunFileError(f"output: {self.dir} is not a plain folder; refusing to write "
                               "through it")
        try:
            self.dir.mkdir(exist_ok=True)
            if resume:
                self._recover()
            else:
                for p in self.dir.iterdir():  # a previous run's snapshots (--overwrite)
                    if _SNAP.match(p.name) or p.name.endswith(".h5.tmp"):
                        p.unlink()
        except OSError as e:
            raise RunFileError(f"output: cannot prepare {self.dir} ({_what(e)})") from None
        self._commit()

    # ---- writing ------------------------------------------------------------------------
    def snapshot(self, t: float, step: int, arrays: dict[str, np.ndarray]) -> None:
        name = f"{max((int(e.name) for e in self.entries), default=-1) + 1:06d}"
        n = len(arrays["x"])
        data = {NAMES.get(k, k): np.asarray(arrays[k]) for k in FIELDS}
        data["index"] = np.arange(n, dtype=np.int32)

        def fill(f):
            f.attrs.update(t=float(t), step=int(step), n=n)
            for k, v in data.items():
                f.create_dataset(k, data=v)

        write_h5(self.dir / f"{name}.h5", fill, "output")
        self.entries.append(_Entry(name, float(t), n, {k: (v.dtype.kind, v.dtype.itemsize,
                                                           v.ndim) for k, v in data.items()}))
        self._commit()

    @property
    def last_t(self) -> float:
        return max((e.t for e in self.entries), default=-math.inf)

    def drop_after(self, t: float) -> None:
        """Remove snapshots later than ``t`` (a resumed run writes them again)."""
        late = [e for e in self.entries if e.t > t + 1e-12]
        self.entries = [e for e in self.entries if e.t <= t + 1e-12]
        self._commit()
        for e in late:
            (self.dir / f"{e.name}.h5").unlink(missing_ok=True)

    def diagnostics(self, rows: list[dict]) -> None:
        self.rows = list(rows)
        self._commit()

    def finish(self, summary: dict) -> None:
        self.outcome = _json(summary)
        self._commit()

    def _commit(self) -> None:
        """Rewrite the index ``run.h5`` (then ``run.xmf``) from what this writer holds."""
        def fill(f):
            f.attrs.update(self.attrs)
            if self.outcome is not None:
                f.attrs["outcome"] = self.outcome
            g = f.create_group("snapshots")
            for e in self.entries:
                g[e.name] = h5py.ExternalLink(f"{SNAPSHOTS}/{e.name}.h5", "/")
            d = f.create_group("diagnostics")
            for k in self.rows[0] if self.rows else ():
                v = [r.get(k, math.nan) for r in self.rows]
                d.create_dataset(k, data=np.array(v, dtype=h5py.string_dtype()) if isinstance(
                    v[0], str) else np.asarray(v, dtype=float))

        write_h5(self.path, fill, "output")
        atomic_write_text(self.xmf, self._xmf_text())

    # ---- resume -------------------------------------------------------------------------
    def _recover(self) -> None:
        """Take over the snapshots of an earlier writer: those the index lists and whose
        files read back whole; files of an older single-file run.h5 are split out first."""
        names: list[str] = []
        try:
            with h5py.File(self.path, "r") as f:
                self.attrs.update({k: f.attrs[k] for k in ("config", "code_version", "created")
                                   if k in f.attrs})
                for name in sorted(f.get("snapshots", {})):
                    link = f["snapshots"].get(name, getlink=True)
                    if isinstance(link, h5py.HardLink):  # the single-file layout (to 0.x)
                        self._split_out(f["snapshots"][name], name)
                    names.append(name)
                if "diagnostics" in f:
                    g = f["diagnostics"]
                    cols = {k: g[k][()] for k in g}
                    n = min((len(v) for v in cols.values()), default=0)
                    self.rows = [{k: (v[i].decode() if isinstance(v[i], bytes) else
                                      float(v[i])) for k, v in cols.items()} for i in range(n)]
        except (OSError, KeyError, ValueError, RuntimeError):
            names = sorted(p.stem for p in self.dir.iterdir() if _SNAP.match(p.name))
            self.recovered.append(f"{self.path.name} was unreadable: rebuilt from "
                                  f"{len(names)} snapshot files")
        for name in names:
            e = _read_entry(self.dir / f"{name}.h5", name)
            if e is None:
                self.recovered.append(f"snapshot {name} (damaged or missing)")
            else:
                self.entries.append(e)

    def _split_out(self, g: h5py.Group, name: str) -> None:
        def fill(f):
            f.attrs.update(dict(g.attrs))
            for k in g:
                f.create_dataset(k, data=g[k][()])

        write_h5(self.dir / f"{name}.h5", fill, "output")

    # ---- ParaView sidecar ---------------------------------------------------------------
    def _xmf_text(self) -> str:
        grids = []
        for e in self.entries:
            h5 = f"{SNAPSHOTS}/{e.name}.h5"
            n = e.n
            at = []
            for k in FIELDS:  # x again as an attribute: readers that take one geometry
                # for the whole series (meshio) still get every snapshot's positions
                key = NAMES.get(k, k)
                kind, size, ndim = e.types[key]
                typ = "NumberType=\"Int\" Precision=\"4\"" if kind == "i" else \
                    f"NumberType=\"Float\" Precision=\"{size}\""
                dims = f"{n} 2" if ndim == 2 else f"{n}"
                at.append(f'<Attribute Name="{key}" AttributeType='
                          f'"{"Vector" if ndim == 2 else "Scalar"}" Center="Node"><DataItem '
                          f'Dimensions="{dims}" {typ} Format="HDF">{h5}:/{key}'
                          f"</DataItem></Attribute>")
            xt = f'NumberType="Float" Precision="{e.types["x"][1]}"'
            grids.append(
                f'<Grid Name="t{e.name}" GridType="Uniform"><Time Value="{e.t:.9g}"/>'
                f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" '
                f'NodesPerElement="1"><DataItem Dimensions="{n}" NumberType="Int" Precision="4" '
                f'Format="HDF">{h5}:/index</DataItem></Topology>'
                f'<Geometry GeometryType="XY"><DataItem Dimensions="{n} 2" {xt} Format="HDF">'
                f"{h5}:/x</DataItem></Geometry>{''.join(at)}</Grid>")
        return ('<?xml version="1.0" ?>\n<Xdmf Version="3.0"><Domain><Grid Name="particles" '
                'GridType="Collection" CollectionType="Temporal">\n' + "\n".join(grids) +
                "\n</Grid></Domain></Xdmf>\n")


def _read_entry(path: Path, name: str) -> _Entry | None:
    """The index entry of one snapshot file, or None when it does not read back whole."""
    try:
        with h5py.File(path, "r") as f:
            keys = [NAMES.get(k, k) for k in FIELDS] + ["index"]
            n = int(f.attrs["n"])
            types = {}
            for k in keys:
                d = f[k]
                if d.shape[0] != n:
                    return None
                types[k] = (d.dtype.kind, d.dtype.itemsize, d.ndim)
            return _Entry(name, float(f.attrs["t"]), n, types)
    except (OSError, KeyError, ValueError, RuntimeError):
        return None


def _pid_in(fd: int) -> int | None:
    try:
        return int(os.pread(fd, 32, 0).decode().strip())
    except (OSError, ValueError):
        return None


def lock_holder(folder: Path) -> int | None:
    """The pid of the process holding ``folder``'s lock (:class:`FolderLock`), or None when
    nobody holds it."""
    try:
        fd = os.open(folder / ".lock", os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(fd, fcntl.LOCK_UN)  # it could be taken: nobody holds it
        return None
    except OSError:
        return _pid_in(fd)
    finally:
        os.close(fd)


class FolderLock:
    """An exclusive lock of a run folder for as long as one process writes it (``flock`` on
    ``.lock``, released by the kernel when the process dies, so kill -9 leaves no stale lock)."""

    def __init__(self, out: Path):
        self.path = out / ".lock"
        try:
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as e:
            raise RunFileError(f"output: cannot lock {out} ({_what(e)})") from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            other = _pid_in(self.fd) or "unknown"
            os.close(self.fd)
            raise ConfigError(f"out: {out} is being written by another taichi-drops process "
                              f"(pid {other}); wait for it or choose another --out") from None
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, f"{os.getpid()}\n".encode(), 0)

    def release(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)  # closing the descriptor drops the flock
            self.fd = -1


def _as_run(stored: dict) -> dict:
    """A stored config with every key, as the run had it (:func:`config.saved`); one that is
    no longer valid (keys of another version) as it was stored."""
    from . import config

    try:
        return config.to_dict(config.saved(stored))
    except (ValueError, TypeError):  # ConfigError is a ValueError
        return stored


def holds_run(out: Path, cfg_dict: dict) -> bool:
    """``out/config.json`` is this config. The stored one is read through ``config.saved``,
    so keys added since it was written take the values it ran with."""
    try:
        old = _as_run(json.loads((out / "config.json").read_text()))
    except (OSError, ValueError):  # not JSON, or unreadable
        return False
    return json.loads(json.dumps(old)) == json.loads(json.dumps(cfg_dict))


def check_out_dir(out: Path, cfg_dict: dict, overwrite: bool) -> None:
    """Refuse a folder that holds a different run (unless ``overwrite``) or is not a folder."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out: {out} exists and is not a folder")
    if out.is_dir() and not (out / "config.json").is_file() and not overwrite and any(
            p.name != ".lock" for p in out.iterdir()):
        raise ConfigError(f"out: {out} holds files but no taichi-drops run; choose a new or "
                          "empty folder, or pass --overwrite")
    if (out / "config.json").is_file() and not overwrite:
        if not holds_run(out, cfg_dict):
            raise ConfigError(f"out: {out} already holds a different run; choose another "
                              "--out, pass --overwrite, or continue it with 'taichi-drops "
                              "resume'")


def atomic_write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode(), "output")


# ---------------------------------------------------------------------------------------------
@dataclass
class Run:
    """A run opened for reading: config, snapshots (numpy arrays), diagnostics, outcome.
    ``dropped`` names the snapshots that were listed but did not read back whole."""

    path: Path
    config: dict
    code_version: str
    times: np.ndarray
    diagnostics: dict[str, np.ndarray]
    outcome: dict | None
    names: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.times)

    def snapshot(self, k: int) -> dict[str, np.ndarray]:
        with h5py.File(self.path, "r") as f:
            g = f["snapshots"][self.names[k]]
            out = {key: g[key][()] for key in g}
            out["t"] = float(g.attrs["t"])
            return out

    def __iter__(self):
        for k in range(len(self)):
            yield self.snapshot(k)

    def snapshots(self):
        """Every snapshot in time order (dicts of numpy arrays with ``t``)."""
        return iter(self)

    @property
    def summary(self) -> dict:
        """The run's summary.json (outcome, fragments, errors, timings); {} while running."""
        p = self.path.parent / "summary.json"
        return json.loads(p.read_text()) if p.exists() else {}

    def render(self, out: str | Path, fields=("velocity",), **kw) -> Path:
        """A video (.mp4, .gif) or, with ``strip=N``, a PNG strip of this run
        (:func:`taichi_drops.render.render_run`)."""
        from .render import render_run

        return render_run(self, list(fields), Path(out), **kw)


def open_run(path: str | Path) -> Run:
    """Open ``run.h5`` (or the folder holding it) for reading. Snapshots whose files are
    missing or damaged are left out and named in ``Run.dropped``."""
    p = Path(path)
    if p.is_dir():
        p = p / "run.h5"
    try:
        with h5py.File(p, "r") as f:
            names, times, dropped = [], [], []
            for n in sorted(f["snapshots"]):
                try:
                    s = f["snapshots"][n]
                    t = float(s.attrs["t"])
                    if s["x"].shape[0] != int(s.attrs["n"]):
                        raise ValueError
                except (OSError, KeyError, ValueError, RuntimeError):
                    dropped.append(n)
                    continue
                names.append(n)
                times.append(t)
            diag = {k: f["diagnostics"][k][()] for k in f["diagnostics"]} \
                if "diagnostics" in f else {}
            outcome = json.loads(f.attrs["outcome"]) if "outcome" in f.attrs else None
            return Run(p, _as_run(json.loads(f.attrs["config"])), str(f.attrs["code_version"]),
                       np.array(times), diag, outcome, names, dropped)
    except (OSError, KeyError, ValueError) as e:
        raise RunFileError(f"run: cannot read {p} ({_what(e)})") from None


# ---------------------------------------------------------------------------------------------
def write_checkpoint(path: str | Path, pool: dict[str, np.ndarray], meta: dict) -> None:
    """Write the whole pool and ``meta`` (JSON-able) to ``path`` atomically."""
    path = Path(path)

    def fill(f):
        f.attrs["meta"] = _json(meta)
        f.attrs["code_version"] = __version__
        g = f.create_group("pool")
        for k, v in pool.items():
            g.create_dataset(k, data=v)

    try:
        write_h5(path, fill, "checkpoint")
    except RunFileError as e:
        raise RunFileError(f"{e}; the previous checkpoint is kept") from None


def _open_checkpoint(path: str | Path, read):
    """``read(f)`` of the checkpoint at ``path``; any failure is one RunFileError."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"checkpoint: no checkpoint at {path}")
    try:
        with h5py.File(path, "r") as f:
            meta = json.loads(f.attrs["meta"])
            if not isinstance(meta, dict):
                raise ValueError("its meta is not a table")
            return read(f), meta
    except (OSError, KeyError, ValueError, TypeError) as e:
        raise RunFileError(f"checkpoint: {path} is corrupt or unreadable ({_what(e)})") from None


def peek_checkpoint(path: str | Path) -> tuple[int, dict]:
    """Particle count and meta of a checkpoint, without reading its pool."""
    return _open_checkpoint(path, lambda f: int(f["pool"]["x"].shape[0]))


def read_checkpoint(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    return _open_checkpoint(path, lambda f: {k: f["pool"][k][()] for k in f["pool"]})

"""The one place that calls ``ti.init``: architecture, precision and CPU thread count."""

from __future__ import annotations

import ctypes.util
import os
from dataclasses import dataclass

ARCHS = ("cpu", "cuda", "vulkan", "auto")


@dataclass(frozen=True)
class Runtime:
    arch: str  # the architecture Taichi actually runs on
    fp: int  # 32 or 64
    threads: int  # CPU threads (ignored on GPUs)


_current: Runtime | None = None

# Taichi's compiled-kernel cache holds 100 MiB by default and, once over it, deletes the least
# recently used quarter of its files at every reset or exit. Every distinct configuration shape
# (resolution, terms, ASR on or off) is its own set of kernels: the test suite alone fills
# 214 MiB from an empty cache, so at 100 MiB it deleted kernels it then compiled again (a clean
# clone's full suite: 1,427 s before, 1,054 s with this and the kept sources below).
CACHE_BYTES = 512 * 1024 * 1024


def _memoise_kernel_sources() -> None:
    """Taichi turns every kernel, and every ``ti.func`` at every call, from Python source into
    its IR when it first runs it, and again after every ``ti.reset``, whether the compiled code
    then loads from the offline cache or not. Two parts of that work depend only on the code
    and are kept here, so each is done once per process:

    - the source lines of each function (``inspect.getsourcelines`` tokenises the file each
      time): about 1 s per process for this code's kernels;
    - the text Taichi formats for every node (its source line with a caret line under it, for
      error messages, with textwrap): about 3 s per process.

    Nothing else changes (error messages stay the same). Skipped if the Taichi version lacks
    these names."""
    try:
        from taichi.lang import kernel_impl
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext as Ctx
    except ImportError:
        return
    plain = getattr(Ctx, "get_pos_info", None)
    if plain is None or getattr(plain, "memoised", False):
        return
    if all(hasattr(kernel_impl, name) for name in ("getsourcelines", "getsourcefile")):
        for name in ("getsourcelines", "getsourcefile"):
            setattr(kernel_impl, name, _per_code(getattr(kernel_impl, name)))
    memo: dict[tuple, str] = {}

    def get_pos_info(self, node) -> str:
        body = getattr(node, "body", None)
        key = (self.file, self.lineno_offset, self.indent, self.func.func.__name__,
               type(node).__name__, node.lineno, node.col_offset, node.end_lineno,
               node.end_col_offset, body[0].lineno if isinstance(body, list) and body else 0)
        text = memo.get(key)
        if text is None:
            text = memo[key] = plain(self, node)
        return text

    get_pos_info.memoised = True
    Ctx.get_pos_info = get_pos_info


def _per_code(lookup):
    """``lookup(func)`` kept per code object (closures made anew share theirs); a copy of a
    list is returned, so that no caller changes the kept one."""
    memo: dict = {}

    def kept(obj):
        code = getattr(obj, "__code__", None)
        if code is None:
            return lookup(obj)
        if code not in memo:
            memo[code] = lookup(obj)
        got = memo[code]
        return (list(got[0]), got[1]) if isinstance(got, tuple) else got

    return kept


def init(arch: str = "cpu", fp: int = 64, threads: int | None = None) -> Runtime:
    """Initialise Taichi once per process.

    arch: ``cpu``, ``cuda``, ``vulkan`` or ``auto`` (a GPU if one is present, else the CPU).
    fp: 32 or 64 (default float precision of every field).
    threads: CPU threads; default all cores.
    """
    global _current
    if arch not in ARCHS:
        raise ValueError(f"arch: must be one of {', '.join(ARCHS)}, got {arch!r}")
    if fp not in (32, 64):
        raise ValueError(f"fp: must be 32 or 64, got {fp!r}")
    threads = threads or os.cpu_count() or 1
    want = Runtime(arch, fp, threads)
    if _current is not None:
        if (_current.fp, _current.threads) != (fp, threads) or arch not in (_current.arch, "auto"):
            raise RuntimeError(f"Taichi already initialised as {_current}; cannot re-init "
                               f"as {want}")
        return _current
    import taichi as ti  # here, not at the top: the CLI imports ARCHS before any input check

    if arch == "auto":
        # ti.gpu probes every GPU backend and can crash where none is installed; CUDA is the
        # GPU backend this code is written and tested for.
        arch = "cuda" if ctypes.util.find_library("cuda") else "cpu"
    _memoise_kernel_sources()
    ti_arch = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan}[arch]
    ti.init(
        arch=ti_arch,
        default_fp=ti.f64 if fp == 64 else ti.f32,
        cpu_max_num_threads=threads,
        offline_cache=True,
        offline_cache_max_size_of_files=CACHE_BYTES,
        log_level=ti.WARN,
    )
    name = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
    _current = Runtime("cpu" if name == "x64" or name == "arm64" else name, fp, threads)
    return _current


def fresh() -> Runtime:
    """Discard every Taichi field and kernel of this process and initialise again with the same
    settings. Fields are numbered by the order they are made in, and compiled kernels are cached
    on disk under those numbers: after a reset a new simulation's fields get the numbers the first
    one's got, so its kernels load from the cache instead of compiling again (measured: the
    second small run in one process took 26 s without a reset, 8 s with one). Everything built on
    Taichi before the call is invalid after it."""
    global _current
    if _current is None:
        return init()
    import taichi as ti

    was, _current = _current, None
    ti.reset()
    return init(was.arch, was.fp, was.threads)


def current() -> Runtime:
    """The active runtime, initialising the CPU f64 default if nothing did yet."""
    return _current if _current is not None else init()

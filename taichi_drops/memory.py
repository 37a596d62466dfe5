"""Memory a run will need, checked before anything is allocated (host only, no Taichi).

The estimate counts the particle pool (capacity = particles x the pool's headroom), each
record twice (the pool and its sort scratch), the per-particle fields of the neighbour grid,
the adaptive resolution and the fragment labeller, and the host's numpy copies during set-up,
snapshots and checkpoints. It errs high: the stretching preset's peak resident set (fp64, two
steps and a checkpoint, one thread) was 349 / 419 / 485 MiB for 8,400 / 33,600 / 134,400
particles against estimates of 410 / 439 / 555 MiB.
"""

from __future__ import annotations

import math
from pathlib import Path

from .config import Config, ConfigError

REAL_FIELDS = 24  # reals of one particle record (state.particle_type: 6 vectors, 12 scalars)
INT_FIELDS = 6  # its 32-bit integers
EXTRA = 200  # other per-particle device fields and host copies [bytes]
BASE = 400 * 2**20  # Python, Taichi and its compiled kernels [bytes]


def particles(cfg: Config) -> int:
    """Particles of the initial lattice (an upper bound with adaptive resolution)."""
    nx = round(cfg.box[0] / cfg.dx)
    ny = round(cfg.box[1] / cfg.dx)
    return nx * ny


def needed(n: int, fp: int = 64, headroom: float = 1.5) -> int:
    """Bytes for a pool of ``n`` particles with ``headroom`` spare capacity."""
    record = REAL_FIELDS * fp // 8 + INT_FIELDS * 4
    return BASE + math.ceil(n * headroom) * (2 * record + EXTRA) + n * (record + EXTRA)


def available() -> int:
    """Bytes this process may still use: MemAvailable, capped by a cgroup limit."""
    avail = math.inf
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                         ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                          "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            lim = Path(limit).read_text().strip()
            if lim != "max" and int(lim) < 2**60:
                avail = min(avail, int(lim) - int(Path(usage).read_text()))
        except (OSError, ValueError):
            continue
    return int(avail) if math.isfinite(avail) else 2**62


def check(n: int, fp: int, max_memory_gib: float | None, what: str, headroom: float = 1.5
          ) -> None:
    """Refuse (ConfigError, one line) a run whose estimate exceeds the memory available, or
    ``max_memory_gib`` when given (the user's override of the machine's figure)."""
    need = needed(n, fp, headroom)
    limit = available() if max_memory_gib is None else max_memory_gib * 2**30
    if need > limit:
        src = "available" if max_memory_gib is None else "allowed by --max-memory"
        raise ConfigError(f"{what}: {n:,} particles need about {need / 2**30:.3g} GiB, more "
                          f"than the {limit / 2**30:.3g} GiB {src}; lower the resolution or "
                          "the box, or set --max-memory GIB")


def check_cfg(cfg: Config, fp: int, max_memory_gib: float | None) -> None:
    check(particles(cfg), fp, max_memory_gib, "resolution/box",
          1.5 if cfg.asr else 1.25)


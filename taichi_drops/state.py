"""The particle store: one struct record per particle in a fixed-capacity pool.

A Taichi field cannot grow, so the pool keeps ``capacity`` records, a 0-d ``n_active`` (records
[0, n_active) are live) and an ``overflow`` flag that kernels raise instead of writing past the
end. The host grows the pool by re-allocation (:meth:`ParticleState.grown`), keeping every
particle. Sorting, splitting and merging move whole records, so no field can be forgotten.
"""


import numpy as np
import taichi as ti

from . import runtime

# sums over every particle (totals, fragment sums, force powers, net forces) accumulate in
# f64 at either precision: at --fp 32 a sum of 10^5 terms would lose 4-5 digits
SUM = ti.f64
LIQUID = 1  # phase flag; it doubles as the colour function c_i (1 liquid, 0 gas)
GAS = 0

def particle_type():
    """The per-particle record, built after ``ti.init`` so ``float`` is the chosen precision.

    Units D = U = rho_L = 1.
    """
    real = ti.f64 if runtime.current().fp == 64 else ti.f32
    vec2 = ti.types.vector(2, real)
    # the fields every neighbour pair reads come first (x and h for the candidate test, then
    # u, rho, p, m, rho0, phase): at f64 they share the record's first 76 bytes, so a pair
    # touches two cache lines of j's record, not four
    return ti.types.struct(
        x=vec2,  # position [D], wrapped into the periodic box
        h=real,  # smoothing length [D]
        u=vec2,  # velocity [U]
        rho=real,  # density [rho_L]
        p=real,  # pressure [rho_L U^2]
        m=real,  # mass [rho_L D^2]
        rho0=real,  # reference density of the particle's phase [rho_L]
        phase=ti.i32,  # LIQUID or GAS
        tag=ti.i32,  # drop of origin: 1 or 2 for liquid, 0 for gas
        n=vec2,  # interface normal (unit, points into the liquid; zero where invalid)
        a=vec2,  # acceleration from pressure and dissipation (acoustic level) [U^2/D]
        f=vec2,  # acceleration from viscosity and surface tension (outer level) [U^2/D]
        dr=vec2,  # displacement of the position shift [D]
        drho=real,  # density rate [rho_L U/D]
        kappa=real,  # interface curvature [1/D]
        gmag=real,  # |colour gradient| (interface indicator) [1/D]
        hr=real,  # bound on h_j of every j with r_ij < 2 h_j: sets the neighbour-search reach [D]
        mr=real,  # reference mass of the particle's band (paper eq. 20) [rho_L D^2]
        dist=real,  # signed distance to the interface, positive in the liquid [D]
        aux=real,  # scratch scalar for two-pass updates
        near=ti.i32,  # 1: another phase within the normal/curvature support (interface)
        pid=ti.i32,  # unique particle id (stable through sorting)
        label=ti.i32,  # liquid fragment label (analysis)
        flag=ti.i32,  # adaptive-resolution event of the current call (asr.py)
    )




@ti.data_oriented
class ParticleState:
    """Fixed-capacity pool of :func:`particle_type` records."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        rec = particle_type()
        self.P = rec.field(shape=self.capacity)
        self.scratch = rec.field(shape=self.capacity)  # for reordering
        self.n_active = ti.field(ti.i32, shape=())
        self.overflow = ti.field(ti.i32, shape=())
        self.next_pid = ti.field(ti.i32, shape=())  # id of the next particle created

    @property
    def n(self) -> int:
        return int(self.n_active[None])

    @ti.kernel
    def scale_velocity(self, factor: float):
        """u <- factor u for every live particle (damped relaxation of validation runs)."""
        for i in range(self.n_active[None]):
            self.P[i].u *= factor

    # --- host <-> device ------------------------------------------------------------------
    def load(self, arrays: dict[str, np.ndarray]) -> None:
        """Replace the pool contents with ``arrays`` (one entry per record field or a subset)."""
        n = len(arrays["x"])
        if n > self.capacity:
            raise ValueError(f"{n} particles exceed the pool capacity {self.capacity}")
        full = {k: np.zeros((self.capacity, *v.shape[1:]), dtype=v.dtype)
                for k, v in self.P.to_numpy().items()}
        for k, v in arrays.items():
            full[k][:n] = v
        if "pid" not in arrays:
            full["pid"][:n] = np.arange(n)
        if "hr" not in arrays and "h" in arrays:
            full["hr"][:n] = arrays["h"]
        if "mr" not in arrays and "m" in arrays:
            full["mr"][:n] = arrays["m"]
        self.P.from_numpy(full)
        self.n_active[None] = n
        self.overflow[None] = 0
        self.next_pid[None] = int(full["pid"][:n].max()) + 1 if n else 0

    def snapshot(self, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """Numpy copies of the live records (every field, or ``keys``)."""
        n = self.n
        data = self.P.to_numpy()
        return {k: v[:n].copy() for k, v in data.items() if keys is None or k in keys}

    def grown(self, capacity: int) -> "ParticleState":
        """A new, larger pool holding every particle of this one (host re-allocation)."""
        if capacity < self.n:
            raise ValueError("a pool cannot shrink below its particle count")
        new = ParticleState(capacity)
        new.load(self.snapshot())
        return new

    # --- reordering (used by the neighbour grid) -----------------------------------------
    @ti.kernel
    def gather(self, order: ti.template()):
        """P[k] <- P[order[k]] for the live records (whole records move)."""
        for k in range(self.n_active[None]):
            self.scratch[k] = self.P[order[k]]
        for k in range(self.n_active[None]):
            self.P[k] = self.scratch[k]

"""Run PySPH's own square-droplet example at a chosen particle count and print particle-steps/s.

The peer benchmark for `taichi-drops bench` (same case: periodic unit box, square of side 0.3,
sigma = 1, equal densities). PySPH is not a dependency: install it separately (it builds from
source). `taichi-drops bench --pysph PYTHON` runs this file with PySPH's interpreter in the same
invocation; by hand:

    OMP_NUM_THREADS=2 PYTHON taichi_drops/bench_pysph.py --n 20000 --steps 200 --openmp

This file is a standalone script: the package never imports it.

Only the module-level resolution constants of the example are changed (dx and what derives
from it); the scheme, equations and time step rule are PySPH's.
"""

import argparse
import json
import math
import sys
import tempfile
import time

ap = argparse.ArgumentParser()
ap.add_argument("--n", type=int, default=20000, help="particle count (approximate)")
ap.add_argument("--steps", type=int, default=200, help="timed steps")
ap.add_argument("--scheme", default="morris")
ap.add_argument("--openmp", action="store_true")
args = ap.parse_args()

import pysph.examples.surface_tension.square_droplet as ex  # noqa: E402

side = round(math.sqrt(args.n))
ex.dx = ex.dy = 1.0 / side
ex.dxb2 = ex.dyb2 = 0.5 * ex.dx
ex.volume = ex.dx * ex.dx
ex.h0 = ex.hdx * ex.dx
ex.epsilon = 0.01 / ex.h0
ex.dt_cfl = 0.25 * ex.h0 / (1.1 * ex.c0)
ex.dt_viscous = 0.125 * ex.h0**2 / ex.nu
ex.dt = 0.9 * min(ex.dt_cfl, ex.dt_viscous, ex.dt_force)

out = tempfile.mkdtemp()
common = ["--scheme", args.scheme, "--disable-output", "-d", out, "-q"]
common += ["--openmp"] if args.openmp else []
# the first run compiles and caches the generated code; then two runs of different length are
# timed and their difference gives the cost per step without set-up
def timed(steps: int) -> tuple[float, int]:
    app = ex.SquareDroplet(fname=f"run{steps}")
    t0 = time.perf_counter()
    app.run([*common, "--max-steps", str(steps)])
    return time.perf_counter() - t0, app.solver.count


timed(2)
t_short, c_short = timed(5)
t_long, c_long = timed(5 + args.steps)
n = side * side
steps = c_long - c_short
wall = t_long - t_short
print(json.dumps(dict(code="pysph", scheme=args.scheme, openmp=args.openmp, n=n, steps=steps,
                      wall_s=wall, particle_steps_per_s=n * steps / wall)))
sys.exit(0)

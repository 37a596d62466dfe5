"""Rim centre of the Gerris sheet per snapshot (thickness per column, the SPH test's measure:
the centroid of the thickness in excess of 1.2 H round the thickest bin, 3-bin mean) and the
rim speed fitted over [t0, t1] tau, against v_TC = sqrt(2 sigma / (rho H))."""
import glob
import math
import sys

import numpy as np

from taichi_drops.validation.taylor_culick import _rim_centre

d = sys.argv[1]
H = 0.1
tau = math.sqrt(H**3 * 30)
v = math.sqrt(2 / 30 / H)
ts, rims, tips = [], [], []
for f in sorted(glob.glob(f"{d}/snap-*.txt")):
    t = float(f.split("snap-")[1][:-4])
    a = np.loadtxt(f, comments="#")
    x, y, T = a[:, 0], a[:, 1], np.clip(a[:, 3], 0, 1)
    c = np.min(np.diff(np.unique(np.round(x, 9))))
    edges = np.arange(0, x.max() + c, c)
    thick = 2 * np.histogram(x, edges, weights=T * c)[0]  # both halves of the sheet
    thick = np.convolve(thick, np.ones(3) / 3, "same")
    mid = 0.5 * (edges[:-1] + edges[1:])
    ts.append(t / tau)
    rims.append(_rim_centre(thick, mid, H) / H)
    tips.append(mid[np.nonzero(thick > 0.05 * H)[0].max()] / H)
ts, rims, tips = map(np.array, (ts, rims, tips))
for t0, t1 in ((3, 6), (2.5, 5), (2, 4), (4, 6)):
    k = (ts >= t0 - 1e-9) & (ts <= t1 + 1e-9)
    if k.sum() >= 3:
        s = -np.polyfit(ts[k], rims[k], 1)[0] * H / tau
        st = -np.polyfit(ts[k], tips[k], 1)[0] * H / tau
        print(f"fit [{t0}, {t1}] tau: rim {s / v:.3f} v_TC, tip {st / v:.3f} v_TC "
              f"({k.sum()} samples)")
np.savetxt(f"{d}/rim.txt", np.c_[ts, rims, tips], header="t/tau rim/H tip/H")

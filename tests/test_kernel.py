"""Kernel and neighbour search by their properties (validation case `kernel`)."""

import numpy as np
import pytest

from taichi_drops.sph.kernel import dw_np, lattice_sum, w_np
from taichi_drops.validation import kernel_checks


def test_kernel_case_passes():
    results = kernel_checks.run()
    failed = [(r.quantity, r.measured) for r in results if not r.passed]
    assert not failed, failed


def test_kernel_is_c2_and_compact():
    h = 1.0
    eps = 1e-7
    for s in (1.0, 2.0):
        r = s * h
        assert abs(w_np(r - eps, h) - w_np(r + eps, h)) < 1e-6
        assert abs(dw_np(r - eps, h) - dw_np(r + eps, h)) < 1e-6
        # second derivative continuous too (C2): compare one-sided slopes of dW
        d2l = (dw_np(r - eps, h) - dw_np(r - 2 * eps, h)) / eps
        d2r = (dw_np(r + 2 * eps, h) - dw_np(r + eps, h)) / eps
        assert abs(d2l - d2r) < 1e-3
    assert w_np(2.0 * h, h) == 0.0
    # non-zero slope at the origin keeps close particles apart (Yang-Liu)
    assert dw_np(0.0, h) < 0.0


@pytest.mark.parametrize("blocks", [True, False])
def test_neighbour_search_detects_a_wrong_radius(blocks):
    # variable h (up to 4 h0: reaches of 2 to 9 rows, so the block ordering scans both ways)
    # in a box of 60 x 45 cells (blocks cut at both edges), after drift across the edges;
    # the brute-force comparison can fail: a grid built for too small an h misses pairs
    assert kernel_checks.neighbour_mismatch(n=500, h0=0.03, blocks=blocks) == 0
    assert kernel_checks.neighbour_mismatch(n=500, h0=0.03, bound=False, blocks=blocks) > 0
    # the drift margin is skin h0 for every particle, coarse or fine (plus the rounding to
    # whole cells): drifting 30 times it loses pairs
    assert kernel_checks.neighbour_mismatch(n=500, h0=0.03, drift=30.0, blocks=blocks) > 0


def test_uniform_grid_search_after_drift_across_the_box():
    # uniform h: the compile-time scan; partners, images and interface flags after every
    # particle has drifted (up to the skin margin) since the rebuild, across the edges too
    assert kernel_checks.neighbour_mismatch(n=800, h0=0.04, spread=0.0) == 0
    # the check can fail: drifting eight times the margin loses pairs
    assert kernel_checks.neighbour_mismatch(n=800, h0=0.04, spread=0.0, drift=8.0) > 0


def test_lattice_sum_scale_free():
    assert np.isclose(lattice_sum(1.3), 1.0650, atol=1e-3)

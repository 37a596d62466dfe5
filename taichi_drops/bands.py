"""Eq. (19)-(20) on the host (numpy, vectorised): the band of a gas particle at distance d.

Band k has spacing dS_k = C_r^k dS_0 (capped at asr_ds_max) and is K dS_k wide; the bands are
pushed out by ``fine_offset`` so that band 0, the finest gas layer, is asr_fine spacings wide.
The kernels in :mod:`taichi_drops.asr` evaluate the same formula on the device.
"""

from __future__ import annotations

import numpy as np

from .config import Config


def fine_offset(cfg: Config) -> float:
    """How far eq. 19's bands are pushed out so that band 0 is asr_fine spacings wide [D]."""
    return (cfg.asr_fine - cfg.asr_k) * cfg.dx


def band_index(cfg: Config, d: np.ndarray) -> np.ndarray:
    """Eq. (19): k = floor(log_Cr(1 + d' (C_r - 1)/(K dS_0))), d' = max(d - offset, 0)."""
    x = np.maximum(np.asarray(d, dtype=float) - fine_offset(cfg), 0.0)
    x *= (cfg.asr_cr - 1.0) / (cfg.asr_k * cfg.dx)
    return np.floor(np.log1p(x) / np.log(cfg.asr_cr) + 1e-12).astype(int)


def band_spacing(cfg: Config, d: np.ndarray) -> np.ndarray:
    """Reference spacing dS_k = C_r^k dS_0 at distance d, capped at asr_ds_max [D]."""
    return np.minimum(cfg.dx * cfg.asr_cr ** band_index(cfg, d), cfg.asr_ds_max)

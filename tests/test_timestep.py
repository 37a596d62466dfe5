"""Time-step limits: values from docs/method.md §3 and the binding limit's name."""

import math

import pytest

from taichi_drops import config, timestep


def _stats(cfg, u=1.0):
    return dict(h_min=cfg.h, u_max=u, a_max=0.0, f_max=0.0, nu_max=cfg.mu_gas / cfg.rho_gas)


def test_water_air_gas_capillary_speed_binds():
    cfg = config.make(we=30, resolution=40)  # h = 0.0325 as in docs/method.md §3
    Dt, dt, lim = timestep.limits(cfg, cfg.sigma, cfg.c_sound, _stats(cfg))
    assert timestep.binding(lim)["binding_acoustic"] == "capillary-gas"
    # sqrt(2 pi sigma/(rho_G h)) = 73 > c + |u| = 11
    assert lim["capillary-gas"] == pytest.approx(
        0.6 * cfg.h / math.sqrt(2 * math.pi * cfg.sigma / (cfg.rho_gas * cfg.h)))
    # docs/method.md §3 table: Brackbill capillary limit 2.3e-3 at We 30
    assert lim["capillary"] == pytest.approx(2.3e-3, rel=0.05)
    assert dt <= Dt


def test_equal_density_no_surface_tension_acoustic_binds():
    cfg = config.make(we=30, rho_ratio=1.0, mu_ratio=1.0, surface_tension="none")
    Dt, dt, lim = timestep.limits(cfg, 0.0, cfg.c_sound, _stats(cfg, u=0.5))
    names = timestep.binding(lim)
    assert names["binding_acoustic"] == "acoustic" and names["binding_outer"] == "speed"
    assert "capillary" not in lim and dt == pytest.approx(min(Dt, 0.6 * cfg.h / 10.5))

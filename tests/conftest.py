"""Taichi is initialised once per test session (CPU, f64, two threads)."""

import pytest

from taichi_drops import runtime


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    return runtime.init("cpu", 64, 2)

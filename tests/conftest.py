"""Taichi runs on the CPU, f64, two threads, and starts afresh for every test: a test's fields
then get the numbers the first simulation of a process gets, and its kernels load from the
offline cache instead of compiling again (runtime.fresh)."""

import pytest

from taichi_drops import runtime


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    return runtime.init("cpu", 64, 2)


@pytest.fixture(autouse=True)
def fresh_taichi(taichi_runtime):
    return runtime.fresh()

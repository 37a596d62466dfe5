"""Taichi runs on the CPU, f64, two threads, and starts afresh for every test: a test's fields
then get the numbers the first simulation of a process gets, and its kernels load from the
offline cache instead of compiling again (runtime.fresh).

Most tests are small runs whose time is mostly kernel compiles, so they compile without
Taichi's own IR optimisation passes (``TI_ADVANCED_OPTIMIZATION=0``; LLVM still optimises):
measured on the stretching preset at 10/D, 30 outer steps, one thread, a cold cache: 17.6 s
against 32.0 s, while a step runs about 13 % slower (bench, 19,600 particles). The long physics
checks, marked ``optimised``, keep the default. The setting reaches the subprocesses a test
starts through the environment. It changes no physics: every tolerance holds either way."""

import pytest

from taichi_drops import runtime


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    return runtime.init("cpu", 64, 2)


@pytest.fixture(autouse=True)
def fresh_taichi(request, taichi_runtime, monkeypatch):
    optimised = request.node.get_closest_marker("optimised") is not None
    monkeypatch.setenv("TI_ADVANCED_OPTIMIZATION", "1" if optimised else "0")
    return runtime.fresh()


def pytest_collection_modifyitems(items):
    """The long physics checks first: the workers then steal the short tests from behind
    them, instead of one long check running alone at the end of the suite."""
    items.sort(key=lambda item: item.get_closest_marker("optimised") is None)

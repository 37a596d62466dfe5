"""Importing the package does not initialise Taichi; the runtime module does."""

import subprocess
import sys


def test_import_does_not_init_taichi():
    code = ("import taichi_drops, taichi_drops.solver, taichi_drops.simulation, taichi_drops.cli\n"
            "import taichi.lang.impl as impl\n"
            "print(impl.get_runtime().prog is None)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "True"


def test_runtime_rejects_bad_values():
    import pytest

    from taichi_drops import runtime

    with pytest.raises(ValueError, match="arch"):
        runtime.init("tpu")
    with pytest.raises(ValueError, match="fp"):
        runtime.init("cpu", 16)

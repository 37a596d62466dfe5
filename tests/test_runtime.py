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


def test_kernel_errors_still_point_at_the_line_with_memoised_positions():
    """runtime keeps Taichi's per-node source text per position: an error in a kernel still
    names its file and line with the caret under the failing name, twice the same."""
    import pytest
    import taichi as ti
    from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    from taichi.lang.exception import TaichiCompilationError

    assert getattr(ASTTransformerContext.get_pos_info, "memoised", False)
    messages = []
    for _ in range(2):
        @ti.kernel
        def broken() -> ti.i32:
            return undefined_name + 1  # noqa: F821

        with pytest.raises(TaichiCompilationError) as e:
            broken()
        messages.append(str(e.value))
    assert messages[0] == messages[1]
    assert "test_runtime.py" in messages[0] and "undefined_name + 1" in messages[0]
    assert "^" * len("undefined_name") in messages[0]


def test_the_kernel_cache_holds_every_configuration_of_the_suite():
    import taichi as ti

    from taichi_drops import runtime

    runtime.current()
    assert ti.lang.impl.current_cfg().offline_cache_max_size_of_files == runtime.CACHE_BYTES
    assert runtime.CACHE_BYTES >= 2 * 214 * 1024 * 1024  # the suite fills 214 MiB

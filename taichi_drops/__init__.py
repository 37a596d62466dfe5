"""taichi-drops: binary drop collisions with two-phase SPH and adaptive spatial resolution.

The Python API (:mod:`taichi_drops.api`)::

    import taichi_drops as td
    run = td.run("stretching", out="runs/s", resolution=10, t_end=2.0)
    run.summary["outcome"], run.render("s.mp4")
    td.open_run("runs/s"), td.sweep("sweeps/a", we=[5, 30], x=[0, 0.5])

Importing the package is cheap and side-effect free: the API loads on first use, and Taichi is
initialised only by :func:`taichi_drops.runtime.init` (``run`` calls it).
"""

__version__ = "0.1.0"
__all__ = ["ConfigError", "Run", "open_run", "run", "sweep"]


def __getattr__(name: str):
    if name in __all__:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'taichi_drops' has no attribute {name!r}")

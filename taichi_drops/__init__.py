"""taichi-drops: binary drop collisions with two-phase SPH and adaptive spatial resolution.

Importing the package is cheap and side-effect free: Taichi is initialised only by
:func:`taichi_drops.runtime.init` (the CLI calls it from ``--arch``/``--fp``/``--threads``).
"""

__version__ = "0.1.0"

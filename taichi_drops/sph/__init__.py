"""SPH building blocks: kernel, neighbour search and one module per physics term."""

"""Run analysis: liquid fragments, drop-shape measures and conservation diagnostics."""

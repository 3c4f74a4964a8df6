"""Pure math of constrained motion: the fundamental equation, models, paths, integrator (no I/O)."""

"""Pure math of constrained motion: the fundamental equation, models, paths, integrator (no I/O).

generated/ holds the plain-numpy model modules derived with sympy by tools/ukgen/dynamics; sympy
is not needed at run time.

May import: uktool.errors and the rest of uktool.planning.dynamics only.
"""

"""Pure-numpy core of LogExp Deform: Lie groups, the parametrization map and mesh solvers.

Nothing in this package imports Blender. Call modules qualified, e.g. ``so3.exp(omega)``.
"""

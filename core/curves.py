"""Curves as paths in time: polylines parametrised by arc length, and loci built from them."""

import numpy as np

from . import _checks


class Polyline:
    """A polyline through ``points (k, 3)``, evaluated by arc-length fraction in [0, 1]."""

    def __init__(self, points):
        P = _checks.batch(points, (3,), "points")
        if P.ndim != 2 or len(P) < 2:
            raise ValueError(f"points: expected shape (k, 3) with k >= 2, got {P.shape}")
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        total = seg.sum()
        if total <= 0:
            raise ValueError("the curve has zero length: give it at least two distinct points")
        self.points = P
        self._s = np.concatenate([[0.0], np.cumsum(seg)]) / total

    def __call__(self, u):
        """Positions at fractions ``u`` (...) -> (..., 3); clamped to the ends outside [0, 1]."""
        u = np.clip(_checks.scalar_batch(u, "u"), 0.0, 1.0)
        return np.stack([np.interp(u, self._s, self.points[:, d]) for d in range(3)], -1)


def locus(curve, start, end):
    """Paths ``t -> (k, 3)`` for points that go from ``start`` to ``end`` (k, 3) along the
    shape of ``curve``: the straight path plus the curve's deviation from its own chord.

    When the curve runs from a point's start to its end, that point follows the curve itself;
    otherwise it follows the curve's shape, and always arrives at t = 0 and t = 1 exactly.
    """
    start = _checks.batch(start, (3,), "start")
    end = _checks.batch(end, (3,), "end")
    c0, c1 = curve(0.0), curve(1.0)

    def path(t):
        t = float(t)
        deviation = curve(t) - ((1.0 - t) * c0 + t * c1)
        return (1.0 - t) * start + t * end + deviation

    return path

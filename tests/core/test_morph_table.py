"""A live morph's path table (issue 15, the reduced frame): ``MorphPlan.tabulate`` solves the
path at evenly spaced factors once, and ``preview(t)`` reads a viewport frame between them.

What users rely on: a frame read from the table is the solved frame to within
``TABLE_TOLERANCE`` (1e-6) of the mesh's size, below the float32 in which Blender stores it,
however far the faces turn (whole turns too); where the table cannot promise that (factors
outside [0, 1], intervals whose error estimate is over the tolerance, plans whose path
constraints or barycenter curves could turn between two snapshots) the frame is solved.
"""

import numpy as np
import pytest

import morph_meshes as mm
from core import morph


def twisted_bent_tube(degrees, around=24, along=64):
    """A capped tube twisted ``degrees`` about its axis, then bent 150 deg."""
    V, F = mm.capped_tube(radius=0.5, length=4.0, around=around, along=along)
    th = np.radians(degrees) * V[:, 0] / 4.0
    T = V.copy()
    T[:, 1] = np.cos(th) * V[:, 1] - np.sin(th) * V[:, 2]
    T[:, 2] = np.sin(th) * V[:, 1] + np.cos(th) * V[:, 2]
    return V, mm.bend(T, np.radians(150.0), 4.0), F


def size_of(V):
    return float(np.linalg.norm(np.ptp(V, axis=0)))


def factors(count):
    """Factors across [0, 1]: random ones, the snapshots' own and the midpoints beside them."""
    t = np.random.default_rng(3).uniform(0.0, 1.0, 24)
    return np.concatenate([t, [0.0, 1.0, 0.5 / count, 1.0 - 0.5 / count, 0.5, 3.0 / count]])


@pytest.mark.parametrize("degrees", [200.0, 720.0])
def test_a_frame_read_from_the_table_is_the_solved_frame_within_the_tolerance(degrees):
    V, T, F = twisted_bent_tube(degrees)
    plan = morph.bind(V, T, F)
    table = plan.tabulate()
    assert table is not None and table.usable.all()
    # More snapshots the further the faces turn (at most TABLE_SPAN radians an interval).
    turn = np.linalg.norm(plan.omega, axis=1).max()
    assert table.count >= min(turn / morph.TABLE_SPAN, morph.TABLE_MAX_INTERVALS)
    size = size_of(V)
    for t in factors(table.count):
        read = plan.preview(t)
        assert read.dtype == np.float32
        error = np.abs(read - plan.evaluate(t)).max() / size
        assert error <= morph.TABLE_TOLERANCE, (t, error)
    # The ends are the keys themselves (to float32).
    np.testing.assert_allclose(plan.preview(0.0), V, atol=1e-6 * size)
    np.testing.assert_allclose(plan.preview(1.0), T, atol=1e-6 * size)
    assert table.checked_error <= morph.TABLE_TOLERANCE


def test_the_error_estimate_bounds_the_interpolation_error_of_every_interval():
    """Each interval's estimate (from the table's sixth differences) is at least the error
    measured in it less float32 rounding, on tables far too coarse for the turn (8 to 24
    intervals for 9.4 rad: errors up to ~1e-2 of the size), so that the estimate, not the
    rounding, is what is checked; the intervals over the tolerance are the ones solved."""
    V, T, F = twisted_bent_tube(540.0, around=16, along=48)
    plan = morph.bind(V, T, F)
    size = size_of(V)
    rounding = 3e-7  # float32: offsets and source (~6e-8 each) times the stencil's weights
    worst = 0.0
    for count in (8, 12, 24):
        table = plan.tabulate(intervals=count)
        for i in range(count):
            for tau in (0.25, 0.5, 0.75):
                t = (i + tau) / count
                error = np.abs(table.read(t) - plan.evaluate(t)).max() / size
                worst = max(worst, error)
                assert error <= table.estimates[i] + rounding, (count, i, error)
        np.testing.assert_array_equal(table.usable,
                                      table.estimates <= morph.TABLE_TOLERANCE)
    assert worst > 1e-4  # the coarse tables do err, and the estimates said so


def test_factors_the_table_cannot_promise_are_solved():
    V, T, F = twisted_bent_tube(200.0, around=16, along=48)
    plan = morph.bind(V, T, F)
    plan.tabulate()
    for t in (-0.25, 1.5):  # outside [0, 1]: extrapolation, solved
        np.testing.assert_array_equal(plan.preview(t), plan.evaluate(t))
    # A tolerance no table meets: every interval is solved, nothing is read.
    table = plan.tabulate(tolerance=1e-14)
    assert table is not None and not table.usable.any()
    for t in (0.1, 0.5, 0.9):
        np.testing.assert_array_equal(plan.preview(t), plan.evaluate(t))


def test_plans_with_curves_or_too_large_a_table_are_not_tabulated():
    V, T, F = twisted_bent_tube(200.0, around=16, along=48)
    tip = np.flatnonzero(V[:, 0] > 3.99)
    start, end = V[tip].mean(axis=0), T[tip].mean(axis=0)
    line = morph.PathConstraint(tip, lambda t: (1.0 - t) * V[tip] + t * T[tip])
    curve = {0: lambda t: (1.0 - t) * start + t * end + [0.0, np.sin(np.pi * t), 0.0]}
    for plan in (morph.bind(V, T, F, path_constraints=[line]),
                 morph.bind(V, T, F, barycenter_paths=curve)):
        assert plan.tabulate() is None and plan.table is None
        np.testing.assert_array_equal(plan.preview(0.4), plan.evaluate(0.4))
    plan = morph.bind(V, T, F)
    budget = 14 * 12 * len(V)  # room for 14 snapshots of (n, 3) float32: fewer intervals
    table = plan.tabulate(max_bytes=budget)
    assert table.count < morph.TABLE_INTERVALS and table.nbytes <= budget
    assert plan.tabulate(max_bytes=5 * 12 * len(V)) is None  # too few for the stencil
    np.testing.assert_array_equal(plan.preview(0.4), plan.evaluate(0.4))


def test_preview_reads_into_a_given_array():
    V, T, F = twisted_bent_tube(200.0, around=16, along=48)
    plan = morph.bind(V, T, F)
    plan.tabulate()
    out = np.empty((len(V), 3), dtype=np.float32)
    assert plan.preview(0.37, out) is out
    np.testing.assert_array_equal(out, plan.preview(0.37))
    with pytest.raises(ValueError, match="C-contiguous float32"):
        plan.preview(0.37, np.empty((len(V), 3)))  # float64: refused, not silently copied
    # A factor the table does not hold is solved, and rounded into the same array.
    assert plan.preview(1.5, out) is out
    np.testing.assert_array_equal(out, plan.evaluate(1.5).astype(np.float32))
    with pytest.raises(ValueError, match="C-contiguous float32"):
        plan.preview(1.5, np.empty((len(V), 3)))

"""core.curves: polylines evaluated by arc-length fraction, and loci that follow a curve's shape.

Oracles: hand-computed points on polylines with known segment lengths."""

import numpy as np
import pytest

from core import curves
from sampling import ARITH_ATOL, HAND_ATOL, assert_close, expect_value_error

# An L of legs 3 and 1 (length 4): fraction u is at arc length 4 u.
L_SHAPE = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 1.0, 0.0]])


def test_polyline_is_parametrised_by_arc_length():
    curve = curves.Polyline(L_SHAPE)
    u = np.array([0.0, 0.25, 0.5, 0.75, 0.875, 1.0])
    expected = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [3, 0.5, 0], [3, 1, 0]],
                        dtype=float)
    assert_close(curve(u), expected, HAND_ATOL)


def test_polyline_keeps_the_shape_of_its_input():
    curve = curves.Polyline(L_SHAPE)
    assert curve(0.3).shape == (3,)
    assert curve(np.zeros((2, 4))).shape == (2, 4, 3)


def test_polyline_clamps_outside_the_unit_interval():
    curve = curves.Polyline(L_SHAPE)
    assert_close(curve([-0.5, 1.5]), L_SHAPE[[0, -1]], 0.0)


def test_polyline_moves_at_constant_speed_over_uneven_segments(rng):
    # Many short and a few long segments: equal steps in u are equal steps in arc length.
    points = np.cumsum(rng.uniform(0.01, 2.0, size=(30, 1)) * [[1.0, 0.0, 0.0]], axis=0)
    curve = curves.Polyline(points)
    steps = np.diff(curve(np.linspace(0.0, 1.0, 11))[:, 0])
    assert_close(steps, np.full(10, (points[-1, 0] - points[0, 0]) / 10), ARITH_ATOL * 10)


def test_polyline_skips_repeated_points():
    # A repeated point is a zero-length segment: no pause there.
    points = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    assert_close(curves.Polyline(points)([0.25, 0.5, 0.75]),
                 np.array([[0.5, 0, 0], [1.0, 0, 0], [1.5, 0, 0]]), HAND_ATOL)


@pytest.mark.parametrize("points, words", [
    (np.zeros((1, 3)), "k >= 2"),
    (np.zeros((4, 2)), "expected"),
    (np.zeros((2, 2, 3)), "k >= 2"),
    (np.ones((3, 3)), "zero length"),
], ids=["one_point", "2d", "batched", "zero_length"])
def test_polyline_rejects_bad_points(points, words):
    expect_value_error(curves.Polyline, (points,), must_contain=words)


def test_polyline_rejects_non_finite_fractions():
    expect_value_error(curves.Polyline(L_SHAPE), (np.nan,))


def test_locus_of_points_on_the_curve_is_the_curve():
    curve = curves.Polyline(L_SHAPE)
    path = curves.locus(curve, L_SHAPE[:1], L_SHAPE[-1:])
    for t in np.linspace(0.0, 1.0, 9):
        assert_close(path(t), curve(t)[None], ARITH_ATOL)


def test_locus_moves_other_points_by_the_curves_deviation(rng):
    # The chord of the L runs from (0,0,0) to (3,1,0); at u = 0.75 the curve is at (3,0,0), so
    # every point is displaced by (3,0,0) - 0.75 (3,1,0) = (0.75, -0.75, 0) off its own chord.
    curve = curves.Polyline(L_SHAPE)
    start = rng.normal(size=(5, 3))
    end = rng.normal(size=(5, 3))
    path = curves.locus(curve, start, end)
    assert_close(path(0.75), 0.25 * start + 0.75 * end + [0.75, -0.75, 0.0], ARITH_ATOL)


def test_locus_arrives_exactly_at_both_ends(rng):
    curve = curves.Polyline(rng.normal(size=(7, 3)))
    start = rng.normal(size=(4, 3))
    end = rng.normal(size=(4, 3))
    path = curves.locus(curve, start, end)
    # The deviation is curve(t) - (1-t) c0 - t c1, zero at the ends up to the rounding of
    # interpolating c0 and c1 themselves.
    assert_close(path(0.0), start, ARITH_ATOL)
    assert_close(path(1.0), end, ARITH_ATOL)


def test_locus_rejects_mismatched_points():
    curve = curves.Polyline(L_SHAPE)
    expect_value_error(curves.locus, (curve, np.zeros((2, 2)), np.zeros((2, 3))),
                       must_contain="expected")

"""N-way blends of keys Relative To other keys (issue 10, row 2): a key sculpted on top of
another is a correction composed on that key's map, not a second map from the basis.

The strip is bent by a chain of keys, each sculpted on the one before: 90 degrees, then 180
in all (relative to the first), then 270 (relative to the second). Weights (1, ..., 1) along
a chain must give the last key's own shape; smaller weights bend the strip by the weighted
sum of the keys' extra bends with its cross-sections kept, where Blender's linear blend of
the same keys folds it. Shapes are compared after removing the mean: translation follows
Blender's linear blend of barycenters by design (as in the two-key morph).
"""

import numpy as np
import pytest

import morph_meshes as mm
from core import morph

LENGTH = 20.0


def pose(S, degrees):
    return mm.bend_segments(S, [(8.0, 0.0), (4.0, np.radians(degrees)), (8.0, 0.0)])


def shape_error(X, Y):
    return np.abs((X - X.mean(0)) - (Y - Y.mean(0))).max()


@pytest.fixture(scope="module")
def chain():
    S, F = mm.strip(nx=60, ny=3)
    keys = [pose(S, 90.0), pose(S, 180.0), pose(S, 270.0)]
    return S, F, keys, morph.bind_blend(S, keys, F, relative_to=[None, 0, 1])


def linear(S, keys, parents, w):
    shown = [k if p is None else k - keys[p] + S for k, p in zip(keys, parents)]
    return S + sum(wi * (k - S) for wi, k in zip(w, shown))


def test_a_chain_of_corrections_at_weight_one_gives_the_last_key(chain):
    S, F, keys, plan = chain
    for w, key in (([1, 0, 0], keys[0]), ([1, 1, 0], keys[1]), ([1, 1, 1], keys[2])):
        # Exact but for rounding (measured 6e-14 of the length).
        assert np.abs(plan.evaluate(w) - key).max() <= 1e-9 * LENGTH, w


@pytest.mark.parametrize("w", [(0.5, 0.5, 0.0), (1.0, 0.5, 0.0), (0.5, 1.0, 0.0),
                               (0.5, 0.5, 0.5), (1.0, 1.0, 0.5), (0.0, 1.0, 0.0)])
def test_partial_weights_bend_by_the_weighted_extra_bends(chain, w):
    # Measured: at most 2.7e-4 of the length from the expected bend; the linear blend of the
    # same keys is 0.08 to 0.7 of the length off. A correction alone (0, 1, 0) bends the
    # basis by its own extra 90 degrees.
    S, F, keys, plan = chain
    expected = pose(S, 90.0 * sum(w))
    ours = shape_error(plan.evaluate(list(w)), expected)
    flat = shape_error(linear(S, keys, [None, 0, 1], w), expected)
    assert ours <= 5e-4 * LENGTH and ours <= 0.01 * flat, (ours, flat)


def test_keys_relative_to_the_basis_blend_as_without_relative_to(chain):
    S, F, keys, _ = chain
    plain = morph.bind_blend(S, keys[:2], F)
    same = morph.bind_blend(S, keys[:2], F, relative_to=[None, None])
    for w in ([1, 0], [0.5, 0.5], [1, 1]):
        np.testing.assert_array_equal(plain.evaluate(w), same.evaluate(w))


def test_parent_alone_is_unchanged_by_its_corrections(chain):
    # The parent's own map does not depend on the keys made on top of it (rounding only).
    S, F, keys, plan = chain
    alone = morph.bind_blend(S, keys[:1], F)
    for t in (0.25, 0.5, 1.0):
        np.testing.assert_allclose(plan.evaluate([t, 0, 0]), alone.evaluate([t]),
                                   atol=1e-12 * LENGTH)


@pytest.mark.parametrize("relative_to, words", [
    ([None], "2 entries"),
    ([None, 2], "below 2"),
    ([1, 1], "itself"),
    ([1, 0], "loop"),
    ([None, "A"], "key index"),
])
def test_bad_relative_to_says_what_to_change(chain, relative_to, words):
    S, F, keys, _ = chain
    with pytest.raises(ValueError, match=words):
        morph.bind_blend(S, keys[:2], F, relative_to=relative_to)

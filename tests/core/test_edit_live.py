"""Live ARAP updates that continue from the last solve (``evaluate(..., warm=True)``).

A viewport update passes ``iterations=plan.live_iterations, warm=True``: while the handles move
a little per update the plan carries on from its last ARAP solve (the rotations predicted by
the field's change, then that many local/global steps) instead of starting again from the
log-exp solution. What users rely on: handles and anchor exact on every update, whole turns
kept over a drag, a jump starting again as a cold solve would, and a drag that comes to rest
approaching the final (converged) shape. Oracles: a cold solve of a fresh plan, the final
solve, ring turns and areas of the generated bar.
"""

import numpy as np
import pytest

from core import arap, mesh, poisson
from edit_meshes import affine, apply, assert_twisted, ends, make_bar, ring_turns, rotvec

EXACT = 1e-9  # handle and anchor vertices are Dirichlet values


@pytest.fixture(scope="module")
def bar():
    return make_bar()


def size(V):
    return 2.0 * float(np.linalg.norm(V - V.mean(axis=0), axis=1).max())


def joint(bar):
    """Limbs x <= 3 (anchor) and x >= 9 (handle); ``bend(t)`` turns the handle by t quarter
    turns about z and carries it along the arc of the joint's length."""
    x = bar.V[:, 0]
    anchor, handle = np.flatnonzero(x <= 3.0 + 1e-9), np.flatnonzero(x >= 9.0 - 1e-9)
    radius = 6.0 / (np.pi / 2)
    start, end = np.array([9.0, 0.0, 0.0]), np.array([3.0 + radius, radius, 0.0])

    def bend(t):
        return affine(rotvec([0.0, 0.0, t * np.pi / 2]), t * (end - start), start)

    return anchor, handle, bend


def p95(bar, P):
    return float(np.percentile(mesh.face_distortion(bar.V, P, bar.F).stretch, 95))


def test_a_drag_lands_handles_and_comes_to_rest_near_the_final_shape(bar):
    """90 updates of one iteration each bend the joint a quarter turn; every update puts the
    handle and anchor exactly, and the last is near the final solve (within 2 % of the bar's
    size; measured 1.1 %)."""
    anchor, handle, bend = joint(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    for t in np.linspace(0.0, 1.0, 91)[1:]:
        M = bend(t)
        P = plan.evaluate(M[None], rotation_reference=plan.handle_logs, iterations=1,
                          warm=True)
        assert plan.iterations == 1
        np.testing.assert_allclose(P[handle], apply(M, bar.V[handle]), rtol=0, atol=EXACT)
        np.testing.assert_allclose(P[anchor], bar.V[anchor], rtol=0, atol=EXACT)
    # The same transforms again give the same live result (see
    # test_the_same_handles_again_give_the_same_live_result); once the controls are still
    # the viewport's settle pass shows the final solve.
    again = plan.evaluate(M[None], rotation_reference=plan.handle_logs, iterations=1,
                          warm=True)
    np.testing.assert_array_equal(again, P)
    final = poisson.bind(bar.V, bar.F, anchor, [handle]).evaluate(M[None])
    assert np.abs(P - final).max() <= 0.02 * size(bar.V)
    # The bent-bar goal of the final solve, already while live (measured 0.094 live, 0.060
    # final).
    assert p95(bar, P) <= 0.1


def test_a_live_720_degree_twist_keeps_two_whole_turns(bar):
    """A control turned 0 -> 720 deg about the bar's axis in 10 deg updates of one iteration
    each: the live shape itself twists by two whole turns, progressing along the bar, every
    cross-section within 12 % of its area, and its vertex rotations read on the field's
    branch (4 pi at the handle, not 0). (Measured: 0.894 at least live, 0.905 final; the
    final solve, which the goal of 0.9 is for, is test_arap's 720-degree test.)"""
    anchor, handle = ends(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    for degrees in range(10, 721, 10):
        M = affine(rotvec([np.radians(degrees), 0.0, 0.0]))
        P = plan.evaluate(M[None], rotation_reference=plan.handle_logs, iterations=1,
                          warm=True)
    turns = assert_twisted(P, bar, 4.0 * np.pi, 0.88)
    omega = plan.rotation_vectors()
    row = np.argmin(np.abs(turns - 7 * np.pi / 2))  # 630 deg, not the principal -90 deg
    np.testing.assert_allclose(omega[bar.rings[row], 0], turns[row], atol=0.15)
    np.testing.assert_allclose(P[handle], bar.V[handle], rtol=0, atol=EXACT)


def test_a_jump_or_a_first_update_starts_again_like_a_cold_solve(bar):
    """Warm updates continue only after small moves: the first update, a jump farther than
    ``WARM_REACH`` and a turn of more than ``WARM_TURN`` give exactly the cold solve of a
    fresh plan with the same iterations; ``warm=False`` never depends on what came before."""
    anchor, handle, bend = joint(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])

    def cold(M, k=2):
        return poisson.bind(bar.V, bar.F, anchor, [handle]).evaluate(M[None], iterations=k)

    np.testing.assert_array_equal(plan.evaluate(bend(0.5)[None], iterations=2, warm=True),
                                  cold(bend(0.5)))
    plan.evaluate(bend(0.51)[None], iterations=2, warm=True)  # a small step: continues
    assert not np.array_equal(plan.evaluate(bend(0.52)[None], iterations=2, warm=True),
                              cold(bend(0.52)))
    far = bend(0.52)
    far[1, 3] += 2.0 * poisson.WARM_REACH * size(bar.V)  # the same turn, carried away
    np.testing.assert_array_equal(plan.evaluate(far[None], iterations=2, warm=True), cold(far))
    np.testing.assert_array_equal(plan.evaluate(bend(0.52)[None], iterations=2),
                                  cold(bend(0.52)))


def test_a_quick_turn_starts_again_like_a_cold_solve(bar):
    """A twist of the bar's end by more than ``WARM_TURN`` in one update, though its
    vertices move less than ``WARM_REACH`` (the bar is thin), is not continued."""
    anchor, handle = ends(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    first = affine(rotvec([np.radians(10.0), 0.0, 0.0]))
    plan.evaluate(first[None], iterations=1, warm=True)
    M = affine(rotvec([np.radians(10.0) + 1.2 * poisson.WARM_TURN, 0.0, 0.0]))
    reach = np.linalg.norm(apply(M, bar.V[handle]) - apply(first, bar.V[handle]), axis=1)
    assert reach.max() < poisson.WARM_REACH * size(bar.V)
    fresh = poisson.bind(bar.V, bar.F, anchor, [handle])
    np.testing.assert_array_equal(plan.evaluate(M[None], iterations=1, warm=True),
                                  fresh.evaluate(M[None], iterations=1))


def test_whole_turn_across_a_branch_is_not_continued(bar):
    """The same handle matrix read one whole turn farther (its rotation reference moved by
    2 pi) is a different edit: a warm update then starts again from the log-exp solution."""
    anchor, handle = ends(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    M = affine(rotvec([np.radians(30.0), 0.0, 0.0]))[None]
    plan.evaluate(M, iterations=1, warm=True)
    reference = plan.handle_logs + np.array([[2.0 * np.pi, 0.0, 0.0]])
    P = plan.evaluate(M, rotation_reference=reference, iterations=1, warm=True)
    fresh = poisson.bind(bar.V, bar.F, anchor, [handle])
    np.testing.assert_array_equal(P, fresh.evaluate(M, rotation_reference=reference,
                                                    iterations=1))
    assert ring_turns(P, bar)[-1] == pytest.approx(np.radians(390.0), abs=1e-6)


def test_the_rotation_turn_is_the_exponential_to_fifth_order(rng):
    """``arap.turned`` (a scaled Cayley map, no sine or cosine) against Rodrigues' formula:
    proper rotations to rounding, within 2e-5 up to 0.3 rad, in float32 as in float64."""
    from core import kernels

    n = 2000
    w = rng.normal(size=(3, n))
    w *= rng.uniform(0.0, 0.3, size=n) / np.linalg.norm(w, axis=0)
    R0 = kernels.rodrigues(*rng.normal(size=(3, n)))
    expected = np.moveaxis(arap._compose(kernels.rodrigues(*w), R0), -1, 0)
    for dtype, tol in ((np.float64, 1e-12), (np.float32, 1e-6)):
        R = arap.turned(w.astype(dtype), R0.astype(dtype))
        assert R.dtype == dtype
        R = np.moveaxis(R.astype(np.float64), -1, 0)
        np.testing.assert_allclose(R, expected, rtol=0, atol=2e-5)
        np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R,
                                   np.broadcast_to(np.eye(3), R.shape), rtol=0, atol=10 * tol)


def test_two_small_turns_compose_to_second_order(rng):
    """A live update applies the field's turn and the last local step's turn as one turn,
    ``arap.after(a, b)`` for ``exp(hat(a)) exp(hat(b))``: the angle between the two is within
    the third Baker-Campbell-Hausdorff term, ``|a| |b| (|a| + |b|) / 12`` (with 20 % for the
    fourth), for turns up to 0.2 rad; the order matters (a swapped pair misses by ``|a x b|``)."""
    from core import kernels

    n = 2000
    a, b = rng.normal(size=(2, 3, n))
    a *= rng.uniform(0.0, 0.2, size=n) / np.linalg.norm(a, axis=0)
    b *= rng.uniform(0.0, 0.2, size=n) / np.linalg.norm(b, axis=0)
    expected = arap._compose(kernels.rodrigues(*a), kernels.rodrigues(*b))

    def angles(R):
        D = np.einsum("jin,jkn->nik", R, expected)  # R^T expected, per vertex
        return np.arccos(np.clip((np.trace(D, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))

    la, lb = np.linalg.norm(a, axis=0), np.linalg.norm(b, axis=0)
    bound = 1.2 * la * lb * (la + lb) / 12.0 + 1e-7
    assert np.all(angles(kernels.rodrigues(*arap.after(a, b))) <= bound)
    swapped = angles(kernels.rodrigues(*arap.after(b, a)))
    assert np.median(swapped / np.linalg.norm(np.cross(a, b, axis=0), axis=0)) > 0.9


def test_the_same_handles_again_give_the_same_live_result(bar):
    # A redraw, an undo or a cancelled bake evaluates the same handles again: the viewport
    # must show what it showed (bit for bit), a final solve in between must not move it,
    # and another iteration count (a changed Live Preview Quality) gives the fresh solve.
    anchor, handle, bend = joint(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    plan.evaluate(bend(0.5)[None], iterations=2, warm=True)
    shown = plan.evaluate(bend(0.51)[None], iterations=2, warm=True)
    np.testing.assert_array_equal(plan.evaluate(bend(0.51)[None], iterations=2, warm=True),
                                  shown)
    plan.evaluate(bend(0.9)[None])  # final quality, as a bake's frames
    np.testing.assert_array_equal(plan.evaluate(bend(0.51)[None], iterations=2, warm=True),
                                  shown)
    fresh = poisson.bind(bar.V, bar.F, anchor, [handle]).evaluate(
        bend(0.51)[None], iterations=3)
    np.testing.assert_array_equal(plan.evaluate(bend(0.51)[None], iterations=3, warm=True),
                                  fresh)

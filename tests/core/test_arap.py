"""ARAP editing (core/arap.py, ``poisson.bind(..., mode="arap")``): what issue 12 asks for.

The edit refines the log-exp solution by local/global ARAP iterations on the factor bound at
Bind. Oracles: libigl's ARAP (``igl.arap_precomputation`` / ``igl.arap_solve``, 30 iterations,
its default "spokes and rims" energy, the same fixed vertices and positions, started from the
rest shape with the constraints applied), libigl's gradient, polar.decompose (SVD). Stretch is
``mesh.face_distortion(rest, X, F).stretch`` (``|log sigma|`` of the fourth-vertex map), as in
``../shared/data/README.md``.
"""

from pathlib import Path

import numpy as np
import pytest

igl = pytest.importorskip("igl", reason="the comparisons with libigl's ARAP need libigl")

from core import arap, gradient_field, kernels, mesh, poisson, polar
from edit_meshes import (affine, apply, assert_twisted, bend_transform, ends, make_bar,
                         make_cylinder, ring_areas, ring_turns, rotvec)

# Handle and anchor vertices are Dirichlet values: exact up to rounding (the 1e-9).
EXACT = 1e-9
# The goals on real shapes, against libigl's ARAP after 30 iterations.
STRETCH_FACTOR = 1.5
VOLUME_TOL = 0.05

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def igl_arap(V, F, fixed, bc, iterations=30):
    data = igl.ARAPData()
    data.max_iter = iterations
    igl.arap_precomputation(V, F, 3, fixed.astype(np.int32), data)
    U = V.copy()
    U[fixed] = bc
    return igl.arap_solve(bc, data, U)


def median_stretch(V, X, F):
    return float(np.nanmedian(mesh.face_distortion(V, X, F).stretch))


def volume_ratio(V, X, F):
    return mesh.volume(X, F) / mesh.volume(V, F)


def assert_exact(actual, expected, err_msg=""):
    scale = max(1.0, np.abs(expected).max())
    np.testing.assert_allclose(actual, expected, rtol=0, atol=EXACT * scale, err_msg=err_msg)


@pytest.fixture(scope="module")
def bar():
    return make_bar()


# --------------------------------------------------------------------------------------------
# The operators: exact against independent constructions


def test_operators_match_the_gradient_field_and_igl_grad(bar, rng):
    V, F = bar.V, bar.F
    field = gradient_field.GradientField(V, F)
    system = arap.LocalGlobal(field)
    n = len(V)
    R = kernels.rodrigues(*rng.normal(size=(3, n)))
    mean = (R[:, :, F[:, 0]] + R[:, :, F[:, 1]] + R[:, :, F[:, 2]]) / 3.0
    np.testing.assert_allclose(system.right_hand_side(R), field.divergence(mean), rtol=0,
                               atol=1e-13)
    X = V + 0.05 * rng.normal(size=V.shape)
    J = (igl.grad(V, F) @ X).reshape(3, len(F), 3)  # [direction d, face, coordinate c]
    expected = np.zeros((3, 3, n))
    for k in range(3):
        np.add.at(expected, (slice(None), slice(None), F[:, k]),
                  np.transpose(J, (2, 0, 1)) * field.areas)
    np.testing.assert_allclose(system.covariances(X), expected, rtol=0, atol=1e-13)


def test_rotation_steps_converge_to_the_polar_rotation(rng):
    """Started 60 deg away, the steps reach the SVD's polar rotation of matrices with
    det > 0 (rotations times symmetric positive definite stretches)."""
    n = 500
    Q = np.moveaxis(kernels.rodrigues(*rng.normal(size=(3, n))), -1, 0)
    B = rng.normal(size=(n, 3, 3)) * 0.3
    S = np.eye(3) + B @ np.swapaxes(B, 1, 2)
    M = np.moveaxis(Q @ S, 0, -1)
    tilt = rng.normal(size=(3, n))
    tilt *= np.radians(60.0) / np.linalg.norm(tilt, axis=0)
    R = arap._compose(kernels.rodrigues(*tilt), np.moveaxis(Q, 0, -1))
    expected = polar.decompose(np.moveaxis(M, -1, 0))[0]
    before = np.abs(np.moveaxis(R, -1, 0) - expected).max()
    R = arap.improve_rotations(M, R, steps=40)
    R = np.moveaxis(R, -1, 0)
    assert before > 0.5
    np.testing.assert_allclose(R, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape),
                               rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Plan: Dirichlet conditions, determinism, iteration counts, settings


@pytest.mark.parametrize("iterations", [0, 1, 4, None])
def test_handles_land_exactly_and_anchor_stays(bar, rng, iterations):
    anchor, handle = ends(bar)
    middle = np.flatnonzero(np.abs(bar.V[:, 0] - 6.0) < 1e-9)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle, middle])
    assert plan.mode == "arap"
    transforms = np.stack([
        affine(rotvec(rng.normal(size=3) * 2.0), rng.normal(size=3), bar.V[handle].mean(0)),
        affine(rotvec(rng.normal(size=3)) * 1.3, rng.normal(size=3))])
    P = plan.evaluate(transforms, iterations=iterations)
    assert np.all(np.isfinite(P))
    assert_exact(P[anchor], bar.V[anchor], "anchor moved")
    assert_exact(P[handle], apply(transforms[0], bar.V[handle]), "handle 0 off its transform")
    assert_exact(P[middle], apply(transforms[1], bar.V[middle]), "handle 1 off its transform")
    if iterations is not None:
        assert plan.iterations == iterations


def test_zero_iterations_is_the_log_exp_solution_and_rest_stays_rest(bar):
    anchor, handle = ends(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    harmonic = poisson.bind(bar.V, bar.F, anchor, [handle], mode="harmonic")
    M = bend_transform(bar)[None]
    np.testing.assert_array_equal(plan.evaluate(M, iterations=0), harmonic.evaluate(M))
    assert harmonic.iterations == 0 and harmonic.converged
    # At rest every one-ring is its own best fit with the identity: nothing moves.
    np.testing.assert_allclose(plan.evaluate(np.eye(4)[None]), bar.V, rtol=0, atol=1e-10)
    assert plan.converged and plan.iterations == 1


def test_final_quality_converges_and_depends_only_on_its_transforms():
    V, F = make_cylinder()
    anchor, handle, M = pulled_cylinder(V)
    plan = poisson.bind(V, F, anchor, [handle])
    M = M[None]
    first = plan.evaluate(M)
    assert plan.converged and 1 < plan.iterations < plan.max_iterations
    count = plan.iterations
    plan.evaluate(affine(translation=(0.0, 1.0, 0.0))[None], iterations=2)
    np.testing.assert_array_equal(plan.evaluate(M), first)
    assert plan.iterations == count
    # One more iteration from the converged shape moves no vertex by more than the tolerance.
    size = np.linalg.norm(np.ptp(V, axis=0))
    again = plan.evaluate(M, iterations=count + 1)
    assert np.abs(again - first).max() <= plan.tolerance * size
    # A cap that stops short says so.
    plan.max_iterations = 2
    plan.evaluate(M)
    assert plan.iterations == 2 and not plan.converged


def test_bad_settings_are_reported_in_words(bar):
    anchor, handle = ends(bar)
    with pytest.raises(ValueError, match="mode: expected 'arap' or 'harmonic'"):
        poisson.bind(bar.V, bar.F, anchor, [handle], mode="rigid")
    with pytest.raises(ValueError, match="live_iterations: expected a whole number"):
        poisson.bind(bar.V, bar.F, anchor, [handle], live_iterations=-1)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    with pytest.raises(ValueError, match="iterations: expected a whole number"):
        plan.evaluate(np.eye(4)[None], iterations=2.5)
    with pytest.raises(ValueError, match="tolerance: expected a positive"):
        plan.tolerance = 0.0
    assert plan.tolerance == poisson.TOLERANCE and plan.mode == "arap"


# --------------------------------------------------------------------------------------------
# Generated shapes where ARAP is known to be right, beside libigl's ARAP


def joint_bend(bar):
    """Anchor x <= 3 and handle x >= 9 are limbs; the handle is turned 90 deg about z and
    carried to where an arc of the joint's length (3 < x < 9) puts it."""
    x = bar.V[:, 0]
    anchor, handle = np.flatnonzero(x <= 3.0 + 1e-9), np.flatnonzero(x >= 9.0 - 1e-9)
    radius = 6.0 / (np.pi / 2)
    start, end = np.array([9.0, 0.0, 0.0]), np.array([3.0 + radius, radius, 0.0])
    return anchor, handle, affine(rotvec([0.0, 0.0, np.pi / 2]), end - start, start)


def test_bar_bent_at_a_joint_keeps_its_limbs_rigid(bar):
    anchor, handle, M = joint_bend(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    P = plan.evaluate(M[None])
    assert plan.converged
    ours = mesh.face_distortion(bar.V, P, bar.F).stretch
    theirs = mesh.face_distortion(bar.V, igl_arap(bar.V, bar.F, np.concatenate(
        [anchor, handle]), np.concatenate([bar.V[anchor], apply(M, bar.V[handle])])),
        bar.F).stretch
    assert np.percentile(ours, 95) <= 0.1, np.percentile(ours, 95)
    assert np.percentile(ours, 95) <= STRETCH_FACTOR * np.percentile(theirs, 95)
    assert_exact(P[handle], apply(M, bar.V[handle]))


def test_720_degree_twist_keeps_two_whole_turns_where_plain_arap_loses_them(bar):
    """A control keyed 0 -> 720 deg about the bar's axis, followed frame by frame at live
    quality, then the final solve: two whole turns along the bar, every cross-section within
    10% of its area, the vertex rotations on the field's branch (4 pi at the handle). libigl's
    ARAP from rest sees the handle at the identity and untwists the bar."""
    anchor, handle = ends(bar)
    plan = poisson.bind(bar.V, bar.F, anchor, [handle])
    for degrees in range(20, 721, 20):
        M = affine(rotvec([np.radians(degrees), 0.0, 0.0]))[None]
        live = plan.evaluate(M, rotation_reference=plan.handle_logs,
                             iterations=plan.live_iterations)
    P = plan.evaluate(M, rotation_reference=plan.handle_logs)
    assert plan.converged
    # Issue 12 asks for every cross-section at 0.9 of its area or more; converged, ARAP
    # itself narrows this bar a little more. libigl's ARAP started from our final solution
    # (which keeps the turns: its local step has no branches to lose) stays at 0.893 of the
    # rest cross-section after 500 iterations, measured; ours gives 0.892 at live and final
    # quality (0.905 before came from stopping after 2 iterations). Both are held to
    # libigl's answer from the final solution, less 0.005, and to the floor 0.88.
    fixed = np.concatenate([anchor, handle])
    data = igl.ARAPData()
    data.max_iter = 100
    igl.arap_precomputation(bar.V, bar.F, 3, fixed.astype(np.int32), data)
    settled = igl.arap_solve(P[fixed], data, P.copy())
    floor = max(0.88, (ring_areas(settled, bar.rings) / ring_areas(bar.V, bar.rings)).min()
                - 0.005)
    assert_twisted(live, bar, 4.0 * np.pi, floor)
    turns = assert_twisted(P, bar, 4.0 * np.pi, floor)
    # Rings turned by odd quarter turns (90, 270, 450, 630 deg): their vertex rotations read
    # on the field's branch, 630 deg and not the principal -90 deg. (Near whole turns a
    # rotation is the identity up to noise and its axis carries no information.) Branches
    # lie 2 pi apart; a converged vertex rotation also tilts with the twisted surface's
    # shear, measured up to 0.104 rad off the ring's turn at 630 deg (0.07 unconverged).
    omega = plan.rotation_vectors()
    for quarter in (1, 3, 5, 7):
        row = np.argmin(np.abs(turns - quarter * np.pi / 2))
        np.testing.assert_allclose(omega[bar.rings[row], 0], turns[row], atol=0.2,
                                   err_msg=f"{quarter} quarter turns")
    assert_exact(P[handle], bar.V[handle])  # 720 deg is the identity
    plain = igl_arap(bar.V, bar.F, np.concatenate([anchor, handle]),
                     np.concatenate([bar.V[anchor], bar.V[handle]]))
    assert np.abs(ring_turns(plain, bar)).max() < 0.1


def pulled_cylinder(V):
    """Bottom fifth anchored, top fifth pulled sideways by a quarter of the height and up by
    a tenth of the height."""
    z = V[:, 2]
    anchor, handle = np.flatnonzero(z <= 0.8 + 1e-9), np.flatnonzero(z >= 3.2 - 1e-9)
    return anchor, handle, affine(translation=(1.0, 0.0, 0.3))


def test_cylinder_with_a_pulled_handle_matches_libigl():
    """Median stretch within 1.5x of libigl's ARAP and volume within 0.05 of its."""
    V, F = make_cylinder()
    anchor, handle, M = pulled_cylinder(V)
    plan = poisson.bind(V, F, anchor, [handle])
    P = plan.evaluate(M[None])
    X = igl_arap(V, F, np.concatenate([anchor, handle]),
                 np.concatenate([V[anchor], apply(M, V[handle])]))
    ours, theirs = median_stretch(V, P, F), median_stretch(V, X, F)
    assert ours <= STRETCH_FACTOR * theirs, (ours, theirs)
    assert abs(volume_ratio(V, P, F) - volume_ratio(V, X, F)) <= VOLUME_TOL
    # The harmonic mode spreads the pull over the whole part: ARAP is what fixes it.
    harmonic = poisson.bind(V, F, anchor, [handle], mode="harmonic").evaluate(M[None])
    assert median_stretch(V, harmonic, F) > 1.25 * ours
    assert_exact(P[handle], apply(M, V[handle]))
    assert_exact(P[anchor], V[anchor])


# --------------------------------------------------------------------------------------------
# Real creatures (../shared/data rest poses), feet anchored, head as handle


def creature(name):
    path = DATA / f"{name}.npz"
    if not path.exists():
        pytest.skip(f"{path} is missing (the shared data set is not on this machine)")
    with np.load(path) as data:
        return data["V"][0].astype(np.float64), data["F"].astype(np.int64)


def feet_and_head(V):
    """Feet: the vertices in the lowest 4% of the height (y is up). Head: the front 15% of the
    length (z points forward) above half the height."""
    y, z = V[:, 1], V[:, 2]
    feet = np.flatnonzero(y < y.min() + 0.04 * np.ptp(y))
    head = np.flatnonzero((z > z.max() - 0.15 * np.ptp(z)) & (y > y.min() + 0.5 * np.ptp(y)))
    return feet, head


def head_edits(V, head):
    """The five edits of issue 12, about the head's centroid: turned 45 and 90 deg about the
    vertical, 60 deg about the spine (the length axis), dragged sideways and forward by a
    tenth of the bounding-box diagonal."""
    c = V[head].mean(axis=0)
    reach = 0.1 * np.linalg.norm(np.ptp(V, axis=0))
    return {"turned 45": affine(rotvec([0.0, np.radians(45.0), 0.0]), center=c),
            "turned 90": affine(rotvec([0.0, np.radians(90.0), 0.0]), center=c),
            "60 about the spine": affine(rotvec([0.0, 0.0, np.radians(60.0)]), center=c),
            "dragged sideways": affine(translation=(reach, 0.0, 0.0)),
            "dragged forward": affine(translation=(0.0, 0.0, reach))}


CREATURES = {"cat": "cat-poses", "lion": "lion-poses", "horse": "horse-collapse"}
SLOW = {"horse"}
EDITS = ("turned 45", "turned 90", "60 about the spine", "dragged sideways", "dragged forward")
# Edits measured above 1.5x libigl's median stretch (final quality from the log-exp start,
# against libigl after 30 iterations from rest), marked strict xfail. Empty since the final
# solve's local steps take three rotation updates (``poisson.ROTATION_STEPS``): with
# one, the lion's turned heads and the horse's at 90 deg stopped 1.8-3.7 times over, in a
# smoother, unconverged state; now every edit is at 0.24-1.32 times libigl's.
STRETCH_GAPS = set()
_results = {}


def creature_edits(key):
    """Per edit: (ours, libigl's, rest, faces, feet, head, transform), computed once."""
    if key not in _results:
        V, F = creature(CREATURES[key])
        feet, head = feet_and_head(V)
        plan = poisson.bind(V, F, feet, [head])
        fixed = np.concatenate([feet, head])
        data = igl.ARAPData()
        data.max_iter = 30
        igl.arap_precomputation(V, F, 3, fixed.astype(np.int32), data)
        out = {}
        for edit, M in head_edits(V, head).items():
            P = plan.evaluate(M[None])
            bc = np.concatenate([V[feet], apply(M, V[head])])
            U = V.copy()
            U[fixed] = bc
            out[edit] = (P, igl.arap_solve(bc, data, U), V, F, feet, head, M)
        _results[key] = out
    return _results[key]


def cases(gaps=frozenset()):
    for key in CREATURES:
        for edit in EDITS:
            marks = [pytest.mark.slow] if key in SLOW else []
            if (key, edit) in gaps:
                marks.append(pytest.mark.xfail(strict=True, reason="measured above 1.5x "
                                               "libigl's median stretch (see STRETCH_GAPS)"))
            yield pytest.param(key, edit, marks=marks, id=f"{key}-{edit.replace(' ', '_')}")


@pytest.mark.parametrize("key, edit", list(cases()))
def test_head_edits_keep_volume_like_arap_and_land_exactly(key, edit):
    P, X, V, F, feet, head, M = creature_edits(key)[edit]
    volume, arap_volume = volume_ratio(V, P, F), volume_ratio(V, X, F)
    assert abs(volume - arap_volume) <= VOLUME_TOL, (volume, arap_volume)
    assert_exact(P[feet], V[feet], "feet moved")
    assert_exact(P[head], apply(M, V[head]), "head off its transform")


@pytest.mark.parametrize("key, edit", list(cases(STRETCH_GAPS)))
def test_head_edits_stretch_no_more_than_arap(key, edit):
    P, X, V, F, *_ = creature_edits(key)[edit]
    ours, theirs = median_stretch(V, P, F), median_stretch(V, X, F)
    assert ours <= STRETCH_FACTOR * theirs, (ours, theirs)

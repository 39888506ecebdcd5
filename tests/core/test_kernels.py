"""core.kernels: the per-component formulas every tool runs per face or point, against
references computed another way (scipy's Rotation, numpy's eigh, matrix products)."""

import numpy as np
from scipy.spatial.transform import Rotation

from core import kernels

# Every kernel is a few elementwise float64 operations on O(1) inputs: 1e-14 leaves a few
# ulps of the entries (which are <= 1 for rotations, scaled by |exp Y| for stretches).
TOL = 1e-14


def rotation_vectors(rng):
    return np.concatenate([
        rng.normal(size=(200, 3)) * 2.0, rng.normal(size=(20, 3)) * 1e-9, np.zeros((1, 3)),
        [[np.pi, 0, 0], [0, 0, -7.0], [1e-5, 0, 0], [0, 3 * np.pi, 0]],
        # Whole turns: 2 pi and 6 pi are the poles of tan(t / 4), which the kernel uses.
        [[0, 2 * np.pi, 0], [0, 0, -6 * np.pi], [4 * np.pi / np.sqrt(3)] * 3,
         [10 * np.pi + 1e-9, 0, 0]]])


def symmetric_batch(rng):
    """Symmetric 3x3 matrices with single, double, triple and nearly triple eigenvalues."""
    Q = Rotation.random(300, random_state=rng).as_matrix()
    lam = rng.normal(size=(300, 3))
    lam[:100, 1] = lam[:100, 0]
    lam[100:200] = lam[100:200, :1]
    lam[200:250] = lam[200:250, :1] + 1e-9 * rng.normal(size=(50, 3))
    lam[250:260] *= 4.0  # stretched far (e^8 along one direction)
    Y = Q @ (lam[:, :, None] * np.swapaxes(Q, 1, 2))
    return 0.5 * (Y + np.swapaxes(Y, 1, 2))


def eigh_exp(Y):
    lam, Q = np.linalg.eigh(Y)
    return (Q * np.exp(lam)[:, None, :]) @ np.swapaxes(Q, 1, 2)


def entries(Y):
    return np.stack([Y[:, i, j] for i, j in kernels.SYM_PAIRS])


def test_rodrigues_matches_scipy_and_rotate_matches_the_matrix(rng):
    w = rotation_vectors(rng)
    R = np.moveaxis(kernels.rodrigues(*w.T), (0, 1), (-2, -1))
    np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), rtol=0, atol=TOL)
    v = rng.normal(size=(len(w), 3))
    moved = np.stack(kernels.rotate(tuple(w.T), tuple(v.T)), axis=1)
    np.testing.assert_allclose(moved, np.einsum("mij,mj->mi", R, v), rtol=0, atol=TOL * 4)


def test_rotation_coefficients_match_their_definitions(rng):
    """(cos t, sin t / t, (1 - cos t) / t^2), here from numpy's cos and sin, at every
    angle the rotation kernels meet: tiny, past pi, whole turns (the poles of tan(t / 4))."""
    t = np.concatenate([np.linalg.norm(rotation_vectors(rng), axis=1),
                        np.pi * np.arange(1, 13), rng.uniform(0.0, 40.0, 500)])
    t = t[t > 0]  # at 0 the quotients are their limits (test below)
    c, a, b = kernels.rotation_coefficients(t, 0.0 * t, 0.0 * t)
    np.testing.assert_allclose(c, np.cos(t), rtol=0, atol=TOL)
    np.testing.assert_allclose(a, np.sin(t) / t, rtol=0, atol=TOL)
    # 1 - cos t as 2 sin^2(t / 2): the reference itself must not cancel at tiny t.
    np.testing.assert_allclose(b, 2.0 * (np.sin(0.5 * t) / t) ** 2, rtol=0, atol=TOL)


def test_sin_cos_match_numpy_at_every_angle_the_poles_included(rng):
    """sin, cos and 1 - cos from one tangent of x / 2, whose poles are the odd multiples of
    pi (there u is ~1e16, never inf, and the quotients still round to sin and cos)."""
    x = np.concatenate([np.pi * np.arange(-13, 14), rng.uniform(-40.0, 40.0, 2000),
                        rng.normal(size=50) * 1e-9, [0.0]])
    s, c, versine = kernels.sin_cos(x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=TOL)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=TOL)
    # Against 2 sin^2(x / 2), relative: no cancellation near x = 0.
    np.testing.assert_allclose(versine, 2.0 * np.sin(0.5 * x) ** 2, rtol=1e-14, atol=1e-300)
    x32 = x.astype(np.float32)
    assert all(v.dtype == np.float32 for v in kernels.sin_cos(x32))


def test_rodrigues_is_exact_at_zero_and_keeps_float32():
    zero = np.zeros(3)
    np.testing.assert_array_equal(kernels.rodrigues(*zero), np.eye(3))
    w32 = np.array([[0.3], [-0.2], [1.1]], dtype=np.float32)
    assert kernels.rodrigues(*w32).dtype == np.float32


def test_quaternion_product_and_matrix_match_scipy(rng):
    a = Rotation.random(100, random_state=rng)
    b = Rotation.random(100, random_state=rng)
    p = np.roll(a.as_quat(), 1, axis=1).T  # scipy is x, y, z, w; ours w first
    q = np.roll(b.as_quat(), 1, axis=1).T
    pq = kernels.quaternion_product(p, q)
    np.testing.assert_allclose(np.moveaxis(kernels.quaternion_matrix(pq), (0, 1), (-2, -1)),
                               (a * b).as_matrix(), rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.moveaxis(kernels.quaternion_matrix(-p), (0, 1), (-2, -1)),
                               a.as_matrix(), rtol=0, atol=TOL * 4)


def test_symmetric_exponential_matches_eigh_with_repeated_eigenvalues(rng):
    Y = symmetric_batch(rng)
    E = eigh_exp(Y)
    scale = np.abs(E).max(axis=(1, 2))[:, None, None]
    got = kernels.sym_full(kernels.sym_exp(entries(Y)))
    assert np.all(np.abs(np.moveaxis(got, (0, 1), (-2, -1)) - E) <= 1e-13 * scale)
    v = rng.normal(size=(len(Y), 3))
    # exp(Y) v = e^s exp(Y - s I) v: the traceless kernel the per-point paths use
    s = np.trace(Y, axis1=1, axis2=2) / 3.0
    Z = entries(Y - s[:, None, None] * np.eye(3))
    applied = np.exp(s)[:, None] * np.stack(kernels.traceless_exp_apply(Z, tuple(v.T)), axis=1)
    expected = np.einsum("mij,mj->mi", E, v)
    assert np.all(np.abs(applied - expected) <= 1e-13 * scale[:, 0] * np.abs(v).max())


def test_symmetric_exponential_of_zero_is_exactly_the_identity():
    np.testing.assert_array_equal(kernels.sym_full(kernels.sym_exp(np.zeros((6, 2)))),
                                  np.eye(3)[:, :, None].repeat(2, 2))


def test_traceless_exponential_applies_to_vectors(rng):
    Y = symmetric_batch(rng)
    Z = Y - np.trace(Y, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    v = rng.normal(size=(len(Y), 3))
    got = np.stack(kernels.traceless_exp_apply(entries(Z), tuple(v.T)), axis=1)
    E = eigh_exp(Z)
    scale = np.abs(E).max(axis=(1, 2)) * np.abs(v).max()
    assert np.all(np.abs(got - np.einsum("mij,mj->mi", E, v)).max(axis=1) <= 1e-13 * scale)

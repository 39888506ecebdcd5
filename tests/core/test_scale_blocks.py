"""Large batches are evaluated a block at a time (issue 15: the 1M-vertex bind's temporaries):
the values must be those of one call over the whole batch, to the last bit, so that no result
of a large mesh depends on where the blocks fall.

Oracle: each function's own per-item formula applied to one item at a time, through numpy
broadcasting over a batch small enough to be a single block (never the blocked path)."""

import numpy as np
import pytest

from core import _checks, morph, quaternion, so3
from core.gradient_field import GradientField

# More than two blocks, with a short last one.
COUNT = 2 * _checks.BLOCK + 1001
# The blocked and single-call values are the same operations on the same numbers.
EXACT = 0.0


def _rotation_vectors(rng, count):
    """Axes in all directions, angles up to 1.1 pi (past the near-pi branch of log)."""
    axis = rng.normal(size=(count, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return axis * rng.uniform(0.0, 1.1 * np.pi, size=(count, 1))


def _single_blocks(fn, x):
    """``fn`` over slices shorter than a block: the unblocked path every time."""
    step = _checks.BLOCK // 2
    return np.concatenate([fn(x[lo:lo + step]) for lo in range(0, len(x), step)])


def test_by_blocks_gives_the_single_call_values(rng):
    x = rng.normal(size=(COUNT, 3))
    got = _checks.by_blocks(lambda a: np.sin(a) * np.linalg.norm(a, axis=1)[:, None], x, (3,))
    assert got.shape == x.shape
    want = np.sin(x) * np.linalg.norm(x, axis=1)[:, None]
    assert np.abs(got - want).max() <= EXACT


@pytest.mark.parametrize("name", ["exp", "log_trusted", "from_matrix"])
def test_large_batches_of_rotations_match_small_ones(rng, name):
    omega = _rotation_vectors(rng, COUNT)
    R = _single_blocks(so3.exp, omega)
    fn, x = {"exp": (so3.exp, omega), "log_trusted": (so3.log_trusted, R),
             "from_matrix": (quaternion.from_matrix, R)}[name]
    got = fn(x)
    want = _single_blocks(fn, x)
    assert got.shape == want.shape
    assert np.abs(got - want).max() <= EXACT


def test_rotation_jumps_of_many_pairs_match_the_formula(rng):
    R = so3.exp(_rotation_vectors(rng, 5000))
    pairs = rng.integers(0, len(R), size=(COUNT, 2))
    got = morph._rotation_jumps(R, pairs)
    diff = R[pairs[:, 0]] - R[pairs[:, 1]]
    want = 2.0 * np.arcsin(np.minimum(
        np.sqrt(np.einsum("pab,pab->p", diff, diff)) / (2.0 * np.sqrt(2.0)), 1.0))
    assert np.abs(got - want).max() <= EXACT


def test_laplacian_assembly_leaves_loose_vertices_out_and_stays_symmetric(rng):
    """Vertices in no face have no entry (the solver fixes them), the matrix is exactly
    symmetric and each row sums to zero (to rounding of its entries)."""
    V = rng.normal(size=(7, 3))
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])  # vertices 4..6 loose
    L = GradientField(V, F).laplacian
    assert L.shape == (7, 7)
    assert L[4:].nnz == 0 and L[:, 4:].nnz == 0
    assert abs(L - L.T).max() == 0.0
    dense = L.toarray()
    assert np.abs(dense.sum(axis=1)).max() <= 1e-12 * np.abs(dense).max()


def test_by_blocks_writes_into_the_array_it_is_given(rng):
    x = rng.normal(size=(COUNT, 3))
    out = np.full((COUNT, 3), np.nan)
    got = _checks.by_blocks(np.sin, x, (3,), out=out)
    assert got is out
    assert np.abs(out - np.sin(x)).max() <= EXACT
    small = np.empty((10, 3))  # a single block still goes into out
    assert _checks.by_blocks(np.cos, x[:10], (3,), out=small) is small
    with pytest.raises(ValueError, match="out: expected a float64 array of shape"):
        _checks.by_blocks(np.sin, x, (3,), out=np.empty((COUNT, 3), dtype=np.float32))


def _twisted_tube():
    """A tube twisted 270 deg and bent, 32 x 400 quads: 25,600 faces, past the threshold of
    two float32 parts (morph._PARALLEL_FACES, morph._FLOAT32_FACES)."""
    import morph_meshes as mm

    V, F = mm.capped_tube(radius=0.5, length=4.0, around=32, along=400)
    th = np.radians(270.0) * V[:, 0] / 4.0
    T = V.copy()
    T[:, 1] = np.cos(th) * V[:, 1] - np.sin(th) * V[:, 2]
    T[:, 2] = np.sin(th) * V[:, 1] + np.cos(th) * V[:, 2]
    T[::7] *= 1.0 + 30.0 * np.abs(np.sin(V[::7, :1]))  # some stretches past the linear blend
    return V, mm.bend(T, np.radians(120.0), 4.0), F


# Blocks this short split the tube's faces into many, none aligned with its two parts.
SHORT_BLOCK = 3001


def _bound_parts(monkeypatch, block):
    V, T, F = _twisted_tube()
    monkeypatch.setattr(_checks, "BLOCK", block)
    plans = [morph.bind(V, T, F, interpolation=i) for i in morph.INTERPOLATIONS]
    return V, plans, [[{k: a for k, a in part.items() if k not in ("scatter", "work")}
                       for part in plan._kernel.parts] for plan in plans]


def test_the_frame_kernel_made_by_blocks_is_the_one_made_at_once(monkeypatch):
    """The kernel's arrays are built a block of faces at a time into the parts (issue 15:
    built for every face at once they were the 1M bind's peak, 0.9 GB): the same numbers
    to the last bit as with one block over the whole mesh, and so the same frames."""
    _, whole_plans, whole = _bound_parts(monkeypatch, 10 ** 9)
    _, short_plans, short = _bound_parts(monkeypatch, SHORT_BLOCK)
    assert len(whole[0]) == 2  # two parts
    assert whole_plans[0]._kernel.blended  # the stretches past 8x are in the kernel
    for a, b in zip(whole, short):
        for pa, pb in zip(a, b):
            assert pa.keys() == pb.keys()
            for name in pa:
                assert pa[name].dtype == pb[name].dtype == np.float32
                np.testing.assert_array_equal(pa[name], pb[name])
    for pa, pb in zip(whole_plans, short_plans):
        for t in (0.4, 1.0, 1.7):
            np.testing.assert_array_equal(pa.evaluate(t), pb.evaluate(t))


def test_consistent_twists_overwriting_R_gives_the_same_twists(monkeypatch):
    """``overwrite_R=True`` (the bind's own SVD output) lends R's memory to the half-way
    rotations: the twists are those of a call that leaves R alone, by blocks or not."""
    from core import mesh, polar

    V, T, F = _twisted_tube()
    R, _, _ = polar.decompose_spectral(mesh.affine_maps(V, T, F))
    adjacency, areas = mesh.face_adjacency(F), mesh.face_areas(V, F)
    monkeypatch.setattr(_checks, "BLOCK", 10 ** 9)
    want = morph.consistent_twists(R, adjacency, areas, 1)
    kept = R.copy()
    assert np.array_equal(R, kept)  # left alone without overwrite_R
    for block in (10 ** 9, SHORT_BLOCK):
        monkeypatch.setattr(_checks, "BLOCK", block)
        R_work = kept.copy()
        got = morph.consistent_twists(R_work, adjacency, areas, 1, overwrite_R=True)
        assert not np.array_equal(R_work, kept)  # its memory was used
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)

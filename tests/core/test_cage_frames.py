"""core.cage frames: mean value and Green frames with float32 coordinates (issue 11's frame
goals), and the log-exp rotation branches over a spin.

The mean value and Green frames apply float32 coordinates to the cage pose's residual from its
affine fit. What users rely on: affine moves of the cage (mean value) and similarities (Green)
stay exact, every other pose lands within the rounding of the float32 positions Blender
stores, and the float64 coordinates the plans report are the method's own."""

import numpy as np
import pytest

from cage_meshes import box_cage, icosphere, random_affine, rel_err, twist
from core import cage, mesh, so3

# Agreement of a float32-coordinate frame with the float64 product, relative to the size of
# the deformed points: float32 rounding of the coordinates and of their sums over ~100 cage
# rows (Blender's own float32 positions round at ~6e-8 of a coordinate).
FLOAT32_RTOL = 1e-6
EXACT_RTOL = 1e-9

CAGE_V, CAGE_F = box_cage(4, size=(1.0, 0.9, 1.1))
SPHERE_V, _ = icosphere(2)
# Points inside, plus a few outside (Green continues them through the faces).
POINTS = np.concatenate([0.6 * SPHERE_V + [0.05, -0.03, 0.04], 1.3 * SPHERE_V[:12]])


def bend(V, amount=1.0):
    x, y, z = V.T
    out = twist(V, 40.0 * amount)
    out[:, 0] += 0.25 * amount * z * z
    return out + 0.1 * np.stack([np.sin(3 * y), np.cos(2 * x), np.sin(x * z)], axis=1)


def float64_frame(binding, V):
    """The frame as the float64 product of the method's coordinates with the pose."""
    if binding.method == "mvc":
        return binding.weights @ V
    normals = mesh.face_normals(V, binding.faces)
    s = cage.cage_green.stretch_factors(binding.rest_cage, V, binding.faces)
    return binding.phi @ V + binding.psi @ (normals * s[:, None])


@pytest.fixture(scope="module")
def bindings():
    return {m: cage.bind(POINTS, CAGE_V, CAGE_F, m) for m in ("mvc", "green")}


@pytest.mark.parametrize("method", ["mvc", "green"])
@pytest.mark.parametrize("amount", [0.3, 1.0, 2.5])
def test_frames_agree_with_the_float64_coordinates(bindings, method, amount):
    b = bindings[method]
    V = bend(CAGE_V, amount)
    expected = float64_frame(b, V)
    assert rel_err(b.evaluate(V), expected) <= FLOAT32_RTOL


@pytest.mark.parametrize("method", ["mvc", "green"])
def test_float64_coordinates_reproduce_the_points(bindings, method):
    """The reported coordinates are float64 and reproduce the rest points to rounding."""
    b = bindings[method]
    assert rel_err(float64_frame(b, CAGE_V), POINTS) <= 1e-13
    W = b.weights if method == "mvc" else b.phi
    assert W.dtype == np.float64
    np.testing.assert_allclose(W.sum(axis=1), 1.0, rtol=0, atol=1e-12)


def test_mvc_affine_moves_stay_exact_far_from_rest(rng):
    """Large affine maps and translations far from the origin: the float32 part sees only
    the residual, which is zero."""
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "mvc")
    for _ in range(5):
        A, t = random_affine(rng, stretch=3.0)
        t = 1e3 * t
        assert rel_err(b.evaluate(CAGE_V @ A.T + t), POINTS @ A.T + t) <= EXACT_RTOL


def test_green_similarities_stay_exact_far_from_rest(rng):
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "green")
    for _ in range(5):
        L = 3.0 * so3.exp(rng.normal(size=3) * 2.0)
        t = 1e3 * rng.normal(size=3)
        assert rel_err(b.evaluate(CAGE_V @ L.T + t), POINTS @ L.T + t) <= EXACT_RTOL


def test_logexp_spin_over_frames_keeps_turning():
    """A cage spun about a tilted axis in 35-degree steps up to two and a half turns: every
    frame is the rigid rotation of the points (branches tracked from frame to frame)."""
    inner = POINTS[: len(SPHERE_V)]
    b = cage.bind(inner, CAGE_V, CAGE_F, "logexp")
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    o = b._origin
    for degrees in range(0, 900, 35):
        R = so3.exp(np.radians(degrees) * axis)
        out = b.evaluate((CAGE_V - o) @ R.T + o, rotation=0.5)
        half = so3.exp(np.radians(0.5 * degrees) * axis)
        assert rel_err(out, (inner - o) @ half.T + o) <= 1e-6, degrees


@pytest.mark.parametrize("method", ["mvc", "green"])
def test_frames_over_several_column_blocks(rng, method):
    """The coordinates are stored in blocks of ``COLUMN_BLOCK`` points; binding chunks of 300
    points straddle the block edges. Every point, the last partial block's included, gets its
    own coordinates' frame (a point written into a neighbour's column would be off by the
    distance between them, far beyond the float32 tolerance)."""
    n = 2 * cage.COLUMN_BLOCK + 700
    points = rng.uniform(-0.4, 0.4, size=(n, 3))
    b = cage.bind(points, CAGE_V, CAGE_F, method, chunk_size=300)
    V = bend(CAGE_V, 1.0)
    assert rel_err(b.evaluate(V), float64_frame(b, V)) <= FLOAT32_RTOL
    assert rel_err(float64_frame(b, CAGE_V), points) <= 1e-13


@pytest.mark.parametrize("workers", [1, 2])
def test_logexp_frames_over_several_point_blocks(rng, monkeypatch, workers):
    """A log-exp frame blends and exponentiates the points group by group of weight blocks
    (each dense over its own faces, the points in spatial order), the groups shared out among
    the threads. Each point's result depends on its own weights only, so every point of a
    many-block binding must get what a binding of that point alone gives, with per-face
    strengths and with faces turned inside out (the mean value fallback), to rounding: a
    point given a neighbour's weights, faces or total, or put back in another's place, would
    be off by the distance between them."""
    monkeypatch.setattr(cage, "_WEIGHT_BLOCK", 64)
    monkeypatch.setattr(cage, "_FRAME_GROUP", 200)  # 12 groups of 3 blocks
    monkeypatch.setattr(cage, "thread_count", lambda: workers)
    points = rng.uniform(-0.4, 0.4, size=(2300, 3))
    b = cage.bind(points, CAGE_V, CAGE_F, "logexp", chunk_size=300)
    assert b._face_weights.n_blocks >= 30 and len(b._groups) >= 10
    assert max(v.shape[0] for v in b._face_weights.values) == 64
    few = rng.choice(len(points), size=40, replace=False)
    alone = cage.bind(points[few], CAGE_V, CAGE_F, "logexp")
    stretch = rng.uniform(0.0, 1.5, size=len(CAGE_F))
    inverted = CAGE_V.copy()
    k = np.argmin(np.linalg.norm(inverted - [0.5, 0.45, 1.1], axis=1))
    inverted[k] = [0.5, 0.45, -1.5]  # its faces turn inside out
    for V, strengths in ((bend(CAGE_V), {}), (bend(CAGE_V), {"stretch": stretch}),
                         (inverted, {})):
        whole = b.evaluate(V, **strengths)
        assert rel_err(whole[few], alone.evaluate(V, **strengths)) <= 1e-12
    assert b.last_warnings  # the inverted pose went through the fallback


@pytest.mark.parametrize("method", ["mvc", "green"])
def test_a_frame_leaves_earlier_frames_alone_and_threads_agree(bindings, method):
    """The mean value and Green frames keep their two (3, n) products between frames (issue
    15: made afresh they cost page faults). A returned frame is the caller's: a later frame
    does not change it, and frames asked for from two threads at once are the frames asked for
    one at a time."""
    import threading

    binding = bindings[method]
    poses = [bend(CAGE_V, a) for a in (0.3, 1.0, 2.5, 0.7)]
    alone = [binding.evaluate(V) for V in poses]
    kept = [a.copy() for a in alone]
    binding.evaluate(bend(CAGE_V, 1.7))
    for a, k in zip(alone, kept):
        np.testing.assert_array_equal(a, k)
    got = [[None] * len(poses) for _ in range(2)]

    def run(slot):
        for _ in range(20):
            for i, V in enumerate(poses):
                got[slot][i] = binding.evaluate(V)

    threads = [threading.Thread(target=run, args=(s,)) for s in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for slot in got:
        for g, k in zip(slot, kept):
            np.testing.assert_array_equal(g, k)

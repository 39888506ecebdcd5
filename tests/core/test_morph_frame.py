"""The per-frame path of the morph (issue 15): work arrays kept between frames, only the keys
that are on read by the N-way blend.

Large meshes (from ``morph._FLOAT32_FACES`` faces) compute a frame in work arrays that each
part of the faces keeps between frames. What users rely on: a frame never changes what an
earlier frame returned, frames asked for from two threads at once are the frames asked for one
at a time, and a blend key at weight 0 changes nothing.
"""

import threading

import numpy as np
import pytest

import morph_meshes as mm
from core import morph

# Positions of the same frame by the same code path agree to rounding; the tolerance only
# allows for a different order of the same float32 sums (measured 0 here).
SAME_TOL = 1e-7


def twisted_bent_tube(around=64, along=160):
    """A capped tube twisted 200 deg about its axis, then bent 150 deg: every face turns and
    tilts. 64 x 160 gives more faces than the float32, two-part threshold."""
    V, F = mm.capped_tube(radius=0.5, length=4.0, around=around, along=along)
    th = np.radians(200.0) * V[:, 0] / 4.0
    T = V.copy()
    T[:, 1] = np.cos(th) * V[:, 1] - np.sin(th) * V[:, 2]
    T[:, 2] = np.sin(th) * V[:, 1] + np.cos(th) * V[:, 2]
    return V, mm.bend(T, np.radians(150.0), 4.0), F


def size_of(*poses):
    return float(np.linalg.norm(np.ptp(np.vstack(poses), axis=0)))


@pytest.fixture(scope="module")
def tube():
    V, T, F = twisted_bent_tube()
    assert len(F) >= max(morph._FLOAT32_FACES, morph._PARALLEL_FACES)
    return V, T, F


@pytest.mark.parametrize("interpolation", morph.INTERPOLATIONS)
def test_a_frame_leaves_the_results_of_earlier_frames_alone(tube, interpolation):
    V, T, F = tube
    plan = morph.bind(V, T, F, interpolation=interpolation)
    first, first_rhs = plan.evaluate(0.3), plan.rhs(0.3)
    kept, kept_rhs = first.copy(), first_rhs.copy()
    later = plan.evaluate(0.8)
    plan.rhs(1.2)
    np.testing.assert_array_equal(first, kept)
    np.testing.assert_array_equal(first_rhs, kept_rhs)
    assert np.abs(later - first).max() > 0.05 * size_of(V, T)  # the frames differ
    np.testing.assert_array_equal(plan.evaluate(0.3), kept)  # and repeat exactly


def test_frames_from_two_threads_are_the_frames_one_at_a_time(tube):
    V, T, F = tube
    plan = morph.bind(V, T, F)
    times = np.linspace(-0.2, 1.2, 8)
    alone = [plan.evaluate(t) for t in times]
    together = [None] * len(times)

    def run(indices):
        for i in indices:
            together[i] = plan.evaluate(times[i])

    threads = [threading.Thread(target=run, args=(range(k, len(times), 2),)) for k in (0, 1)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    scale = size_of(V, T)
    for t, a, b in zip(times, alone, together):
        assert np.abs(a - b).max() <= SAME_TOL * scale, t


@pytest.mark.parametrize("weights", [(0.6, 0.0, 0.7), (1.0, 0.0, 0.0), (0.0, 0.0, 0.5),
                                     (0.5, 0.0, 0.5), (0.0, 0.0, 0.0)])
def test_a_blend_key_at_weight_zero_changes_nothing(tube, weights):
    """Three keys with the middle one off blend as the two others alone: the blend reads
    only the keys that are on (in their order), so a rig's many keys at 0 cost nothing and
    change nothing."""
    V, T, F = tube
    swollen = V * [1.0, 1.6, 1.6]
    waved = V + 0.15 * np.sin(2.0 * V[:, [2, 0, 1]])
    three = morph.bind_blend(V, [T, swollen, waved], F)
    two = morph.bind_blend(V, [T, waved], F)
    got = three.evaluate(weights)
    expected = two.evaluate((weights[0], weights[2]))
    assert np.abs(got - expected).max() <= SAME_TOL * size_of(V, T, waved)
    if weights == (0.0, 0.0, 0.0):
        assert np.abs(got - V).max() <= SAME_TOL * size_of(V)


# The float32 frame of a tiny mesh against the same mesh at unit scale: measured 4e-8 .. 6e-8 of
# the size for the blend (it was 9e-2 before the in-plane stretch test was formed in ratios),
# the two-key morph alike; 1e-6 is the morph's shape tolerance (SHAPE_TOL of test_morph.py).
SCALE_TOL = 1e-6


@pytest.mark.parametrize("scale", [1e-4, 1e3])
def test_frames_of_tiny_and_huge_meshes_are_the_frames_at_unit_scale(tube, scale):
    """Edges of 2.5e-6 .. 5e-6 units (a 0.4 mm tube) and of 25 .. 50 units: the float32
    products of both the blend's stretch test and the morph keep their accuracy."""
    V, T, F = tube
    keys = [T, V * [1.0, 1.6, 1.6]]
    size = size_of(V, T, keys[1])
    unit = morph.bind_blend(V, keys, F)
    scaled = morph.bind_blend(V * scale, [k * scale for k in keys], F)
    for w in ((0.5, 0.5), (1.0, 1.0), (0.8, 0.0)):
        err = np.abs(scaled.evaluate(w) / scale - unit.evaluate(w)).max()
        assert err <= SCALE_TOL * size, (w, err / size)
    unit, scaled = morph.bind(V, T, F), morph.bind(V * scale, T * scale, F)
    for t in (0.3, 0.7):
        err = np.abs(scaled.evaluate(t) / scale - unit.evaluate(t)).max()
        assert err <= SCALE_TOL * size, (t, err / size)

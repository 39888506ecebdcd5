"""The share rule of N-way blends with keys on together (issue 10): where the linear sum of
the shapes leaves the band of its inputs, the blend takes the rotation-aware map, and that
mistrust is spread over the face graph before it is used.

A share that jumps from 0 to 1 across an edge puts maps of two kinds side by side, the linear
sum's on one face and the rotation-aware one on the next: on the ICT facial rig that seam was
where blends of mouth and jaw shapes left up to 52 edges more than 50 % out of band (all 351
pairs within the goal now; `tests/data` checks the hardest). What must hold on any mesh: a
mistrust spread is smooth across edges, stays exactly full where a whole region is
untrusted (the rigid turn of two keys that turn one way), and vanishes far from any
untrusted face.
"""

import numpy as np

import morph_meshes as mm
from core import mesh, morph


def sheet():
    """A 4 x 4 sheet of 40 x 40 cells (3200 triangles)."""
    return mm.grid(40, 40, size_x=4.0, size_y=4.0)


def test_spread_mistrust_is_smooth_across_edges():
    V, F = sheet()
    centroids = V[F].mean(axis=1)
    # A disc of untrusted faces in a trusted sheet: the share jumps 0 -> 1 at its rim.
    mistrust = (np.linalg.norm(centroids[:, :2] - 2.0, axis=1) < 0.5).astype(np.float64)
    spread = morph._FaceSpread(F)(mistrust)
    pairs = mesh.face_adjacency(F)
    jump = np.abs(spread[pairs[:, 0]] - spread[pairs[:, 1]]).max()
    # 4 rounds of vertex means over a disc 5 cells wide: measured 0.151 across an edge (1.0
    # before the spread; 0.185 with 12 rounds of face-neighbour means, the first spread); the
    # bound leaves room for other triangulations of the sheet.
    assert jump <= 0.25, jump
    assert spread.max() <= 1.0 + 1e-12 and spread.min() >= 0.0


def test_spread_keeps_a_uniform_mistrust_and_leaves_far_faces_alone():
    V, F = sheet()
    ones = morph._FaceSpread(F)(np.ones(len(F)))
    np.testing.assert_allclose(ones, 1.0, rtol=0, atol=1e-12)
    centroids = V[F].mean(axis=1)
    corner = (centroids[:, 0] < 0.3) & (centroids[:, 1] < 0.3)
    spread = morph._FaceSpread(F)(corner.astype(np.float64))
    # The spread reaches 4 vertex rings past the corner's faces (to 0.77 of the 4 units
    # across, measured): the far corner lies well beyond.
    far = np.linalg.norm(centroids[:, :2] - 4.0, axis=1) < 1.0
    assert far.sum() > 100
    assert np.all(spread[far] == 0.0)


def test_share_is_full_where_the_linear_sum_is_untrusted_and_follows_added_weight():
    mistrust = np.array([0.0, 0.5, 1.0])
    turns = np.zeros((2, 3))
    np.testing.assert_allclose(morph._turned_share(1.0, mistrust, turns),
                               [0.0, 0.5 ** morph._MISTRUST_POWER, 1.0])
    # Half a key added on top: half the linear sum's part at most.
    np.testing.assert_allclose(morph._turned_share(0.5, mistrust, turns)[[0, 2]], [0.5, 1.0])
    # A key that turns a face a whole turn keeps the rotation-aware map there.
    turns[1, 0] = np.radians(360.0)
    assert morph._turned_share(1.0, mistrust, turns)[0] == 1.0


def test_a_part_spreads_over_its_faces_and_those_within_reach_as_the_whole_mesh_does(rng):
    """Each part of a large blend spreads the mistrust on its own thread, over its faces and
    the other part's faces within reach (``_FaceSpread.around``): its own faces
    get the whole mesh's values, for any split of the faces."""
    V, F = sheet()
    spread = morph._FaceSpread(F)
    x = rng.uniform(size=len(F)) ** 4
    whole = spread(x)
    halves = morph._halves_in_space(V, F)
    for own in halves + [np.flatnonzero(rng.uniform(size=len(F)) < 0.5)]:
        ghost = spread.around(own)
        assert not np.isin(ghost, own).any()
        local = spread.restricted(own, ghost)(np.concatenate([x[own], x[ghost]]))
        np.testing.assert_allclose(local, whole[own], rtol=0, atol=1e-14)
    # Split in space, a half of the sheet reaches only a band of the other half: measured
    # 12.5 % of the faces (5 vertex rings of the 40 across), against all of them for a split
    # that interleaves the faces.
    assert max(len(spread.around(h)) for h in halves) <= 0.2 * len(F)
    assert len(spread.around(np.arange(0, len(F), 2))) == len(F) // 2

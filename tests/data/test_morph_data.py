"""The morph on real scanned and sculpted poses (issue 10's goals), beside Blender's linear
blend of the same pair; skipped where ``../shared/data`` is missing.

Per pair (rest -> pose) at t = 1/2: the share of edges more than 10 % out of the band of their
key lengths at most the linear blend's + 0.5 points, and the count more than 50 % out at most
twice the linear blend's + 10.
"""

import numpy as np
import pytest

from realdata import load
from core import mesh, morph


def measure(S, T, F, X):
    excess = mesh.edge_band_excess((S, T), X, F)
    return 100.0 * np.mean(excess > 0.1), int(np.count_nonzero(excess > 0.5))


def check_pair(S, T, F):
    share, count = measure(S, T, F, morph.bind(S, T, F).evaluate(0.5))
    lin_share, lin_count = measure(S, T, F, 0.5 * (S + T))
    assert share <= lin_share + 0.5 and count <= 2 * lin_count + 10, (
        f"morph {share:.2f} % / {count}, linear {lin_share:.2f} % / {lin_count}")
    return share


@pytest.mark.parametrize("pose", range(1, 9))
@pytest.mark.parametrize("name", ["cat-poses", "lion-poses"])
def test_animal_poses(name, pose):
    V, F, _ = load(name)
    check_pair(V[0], V[pose], F)


@pytest.mark.parametrize("pose", range(1, 6))
def test_collapsing_horse_stays_within_five_percent(pose):
    V, F, _ = load("horse-collapse")
    assert check_pair(V[0], V[pose], F) <= 5.0


@pytest.mark.parametrize("pose", [3, 6, 9])
def test_galloping_elephant_keeps_its_win(pose):
    V, F, _ = load("elephant-gallop")
    assert check_pair(V[0], V[pose], F) <= 0.3


@pytest.mark.parametrize("shape", ["PupilDilate_L", "PupilDilate_R", "jawOpen", "mouthClose",
                                   "eyeBlink_L", "mouthSmile_R"])
def test_facial_rig_shapes(shape):
    V, F, archive = load("ict-face")
    names = [str(n) for n in archive["names"]]
    check_pair(V[0], V[names.index(shape)], F)


# N-way on the facial rig (issue 10's goal): mouth and jaw shapes on together at weights
# (1, 1), at most 10 edges more than 50 % and at most 0.5 % of edges more than 10 % outside
# the band of every input (the basis, both shapes) and of the linear sum. These are the pairs
# that were over the goal or nearest to it over all 351 pairs (mouthClose is sculpted as a
# correction on top of jawOpen); the whole table is `issues show 10`'s note.
NWAY_PAIRS = [("mouthClose", "mouthShrugLower"), ("jawOpen", "mouthClose"),
              ("jawForward", "mouthRollUpper"), ("mouthClose", "mouthLeft"),
              ("mouthClose", "mouthRight"), ("jawLeft", "mouthClose"),
              ("jawForward", "mouthClose"), ("mouthRollUpper", "mouthShrugLower"),
              ("mouthClose", "mouthPucker"), ("jawLeft", "jawRight"), ("jawForward", "jawOpen"),
              ("mouthSmile_L", "mouthSmile_R")]


@pytest.fixture(scope="module")
def facial_blend():
    V, F, archive = load("ict-face")
    names = [str(n) for n in archive["names"]]
    used = sorted({names.index(s) for pair in NWAY_PAIRS for s in pair})
    plan = morph.bind_blend(V[0], V[used], F)
    return V, F, names, used, plan


@pytest.mark.parametrize("pair", NWAY_PAIRS, ids=lambda p: "+".join(p))
def test_facial_rig_shapes_on_together(facial_blend, pair):
    V, F, names, used, plan = facial_blend
    a, b = (used.index(names.index(s)) for s in pair)
    w = np.zeros(len(used))
    w[[a, b]] = 1.0
    X = plan.evaluate(w)
    basis, A, B = V[0], V[used[a]], V[used[b]]
    excess = mesh.edge_band_excess((basis, A, B, A + B - basis), X, F)
    share, count = 100.0 * np.mean(excess > 0.1), int(np.count_nonzero(excess > 0.5))
    assert count <= 10 and share <= 0.5, f"{share:.3f} % / {count} edges"

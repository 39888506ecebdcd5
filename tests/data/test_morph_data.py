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

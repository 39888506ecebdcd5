"""core.cage on an artist cage: the Cyberware horse (48,485 vertices) in its 51-vertex cage,
with the cage's 4 artist deformations (../shared/data/cage-horse.npz, from Ju, Schaefer and
Warren 2005). The data is not part of the repository: these tests are skipped without it."""

from pathlib import Path

import numpy as np
import pytest

from cage_meshes import random_affine, rel_err
from core import cage, cage_make, mesh

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "cage-horse.npz"
# The requirement for affine precision: relative to the size of the moved points.
AFFINE_RTOL = 1e-9
# The goal: log-exp volume within 0.1 of mean value's on each artist deformation
# (measured 0.001, 0.004, 0.010, 0.069).
VOLUME_GAP = 0.1


@pytest.fixture(scope="module")
def horse():
    if not DATA.exists():
        pytest.skip(f"{DATA} is missing (shared data for development, not in the repository)")
    d = np.load(DATA)
    return {k: d[k].astype(np.int64 if k in ("F", "CF") else np.float64) for k in d.files}


@pytest.fixture(scope="module")
def bound(horse):
    return {m: cage.bind(horse["V"], horse["CV"], horse["CF"], m) for m in ("mvc", "logexp")}


def test_horse_is_inside_its_cage(bound):
    assert not bound["logexp"].outside.any()
    assert bound["logexp"].warnings == []


def test_logexp_random_affine_maps_of_the_artist_cage(horse, bound, rng):
    b = bound["logexp"]
    for _ in range(4):
        A, t = random_affine(rng)
        out = b.evaluate(horse["CV"] @ A.T + t)
        assert rel_err(out, horse["V"] @ A.T + t) <= AFFINE_RTOL


@pytest.mark.parametrize("pose", range(4))
def test_logexp_volume_is_near_mean_value_on_artist_deformations(horse, bound, pose):
    rest = mesh.volume(horse["V"], horse["F"])
    cage_pose = horse["D"][pose]
    bound["logexp"].reset_tracking()
    logexp = mesh.volume(bound["logexp"].evaluate(cage_pose), horse["F"]) / rest
    mvc = mesh.volume(bound["mvc"].evaluate(cage_pose), horse["F"]) / rest
    assert bound["logexp"].last_warnings == []
    assert abs(logexp - mvc) <= VOLUME_GAP, (logexp, mvc)


def test_make_cage_around_the_horse_encloses_it_and_binds(horse):
    """Make Cage on the horse (thin legs close together): closed, manifold, every vertex
    inside (mean value inside test of bind), and an affine move of it is reproduced."""
    V = horse["V"]
    CV, CF = cage_make.enclosing_cage(V, horse["F"])
    _, _, notes = cage._check_cage(CV, CF)
    assert notes == [] and cage_make.self_intersections(CV, CF) == 0
    assert cage_make.clearance(CV, CF, V).min() > 0
    b = cage.bind(V[::8], CV, CF, "logexp")
    assert not b.outside.any()
    A = np.diag([1.5, 1.0, 1.0 / 1.5])
    assert rel_err(b.evaluate(CV @ A.T), V[::8] @ A.T) <= AFFINE_RTOL

"""Cages on an artist cage (issue 11's goals): the Cyberware horse (48,485 vertices) in its
51-vertex cage, with the cage's 4 artist deformations (``cage-horse.npz``, from Ju, Schaefer
and Warren 2005); skipped where ``../shared/data`` is missing.

Log-exp: affine maps of the artist cage reproduced to 1e-9 of the size; on the artist
deformations its volume within 0.1 of mean value's. Make Cage: around the horse (thin legs
close together) a closed cage that encloses it and binds.
"""

import numpy as np
import pytest

from realdata import load
from core import cage, cage_make, mesh

# The requirement for affine precision: relative to the size of the moved points.
AFFINE_RTOL = 1e-9
# The goal: log-exp volume within 0.1 of mean value's on each artist deformation
# (measured 0.001, 0.004, 0.010, 0.069; before the tetrahedron maps up to 0.233).
VOLUME_GAP = 0.1


@pytest.fixture(scope="module")
def horse():
    V, F, archive = load("cage-horse")
    return {"V": V, "F": F, "CV": archive["CV"].astype(np.float64),
            "CF": archive["CF"].astype(np.int64), "D": archive["D"].astype(np.float64)}


@pytest.fixture(scope="module")
def bound(horse):
    return {m: cage.bind(horse["V"], horse["CV"], horse["CF"], m) for m in ("mvc", "logexp")}


def affine_error(actual, expected):
    return float(np.abs(actual - expected).max() / np.linalg.norm(np.ptp(expected, axis=0)))


def stretching_map(rng):
    """A random map with det > 0 and singular values 2, 1, 1/2 (not a similarity)."""
    Q1, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q2, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    A = Q1 @ np.diag([2.0, 1.0, 0.5]) @ Q2.T
    return A * np.sign(np.linalg.det(A)), rng.normal(size=3)


def test_horse_is_inside_its_cage(bound):
    assert not bound["logexp"].outside.any()
    assert bound["logexp"].warnings == []


def test_logexp_random_affine_maps_of_the_artist_cage(horse, bound):
    rng = np.random.default_rng(11)
    b = bound["logexp"]
    for _ in range(4):
        A, t = stretching_map(rng)
        out = b.evaluate(horse["CV"] @ A.T + t)
        assert affine_error(out, horse["V"] @ A.T + t) <= AFFINE_RTOL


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
    V = horse["V"]
    CV, CF = cage_make.enclosing_cage(V, horse["F"])
    _, _, notes = cage._check_cage(CV, CF)
    assert notes == [] and cage_make.self_intersections(CV, CF) == 0
    assert cage_make.clearance(CV, CF, V).min() > 0
    b = cage.bind(V[::8], CV, CF, "logexp")
    assert not b.outside.any()
    A = np.diag([1.5, 1.0, 1.0 / 1.5])
    assert affine_error(b.evaluate(CV @ A.T), V[::8] @ A.T) <= AFFINE_RTOL

"""The live morph's path table (``MorphPlan.tabulate`` / ``preview``) on real poses and facial
shapes; skipped where ``../shared/data`` is missing.

A viewport frame read from the table is the solved frame to within the table's tolerance
(1e-6 of the mesh's size), on meshes whose faces turn by up to 7.5 rad between the keys (a cat
rolling over) and on the facial rig's small shapes; measured 1.5e-8 to 3.3e-7 with every
interval usable. The generated twin is ``tests/core/test_morph_table.py``.
"""

import numpy as np
import pytest

from realdata import load
from core import morph


def check_table(S, T, F):
    plan = morph.bind(S, T, F)
    table = plan.tabulate()
    assert table is not None and table.usable.all()
    size = float(np.linalg.norm(np.ptp(S, axis=0)))
    for t in np.random.default_rng(1).uniform(0.0, 1.0, 8):
        error = np.abs(plan.preview(t) - plan.evaluate(t)).max() / size
        assert error <= morph.TABLE_TOLERANCE, (t, error)


@pytest.mark.parametrize("name, pose", [("cat-poses", 4), ("cat-poses", 8), ("lion-poses", 4),
                                        ("horse-collapse", 5), ("elephant-gallop", 6)])
def test_animal_poses(name, pose):
    V, F, _ = load(name)
    check_table(V[0], V[pose], F)


@pytest.mark.parametrize("shape", ["jawOpen", "PupilDilate_L", "eyeBlink_L", "mouthClose"])
def test_facial_rig_shapes(shape):
    V, F, archive = load("ict-face")
    names = [str(n) for n in archive["names"]]
    check_table(V[0], V[names.index(shape)], F)

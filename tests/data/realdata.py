"""Loading the real meshes of ``../shared/data`` (beside the repository's folder).

The meshes are research data that never enter the project: every test that loads one is
skipped when the folder or the file is missing, so a clean clone elsewhere runs the generated
suite only.
"""

import os
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DATA = os.path.normpath(os.path.join(REPO, "..", "shared", "data"))
if REPO not in sys.path:
    sys.path.insert(0, REPO)


def load(name):
    """``(V (k, n, 3) float64, F (m, 3) int64, archive)`` of ``<name>.npz``, or skip."""
    path = os.path.join(DATA, name + ".npz")
    if not os.path.isfile(path):
        pytest.skip(f"{path} not found (real meshes live in ../shared/data)")
    archive = np.load(path)
    return archive["V"].astype(np.float64), archive["F"].astype(np.int64), archive

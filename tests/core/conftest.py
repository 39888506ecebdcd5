"""Shared fixtures for the pure-numpy tests of ``core``.

The tests import the package as ``from core import so3``, so the repository root must be on
``sys.path`` whatever directory pytest is started from; the helper module ``sampling`` lives
next to this file.
"""

import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

_HERE = Path(__file__).resolve().parent
_REPO_ROOT = _HERE.parents[1]

for _path in (str(_REPO_ROOT), str(_HERE)):
    if _path not in sys.path:
        sys.path.insert(0, _path)

# The shared checks in sampling.py use plain asserts: have pytest explain their failures too.
pytest.register_assert_rewrite("sampling")


@pytest.fixture
def rng(request):
    """A generator seeded from the test file and test name (parameters included): every test
    draws its own reproducible samples, independent of test order, of the directory pytest
    was started from and of ``PYTHONHASHSEED``."""
    key = f"{request.node.path.name}::{request.node.name}"
    seed = zlib.crc32(key.encode("utf-8"))
    return np.random.default_rng(seed)

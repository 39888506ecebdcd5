"""Input coercion shared by the core modules: one place that turns user input into float64
arrays of the expected trailing shape, or raises ``ValueError`` saying what was expected."""

import numpy as np


def _shape_text(trailing):
    inner = ", ".join(str(d) for d in trailing)
    return "(..., " + inner + ")" if trailing else "(...)"


def batch(x, trailing, name="input"):
    """Return ``x`` as a float64 array whose last axes equal ``trailing``.

    Raises ValueError naming the expected shape when the trailing axes differ, and when any
    value is NaN or infinite.
    """
    arr = np.asarray(x, dtype=np.float64)
    trailing = tuple(trailing)
    k = len(trailing)
    if arr.ndim < k or tuple(arr.shape[arr.ndim - k:]) != trailing:
        raise ValueError(
            f"{name}: expected shape {_shape_text(trailing)}, got {tuple(arr.shape)}"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains NaN or infinite values (first at index {tuple(bad)})")
    return arr


def square(x, sizes, name="input"):
    """Return ``x`` as a float64 batch of n x n matrices with n in ``sizes``."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != arr.shape[-2] or arr.shape[-1] not in sizes:
        options = " or ".join(_shape_text((n, n)) for n in sizes)
        raise ValueError(f"{name}: expected shape {options}, got {tuple(arr.shape)}")
    return batch(arr, arr.shape[-2:], name)


def scalar_batch(t, name="t"):
    """Return ``t`` as a float64 array (any shape), rejecting non-finite values."""
    arr = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def sinc(x):
    """sin(x)/x, exact at 0 and accurate near it (numpy's sinc is normalised by pi)."""
    return np.sinc(np.asarray(x) / np.pi)

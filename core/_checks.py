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
        raise ValueError(f"{name}: contains NaN or infinite values (first at "
                         f"{place(bad, arr.ndim - k, trailing)})")
    return arr


def place(index, leading, trailing):
    """Words for an element's place, in plain numbers: "vertex 5" in an (n, 3) array of
    positions, "entry 2" or "entry (2, 1)" elsewhere."""
    index = [int(i) for i in index]
    if leading == 1 and tuple(trailing) == (3,):
        return f"vertex {index[0]}"
    where = index[:leading] if leading else index
    return "entry " + (str(where[0]) if len(where) == 1 else
                       "(" + ", ".join(str(i) for i in where) + ")")


def finite_result(X, what, fix="use a value closer to the 0..1 range"):
    """``X`` unchanged, or ValueError saying that ``what`` (e.g. "factor 1000") gives
    positions too large for numbers to hold, and ``fix``: the result is never written as NaN
    or inf."""
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{what} carries the shape beyond what numbers can hold (infinite "
                         f"positions); {fix}")
    return X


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


def det(A):
    """Determinants of a batch of square matrices, (..., n, n) -> (...).

    2 x 2 and 3 x 3 use the cofactor expansion (vectorised: measured 6x faster than
    ``np.linalg.det``'s batched LU on 200k matrices); larger sizes use ``np.linalg.det``.
    """
    n = A.shape[-1]
    if n == 3:
        a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
        d, e, f = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
        g, h, i = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
        return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if n == 2:
        return A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    return np.linalg.det(A)


def inv(A):
    """Inverses of a batch of square matrices, (..., n, n) -> (..., n, n).

    3 x 3 uses the adjugate (rows are cross products of columns, over the determinant):
    vectorised, measured twice as fast as ``np.linalg.inv``'s batched LU on 200k matrices,
    and as accurate for the well-conditioned frames it serves. Singular inputs give inf or
    NaN, as ``np.linalg.inv`` would raise; callers mask degenerate faces first.
    """
    if A.shape[-1] != 3:
        return np.linalg.inv(A)
    c0, c1, c2 = A[..., :, 0], A[..., :, 1], A[..., :, 2]
    rows = np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=-2)
    det_ = np.einsum("...i,...i->...", c0, rows[..., 0, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        return rows / det_[..., None, None]



# Items per block in ``by_blocks``: large enough that numpy's per-call cost vanishes, small
# enough that a function's temporaries stay a few MB (the 1M-vertex tube has 2M faces).
BLOCK = 1 << 17


def by_blocks(fn, x, trailing, out=None):
    """``fn(x)`` for a function that treats the items along the first axis of ``x``
    independently, evaluated over blocks of ``BLOCK`` items into one float64 array
    ``(len(x),) + trailing``: the same values, with the temporaries of one block at a time.
    ``out``: a float64 array of that shape to write them into (memory the caller has done
    with; ``fn`` must not read it)."""
    if out is not None:
        if out.shape != (len(x),) + tuple(trailing) or out.dtype != np.float64:
            raise ValueError(f"out: expected a float64 array of shape "
                             f"{(len(x),) + tuple(trailing)}, got {out.dtype} {out.shape}")
    elif len(x) <= BLOCK:
        return fn(x)
    else:
        out = np.empty((len(x),) + tuple(trailing))
    for lo in range(0, len(x), BLOCK):
        out[lo:lo + BLOCK] = fn(x[lo:lo + BLOCK])
    return out

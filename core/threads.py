"""The one thread policy of the core.

numpy's array loops, scipy's sparse products and LAPACK's SVD release the GIL, so a second
thread pays when it gets large, few array operations: half the faces of a frame, a chunk of
cage points, a factorisation beside a bind's SVD. All of them share one pool whose size is
decided here: ``set_count`` (the add-on preference), else ``LOGEXP_THREADS`` in the
environment, else ``min(2, cores)`` (more threads measured no faster on the per-frame work,
which is bound by memory).
"""

import contextlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

_pool = None
_chosen = None


def set_count(n):
    """Use ``n`` worker threads from now on; 0 or None returns to ``LOGEXP_THREADS`` or the
    automatic count. The shared pool is rebuilt at its next use (work already submitted
    finishes on the old one)."""
    global _chosen, _pool
    if n is not None and (int(n) != n or n < 0):
        raise ValueError(f"threads: expected a whole number >= 0 (0: automatic), got {n!r}")
    _chosen = int(n) if n else None
    if _pool is not None:
        _pool.shutdown(wait=False)
        _pool = None


def count():
    """Worker threads the tools may use (at least 1)."""
    if _chosen is not None:
        return _chosen
    value = os.environ.get("LOGEXP_THREADS", "")
    if value.strip().isdigit() and int(value) > 0:
        return int(value)
    return max(1, min(2, os.cpu_count() or 1))


def pool():
    """The shared executor (created on first use; its workers are daemon-like and idle)."""
    global _pool
    if _pool is None:
        # One more worker than count(): a background factorisation may occupy one while a
        # frame's halves run on the others.
        _pool = ThreadPoolExecutor(max_workers=count() + 1, thread_name_prefix="logexp")
    return _pool


def map_chunks(func, n, chunk_size, threads=None, progress=None):
    """Call ``func(start, stop)`` over chunks of ``range(n)`` on up to ``threads`` threads
    (default ``count()``), at most ``2 * threads`` chunks in flight so memory stays bounded;
    ``progress(fraction)`` after each chunk, from the calling thread. On more than one
    thread, BLAS is held to one thread of its own while the chunks run."""
    bounds = [(s, min(s + chunk_size, n)) for s in range(0, n, chunk_size)]
    threads = count() if threads is None else int(threads)
    done = 0

    def finished(size):
        nonlocal done
        done += size
        if progress is not None:
            progress(done / n)

    if threads <= 1 or len(bounds) == 1:
        for s, e in bounds:
            func(s, e)
            finished(e - s)
        return
    # Its own executor of exactly ``threads`` workers: a bind asks for that many. The workers
    # are the parallelism, so BLAS runs on one thread beside them (``one_blas_thread``).
    with one_blas_thread(), \
            ThreadPoolExecutor(max_workers=threads, thread_name_prefix="logexp-chunks") as executor:
        pending = []
        for s, e in bounds:
            pending.append((executor.submit(func, s, e), e - s))
            if len(pending) >= 2 * threads:
                future, size = pending.pop(0)
                future.result()
                finished(size)
        for future, size in pending:
            future.result()
            finished(size)


@contextlib.contextmanager
def one_blas_thread():
    """BLAS and LAPACK on one thread inside the block, for work whose parallelism is our own
    workers (``map_chunks``): OpenBLAS's threads beside them, or called from two workers at
    once, measured up to twice the CPU time for the same products. Process-wide while any
    such block runs: nested or overlapping blocks (two binds on two threads) share one limit,
    restored when the last of them ends (each restoring what it found left BLAS on one
    thread for good when they overlapped). Needs the threadpoolctl package (bundled with the
    extension), and does nothing without it."""
    global _blas_depth, _blas_restore
    with _blas_lock:
        if _blas_depth == 0:
            _blas_restore = _limit_blas()
        _blas_depth += 1
    try:
        yield
    finally:
        with _blas_lock:
            _blas_depth -= 1
            if _blas_depth == 0 and _blas_restore is not None:
                restore, _blas_restore = _blas_restore, None
                restore()


_blas_lock = threading.Lock()
_blas_depth = 0
_blas_restore = None


def _limit_blas():
    """Limit BLAS to one thread; returns the call that restores the limits found, or None
    without threadpoolctl."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return None
    return threadpool_limits(1, user_api="blas").restore_original_limits

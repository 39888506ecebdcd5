"""core.threads: the worker count the add-on preference sets wins over the environment; BLAS
held to one thread while our own workers run."""

import pytest

from core import threads


def test_set_count_overrides_the_environment_and_zero_restores_it(monkeypatch):
    monkeypatch.setenv("LOGEXP_THREADS", "5")
    try:
        assert threads.count() == 5
        threads.set_count(3)
        assert threads.count() == 3
        assert threads.pool()._max_workers == 4  # one more for a background factorisation
        threads.set_count(0)
        assert threads.count() == 5
        assert threads.pool()._max_workers == 6
        monkeypatch.delenv("LOGEXP_THREADS")
        threads.set_count(None)
        assert 1 <= threads.count() <= 2
    finally:
        threads.set_count(None)


@pytest.mark.parametrize("bad", [-1, 1.5])
def test_set_count_refuses_what_is_no_count(bad):
    with pytest.raises(ValueError, match="whole number"):
        threads.set_count(bad)


@pytest.fixture
def blas():
    """The thread counts of the loaded BLAS libraries, read anew at each call."""
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def counts():
        return [p["num_threads"] for p in threadpoolctl.threadpool_info()
                if p["user_api"] == "blas"]

    if not counts():
        pytest.skip("no BLAS library that threadpoolctl knows is loaded")
    return counts


def test_one_blas_thread_limits_and_restores(blas):
    before = blas()
    with threads.one_blas_thread():
        assert blas() == [1] * len(before)
    assert blas() == before


def test_overlapping_blas_limits_restore_once_the_last_one_ends(blas):
    # A block inside another (nested), and two that overlap without nesting (two binds on two
    # threads, the first ending first): the limit holds until the last one ends, and then
    # the threads are as they were, not left at 1.
    before = blas()
    with threads.one_blas_thread():
        with threads.one_blas_thread():
            assert blas() == [1] * len(before)
        assert blas() == [1] * len(before)
    assert blas() == before
    first, second = threads.one_blas_thread(), threads.one_blas_thread()
    first.__enter__()
    second.__enter__()
    first.__exit__(None, None, None)
    assert blas() == [1] * len(before)
    second.__exit__(None, None, None)
    assert blas() == before

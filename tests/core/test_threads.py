"""core.threads: the worker count the add-on preference sets wins over the environment."""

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

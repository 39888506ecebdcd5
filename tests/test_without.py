"""tests/without.py: LOGEXP_WITHOUT makes packages unimportable, in a fresh interpreter."""

import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PROBE = ("import importlib.util, sys; sys.path.insert(0, {here!r}); import without; "
         "print(sorted(without.install()))\n"
         "for name in ('cholespy', 'igl', 'scipy'):\n"
         "    try:\n"
         "        __import__(name); print(name, 'ok')\n"
         "    except ImportError as err: print(name, 'blocked')\n")


def probe(value):
    env = dict(os.environ, LOGEXP_WITHOUT=value)
    out = subprocess.run([sys.executable, "-c", PROBE.format(here=HERE)], env=env,
                         capture_output=True, text=True, check=True).stdout.split("\n")
    return out[0], {line.split()[0]: line.split()[1] for line in out[1:] if line}


def test_blocks_what_it_names_and_nothing_else():
    blocked, state = probe("cholespy")
    assert blocked == "['cholespy']" and state == {"cholespy": "blocked", "igl": "ok",
                                                   "scipy": "ok"}
    blocked, state = probe("libigl")
    assert blocked == "['igl']" and state == {"cholespy": "ok", "igl": "blocked", "scipy": "ok"}
    _, state = probe("cholespy, libigl")
    assert state == {"cholespy": "blocked", "igl": "blocked", "scipy": "ok"}
    _, state = probe("")
    assert state == {"cholespy": "ok", "igl": "ok", "scipy": "ok"}


def test_a_typo_is_an_error_not_a_normal_run():
    sys.path.insert(0, HERE)
    try:
        import without
    finally:
        sys.path.remove(HERE)
    with pytest.raises(ValueError, match="unknown package.*cholespi"):
        without.blocked_modules("cholespi")

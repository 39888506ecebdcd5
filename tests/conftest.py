"""Collect the repository root as a plain directory, not as a Python package.

The root is the add-on package (it has __init__.py), so pytest would otherwise import it before
the first test, under the name of the folder the repository was cloned into: that fails when the
name is no identifier ("attempted relative import"), and otherwise imports the add-on, and with it
bpy, into the pytest process. Hooks in a conftest only apply below its folder, so the hook is
registered as a global plugin here; this file is loaded before collection starts.
"""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _load_without():
    """tests/without.py, loaded by path: tests/ must not go on sys.path (tests/core would
    then shadow the add-on's core package)."""
    import importlib.util

    path = Path(__file__).resolve().parent / "without.py"
    spec = importlib.util.spec_from_file_location("logexp_without", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


# LOGEXP_WITHOUT=cholespy|libigl: test as on a platform without that wheel (see without.py).
without = _load_without()
BLOCKED = without.install()


class _RootIsADirectory:
    @pytest.hookimpl(tryfirst=True)
    def pytest_collect_directory(self, path, parent):
        if Path(path).resolve() == ROOT:
            return pytest.Dir.from_parent(parent, path=Path(path))
        return None


def pytest_report_header(config):
    if BLOCKED:
        return "LOGEXP_WITHOUT: {} made unimportable".format(", ".join(sorted(BLOCKED)))
    return None


def pytest_configure(config):
    if not config.pluginmanager.has_plugin("logexp-root-is-a-directory"):
        config.pluginmanager.register(_RootIsADirectory(), "logexp-root-is-a-directory")

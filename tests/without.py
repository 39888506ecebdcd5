"""Run the tests as on a platform without some bundled package: ``LOGEXP_WITHOUT=cholespy`` or
``LOGEXP_WITHOUT=libigl`` or ``threadpoolctl`` (comma-separated for several) makes them
unimportable.

Loaded by tests/conftest.py for the pytest process and by blender/harness.py for each Blender
process, before anything imports the packages. A meta-path finder placed first answers
ModuleNotFoundError for the blocked top-level modules, as a missing wheel would.
Standard library only.
"""

from __future__ import annotations

import importlib.abc
import os
import sys

# Distribution names as users know them -> the module they install.
MODULES = {"cholespy": "cholespy", "libigl": "igl", "igl": "igl", "threadpoolctl": "threadpoolctl"}
ENV = "LOGEXP_WITHOUT"


def blocked_modules(value: str | None = None) -> set[str]:
    """Top-level modules named by ``LOGEXP_WITHOUT`` (or ``value``); ValueError on an unknown
    name, so a typo cannot silently test the normal configuration."""
    value = os.environ.get(ENV, "") if value is None else value
    names = {n.strip().lower() for n in value.split(",") if n.strip()}
    unknown = sorted(names - set(MODULES))
    if unknown:
        raise ValueError("{}: unknown package(s) {}; expected some of {}".format(
            ENV, ", ".join(unknown), ", ".join(sorted(MODULES))))
    return {MODULES[n] for n in names}


class _Blocker(importlib.abc.MetaPathFinder):
    def __init__(self, modules: set[str]):
        self.modules = frozenset(modules)

    def find_spec(self, fullname, path=None, target=None):
        if fullname.partition(".")[0] in self.modules:
            raise ModuleNotFoundError(
                "No module named {!r} ({} blocks it)".format(fullname, ENV), name=fullname)
        return None


def install(value: str | None = None) -> set[str]:
    """Block the modules ``LOGEXP_WITHOUT`` names (once; already imported ones are dropped)."""
    modules = blocked_modules(value)
    if modules and not any(isinstance(f, _Blocker) for f in sys.meta_path):
        for name in list(sys.modules):
            if name.partition(".")[0] in modules:
                del sys.modules[name]
        sys.meta_path.insert(0, _Blocker(modules))
    return modules

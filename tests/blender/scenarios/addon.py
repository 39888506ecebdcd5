"""The one place scenarios reach into the add-on: its package name and internal modules.

Scenarios write `addon.bridge.triangles(mesh)`; the attribute is looked up in INTERNALS and
imported from the enabled add-on on first use, so renaming an internal module is a one-line
change here.
"""

import functools
import importlib

import harness

NAME = harness.ADDON_MODULE  # "bl_ext.user_default.logexp_deform"

INTERNALS = {
    "bridge": "operators.bridge",
    "cage_live": "operators.cage_live",
    "edit_live": "operators.edit_live",
    "morph_live": "operators.morph_live",
    "jobs": "operators.jobs",
    "preferences": "ui.preferences",
    "cli": "operators.cli",
    "panels": "ui.panels",
    "core_morph": "core.morph",
    "core_cage": "core.cage",
    "core_cage_make": "core.cage_make",
    "poisson": "core.poisson",
    "pointcache": "core.pointcache",
    "solve": "core.solve",
    "threads": "core.threads",
    "menus": "ui.menus",
}


def package():
    """The enabled add-on package itself."""
    return importlib.import_module(NAME)


@functools.cache
def addon_module(dotted: str):
    """The add-on's module `dotted` (e.g. "operators.bridge"), imported once."""
    return importlib.import_module(NAME + "." + dotted)


def __getattr__(name: str):
    if name not in INTERNALS:
        raise AttributeError("the add-on has no internal module called {!r} in "
                             "scenarios/addon.py INTERNALS".format(name))
    return addon_module(INTERNALS[name])

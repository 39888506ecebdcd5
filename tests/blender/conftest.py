"""Fixtures for tests that run Blender (the bpy module) in subprocesses; see harness.py.

The scenarios/ folder holds no test_*.py files: pytest never collects or imports it."""

from __future__ import annotations

import importlib.util
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import harness  # noqa: E402


def pytest_collection_modifyitems(config, items):
    for item in items:
        if str(item.path).startswith(HERE + os.sep):
            item.add_marker(pytest.mark.blender)


@pytest.fixture(scope="session")
def extension_zip() -> str:
    """Path of dist/<id>-<version>-<this platform>.zip; fails (never builds) when it is
    missing or stale."""
    try:
        return harness.find_zip()
    except AssertionError as ex:
        pytest.fail(str(ex), pytrace=False)


@pytest.fixture(scope="session")
def blender(extension_zip, tmp_path_factory) -> harness.Blender:
    """The extension installed from its zip into a private BLENDER_USER_RESOURCES.

    `blender.run("module.function", timeout=300, **params)` calls that scenario of
    scenarios/<module>.py in a fresh bpy process with the add-on enabled and returns the dict
    it returns; `blender.python`, `blender.user_resources`,
    `blender.extension_dir` and `blender.site_packages()` are there for tests that need them.
    """
    if importlib.util.find_spec("bpy") is None:
        pytest.fail("bpy is not installed for {}: run the tests with `make test` or "
                    "`make test-lts`".format(sys.executable), pytrace=False)
    user_resources = tmp_path_factory.mktemp("blender_user_resources")
    return harness.Blender.install(extension_zip, str(user_resources), python=sys.executable)

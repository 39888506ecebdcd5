"""The per-platform zips `make extension` builds: what each one carries; pure Python, no bpy.

A user picks the zip named for their platform; Blender installs its wheels without asking. So
each zip must hold the wheels its platform runs (scipy always; libigl and cholespy where PyPI has
a wheel, else the core's fallbacks serve) for every Python that Blender version range uses, no
wheel of another platform (dead weight of 40-60 MB each), and nothing of the development tree.
"""

from __future__ import annotations

import os
import sys
import zipfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "blender"))

import harness  # noqa: E402  (standard library only at module level)

PLATFORMS = ["linux-x64", "linux-arm64", "windows-x64", "windows-arm64", "macos-arm64",
             "macos-x64"]
# Measured on PyPI with `pip download --platform ...` (see blender_manifest.toml): the
# distributions each platform gets, per Python ("3.11": Blender 4.5 LTS, "3.13": 5.1+).
# threadpoolctl is pure Python: one wheel in every zip.
FULL = {"scipy", "libigl", "cholespy", "threadpoolctl"}
EXPECTED = {
    "linux-x64": {"3.11": FULL, "3.13": FULL},
    "windows-x64": {"3.11": FULL, "3.13": FULL},
    "macos-arm64": {"3.11": FULL, "3.13": FULL},
    "linux-arm64": {"3.11": {"scipy", "libigl", "threadpoolctl"},
                    "3.13": {"scipy", "libigl", "threadpoolctl"}},
    "windows-arm64": {"3.11": {"scipy", "threadpoolctl"}, "3.13": {"scipy", "threadpoolctl"}},
    # Blender 5.x no longer runs on Intel Macs: 4.5 LTS's Python only; the pure wheel counts
    # for 3.13 too, but a macos-x64 Blender never runs 3.13.
    "macos-x64": {"3.11": FULL, "3.13": {"threadpoolctl"}},
}
DEV_TREE = ("tests/", "tools/", "scripts/", "docs/", "requirements/", "dist/", "out/",
            ".venv", ".bench/", ".ci/")
DEV_FILES = ("Makefile", "pyproject.toml", "README.md", ".gitignore")


def pythons(wheel: str) -> set[str]:
    """Python versions (of 3.11 and 3.13) a wheel installs into."""
    py_tag, abi_tag = os.path.basename(wheel)[: -len(".whl")].split("-")[-3:-1]
    if py_tag == "py3":
        return {"3.11", "3.13"}
    tag = int(py_tag[3:])
    if abi_tag == "abi3":
        return {v for v in ("3.11", "3.13") if int(v[2:]) >= tag}
    return {"3.{}".format(tag)} & {"3.11", "3.13"}


def zip_listing(platform: str) -> list[str]:
    path = harness.zip_path(platform)
    if not os.path.isfile(path):
        pytest.fail("{} not found: run `make extension` first".format(
            os.path.relpath(path, ROOT)), pytrace=False)
    with zipfile.ZipFile(path) as zf:
        return zf.namelist()


def test_manifest_names_every_platform():
    assert sorted(harness.manifest()["platforms"]) == sorted(PLATFORMS)


@pytest.mark.parametrize("platform", PLATFORMS)
def test_manifest_wheels_per_platform(platform):
    got: dict[str, set[str]] = {}
    for wheel in harness.platform_wheels(platform):
        dist = os.path.basename(wheel).split("-")[0]
        for py in pythons(wheel):
            got.setdefault(py, set()).add(dist)
    assert got == EXPECTED[platform]
    # One wheel per distribution and Python: Blender would install whichever it met first.
    for py in got:
        dists = [os.path.basename(w).split("-")[0] for w in harness.platform_wheels(platform)
                 if py in pythons(w) and "abi3" not in w]
        assert len(dists) == len(set(dists)), (platform, py, dists)


def test_every_manifest_wheel_belongs_to_one_listed_platform():
    for wheel in harness.manifest()["wheels"]:
        assert harness.wheel_platform(wheel) in PLATFORMS + ["any"], wheel


def test_wheel_platform_reading():
    assert harness.wheel_platform("a-1-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64"
                                  ".whl") == "linux-x64"
    assert harness.wheel_platform("a-1-cp312-abi3-manylinux_2_28_aarch64.whl") == "linux-arm64"
    assert harness.wheel_platform("a-1-cp311-cp311-win_amd64.whl") == "windows-x64"
    assert harness.wheel_platform("a-1-cp311-cp311-win_arm64.whl") == "windows-arm64"
    assert harness.wheel_platform("a-1-cp311-cp311-macosx_12_0_arm64.whl") == "macos-arm64"
    assert harness.wheel_platform("a-1-cp311-cp311-macosx_10_14_x86_64.whl") == "macos-x64"
    assert harness.wheel_platform("a-1-py3-none-any.whl") == "any"
    with pytest.raises(ValueError, match="unknown platform"):
        harness.wheel_platform("a-1-cp311-cp311-freebsd_14_0_amd64.whl")


@pytest.mark.parametrize("platform", PLATFORMS)
def test_zip_carries_exactly_its_platforms_wheels(platform):
    names = zip_listing(platform)
    wheels = sorted(n for n in names if n.endswith(".whl"))
    assert wheels == sorted(w.removeprefix("./") for w in harness.platform_wheels(platform))
    foreign = [w for w in wheels if harness.wheel_platform(w) not in (platform, "any")]
    assert not foreign, "{} carries wheels of other platforms: {}".format(platform, foreign)
    assert not [w for w in wheels if "numpy" in w.lower()], "never bundle numpy"


@pytest.mark.parametrize("platform", PLATFORMS)
def test_zip_has_no_development_files(platform):
    names = zip_listing(platform)
    assert {"blender_manifest.toml", "__init__.py"} <= set(names)
    shipped = [n for n in names if n.startswith(DEV_TREE) or n in DEV_FILES
               or "__pycache__" in n or os.path.basename(n).startswith(".")]
    assert not shipped, "development files in the {} zip: {}".format(platform, shipped[:10])
    top = {n.split("/")[0] for n in names}
    assert top == {"blender_manifest.toml", "__init__.py", "core", "operators", "ui", "wheels"}


@pytest.mark.parametrize("platform", PLATFORMS)
def test_zip_manifest_says_its_platform(platform):
    with zipfile.ZipFile(harness.zip_path(platform)) as zf:
        text = zf.read("blender_manifest.toml").decode("utf-8")
    # The builder appends [build.generated] with the one platform the zip is for.
    assert 'platforms = ["{}"]'.format(platform) in text

"""Checks the Blender test modules share (pytest side; no bpy)."""

import numpy as np


def bbox(points):
    """The diagonal of the points' bounding box: the scale tolerances are relative to."""
    return float(np.linalg.norm(np.ptp(np.asarray(points), axis=0)))


def assert_refused(case, phrase, name=""):
    """`case` ({"ret", "msg"} or a (ret, msg) pair) is a refusal whose message has `phrase`."""
    ret, msg = (case["ret"], case["msg"]) if isinstance(case, dict) else case
    assert ret == ["CANCELLED"], (name, ret, msg)
    assert phrase in msg, (name, msg)


def assert_moved(moved, reference, at_least):
    """Some coordinate of `moved` is more than `at_least` away from `reference` (the rest
    shape, or an earlier frame): a test that compares the add-on with itself must compare
    something that moved."""
    shift = float(np.abs(np.asarray(moved) - np.asarray(reference)).max())
    assert shift > at_least, "moved only {:.3g} from the reference shape (needs > {})".format(
        shift, at_least)

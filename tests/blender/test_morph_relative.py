"""N-way blends honour Relative To: a key sculpted Relative To another key is a correction
composed on top of that key's map (issue 10, row 2), driven through ``bpy.ops`` on a bar
whose second key bends it further on top of the first.

Tolerances: positions read back from Blender are float32 (about 1e-7 of the 4-unit bar), so
live frames match the float64 core to 1e-5 of the bar's size, as in test_morph.py.
"""

import numpy as np

from checks import bbox

F32_TOL = 1e-5


def _shape_error(X, Y):
    """Largest distance after removing the mean: the shape, whatever the placement."""
    X, Y = np.asarray(X), np.asarray(Y)
    return float(np.abs((X - X.mean(0)) - (Y - Y.mean(0))).max())


def test_a_correction_key_composes_on_the_key_it_is_relative_to(blender):
    out = blender.run("morph_relative.correction_on_top",
                      weights=[[1.0, 1.0], [0.5, 0.5], [1.0, 0.5], [0.0, 0.0]])
    assert out["ret"] == ["FINISHED"], out["msg"]
    size = bbox(out["rest"])
    for f in out["frames"]:
        np.testing.assert_allclose(f["live"], f["core"], atol=F32_TOL * size,
                                   err_msg=str(f["weights"]))
    full, half, partial, rest = out["frames"]
    # Both at 1: the correction key's own shape, the bar bent 300 degrees (Blender's linear
    # blend gives it too; float32 read-back only).
    np.testing.assert_allclose(full["live"], full["expected"], atol=F32_TOL * size)
    np.testing.assert_allclose(rest["live"], out["rest"], atol=F32_TOL * size)
    # Both at 0.5 the bar bends half as far (150 degrees) and keeps its shape, closer than the
    # two-key morph of the whole 300-degree bend at its middle; the linear blend of the shown
    # keys folds it. Measured (of the size): (0.5, 0.5) ours 1.4e-3, two-key 5.5e-3, linear
    # 0.56; (1, 0.5) ours 2.8e-4, two-key 3.1e-3, linear 0.19.
    for f in (half, partial):
        ours, whole, linear = (_shape_error(f[k], f["expected"])
                               for k in ("live", "whole", "linear"))
        assert ours <= 0.5 * whole and ours <= 0.01 * linear, (f["weights"], ours, whole,
                                                               linear)


def test_keys_relative_to_each_other_in_a_loop_are_refused(blender):
    out = blender.run("morph_relative.relative_loop_is_refused")
    assert out["ret"] == ["CANCELLED"]
    assert "loop" in out["msg"] and "Relative To the basis" in out["msg"], out["msg"]
    assert out["before"].keys() == out["after"].keys()
    for name, P in out["before"].items():
        np.testing.assert_array_equal(out["after"][name], P)
    assert not any(out["mute"])

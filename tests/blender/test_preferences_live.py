"""The Live Preview Quality preference (issue 14 row 4): Fast, Balanced or Final changes what a
viewport update of an ARAP edit solves, and it is saved with the preferences.

Scenarios: scenarios/preferences_live.py. The live path's own float64 result equals the core
evaluated with the quality's iterations (Fast: 1, Balanced: the object's Live Iterations, 4
here; Final: until converged) to 1e-9; the shape key Blender shows holds it in float32
(F32_TOL, relative to the 8-unit bar, as in test_edit.py).
"""

import numpy as np

from checks import bbox

F32_TOL = 1e-5


def test_live_preview_quality_sets_the_iterations_of_a_live_update(blender):
    out = blender.run("preferences_live.quality_changes_live_updates")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["default"] == "BALANCED"
    runs = out["runs"]
    scale = bbox(out["rest"])
    for quality, run in runs.items():
        assert run["module"] == quality
        cores = {name: np.array(X) for name, X in run["cores"].items()}
        np.testing.assert_allclose(run["live64"], cores[quality], rtol=0, atol=1e-9,
                                   err_msg=quality)
        np.testing.assert_allclose(run["live_key"], cores[quality], rtol=0,
                                   atol=F32_TOL * scale, err_msg=quality)
        # ... and not what another quality solves (else this test could not tell them apart)
        for other, X in cores.items():
            if other != quality:
                assert np.abs(X - cores[quality]).max() > 1e-4 * scale, (quality, other)
    assert runs["FAST"]["shown"] == "live, 1 iteration(s)"
    assert runs["BALANCED"]["shown"] == "live, 4 iteration(s)"
    assert runs["FINAL"]["shown"].startswith("final, converged after")
    assert runs["FINAL"]["core_iterations"] > 4


def test_live_preview_quality_is_saved_with_the_preferences(blender):
    out = blender.run("preferences_live.quality_is_saved_with_the_preferences")
    assert out["saved"] is True
    assert out["in_memory"] == "FAST"
    assert out["read"] == "FINAL" and out["module"] == "FINAL", out

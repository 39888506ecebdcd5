"""Live ARAP updates in Blender: a drag continues from the last update (``warm=True``).

Scenarios: scenarios/edit_live_quality.py. Positions cross Blender as float32: F32_TOL = 1e-5
of the bar's size covers the rounding.
"""

import numpy as np

from checks import bbox

F32_TOL = 1e-5


def test_a_drag_in_the_viewport_continues_like_the_core(blender):
    """Every update of a small-step drag shows what the core's warm updates give for the same
    transforms, handles exactly on their control and anchor at rest; the last one is not the
    cold solve of its transforms (the drag continued) and is nearer to the final shape than
    that cold solve with the same iterations (measured: 1.7 % and 2.8 % of the bar's size)."""
    out = blender.run("edit_live_quality.drag_continues_like_the_core")
    assert out["ret"] == ["FINISHED"], out["msg"]
    rest = np.array(out["rest"])
    scale = bbox(rest)
    top, anchor = out["top"], out["anchor"]
    for live, core, T in zip(out["live"], out["core"], out["T"]):
        live, core, T = np.array(live), np.array(core), np.array(T)
        np.testing.assert_allclose(live, core, atol=F32_TOL * scale)
        np.testing.assert_allclose(live[top], rest[top] @ T[:3, :3].T + T[:3, 3],
                                   atol=F32_TOL * scale)
        np.testing.assert_allclose(live[anchor], rest[anchor], atol=F32_TOL * scale)
    last, cold, final = (np.array(out[k]) for k in ("live", "cold", "final"))
    last = last[-1]
    assert np.abs(last - cold).max() > 100 * F32_TOL * scale
    assert np.abs(last - final).max() < np.abs(cold - final).max()
    assert out["quality"].startswith("live")

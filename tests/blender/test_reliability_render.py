"""Animation renders of the live tools (issue 13, row 1): every frame of
``render.render(animation=True)`` shows that frame's result, equal to a still of the frame.

Scenarios: scenarios/reliability_render.py. Pictures are Workbench renders of 48 x 48 pixels
without anti-aliasing, saved as 8-bit PNG: the animation frame and the still of the same frame
render the same scene, so they must agree to within one 8-bit step (PIXEL_TOL), while two
frames of the animation differ in many pixels by far more (MOVED). The result key read after
each rendered frame agrees with the tool's own evaluation of that frame to F32_TOL of the
object's size (Blender keeps positions as float32).
"""

import numpy as np
import pytest

from checks import bbox

PIXEL_TOL = 1.5 / 255
MOVED = 0.1  # a pixel changed by more than this counts as changed
MIN_CHANGED = 3  # pixels that change from one frame to the next, at least
F32_TOL = 1e-5


def check_render(out):
    assert out["ret"] == ["FINISHED"], out["msg"]
    frames = out["frames"]
    animation = [np.asarray(a) for a in out["animation"]]
    stills = [np.asarray(s) for s in out["stills"]]
    scale = bbox(out["own"][-1])
    for f, key, own in zip(frames, out["animation_keys"], out["own"]):
        np.testing.assert_allclose(key, own, atol=F32_TOL * scale,
                                   err_msg=f"result key after rendering frame {f}")
    for f, key, own in zip(frames, out["still_keys"], out["own"]):
        np.testing.assert_allclose(key, own, atol=F32_TOL * scale,
                                   err_msg=f"result key after rendering the still of frame {f}")
    for i in range(len(frames) - 1):
        changed = int((np.abs(animation[i + 1] - animation[i]).max(axis=-1) > MOVED).sum())
        assert changed >= MIN_CHANGED, (
            f"frames {frames[i]} and {frames[i + 1]} of the animation render differ in only "
            f"{changed} pixels")
    for f, a, s in zip(frames, animation, stills):
        worst = float(np.abs(a - s).max())
        assert worst <= PIXEL_TOL, (
            f"frame {f} of the animation differs from its still by {worst * 255:.0f}/255")


@pytest.mark.parametrize("tool", ["morph", "morph_driven", "morph_blend", "edit", "cage",
                                  "cage_hidden"])
def test_animation_render_shows_every_frame_like_its_still(blender, tmp_path, tool):
    out = blender.run("reliability_render.render", out=str(tmp_path), tool=tool)
    check_render(out)

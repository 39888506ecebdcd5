"""Live morph frames through the bridge's shared write buffer (issue 15).

Scenarios: scenarios/morph_frame.py. Positions are stored by Blender in float32, so a frame
read back from the evaluated mesh agrees with the float64 core to about 1e-7 of the
coordinates; F32_TOL = 1e-5 of the bounding box leaves room, as in test_morph.py.
"""

import numpy as np

from checks import bbox

F32_TOL = 1e-5


def test_objects_of_different_sizes_keep_their_own_frames(blender):
    out = blender.run("morph_frame.objects_of_different_sizes_keep_their_own_frames")
    assert all(ret == ["FINISHED"] for ret, _ in out["rets"]), out["rets"]
    assert out["counts"][0] != out["counts"][1]  # the write buffer changes size every write
    for frame in out["frames"]:
        factors = [row["factor"] for row in frame["objects"]]
        assert factors[0] != factors[1], frame["frame"]  # each object its own factor
        for row in frame["objects"]:
            live, core = np.asarray(row["live"]), np.asarray(row["core"])
            assert live.shape == core.shape
            np.testing.assert_allclose(live, core, atol=F32_TOL * bbox(core),
                                       err_msg=f"frame {frame['frame']}")

"""Transform in-betweens through bpy.ops.logexp.inbetween on generated objects and bones.

Scenarios: scenarios/inbetween.py. Keys are stored as float32 channel values, so rotations
read back from Blender carry errors of a few 1e-7; KEY_TOL = 1e-5 leaves room for that and
for the conversion to Euler angles.
"""

import math

import numpy as np
import pytest
from checks import assert_refused

from core import so3

KEY_TOL = 1e-5


def rotations(sampled, index=0):
    return np.array([frame[index] for frame in sampled["basis"]])[:, :3, :3]


def angle_between(Ra, Rb):
    return np.linalg.norm(so3.log(np.swapaxes(Ra, -1, -2) @ Rb), axis=-1)


def test_euler_keys_become_the_geodesic(blender):
    """Blender's per-channel Euler curves leave the shortest rotation path; the in-betweens
    lie on it, at constant angular speed."""
    out = blender.run("inbetween.euler_keys_become_the_geodesic")
    assert out["ret"] == ["FINISHED"], out["msg"]
    # Only the rotation was animated: location and scale stay unkeyed (float32 channel noise
    # of ~1e-7 must not count as motion).
    assert out["paths"] == ["rotation_euler"]
    R_before, R_after = rotations(out["before"]), rotations(out["after"])
    R0, R1 = R_after[0], R_after[-1]
    omega = so3.log(R0.T @ R1)
    keyed = np.arange(0, 25, 2)  # frames 1, 3, ..., 25 as indices
    t = keyed / 24.0
    geodesic = R0 @ so3.exp(t[:, None] * omega)
    assert angle_between(geodesic, R_after[keyed]).max() < KEY_TOL
    # Constant speed: every two-frame step turns by the same angle.
    steps = angle_between(R_after[keyed[:-1]], R_after[keyed[1:]])
    assert np.ptp(steps) < KEY_TOL
    # The test can fail: Blender's own curves were off the geodesic by degrees at mid-way.
    assert angle_between(geodesic[6], R_before[12]) > math.radians(5)


@pytest.mark.parametrize("turn_deg, end", [(270.0, (4, 0, 1)), (720.0, (0, 0, 2))])
def test_keyed_turns_survive_and_screw_is_uniform(blender, turn_deg, end):
    """A key of 270 deg (or two whole turns) is not read as -90 deg (or no turn), and the
    screw motion advances by the same rigid step between consecutive in-betweens."""
    out = blender.run("inbetween.screw_between_two_keys", turn=turn_deg, end=end, step=3)
    assert out["ret"] == ["FINISHED"], out["msg"]
    z = np.degrees([e[0][2] for e in out["after"]["euler"]])
    expected = np.linspace(0.0, turn_deg, len(z))
    # Keys every 3 of 24 frames: the Euler Z channel itself winds through the whole turn.
    np.testing.assert_allclose(z, expected, atol=1e-3)
    G = np.array([b[0] for b in out["after"]["basis"]])
    rel = np.linalg.inv(G[:-1]) @ G[1:]
    assert np.abs(rel - rel[0]).max() < 1e-4


def test_whole_turns_with_a_sideways_slide_move_straight(blender):
    """Two whole turns plus a sideways move have no screw (its axis would be at infinity):
    the rotation keeps both turns and the location moves on the straight line."""
    out = blender.run("inbetween.screw_between_two_keys", turn=720.0, end=(6, 0, 0), step=4)
    assert out["ret"] == ["FINISHED"], out["msg"]
    z = np.degrees([e[0][2] for e in out["after"]["euler"]])
    np.testing.assert_allclose(z, np.linspace(0, 720, 7), atol=1e-3)
    x = [b[0][0][3] for b in out["after"]["basis"]]
    np.testing.assert_allclose(x, np.linspace(0, 6, 7), atol=KEY_TOL)


def test_scale_moves_log_linearly_with_rotation(blender):
    """Scale 1 -> 4 with a quarter turn: mid-way the scale is 2 (log-linear), not 2.5."""
    out = blender.run("inbetween.scale_with_rotation")
    assert out["ret"] == ["FINISHED"], out["msg"]
    np.testing.assert_allclose(out["scale"], [2.0, 2.0, 2.0], rtol=KEY_TOL)
    assert out["z"] == pytest.approx(math.radians(45), abs=KEY_TOL)
    # Two end keys on 6 channels plus 3 in-betweens (frames 6, 11, 16) on 6 channels.
    assert out["keys"] == 2 * 6 + 3 * 6


def test_pose_bones_slerp_and_unselected_bones_untouched(blender):
    """In Pose Mode the selected bones get in-betweens along the slerp; others get none."""
    out = blender.run("inbetween.pose_bones_slerp")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["lower_after"] == out["lower_before"]
    R = rotations(out["upper"])
    angles = np.degrees(angle_between(R[:1], R))
    np.testing.assert_allclose(angles, [0, 42.5, 85, 127.5, 170], atol=1e-3)
    q = np.array([f[0] for f in out["upper"]["quat"]])
    assert np.all(np.sum(q[:-1] * q[1:], axis=1) > 0)  # one hemisphere, no flips


def test_only_the_selected_slot_of_a_shared_action_is_keyed(blender):
    """Two objects animated by one slotted action: keys go into the selected one's slot."""
    out = blender.run("inbetween.shared_action_slots")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["slots"] == 2
    assert out["after"] == [out["before"][0] + 3 * 3, out["before"][1]]


def test_refusals_report_and_change_nothing(blender):
    out = blender.run("inbetween.refusals_change_nothing")
    words = {
        "no_key_at_end": "no transform key at frame 30",
        "reversed": "must come after start frame",
        "no_room": "lower the step",
        "mirrored": "negative or zero scale",
        "unkeyed": "no transform key at frame 1",
    }
    for name, phrase in words.items():
        assert_refused(out[name], phrase, name)
        assert out[name]["unchanged"], name
    assert out["edit_mode_poll"] is False
    assert out["nothing_selected_poll"] is False
    # Undo needs a window, which headless Blender lacks; the flag is what enables it.
    assert out["undo_flag"] is True


def test_linked_object_is_refused(blender, tmp_path):
    library = str(tmp_path / "library.blend")
    out = blender.run("inbetween.linked_object_is_refused", library=library)
    assert out["library"]
    assert_refused(out, "linked from a library")

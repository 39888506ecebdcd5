"""Transform in-betweens through bpy.ops.logexp.inbetween on generated objects and bones.

Keys are stored as float32 channel values, so rotations read back from Blender carry errors
of a few 1e-7; KEY_TOL = 1e-5 leaves room for that and for the conversion to Euler angles.
"""

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
from core import so3  # noqa: E402

KEY_TOL = 1e-5

# Shared by the tests below: key an object at two frames, optionally run the operator, and
# sample matrix_basis and the rotation channels at every frame.
SETUP = """
import math
from bpy_extras import anim_utils

def key(obj, frame, loc=None, euler=None, quat=None, scale=None):
    if loc is not None:
        obj.location = loc; obj.keyframe_insert("location", frame=frame)
    if euler is not None:
        obj.rotation_euler = [math.radians(a) for a in euler]
        obj.keyframe_insert("rotation_euler", frame=frame)
    if quat is not None:
        obj.rotation_quaternion = quat; obj.keyframe_insert("rotation_quaternion", frame=frame)
    if scale is not None:
        obj.scale = scale; obj.keyframe_insert("scale", frame=frame)

def sample(targets, frames):
    out = {"basis": [], "euler": [], "quat": []}
    scene = bpy.context.scene
    for f in frames:
        scene.frame_set(f)
        out["basis"].append([[list(row) for row in t.matrix_basis] for t in targets])
        out["euler"].append([list(t.rotation_euler) for t in targets])
        out["quat"].append([list(t.rotation_quaternion) for t in targets])
    return out

def key_count(target):
    ad = target.id_data.animation_data
    if ad is None or ad.action is None:
        return 0
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    prefix = "" if isinstance(target, bpy.types.Object) else target.path_from_id()
    return sum(len(fc.keyframe_points) for fc in bag.fcurves if fc.data_path.startswith(prefix))

def run(**kw):
    try:
        return sorted(bpy.ops.logexp.inbetween(**kw)), ""
    except RuntimeError as err:
        return ["CANCELLED"], str(err)
"""


def rotations(sampled, index=0):
    return np.array([frame[index] for frame in sampled["basis"]])[:, :3, :3]


def angle_between(Ra, Rb):
    return np.linalg.norm(so3.log(np.swapaxes(Ra, -1, -2) @ Rb), axis=-1)


def test_euler_keys_become_the_geodesic(blender):
    """Blender's per-channel Euler curves leave the shortest rotation path; the in-betweens
    lie on it, at constant angular speed."""
    code = SETUP + """
obj = make_cube_object("Rod")
key(obj, 1, euler=(0, 0, 0)); key(obj, 25, euler=(90, 0, 120))
frames = list(range(1, 26))
before = sample([obj], frames)
ret, msg = run(frame_start=1, frame_end=25, step=2, method="LOGEXP", timing="LINEAR")
after = sample([obj], frames)
ad = obj.animation_data
bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
result = {"ret": ret, "msg": msg, "before": before, "after": after,
          "paths": sorted({fc.data_path for fc in bag.fcurves})}
"""
    out = blender.run(code)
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
    code = SETUP + """
obj = make_cube_object("Spinner")
key(obj, 1, loc=(0, 0, 0), euler=(0, 0, 0))
key(obj, 25, loc=params["end"], euler=(0, 0, params["turn"]))
ret, msg = run(frame_start=1, frame_end=25, step=3, method="SCREW")
result = {"ret": ret, "msg": msg, "after": sample([obj], list(range(1, 26, 3)))}
"""
    out = blender.run(code, turn=turn_deg, end=end)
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
    code = SETUP + """
obj = make_cube_object("Wheel")
key(obj, 1, loc=(0, 0, 0), euler=(0, 0, 0)); key(obj, 25, loc=(6, 0, 0), euler=(0, 0, 720))
ret, msg = run(frame_start=1, frame_end=25, step=4, method="SCREW")
result = {"ret": ret, "msg": msg, "after": sample([obj], list(range(1, 26, 4)))}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    z = np.degrees([e[0][2] for e in out["after"]["euler"]])
    np.testing.assert_allclose(z, np.linspace(0, 720, 7), atol=1e-3)
    x = [b[0][0][3] for b in out["after"]["basis"]]
    np.testing.assert_allclose(x, np.linspace(0, 6, 7), atol=KEY_TOL)


def test_scale_moves_log_linearly_with_rotation(blender):
    """Scale 1 -> 4 with a quarter turn: mid-way the scale is 2 (log-linear), not 2.5."""
    code = SETUP + """
obj = make_cube_object("Grower")
key(obj, 1, euler=(0, 0, 0), scale=(1, 1, 1)); key(obj, 21, euler=(0, 0, 90), scale=(4, 4, 4))
ret, msg = run(frame_start=1, frame_end=21, step=5, method="SCREW")
bpy.context.scene.frame_set(11)
result = {"ret": ret, "msg": msg, "scale": list(obj.scale),
          "z": obj.rotation_euler.z, "keys": key_count(obj)}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    np.testing.assert_allclose(out["scale"], [2.0, 2.0, 2.0], rtol=KEY_TOL)
    assert out["z"] == pytest.approx(math.radians(45), abs=KEY_TOL)
    # Two end keys on 6 channels plus 3 in-betweens (frames 6, 11, 16) on 6 channels.
    assert out["keys"] == 2 * 6 + 3 * 6


def test_pose_bones_slerp_and_unselected_bones_untouched(blender):
    """In Pose Mode the selected bones get in-betweens along the slerp; others get none."""
    code = SETUP + """
arm_data = bpy.data.armatures.new("Rig")
arm = bpy.data.objects.new("Rig", arm_data)
bpy.context.scene.collection.objects.link(arm)
select_only(arm)
bpy.ops.object.mode_set(mode="EDIT")
for i, name in enumerate(("Upper", "Lower")):
    eb = arm_data.edit_bones.new(name); eb.head = (0, 0, i); eb.tail = (0, 0, i + 1)
bpy.ops.object.mode_set(mode="POSE")
upper, lower = arm.pose.bones["Upper"], arm.pose.bones["Lower"]
half = math.radians(170) / 2
for pb in (upper, lower):
    pb.rotation_mode = "QUATERNION"
    key(pb, 1, quat=(1, 0, 0, 0)); key(pb, 17, quat=(math.cos(half), math.sin(half), 0, 0))
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])
for pb in arm.pose.bones:
    bridge.select_pose_bone(pb, pb.name == "Upper")
lower_keys = key_count(lower)
ret, msg = run(frame_start=1, frame_end=17, step=4)
result = {"ret": ret, "msg": msg, "lower_before": lower_keys, "lower_after": key_count(lower),
          "upper": sample([upper], [1, 5, 9, 13, 17])}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["lower_after"] == out["lower_before"]
    R = rotations(out["upper"])
    angles = np.degrees(angle_between(R[:1], R))
    np.testing.assert_allclose(angles, [0, 42.5, 85, 127.5, 170], atol=1e-3)
    q = np.array([f[0] for f in out["upper"]["quat"]])
    assert np.all(np.sum(q[:-1] * q[1:], axis=1) > 0)  # one hemisphere, no flips


def test_only_the_selected_slot_of_a_shared_action_is_keyed(blender):
    """Two objects animated by one slotted action: keys go into the selected one's slot."""
    code = SETUP + """
a = make_cube_object("A"); key(a, 1, loc=(0, 0, 0)); key(a, 21, loc=(3, 0, 0))
b = make_cube_object("B")
b.animation_data_create(); b.animation_data.action = a.animation_data.action
key(b, 1, loc=(0, 0, 0)); key(b, 21, loc=(0, 5, 0))
before = (key_count(a), key_count(b))
select_only(a)
ret, msg = run(frame_start=1, frame_end=21, step=5)
result = {"ret": ret, "msg": msg, "before": before, "after": (key_count(a), key_count(b)),
          "slots": len(a.animation_data.action.slots)}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["slots"] == 2
    assert out["after"] == [out["before"][0] + 3 * 3, out["before"][1]]


def test_refusals_report_and_change_nothing(blender):
    code = SETUP + """
obj = make_cube_object("Keyed")
key(obj, 1, loc=(0, 0, 0), euler=(0, 0, 0)); key(obj, 20, loc=(1, 0, 0), euler=(0, 0, 50))
cases = {
    "no_key_at_end": dict(frame_start=1, frame_end=30),
    "reversed": dict(frame_start=20, frame_end=1),
    "no_room": dict(frame_start=1, frame_end=20, step=40),
}
out = {}
for name, kw in cases.items():
    count = key_count(obj)
    ret, msg = run(**kw)
    out[name] = {"ret": ret, "msg": msg, "unchanged": key_count(obj) == count}

mirrored = make_cube_object("Mirrored")
key(mirrored, 1, scale=(1, 1, 1)); key(mirrored, 20, scale=(-1, 1, 1))
count = key_count(mirrored)
ret, msg = run(frame_start=1, frame_end=20)
out["mirrored"] = {"ret": ret, "msg": msg, "unchanged": key_count(mirrored) == count}

bare = make_cube_object("Unkeyed")
ret, msg = run(frame_start=1, frame_end=20)
out["unkeyed"] = {"ret": ret, "msg": msg, "unchanged": bare.animation_data is None}

bpy.ops.object.mode_set(mode="EDIT")
out["edit_mode_poll"] = bpy.ops.logexp.inbetween.poll()
bpy.ops.object.mode_set(mode="OBJECT")
for o in bpy.context.view_layer.objects:
    o.select_set(False)
out["nothing_selected_poll"] = bpy.ops.logexp.inbetween.poll()
out["undo_flag"] = "UNDO" in bpy.types.LOGEXP_OT_inbetween.bl_options
result = out
"""
    out = blender.run(code)
    words = {
        "no_key_at_end": "no transform key at frame 30",
        "reversed": "must come after start frame",
        "no_room": "lower the step",
        "mirrored": "negative or zero scale",
        "unkeyed": "no transform key at frame 1",
    }
    for name, phrase in words.items():
        case = out[name]
        assert case["ret"] == ["CANCELLED"], name
        assert phrase in case["msg"], (name, case["msg"])
        assert case["unchanged"], name
    assert out["edit_mode_poll"] is False
    assert out["nothing_selected_poll"] is False
    # Undo needs a window, which headless Blender lacks; the flag is what enables it.
    assert out["undo_flag"] is True


def test_linked_object_is_refused(blender, tmp_path):
    library = str(tmp_path / "library.blend")
    code = SETUP + """
obj = make_cube_object("Prop")
key(obj, 1, loc=(0, 0, 0)); key(obj, 9, loc=(2, 0, 0))
bpy.ops.wm.save_as_mainfile(filepath=params["library"])
bpy.ops.wm.read_homefile(use_empty=True)
with bpy.data.libraries.load(params["library"], link=True) as (src, dst):
    dst.objects = ["Prop"]
linked = dst.objects[0]
bpy.context.scene.collection.objects.link(linked)
select_only(linked)
ret, msg = run(frame_start=1, frame_end=9)
result = {"ret": ret, "msg": msg, "library": linked.library is not None}
"""
    out = blender.run(code, library=library)
    assert out["library"]
    assert out["ret"] == ["CANCELLED"]
    assert "linked from a library" in out["msg"]

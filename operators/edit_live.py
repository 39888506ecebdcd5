"""Live Poisson editing: control objects move handle regions, the mesh follows at once.

Bind stores each control's world matrix (and its Euler channels); a handle's transform is
then, in the mesh's own space, ``W_now^-1 C_now C_bind^-1 W_bind`` (W the mesh's world matrix,
C the control's), so moving mesh and controls together changes nothing. The rotation branch
of each handle comes from the control's Euler channels when it has them (a control keyed
0 -> 720 deg twists two turns, at any frame, in any order), and otherwise from the previous
solve (a handle dragged past 180 deg keeps turning the same way).
"""

import math

import bpy
import numpy as np

from ..core import inbetween as path_core
from ..core import poisson
from . import bridge, live

TOOL = "edit"
RESULT_KEY = "LogExp Edit"
BLEND = {"LOGEXP": "logexp", "LINEAR": "linear"}

def check_object(obj):
    if obj is None:
        raise ValueError("Select a mesh object to edit")
    if obj.type != "MESH":
        raise ValueError(f'"{obj.name}" is a {obj.type.lower()}, not a mesh')
    if obj.library is not None or obj.data.library is not None:
        raise ValueError(f'"{obj.name}" is linked from a library and cannot be changed: make '
                         "it local or use a library override")
    if obj.mode == "EDIT":
        raise ValueError("Leave Edit Mode first")


def rest_positions(obj):
    """The basis the edit starts from: the reference shape key, or the mesh itself."""
    keys = obj.data.shape_keys
    if keys is not None:
        return bridge.shape_key_positions(keys.reference_key)
    return bridge.vertex_positions(obj.data)


def plan_key(obj):
    s = obj.logexp_edit
    mesh = obj.data
    return (s.anchor_group, tuple(h.vertex_group for h in s.handles), s.order,
            len(mesh.vertices), len(mesh.polygons), len(mesh.loops))


def build_plan(obj):
    """Weights and factorisation for the object's settings. Raises ValueError on bad input."""
    check_object(obj)
    s = obj.logexp_edit
    if not len(s.handles):
        raise ValueError("Add at least one handle (a vertex group and a control object)")
    names = [h.vertex_group for h in s.handles]
    for i, h in enumerate(s.handles):
        if not h.vertex_group:
            raise ValueError(f"Handle {i + 1} has no vertex group")
        if h.control is None:
            raise ValueError(f'Handle "{h.vertex_group}" has no control object')
        if h.control == obj:
            raise ValueError(f'Handle "{h.vertex_group}": the mesh cannot be its own control')
    if len(set(names)) != len(names):
        raise ValueError("A vertex group is used by two handles: give each handle its own")
    anchor = (bridge.vertex_group_indices(obj, s.anchor_group) if s.anchor_group
              else np.zeros(0, dtype=np.int64))
    if s.anchor_group and anchor.size == 0:
        raise ValueError(f'The anchor group "{s.anchor_group}" is empty: assign vertices to '
                         "it, or clear it to use two or more handles alone")
    handles = []
    for name in names:
        idx = bridge.vertex_group_indices(obj, name)
        if idx.size == 0:
            raise ValueError(f'Handle group "{name}" is empty: assign vertices to it')
        handles.append(idx)
    faces = bridge.triangles(obj.data)
    if len(faces) == 0:
        raise ValueError(f'"{obj.name}" has no faces to edit')
    return poisson.bind(rest_positions(obj), faces, anchor, handles, order=int(s.order),
                        blend=BLEND[s.blend])


def get_plan(obj):
    plan = runtime.cached(obj)
    if plan is not None:
        return plan
    if bridge.topology_text(obj.data) != obj.logexp_edit.signature:
        raise ValueError(f'The mesh of "{obj.name}" changed since Bind (vertices or faces '
                         "added or removed): press Bind again")
    plan = build_plan(obj)
    runtime.remember(obj, plan)
    return plan


def _matrix(values):
    return np.array(values, dtype=np.float64).reshape(4, 4)


def handle_transforms(obj):
    """(h, 4, 4) transforms of the handles in the mesh's space, and their rotation references."""
    s = obj.logexp_edit
    W_bind = _matrix(s.bind_matrix)
    W_now = np.array(obj.matrix_world, dtype=np.float64)
    to_mesh = np.linalg.inv(W_now)
    transforms, references = [], []
    for h in s.handles:
        if h.control is None or h.control.name not in bpy.data.objects:
            raise ValueError(f'The control object of handle "{h.vertex_group}" was deleted: '
                             "pick another control, or Unbind")
        C_now = np.array(h.control.matrix_world, dtype=np.float64)
        T = to_mesh @ C_now @ np.linalg.inv(_matrix(h.bind_matrix)) @ W_bind
        transforms.append(T)
        references.append(_channel_reference(obj, h, T) if h.control.rotation_mode in
                          _EULER_MODES else np.array(h.last_log, dtype=np.float64))
    return np.array(transforms), np.array(references)


_EULER_MODES = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}
_EULER_STEP = math.radians(60.0)  # channel samples closer than 180 deg: no branch is skipped


def _channel_reference(obj, handle, T):
    """Rotation vector of the handle's turn as its Euler channels tell it (whole turns kept),
    expressed in the mesh's space."""
    from mathutils import Euler

    control = handle.control
    start = np.array(handle.bind_euler, dtype=np.float64)
    end = np.array(control.rotation_euler, dtype=np.float64)
    steps = int(np.ceil(np.abs(end - start).max() / _EULER_STEP)) + 2
    rotations = np.array([np.array(Euler(start + s * (end - start), control.rotation_mode)
                                   .to_matrix(), dtype=np.float64)
                          for s in np.linspace(0.0, 1.0, steps)])
    body = path_core.unwrap_rotations(rotations)[-1]
    # Channel rotations act in the control's parent frame: R_bind^T R_now in body terms, i.e.
    # R_bind body in the parent frame; carry that into world and then mesh space.
    parent = (np.array(control.matrix_world, dtype=np.float64)
              @ np.linalg.inv(np.array(control.matrix_basis, dtype=np.float64)))
    to_mesh = np.linalg.inv(np.array(obj.matrix_world, dtype=np.float64)) @ parent
    R_frame = path_core.split(to_mesh)[0] if np.linalg.det(to_mesh[:3, :3]) > 0 else np.eye(3)
    return R_frame @ (rotations[0] @ body)


def inputs(obj):
    s = obj.logexp_edit
    mats = [np.array(obj.matrix_world)] + [np.array(h.control.matrix_world) if h.control
                                           else np.zeros((4, 4)) for h in s.handles]
    channels = [tuple(h.control.rotation_euler) if h.control else () for h in s.handles]
    return (np.array(mats), tuple(channels), s.blend)


def evaluate(obj, plan=None):
    plan = plan or get_plan(obj)
    s = obj.logexp_edit
    plan.blend = BLEND[s.blend]
    transforms, references = handle_transforms(obj)
    X = plan.evaluate(transforms, rotation_reference=references)
    for h, log in zip(s.handles, plan.handle_logs):
        h.last_log = tuple(float(v) for v in log)
    return X


def restart_tracking(obj):
    """Forget the handles' last rotation vectors: turns are tracked afresh from Bind."""
    for h in obj.logexp_edit.handles:
        h.last_log = (0.0, 0.0, 0.0)


def watched(obj):
    return {h.control.name for h in obj.logexp_edit.handles if h.control is not None}


runtime = live.Runtime(TOOL, "logexp_edit", RESULT_KEY, plan_key, inputs,
                       lambda obj, _inputs: evaluate(obj), watched)
status, notes, forget, remember = runtime.status, runtime.notes, runtime.forget, runtime.remember
apply, unbind = runtime.apply, runtime.unbind


def on_setting_changed(self, context):
    runtime.on_setting_changed(self, context)


def register():
    live.register_tool(runtime)


def unregister():
    live.unregister_tool(runtime)
    runtime.forget()

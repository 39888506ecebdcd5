"""Live cage deformation: editing, moving or animating the cage deforms the mesh at once.

The cage is read from its evaluated mesh (its shape keys, armature and modifiers, and Edit
Mode changes) in the deformed mesh's own space, so moving the cage object carries the mesh
with it. The binding (weights over the rest cage) is rebuilt lazily after a load or an undo
from the rest cage saved at Bind.
"""

import bpy
import numpy as np

from . import bridge, live

TOOL = "cage"
RESULT_KEY = "LogExp Cage"
METHOD = {"MVC": "mvc", "GREEN": "green", "LOGEXP": "logexp"}

_rest_cages = {}  # Object.name_full -> (rest cage vertices, cage faces) of the last Bind


def check_object(obj):
    if obj is None:
        raise ValueError("Select the mesh object to deform")
    if obj.type != "MESH":
        raise ValueError(f'"{obj.name}" is a {obj.type.lower()}, not a mesh')
    if obj.library is not None or obj.data.library is not None:
        raise ValueError(f'"{obj.name}" is linked from a library and cannot be changed: make '
                         "it local or use a library override")
    if obj.mode == "EDIT":
        raise ValueError("Leave Edit Mode on the deformed mesh first")
    cage = obj.logexp_cage.cage
    if cage is None and obj.logexp_cage.bound:
        raise ValueError(f'The cage "{obj.logexp_cage.cage_name}" was deleted: choose another '
                         "cage and Bind again, or Unbind")
    if cage is None:
        raise ValueError("Choose a cage object")
    if cage.name not in bpy.data.objects:
        raise ValueError("The cage object was deleted: choose another cage, or Unbind")
    if cage == obj:
        raise ValueError("The cage and the deformed mesh are the same object: choose a "
                         "separate, closed cage mesh")
    if cage.type != "MESH":
        raise ValueError(f'The cage "{cage.name}" is a {cage.type.lower()}, not a mesh')


def rest_positions(obj):
    keys = obj.data.shape_keys
    if keys is not None:
        return bridge.shape_key_positions(keys.reference_key)
    return bridge.vertex_positions(obj.data)


def current_cage(obj, depsgraph=None):
    depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
    return bridge.evaluated_mesh_in(obj.logexp_cage.cage, obj, depsgraph)


def binding_key(obj):
    s = obj.logexp_cage
    return (s.cage.name if s.cage else "", s.method, len(obj.data.vertices))


def build_binding(obj, rest_cage=None, progress=None):
    """Bind the mesh to the cage as it is now (or to a given rest cage)."""
    from ..core import cage as cage_core

    check_object(obj)
    s = obj.logexp_cage
    V_cage, F_cage = rest_cage if rest_cage is not None else current_cage(obj)
    return cage_core.bind(rest_positions(obj), V_cage, F_cage, method=METHOD[s.method],
                          **({"progress": progress} if progress is not None else {}))


def remember(obj, binding, rest_cage):
    runtime.remember(obj, binding)
    _rest_cages[obj.name_full] = rest_cage
    s = obj.logexp_cage
    # ID properties (saved with the file): the binding is rebuilt from them after a reload.
    s["rest_cage"] = np.asarray(rest_cage[0], dtype=np.float64).reshape(-1).tolist()
    s["rest_faces"] = np.asarray(rest_cage[1], dtype=np.int64).reshape(-1).tolist()


def get_binding(obj):
    binding = runtime.cached(obj)
    if binding is not None:
        return binding
    s = obj.logexp_cage
    if bridge.topology_text(obj.data) != s.signature:
        raise ValueError(f'The mesh of "{obj.name}" changed since Bind (vertices or faces '
                         "added or removed): press Bind again")
    rest = _rest_cages.get(obj.name_full)
    if rest is None:
        if "rest_cage" not in s or "rest_faces" not in s:
            raise ValueError("The rest cage of this binding is missing: press Bind again")
        V = np.array(s["rest_cage"], dtype=np.float64).reshape(-1, 3)
        F = np.array(s["rest_faces"], dtype=np.int64).reshape(-1, 3)
        rest = (V, F)
    binding = build_binding(obj, rest)
    runtime.remember(obj, binding)
    _rest_cages[obj.name_full] = rest
    return binding


def strengths(obj, n_cage):
    """Per-cage-vertex strengths of rotation, scale and stretch: the slider value inside its
    vertex group (by weight), 1 elsewhere; a plain number when no group is set."""
    s = obj.logexp_cage
    cage = s.cage
    out = {}
    for name in ("rotation", "scale", "stretch"):
        value = getattr(s, f"{name}_strength")
        group = getattr(s, f"{name}_group")
        if group:
            w = bridge.vertex_group_weights(cage, group)
            if len(w) != n_cage:
                raise ValueError("The cage's vertex count changed since Bind: press Bind again")
            out[name] = 1.0 + (value - 1.0) * w
        else:
            out[name] = float(value)
    return out


def evaluate(obj, binding=None, frame_inputs=None):
    """Deformed positions for the cage as it is now. ``frame_inputs``: what ``inputs`` just
    read (the evaluated cage and the strengths), so a live frame reads them once."""
    frame_inputs = frame_inputs or inputs(obj)
    binding = binding or get_binding(obj)
    V_cage, F_cage, method, strength = frame_inputs
    rest_faces = _rest_cages[obj.name_full][1]
    if len(F_cage) != len(rest_faces) or not np.array_equal(F_cage, rest_faces):
        raise ValueError(f'The cage "{obj.logexp_cage.cage.name}" changed its topology since '
                         "Bind: press Bind again")
    if method == "LOGEXP":
        return binding.evaluate(V_cage, **dict(strength))
    return binding.evaluate(V_cage)


def inputs(obj):
    check_object(obj)  # a deleted cage has no inputs: say so
    s = obj.logexp_cage
    V_cage, F_cage = current_cage(obj)
    # The strengths as they reach the core, so editing a region group's weights counts too.
    strength = strengths(obj, len(V_cage)) if s.method == "LOGEXP" else {}
    return (V_cage, F_cage, s.method,
            tuple((k, strength[k]) for k in sorted(strength)))


def _note(obj):
    return "; ".join(getattr(get_binding(obj), "last_warnings", None) or [])


def watched(obj):
    cage = obj.logexp_cage.cage
    return {cage.name} if cage is not None else set()


runtime = live.Runtime(TOOL, "logexp_cage", RESULT_KEY, binding_key, inputs,
                       lambda obj, frame_inputs: evaluate(obj, frame_inputs=frame_inputs),
                       watched, note=_note)
status, notes, forget, apply, unbind = (runtime.status, runtime.notes, runtime.forget,
                                        runtime.apply, runtime.unbind)


def on_setting_changed(self, context):
    runtime.on_setting_changed(self, context)


def register():
    live.register_tool(runtime)


def unregister():
    live.unregister_tool(runtime)
    runtime.forget()

"""Live morphs: plans cached per object, evaluated into a result shape key on frame change.

The settings (``Object.logexp_morph``) are saved with the file; the prepared plans are not
(they hold factorisations), so they are rebuilt lazily the first time a bound object is
evaluated after a load or an undo. Evaluation writes the morphed positions into the result
shape key (value 1, relative to the basis) while the source and target keys are muted, so
the evaluated mesh is the morph and the user's other keys still add on top.
"""

import bpy
import numpy as np

from ..core import curves
from ..core import morph as morph_core
from . import bridge, live

RESULT_KEY = "LogExp Morph"
INTERPOLATION = {"LOGEXP": "logexp", "LINEAR_STRETCH": "linear_stretch"}

TOOL = "morph"


def check_object(obj):
    """Raise ValueError, in words saying what to change, when ``obj`` cannot be morphed."""
    if obj is None:
        raise ValueError("Select a mesh object with shape keys")
    if obj.type != "MESH":
        raise ValueError(f'"{obj.name}" is a {obj.type.lower()}, not a mesh: morphing works '
                         "on mesh shape keys")
    if obj.library is not None or obj.data.library is not None:
        raise ValueError(f'"{obj.name}" is linked from a library and cannot be changed: make '
                         "it local or use a library override")
    keys = obj.data.shape_keys
    if keys is None or len(keys.key_blocks) < 2:
        raise ValueError(f'"{obj.name}" needs at least two shape keys (a basis and a target)')
    if keys.library is not None:
        raise ValueError(f'the shape keys of "{obj.name}" are linked from a library')
    if obj.mode == "EDIT":
        raise ValueError("Leave Edit Mode first: shape keys are written back when it ends")


def _key(obj, name, role):
    keys = obj.data.shape_keys
    if not name:
        raise ValueError(f"Choose a {role} shape key")
    block = keys.key_blocks.get(name)
    if block is None:
        raise ValueError(f'"{obj.name}" has no shape key "{name}" (the {role})')
    if name == RESULT_KEY:
        raise ValueError(f'"{RESULT_KEY}" holds the morph result; choose another {role} key')
    return block


def chosen_keys(obj):
    """The shape keys the settings name, validated: (source, target) or the blend keys."""
    settings = obj.logexp_morph
    if settings.mode == "TWO_KEY":
        source = _key(obj, settings.source_key, "source")
        target = _key(obj, settings.target_key, "target")
        if source == target:
            raise ValueError("Source and target are the same shape key: choose two different "
                             "keys")
        return [source, target]
    if not len(settings.blend_keys):
        raise ValueError("Add at least one shape key to the blend list")
    names = [item.key for item in settings.blend_keys]
    if len(set(names)) != len(names):
        raise ValueError("A shape key is in the blend list twice: keep each once")
    reference = obj.data.shape_keys.reference_key
    blocks = [_key(obj, name, "blend") for name in names]
    if reference in blocks:
        raise ValueError(f'"{reference.name}" is the basis the blend is relative to; remove '
                         "it from the blend list")
    return blocks


def plan_key(obj):
    """Everything the plan depends on, as one comparable value."""
    s = obj.logexp_morph
    mesh = obj.data
    constraints = tuple((c.vertex_group, c.curve.name if c.curve else "", c.hard, c.weight)
                        for c in s.constraints)
    blend = tuple(item.key for item in s.blend_keys)
    return (s.mode, s.source_key, s.target_key, s.interpolation, s.area_weighting, s.turns,
            constraints, blend, len(mesh.vertices), len(mesh.polygons), len(mesh.loops))


def build_plan(obj):
    """Prepare the morph the object's settings describe. Raises ValueError on bad input."""
    check_object(obj)
    settings = obj.logexp_morph
    blocks = chosen_keys(obj)
    mesh = obj.data
    faces = bridge.triangles(mesh)
    if len(faces) == 0:
        raise ValueError(f'"{obj.name}" has no faces to morph')
    if settings.mode == "BLEND":
        basis = bridge.shape_key_positions(mesh.shape_keys.reference_key)
        keys = [bridge.shape_key_positions(b) for b in blocks]
        return morph_core.bind_blend(basis, keys, faces,
                                        area_weighting=settings.area_weighting)
    source = bridge.shape_key_positions(blocks[0])
    target = bridge.shape_key_positions(blocks[1])
    constraints = []
    for item in settings.constraints:
        if not item.vertex_group or item.curve is None:
            raise ValueError("Every path constraint needs a vertex group and a curve object")
        if item.curve.name not in bpy.data.objects:
            raise ValueError(f'The curve of constraint "{item.vertex_group}" was deleted')
        idx = bridge.vertex_group_indices(obj, item.vertex_group)
        if idx.size == 0:
            raise ValueError(f'Vertex group "{item.vertex_group}" is empty: assign vertices '
                             "to it or remove the constraint")
        curve = curves.Polyline(bridge.curve_points(item.curve, obj))
        constraints.append(morph_core.PathConstraint(
            idx, curves.locus(curve, source[idx], target[idx]),
            None if item.hard else item.weight))
    return morph_core.bind(
        source, target, faces, interpolation=INTERPOLATION[settings.interpolation],
        area_weighting=settings.area_weighting, turns=settings.turns,
        path_constraints=constraints)


def get_plan(obj):
    """The cached plan of a bound object, rebuilt when its settings or topology changed."""
    plan = runtime.cached(obj)
    if plan is not None:
        return plan
    if bridge.topology_text(obj.data) != obj.logexp_morph.signature:
        raise ValueError(f'The mesh of "{obj.name}" changed since Bind (vertices or faces '
                         "added or removed): press Bind again")
    plan = build_plan(obj)
    runtime.remember(obj, plan)
    return plan


def evaluate(obj, plan=None, factor=None):
    """Morphed positions (n, 3) of a bound object at its current factor (or weights)."""
    plan = plan or get_plan(obj)
    settings = obj.logexp_morph
    if settings.mode == "BLEND":
        return plan.evaluate(np.array([item.weight for item in settings.blend_keys]))
    return plan.evaluate(settings.factor if factor is None else factor)


def inputs(obj):
    """What a frame's result depends on besides the plan: the factor or the weights."""
    settings = obj.logexp_morph
    if settings.mode == "BLEND":
        return ("blend",) + tuple(item.weight for item in settings.blend_keys)
    return ("factor", settings.factor)


runtime = live.Runtime(TOOL, "logexp_morph", RESULT_KEY, plan_key, inputs,
                       lambda obj, _inputs: evaluate(obj), lambda obj: set())
status, notes, forget, remember, apply = (runtime.status, runtime.notes, runtime.forget,
                                          runtime.remember, runtime.apply)


def on_setting_changed(self, context):
    """``update=`` of the factor and weights: re-evaluate when a user drags the slider."""
    runtime.on_setting_changed(self, context)


def register():
    live.register_tool(runtime)


def unregister():
    live.unregister_tool(runtime)
    runtime.forget()

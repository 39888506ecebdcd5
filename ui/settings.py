"""Settings saved with the file: one PropertyGroup per tool behind ``Scene.logexp``."""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       FloatVectorProperty, IntProperty, PointerProperty, StringProperty)

from ..operators.inbetween import InbetweenOptions
from ..operators.live import on_setting_changed
from . import preferences
from .preferences import CAGE_METHODS, EDIT_ORDERS, MORPH_INTERPOLATIONS

# Ranges. A factor or weight is soft-limited to 0..1 (the keys themselves) and hard-limited to
# +-FACTOR_LIMIT: extrapolating further raises the target's stretch to powers no mesh needs
# (a 5x stretch at factor 10 is 10 million times longer) and, far enough, beyond floats.
FACTOR_LIMIT = 10.0
STRENGTH_LIMIT = 10.0  # cage strengths: how many times the cage's rotation/scale/stretch
FRAME_LIMIT = 1048574  # Blender's last frame (MAXFRAME)
TURNS_LIMIT = 20


def _preferred(prop, preference, items, **kw):
    """An enum setting whose default is the add-on preference ``preference``."""
    getter, setter = preferences.follows_preference(prop, preference, items)
    return EnumProperty(items=items, get=getter, set=setter, **kw)


class _BoundTool:
    """What every live tool's settings hold: the bake range and cache file, and the bind state
    saved with the file so a tool resumes after reload (a mixin: Blender registers its
    annotations with each PropertyGroup that inherits it)."""

    frame_start: IntProperty(name="Start", default=1, min=-FRAME_LIMIT, max=FRAME_LIMIT,
                             description="First frame to bake")
    frame_end: IntProperty(name="End", default=48, min=-FRAME_LIMIT, max=FRAME_LIMIT,
                           description="Last frame to bake")
    cache_path: StringProperty(name="Cache File", subtype="FILE_PATH", default="",
                               options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                               description="Point cache (.pc2) written by Bake Point Cache; empty: "
                               "//<object>_<tool>.pc2 next to the .blend")
    bound: BoolProperty(default=False)
    result_key: StringProperty(default="")
    signature: StringProperty(default="", description="Topology of the mesh at Bind")
    created_basis: BoolProperty(default=False, description="Bind added the Basis key")
    fingerprint: StringProperty(default="", description="What the plan was built from at "
                                "Bind: a checksum of each part (operators/plans.py)")


class LOGEXP_PG_inbetween(InbetweenOptions, bpy.types.PropertyGroup):
    """The in-between range and path the sidebar offers (declared with the operator)."""


class LOGEXP_PG_settings(bpy.types.PropertyGroup):
    inbetween: PointerProperty(type=LOGEXP_PG_inbetween)


def _curve_poll(self, obj):
    return obj.type == "CURVE"


class LOGEXP_PG_morph_constraint(bpy.types.PropertyGroup):
    vertex_group: StringProperty(name="Vertex Group",
                                 description="Vertices whose path follows the curve")
    curve: PointerProperty(name="Curve", type=bpy.types.Object, poll=_curve_poll,
                           description="Curve whose shape the vertices follow from their "
                           "source to their target position")
    hard: BoolProperty(name="Exact", default=True,
                       description="Follow the curve exactly; off follows it with a weight")
    weight: FloatProperty(name="Weight", default=10.0, min=1e-6, max=1e6, soft_min=0.1,
                          soft_max=1000.0,
                          description="How strongly a soft constraint pulls to its curve")


class LOGEXP_PG_blend_key(bpy.types.PropertyGroup):
    key: StringProperty(name="Shape Key", description="Shape key blended relative to the basis")
    weight: FloatProperty(name="Weight", default=0.0, soft_min=0.0, soft_max=1.0,
                          min=-FACTOR_LIMIT, max=FACTOR_LIMIT, subtype="FACTOR",
                          update=on_setting_changed,
                          description="Weight of this key in the rotation-aware blend")


class LOGEXP_PG_key_state(bpy.types.PropertyGroup):
    """A shape key's state when Bind muted it, restored at Unbind."""

    key: StringProperty(description="The key's name at Bind")
    checksum: StringProperty(description="CRC-32 of its coordinates: finds it after a rename")
    mute: BoolProperty()
    value: FloatProperty(min=-10.0, max=10.0,  # a shape key value's own hard range
                         description="Its value at Bind")


class LOGEXP_PG_morph(_BoundTool, bpy.types.PropertyGroup):
    mode: EnumProperty(name="Mode", default="TWO_KEY", items=[
        ("TWO_KEY", "Two Keys", "Morph from a source key to a target key with one factor"),
        ("BLEND", "N-way Blend", "Blend several keys with weights, rotation-aware"),
    ])
    source_key: StringProperty(name="Source", description="Shape key at factor 0")
    target_key: StringProperty(name="Target", description="Shape key at factor 1")
    interpolation: _preferred("interpolation", "morph_interpolation", MORPH_INTERPOLATIONS,
                              name="Interpolation")
    area_weighting: BoolProperty(name="Area Weighting", default=True,
                                 description="Weigh faces by their area in the solve")
    turns: IntProperty(name="Extra Turns", default=0, soft_min=-3, soft_max=3,
                       min=-TURNS_LIMIT, max=TURNS_LIMIT,
                       description="Whole turns added to the least rotation the keys allow")
    factor: FloatProperty(name="Factor", default=0.0, soft_min=0.0, soft_max=1.0,
                          min=-FACTOR_LIMIT, max=FACTOR_LIMIT, subtype="FACTOR",
                          update=on_setting_changed,
                          description="0 is the source, 1 the target; outside extrapolates. "
                          "Keyframe it to animate the morph")
    constraints: CollectionProperty(type=LOGEXP_PG_morph_constraint)
    constraint_index: IntProperty(default=0, min=0)
    blend_keys: CollectionProperty(type=LOGEXP_PG_blend_key)
    blend_index: IntProperty(default=0, min=0)
    inbetweens: IntProperty(name="In-betweens", default=3, min=1, max=64,
                            description="Number of in-between shape keys to bake")
    muted: StringProperty(default="", description="Keys muted at Bind (tab-joined; files "
                          "bound before key_states)")
    key_states: CollectionProperty(type=LOGEXP_PG_key_state,
                                   description="The state of the keys Bind muted")
    distortion_attribute: StringProperty(default="", description="The colour attribute Show "
                                         "Distortion made (only that one is painted again)")


def _not_self(self, obj):
    return obj != self.id_data


class LOGEXP_PG_edit_handle(bpy.types.PropertyGroup):
    vertex_group: StringProperty(name="Vertex Group", description="Vertices this handle moves")
    control: PointerProperty(name="Control", type=bpy.types.Object, poll=_not_self,
                             description="Object whose motion since Bind moves the handle")
    bind_matrix: FloatVectorProperty(size=16, options={"HIDDEN"})
    bind_euler: FloatVectorProperty(size=3, subtype="EULER", unit="ROTATION",
                                    options={"HIDDEN"})
    last_log: FloatVectorProperty(size=3, unit="ROTATION", options={"HIDDEN"},
                                  description="Rotation vector of the last solve (continuity)")


class LOGEXP_PG_edit(_BoundTool, bpy.types.PropertyGroup):
    anchor_group: StringProperty(name="Anchor", description="Vertices that stay at rest")
    handles: CollectionProperty(type=LOGEXP_PG_edit_handle)
    handle_index: IntProperty(default=0, min=0)
    order: _preferred("order", "edit_order", EDIT_ORDERS, name="Falloff")
    blend: EnumProperty(name="Blend", default="LOGEXP", update=on_setting_changed,
                        items=[
        ("LOGEXP", "Log-Exp", "Blend rotations and stretches in the Lie algebra"),
        ("LINEAR", "Linear Matrices", "Blend 3x3 matrices linearly (collapses twists; for "
         "comparison)"),
    ])
    mode: EnumProperty(name="Mode", default="ARAP", update=on_setting_changed, items=[
        ("ARAP", "ARAP", "As rigid as possible: the log-exp edit refined so the mesh bends "
         "where it must and stays rigid elsewhere; whole turns of the handles are kept"),
        ("HARMONIC", "Harmonic", "The handles' rotations and scales spread smoothly over the "
         "mesh by the falloff weights: a stylised, even bend"),
    ])
    live_iterations: IntProperty(
        name="Live Iterations", default=4, min=0, max=200, soft_max=20,
        update=on_setting_changed,
        description="ARAP iterations per viewport update while a control moves; Bake, Apply "
        "and a control coming to rest iterate until the result has converged")
    bind_matrix: FloatVectorProperty(size=16, options={"HIDDEN"})


def _cage_poll(self, obj):
    return obj.type == "MESH" and obj != self.id_data


def _strength(name, what):
    return FloatProperty(name=name, default=1.0, min=0.0, soft_max=2.0, max=STRENGTH_LIMIT,
                         subtype="FACTOR", update=on_setting_changed,
                         description=f"How much of the cage's {what} reaches the mesh (1: all, "
                         "0: none); inside the vertex group below when one is set")


def _region(what):
    return StringProperty(name="Region", update=on_setting_changed,
                          description=f"Cage vertex group where the {what} strength applies "
                          "(weighted); empty applies it everywhere")


class LOGEXP_PG_cage(_BoundTool, bpy.types.PropertyGroup):
    cage: PointerProperty(name="Cage", type=bpy.types.Object, poll=_cage_poll,
                          description="Closed low-poly mesh around the deformed mesh")
    method: _preferred("method", "cage_method", CAGE_METHODS, name="Method")
    rotation_strength: _strength("Rotation", "rotation")
    scale_strength: _strength("Scale", "uniform scale")
    stretch_strength: _strength("Stretch", "stretch (non-uniform scale)")
    rotation_group: _region("rotation")
    scale_group: _region("scale")
    stretch_group: _region("stretch")
    cage_name: StringProperty(default="", description="The cage bound to, for messages")


classes = (LOGEXP_PG_inbetween, LOGEXP_PG_settings, LOGEXP_PG_morph_constraint,
           LOGEXP_PG_blend_key, LOGEXP_PG_key_state, LOGEXP_PG_morph, LOGEXP_PG_edit_handle,
           LOGEXP_PG_edit, LOGEXP_PG_cage)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.logexp = PointerProperty(type=LOGEXP_PG_settings)
    bpy.types.Object.logexp_morph = PointerProperty(type=LOGEXP_PG_morph)
    bpy.types.Object.logexp_edit = PointerProperty(type=LOGEXP_PG_edit)
    bpy.types.Object.logexp_cage = PointerProperty(type=LOGEXP_PG_cage)


def unregister():
    del bpy.types.Object.logexp_cage
    del bpy.types.Object.logexp_edit
    del bpy.types.Object.logexp_morph
    del bpy.types.Scene.logexp
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)

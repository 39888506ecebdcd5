"""Shape-key morph operators: Bind, Bake (in-betweens or point cache), Unbind, Distortion,
and the path-constraint and blend-key lists."""

import bpy
import numpy as np
from bpy.props import EnumProperty

from ..core import mesh as mesh_core
from . import bridge, common, morph_live

DISTORTION_ATTRIBUTE = "LogExp Distortion"
RISKY_COLOR = (1.0, 0.85, 0.1, 1.0)  # faces Bind found risky
DISTORTION_FULL_SCALE = 0.25  # |log S| painted fully red: a quarter more or less length


class _Morph:
    runtime = morph_live.runtime


class LOGEXP_OT_morph_bind(_Morph, common.Bind, bpy.types.Operator):
    """Prepare the rotation-aware morph of the chosen shape keys and show it live in a
    result shape key driven by the factor"""

    bl_idname = "logexp.morph_bind"
    bl_label = "Bind Morph"


class LOGEXP_OT_morph_unbind(_Morph, common.Unbind, bpy.types.Operator):
    """Remove the live morph: delete its result key and unmute the source and target"""

    bl_idname = "logexp.morph_unbind"
    bl_label = "Unbind Morph"


class LOGEXP_OT_morph_bake(_Morph, common.BakePointCache, bpy.types.Operator):
    """Bake the morph so it plays and renders without this extension: as in-between shape
    keys driven by one slider, or as a point cache played by a Mesh Cache modifier"""

    bl_idname = "logexp.morph_bake"
    bl_label = "Bake Morph"

    target: EnumProperty(name="Bake To", default="INBETWEENS", items=[
        ("INBETWEENS", "In-between Shape Keys",
         "Exact in-between keys driven from one slider; exports as blend shapes"),
        ("POINTCACHE", "Point Cache",
         "A .pc2 file for the frame range, played by a Mesh Cache modifier"),
    ])

    def bake(self, context, obj):
        """Bake, unbind, and keep the source and target muted: the bake replaces them (job
        steps, see ``common.Long``)."""
        s = obj.logexp_morph
        names = (s.source_key, s.target_key)
        if self.target == "POINTCACHE":
            message = yield from self.bake_point_cache(context, obj)
        else:
            self.runtime.check_object(obj)
            message = yield from bake_inbetweens(obj, self.runtime.get_plan(obj))
        bridge.mute_keys(obj, names)
        return message


_NAME_BYTES = 63  # Blender's longest shape-key and custom-property name


def slider_name(obj):
    return f"LogExp {obj.logexp_morph.target_key}"


def bake_inbetweens(obj, plan):
    """Shape keys at t = 0, 1/(N+1), ..., 1, each driven by a hat function of one slider;
    unbinds. Job steps (``operators.jobs``): names are checked and positions computed, with a
    yield after each, before anything is added; the caller runs it in
    ``bridge.all_or_nothing`` so an error later removes what was added."""
    settings = obj.logexp_morph
    if settings.mode != "TWO_KEY":
        raise ValueError("In-between keys need the two-key mode (one slider); bake an N-way "
                         "blend to a point cache instead")
    n = settings.inbetweens
    ts = np.linspace(0.0, 1.0, n + 2)
    h = 1.0 / (n + 1)
    existing = set(bridge.shape_key_names(obj))
    names = [f"{settings.target_key} {t:.3f}" for t in ts]
    clash = [name for name in names if name in existing]
    if clash:
        raise ValueError(f'Shape key "{clash[0]}" already exists: remove the earlier bake '
                         "or rename it")
    slider = slider_name(obj)
    longest = max([slider] + names, key=lambda text: len(text.encode()))
    if len(longest.encode()) > _NAME_BYTES:
        over = len(longest.encode()) - _NAME_BYTES
        raise ValueError(f'The baked name "{longest}" is longer than Blender keeps '
                         f'({_NAME_BYTES} bytes): rename the target key '
                         f'"{settings.target_key}" {over} character(s) shorter')
    positions = []
    for i, t in enumerate(ts):
        positions.append(plan.evaluate(float(t)))
        yield 0.9 * (i + 1) / len(ts)
    bridge.add_slider(obj, slider, settings.factor,
                      f"Baked LogExp morph to {settings.target_key}")
    skip_source = settings.source_key == bridge.reference_key_name(obj)
    for t, name, X in zip(ts, names, positions):
        if t == 0.0 and skip_source:
            continue  # the basis itself: a key equal to it would add nothing
        name = bridge.add_shape_key(obj, name, X)
        bridge.drive_key_by_property(obj, name, slider,
                                     f"max(0.0, 1.0 - abs(s - {t:.9g}) * {1.0 / h:.9g})")
    # Key the slider like the factor was keyed, so the bake plays the same timing.
    bridge.copy_keyframes(obj, "logexp_morph.factor", slider)
    morph_live.runtime.unbind(obj)
    return (f"Baked {len(ts)} shape keys driven by the property \"{slider}\" of "
            f"\"{obj.name}\"; source and target stay muted")


class LOGEXP_OT_morph_show_distortion(_Morph, common.OnBoundMesh, bpy.types.Operator):
    """Paint each face by how much the morph stretches it at the current frame (blue: rigid,
    red: a quarter longer or shorter or more), in the colour attribute "LogExp Distortion"
    (numbered when a colour attribute of yours has that name)"""

    bl_idname = "logexp.morph_show_distortion"
    bl_label = "Show Distortion"

    def execute(self, context):
        obj = context.active_object
        try:
            plan = self.runtime.get_plan(obj)
            X = self.runtime.evaluate(obj, plan)
        except ValueError as err:
            return common.cancel(self, err)
        mesh = obj.data
        rest = plan.source if hasattr(plan, "source") else plan.basis
        stretch = mesh_core.face_distortion(rest, X, bridge.triangles(mesh)).stretch
        per_polygon = np.zeros(bridge.polygon_count(obj))
        np.maximum.at(per_polygon, bridge.triangle_polygons(mesh),
                      np.nan_to_num(stretch, nan=DISTORTION_FULL_SCALE,
                                    posinf=DISTORTION_FULL_SCALE))
        level = np.clip(per_polygon / DISTORTION_FULL_SCALE, 0.0, 1.0)
        rgba = np.stack([level, 0.15 * np.ones_like(level), 1.0 - level,
                         np.ones_like(level)], axis=1)
        risky = np.concatenate([getattr(plan, "sliver_faces", np.zeros(0, np.int64)),
                                getattr(plan, "turned_faces", np.zeros(0, np.int64))])
        if len(risky):
            rgba[bridge.triangle_polygons(mesh)[risky]] = RISKY_COLOR
        settings = obj.logexp_morph
        settings.distortion_attribute = bridge.set_face_colors(
            mesh, DISTORTION_ATTRIBUTE, rgba, ours=settings.distortion_attribute)
        note = (f"; {len(plan.sliver_faces)} sliver and {len(plan.turned_faces)} turned "
                "face(s) in yellow") if len(risky) else ""
        self.report({"INFO"}, f"Largest stretch {np.nanmax(per_polygon):.3f} (|log S|){note}")
        return {"FINISHED"}


class _Constraints:
    settings_attr, collection, index = "logexp_morph", "constraints", "constraint_index"


class LOGEXP_OT_morph_constraint_add(_Constraints, common.ListAdd, bpy.types.Operator):
    """Add a path constraint"""

    bl_idname = "logexp.morph_constraint_add"
    bl_label = "Add Path Constraint"


class LOGEXP_OT_morph_constraint_remove(_Constraints, common.ListRemove, bpy.types.Operator):
    """Remove the selected path constraint"""

    bl_idname = "logexp.morph_constraint_remove"
    bl_label = "Remove Path Constraint"


class _BlendKeys:
    settings_attr, collection, index = "logexp_morph", "blend_keys", "blend_index"


class LOGEXP_OT_morph_blend_key_add(_BlendKeys, common.ListAdd, bpy.types.Operator):
    """Add a blend key"""

    bl_idname = "logexp.morph_blend_key_add"
    bl_label = "Add Blend Key"


class LOGEXP_OT_morph_blend_key_remove(_BlendKeys, common.ListRemove, bpy.types.Operator):
    """Remove the selected blend key"""

    bl_idname = "logexp.morph_blend_key_remove"
    bl_label = "Remove Blend Key"


classes = (LOGEXP_OT_morph_bind, LOGEXP_OT_morph_unbind, LOGEXP_OT_morph_bake,
           LOGEXP_OT_morph_show_distortion, LOGEXP_OT_morph_constraint_add,
           LOGEXP_OT_morph_constraint_remove, LOGEXP_OT_morph_blend_key_add,
           LOGEXP_OT_morph_blend_key_remove)

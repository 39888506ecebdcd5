"""Shape-key morph operators: Bind, Bake (in-betweens or point cache), Unbind, Distortion."""

import bpy
import numpy as np
from bpy.props import EnumProperty

from ..core import mesh as mesh_core
from . import bridge, common, live, morph_live

DISTORTION_ATTRIBUTE = "LogExp Distortion"
DISTORTION_FULL_SCALE = 0.25  # |log S| painted fully red: a quarter more or less length


class LOGEXP_OT_morph_bind(bpy.types.Operator):
    """Prepare the rotation-aware morph of the chosen shape keys and show it live in a
    result shape key driven by the factor"""

    bl_idname = "logexp.morph_bind"
    bl_label = "Bind Morph"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return common.active_mesh(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        settings = obj.logexp_morph
        try:
            morph_live.check_object(obj)
            if settings.bound:
                unbind(obj)
            morph_live.forget(obj)
            plan = morph_live.build_plan(obj)
        except ValueError as err:
            return common.cancel(self, err)
        keys = obj.data.shape_keys
        muted = [b for b in morph_live.chosen_keys(obj)
                 if b != keys.reference_key and not b.mute]
        for block in muted:
            block.mute = True
        result = bridge.ensure_shape_key(obj, morph_live.RESULT_KEY, keys.reference_key)
        result.value = 1.0
        result.slider_min = 0.0
        result.mute = False
        settings.muted = "\t".join(b.name for b in muted)
        settings.result_key = result.name
        settings.signature = bridge.topology_text(obj.data)
        settings.bound = True
        live.lock_interface_for_render(context.scene)
        morph_live.remember(obj, plan)
        morph_live.apply(obj)
        notes = "; ".join(plan.warnings)
        self.report({"WARNING"} if notes else {"INFO"},
                    f'Bound "{obj.name}"' + (f" ({notes})" if notes else ""))
        return {"FINISHED"}


def unbind(obj):
    """Remove the result key and restore the keys muted at Bind."""
    settings = obj.logexp_morph
    keys = obj.data.shape_keys
    if keys is not None:
        result = keys.key_blocks.get(settings.result_key or morph_live.RESULT_KEY)
        if result is not None:
            obj.shape_key_remove(result)
        for name in filter(None, settings.muted.split("\t")):
            block = keys.key_blocks.get(name)
            if block is not None:
                block.mute = False
    settings.bound = False
    settings.result_key = ""
    settings.muted = ""
    morph_live.forget(obj)


LOGEXP_OT_morph_unbind = common.unbind_operator(
    "logexp.morph_unbind", "Unbind Morph",
    "Remove the live morph: delete its result key and unmute the source and target",
    morph_live.runtime, unbind=lambda obj: unbind(obj))


class LOGEXP_OT_morph_bake(bpy.types.Operator):
    """Bake the morph so it plays and renders without this extension: as in-between shape
    keys driven by one slider, or as a point cache played by a Mesh Cache modifier"""

    bl_idname = "logexp.morph_bake"
    bl_label = "Bake Morph"
    bl_options = {"REGISTER", "UNDO"}

    target: EnumProperty(name="Bake To", default="INBETWEENS", items=[
        ("INBETWEENS", "In-between Shape Keys",
         "Exact in-between keys driven from one slider; exports as blend shapes"),
        ("POINTCACHE", "Point Cache",
         "A .pc2 file for the frame range, played by a Mesh Cache modifier"),
    ])

    @classmethod
    def poll(cls, context):
        obj = common.active_mesh(cls, context)
        if obj is not None and not obj.logexp_morph.bound:
            cls.poll_message_set("Bind the morph first")
            return False
        return obj is not None

    def execute(self, context):
        obj = context.active_object
        try:
            morph_live.check_object(obj)
            plan = morph_live.get_plan(obj)
            if self.target == "INBETWEENS":
                message = bake_inbetweens(obj, plan)
            else:
                message = bake_point_cache(context, obj, plan)
        except (ValueError, OSError) as err:
            return common.cancel(self, err)
        self.report({"INFO"}, message)
        return {"FINISHED"}


def slider_name(obj):
    return f"LogExp {obj.logexp_morph.target_key}"


def bake_inbetweens(obj, plan):
    """Shape keys at t = 0, 1/(N+1), ..., 1, each driven by a hat function of one slider."""
    settings = obj.logexp_morph
    if settings.mode != "TWO_KEY":
        raise ValueError("In-between keys need the two-key mode (one slider); bake an N-way "
                         "blend to a point cache instead")
    n = settings.inbetweens
    ts = np.linspace(0.0, 1.0, n + 2)
    h = 1.0 / (n + 1)
    keys = obj.data.shape_keys
    basis = keys.reference_key
    names = [f"{settings.target_key} {t:.3f}" for t in ts]
    clash = [name for name in names if name in keys.key_blocks]
    if clash:
        raise ValueError(f'Shape key "{clash[0]}" already exists: remove the earlier bake '
                         "or rename it")
    positions = [plan.evaluate(float(t)) for t in ts]
    slider = slider_name(obj)
    obj[slider] = float(settings.factor)
    ui = obj.id_properties_ui(slider)
    ui.update(min=0.0, max=1.0, soft_min=0.0, soft_max=1.0,
              description=f"Baked LogExp morph to {settings.target_key}")
    skip_source = keys.key_blocks.get(settings.source_key) == basis
    for t, name, X in zip(ts, names, positions):
        if t == 0.0 and skip_source:
            continue  # the basis itself: a key equal to it would add nothing
        block = obj.shape_key_add(name=name, from_mix=False)
        block.relative_key = basis
        bridge.set_shape_key_positions(block, X)
        fcurve = block.driver_add("value")
        driver = fcurve.driver
        driver.type = "SCRIPTED"
        var = driver.variables.new()
        var.name = "s"
        var.type = "SINGLE_PROP"
        var.targets[0].id_type = "OBJECT"
        var.targets[0].id = obj
        var.targets[0].data_path = f'["{slider}"]'
        driver.expression = f"max(0.0, 1.0 - abs(s - {t:.9g}) * {1.0 / h:.9g})"
    _copy_factor_animation(obj, slider)
    unbind(obj)
    # The baked keys replace the source and target: keep those muted.
    for name in (settings.source_key, settings.target_key):
        block = keys.key_blocks.get(name)
        if block is not None and block != basis:
            block.mute = True
    return (f"Baked {len(ts)} shape keys driven by the property \"{slider}\" of "
            f"\"{obj.name}\"; source and target stay muted")


def _copy_factor_animation(obj, slider):
    """Key the slider like the factor was keyed, so the bake plays the same timing."""
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return
    from bpy_extras import anim_utils

    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    if bag is None:
        return
    source = next((fc for fc in bag.fcurves if fc.data_path == "logexp_morph.factor"), None)
    if source is None:
        return
    for kp in source.keyframe_points:
        obj[slider] = kp.co.y
        obj.keyframe_insert(f'["{slider}"]', frame=kp.co.x)
    target = next(fc for fc in bag.fcurves if fc.data_path == f'["{slider}"]')
    for kp_src, kp_dst in zip(source.keyframe_points, target.keyframe_points):
        kp_dst.interpolation = kp_src.interpolation
        kp_dst.easing = kp_src.easing
        kp_dst.handle_left_type, kp_dst.handle_right_type = (kp_src.handle_left_type,
                                                             kp_src.handle_right_type)
        kp_dst.handle_left, kp_dst.handle_right = kp_src.handle_left, kp_src.handle_right


def bake_point_cache(context, obj, plan):
    """Evaluate every frame of the range into a .pc2 file and play it with Mesh Cache."""
    settings = obj.logexp_morph
    absolute = live.bake_point_cache(context, obj, lambda: morph_live.evaluate(obj, plan),
                                     settings.frame_start, settings.frame_end,
                                     settings.cache_path, "morph")
    keys = obj.data.shape_keys
    names = (settings.source_key, settings.target_key)
    unbind(obj)
    for block in keys.key_blocks:
        if block.name in names and block != keys.reference_key:
            block.mute = True
    return (f"Baked frames {settings.frame_start}-{settings.frame_end} to {absolute} and "
            "added a Mesh Cache modifier")


class LOGEXP_OT_morph_show_distortion(bpy.types.Operator):
    """Paint each face by how much the morph stretches it at the current frame (blue: rigid,
    red: a quarter longer or shorter or more), in the colour attribute "LogExp Distortion\""""

    bl_idname = "logexp.morph_show_distortion"
    bl_label = "Show Distortion"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = common.active_mesh(cls, context)
        if obj is not None and not obj.logexp_morph.bound:
            cls.poll_message_set("Bind the morph first")
            return False
        return obj is not None

    def execute(self, context):
        obj = context.active_object
        try:
            plan = morph_live.get_plan(obj)
            X = morph_live.evaluate(obj, plan)
        except ValueError as err:
            return common.cancel(self, err)
        mesh = obj.data
        rest = plan.source if hasattr(plan, "source") else plan.basis
        stretch = mesh_core.face_distortion(rest, X, bridge.triangles(mesh)).stretch
        per_polygon = np.zeros(len(mesh.polygons))
        np.maximum.at(per_polygon, bridge.triangle_polygons(mesh),
                      np.nan_to_num(stretch, nan=DISTORTION_FULL_SCALE,
                                    posinf=DISTORTION_FULL_SCALE))
        level = np.clip(per_polygon / DISTORTION_FULL_SCALE, 0.0, 1.0)
        rgba = np.stack([level, 0.15 * np.ones_like(level), 1.0 - level,
                         np.ones_like(level)], axis=1)
        bridge.set_face_colors(mesh, DISTORTION_ATTRIBUTE, rgba)
        self.report({"INFO"}, f"Largest stretch {np.nanmax(per_polygon):.3f} (|log S|)")
        return {"FINISHED"}


LOGEXP_OT_morph_constraint_add, LOGEXP_OT_morph_constraint_remove = common.list_operators(
    "morph_constraint", "logexp_morph", "constraints", "constraint_index", "Path Constraint")
LOGEXP_OT_morph_blend_key_add, LOGEXP_OT_morph_blend_key_remove = common.list_operators(
    "morph_blend_key", "logexp_morph", "blend_keys", "blend_index", "Blend Key")

classes = (LOGEXP_OT_morph_bind, LOGEXP_OT_morph_unbind, LOGEXP_OT_morph_bake,
           LOGEXP_OT_morph_show_distortion, LOGEXP_OT_morph_constraint_add,
           LOGEXP_OT_morph_constraint_remove, LOGEXP_OT_morph_blend_key_add,
           LOGEXP_OT_morph_blend_key_remove)

"""Blender helpers for scripts/demo.py: generated meshes, keys, onion-skin ghosts, trails,
text labels, cameras and Workbench renders.

Everything here is plain bpy (no extension code), so the scenes it builds only hold meshes,
curves, text and keys: the saved .blend plays in any Blender.
"""

import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

FRAME_START, FRAME_END = 1, 25
RESOLUTION = (640, 360)

# Colours per method, sRGB-ish (the scenes use the Standard view transform).
BLENDER_EULER = (0.93, 0.48, 0.10)
BLENDER_QUAT = (0.85, 0.14, 0.20)
LOGEXP = (0.12, 0.38, 0.88)
SCREW = (0.05, 0.62, 0.42)
INK = (0.10, 0.10, 0.12)
GREY = (0.55, 0.55, 0.58)
LIGHT = (0.82, 0.82, 0.84)
BACKGROUND = (0.97, 0.97, 0.96)


def _linear(c):
    """sRGB component to the scene-linear value Blender stores in ``Object.color``."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _rgba(rgb):
    return (_linear(rgb[0]), _linear(rgb[1]), _linear(rgb[2]), 1.0)


def fade(rgb, amount):
    """``rgb`` mixed with white: amount 0 keeps the colour, 1 gives white."""
    return tuple(c + (1.0 - c) * amount for c in rgb)


# ----------------------------------------------------------------------------- scenes

def new_scene(name, light="STUDIO"):
    """An empty scene set up for Workbench renders with object colours.

    ``light`` "STUDIO" shades by the normal (3D views), "FLAT" shows the object colours as
    they are (diagrams seen from above)."""
    scene = bpy.data.scenes.new(name)
    scene.frame_start, scene.frame_end = FRAME_START, FRAME_END
    scene.frame_current = FRAME_START
    render = scene.render
    render.engine = "BLENDER_WORKBENCH"
    render.resolution_x, render.resolution_y = RESOLUTION
    render.resolution_percentage = 100
    render.film_transparent = False
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGB"
    render.image_settings.compression = 90
    scene.display.render_aa = "8"
    shading = scene.display.shading
    shading.light = light
    shading.color_type = "OBJECT"
    shading.show_object_outline = True
    shading.object_outline_color = (0.25, 0.25, 0.28)
    shading.show_specular_highlight = False
    shading.show_cavity = False
    shading.show_shadows = False
    shading.use_world_space_lighting = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    world = bpy.data.worlds.new(name)
    world.color = _rgba(BACKGROUND)[:3]
    scene.world = world
    return scene


def collection(scene, name):
    """A new collection named ``name`` (made unique by Blender) under the scene's master."""
    coll = bpy.data.collections.new(name)
    scene.collection.children.link(coll)
    return coll


def activate(scene):
    """Make ``scene`` the window's scene (operators and frame changes act on it)."""
    bpy.context.window.scene = scene
    # Blender 4.5 builds the new scene's depsgraph lazily: until then frame_set does not
    # evaluate its animation (5.x does it at once).
    bpy.context.evaluated_depsgraph_get()


def select_only(scene, objects):
    layer = scene.view_layers[0]
    for obj in scene.objects:
        obj.select_set(False, view_layer=layer)
    for obj in objects:
        obj.select_set(True, view_layer=layer)
    layer.objects.active = objects[0] if objects else None


# ----------------------------------------------------------------------------- meshes

def _mesh(name, verts, faces):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    mesh.update()
    return mesh


def prism_mesh(name, outline, z0, z1):
    """A polygon ``outline`` [(x, y), ...] (counter-clockwise) extruded from z0 to z1."""
    n = len(outline)
    verts = [(x, y, z0) for x, y in outline] + [(x, y, z1) for x, y in outline]
    faces = [list(range(n))[::-1], list(range(n, 2 * n))]
    faces += [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    return _mesh(name, verts, faces)


def boxes_mesh(name, boxes):
    """One mesh of axis-aligned boxes, each given by its (min, max) corners."""
    verts, faces = [], []
    for lo, hi in boxes:
        base = len(verts)
        for i in range(8):
            verts.append((hi[0] if i & 1 else lo[0], hi[1] if i & 2 else lo[1],
                          hi[2] if i & 4 else lo[2]))
        quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2),
                 (1, 3, 7, 5)]
        faces += [tuple(base + k for k in q) for q in quads]
    return _mesh(name, verts, faces)


def uv_sphere_mesh(name, radius, segments=24, rings=12):
    verts = [(0.0, 0.0, -radius)]
    for j in range(1, rings):
        phi = math.pi * j / rings - 0.5 * math.pi
        for i in range(segments):
            th = 2.0 * math.pi * i / segments
            verts.append((radius * math.cos(phi) * math.cos(th),
                          radius * math.cos(phi) * math.sin(th), radius * math.sin(phi)))
    verts.append((0.0, 0.0, radius))
    top = len(verts) - 1
    faces = [(0, 1 + (i + 1) % segments, 1 + i) for i in range(segments)]
    for j in range(rings - 2):
        a, b = 1 + j * segments, 1 + (j + 1) * segments
        faces += [(a + i, a + (i + 1) % segments, b + (i + 1) % segments, b + i)
                  for i in range(segments)]
    last = 1 + (rings - 2) * segments
    faces += [(last + i, last + (i + 1) % segments, top) for i in range(segments)]
    return _mesh(name, verts, faces)


def add_object(name, data, coll, color=GREY, matrix=None):
    obj = bpy.data.objects.new(name, data)
    coll.objects.link(obj)
    obj.color = _rgba(color)
    if matrix is not None:
        obj.matrix_world = matrix
    return obj


# ----------------------------------------------------------------------------- keys

def key_transform(obj, frame, location=None, euler=None, quaternion=None, scale=None):
    """Key the given channels of ``obj`` at ``frame`` (angles in degrees)."""
    if location is not None:
        obj.location = location
        obj.keyframe_insert("location", frame=frame)
    if euler is not None:
        obj.rotation_euler = [math.radians(a) for a in euler]
        obj.keyframe_insert("rotation_euler", frame=frame)
    if quaternion is not None:
        obj.rotation_quaternion = quaternion
        obj.keyframe_insert("rotation_quaternion", frame=frame)
    if scale is not None:
        obj.scale = scale
        obj.keyframe_insert("scale", frame=frame)


def fcurves(obj):
    """The F-curves of the object's action (slotted actions in 4.4+, no Action.fcurves in 5.x)."""
    from bpy_extras import anim_utils

    ad = obj.animation_data
    if ad is None or ad.action is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    return list(bag.fcurves) if bag is not None else []


def set_interpolation(obj, kind="LINEAR"):
    for fc in fcurves(obj):
        for kp in fc.keyframe_points:
            kp.interpolation = kind


def Matrix_translation(v):
    return Matrix.Translation(Vector(v))


def key_count(obj):
    return sum(len(fc.keyframe_points) for fc in fcurves(obj))


def run_inbetween(scene, objects, **settings):
    """``bpy.ops.logexp.inbetween`` on ``objects`` (selected, first one active) in ``scene``."""
    activate(scene)
    select_only(scene, objects)
    result = bpy.ops.logexp.inbetween(frame_start=FRAME_START, frame_end=FRAME_END, **settings)
    if result != {"FINISHED"}:
        raise RuntimeError(f"logexp.inbetween {settings} returned {result}")
    select_only(scene, [])
    return result


# ----------------------------------------------------------------------------- sampling

def sample_matrices(scene, obj, frames):
    """``matrix_world`` of ``obj`` at each (possibly fractional) frame, as numpy (k, 4, 4)."""
    out = np.empty((len(frames), 4, 4))
    for i, f in enumerate(frames):
        whole = math.floor(f)
        scene.frame_set(int(whole), subframe=float(f - whole))
        out[i] = np.array(obj.matrix_world)
    scene.frame_set(FRAME_START)
    return out


def dense_frames(per_frame=4):
    n = (FRAME_END - FRAME_START) * per_frame
    return [FRAME_START + i / per_frame for i in range(n + 1)]


def ghosts(obj, matrices, frames, color, coll, offsets=None, faded=0.65, lift=0.0):
    """Static copies of ``obj``'s mesh at ``matrices`` (onion skin), early ones paler.

    ``offsets`` (k, 3), if given, translate each copy (a film strip instead of an overlay);
    ``lift`` raises each copy that much above the previous one (later on top, seen from above).
    """
    made = []
    k = len(matrices)
    for i, (M, f) in enumerate(zip(matrices, frames)):
        M = Matrix(M.tolist())
        if offsets is not None:
            M = Matrix.Translation(Vector(offsets[i])) @ M
        if lift:
            M = Matrix.Translation((0.0, 0.0, lift * i)) @ M
        amount = faded * (1.0 - i / max(k - 1, 1))
        ghost = add_object(f"{obj.name} f{f:g}", obj.data, coll, fade(color, amount), M)
        made.append(ghost)
    return made


def trail(name, points, color, coll, radius=0.03):
    """A poly curve with a round bevel through ``points`` (k, 3)."""
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = radius
    curve.bevel_resolution = 2
    curve.use_fill_caps = True
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    flat = np.concatenate([np.asarray(points, float), np.ones((len(points), 1))], axis=1)
    spline.points.foreach_set("co", flat.astype(np.float32).ravel())
    return add_object(name, curve, coll, color)


def segment(name, a, b, color, coll, radius=0.02):
    return trail(name, [a, b], color, coll, radius)


# ----------------------------------------------------------------------------- cameras

def camera_top(scene, coll, center, width):
    """Orthographic camera looking straight down at ``center`` (x, y), ``width`` wide."""
    data = bpy.data.cameras.new(f"{scene.name} camera")
    data.type = "ORTHO"
    data.ortho_scale = width
    data.clip_start, data.clip_end = 0.1, 200.0
    cam = add_object(f"{scene.name} camera", data, coll)
    cam.location = (center[0], center[1], 50.0)
    cam.rotation_euler = (0.0, 0.0, 0.0)
    scene.camera = cam
    return cam


def camera_look(scene, coll, location, target, lens=50.0, shift=(0.0, 0.0)):
    """Perspective camera at ``location`` aimed at ``target``, z up; ``shift`` moves the
    frame (fractions of its width) without turning the camera."""
    data = bpy.data.cameras.new(f"{scene.name} camera")
    data.lens = lens
    data.shift_x, data.shift_y = shift
    data.clip_start, data.clip_end = 0.1, 200.0
    cam = add_object(f"{scene.name} camera", data, coll)
    cam.location = location
    direction = Vector(target) - Vector(location)
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    return cam


def _view_width(cam, depth):
    data = cam.data
    if data.type == "ORTHO":
        return data.ortho_scale
    return depth * data.sensor_width / data.lens


def label(cam, coll, text, u, v, size=0.035, color=INK, align="LEFT"):
    """A text object fixed to the camera at screen position (u, v).

    u runs from -0.5 (left edge) to 0.5 (right edge); v from -0.5 to 0.5 of the *width*
    (so the picture's top edge is at v = 0.5 * height / width); ``size`` is the letter height
    as a fraction of the picture width.
    """
    depth = 1.0
    width = _view_width(cam, depth)
    curve = bpy.data.curves.new(f"label: {text[:24]}", "FONT")
    curve.body = text
    curve.size = size * width
    curve.align_x = align
    curve.align_y = "CENTER"
    obj = add_object(curve.name, curve, coll, color)
    obj.parent = cam
    data = cam.data
    obj.location = ((u + data.shift_x) * width, (v + data.shift_y) * width, -depth)
    return obj


def text_facing(cam, coll, text, location, size, color=INK, align="CENTER"):
    """A text object at world ``location`` turned to face the camera (``size`` in world units)."""
    obj = text_at(coll, text, location, size, color, align)
    obj.rotation_euler = cam.rotation_euler.copy()  # cam has no parent; matrix_world may be stale
    return obj


def text_at(coll, text, location, size, color=INK, align="CENTER"):
    """A text object lying in the XY plane (for top views) at ``location``."""
    curve = bpy.data.curves.new(f"text: {text[:24]}", "FONT")
    curve.body = text
    curve.size = size
    curve.align_x = align
    curve.align_y = "CENTER"
    obj = add_object(curve.name, curve, coll, color)
    obj.location = location
    return obj


def top_edge():
    return 0.5 * RESOLUTION[1] / RESOLUTION[0]


# ----------------------------------------------------------------------------- render

def viewport_object_colours():
    """Solid shading with object colours in every 3D View, so the saved file looks like the
    renders when opened."""
    for screen in bpy.data.screens:
        for area in screen.areas:
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    space.shading.type = "SOLID"
                    space.shading.color_type = "OBJECT"



def render(scene, path, frame=FRAME_END):
    activate(scene)
    scene.frame_set(frame)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path


def fit_top_camera(scene, coll, points, margin=0.6, top_space=0.18, bottom_space=0.04):
    """Top camera framing ``points`` (k, 2 or 3), leaving ``top_space`` and ``bottom_space``
    (fractions of the picture height) free for labels."""
    pts = np.asarray(points, float)[:, :2]
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    aspect = RESOLUTION[0] / RESOLUTION[1]
    usable = 1.0 - top_space - bottom_space
    height = max((hi[1] - lo[1]) / usable, (hi[0] - lo[0]) / aspect)
    width = height * aspect
    cy = 0.5 * (lo[1] + hi[1]) + 0.5 * (top_space - bottom_space) * height
    return camera_top(scene, coll, (0.5 * (lo[0] + hi[0]), cy), width)


def mesh_points(obj, matrices):
    """World positions of ``obj``'s mesh vertices under each matrix: (k * n, 3)."""
    co = np.array([v.co for v in obj.data.vertices])
    hom = np.concatenate([co, np.ones((len(co), 1))], axis=1)
    return np.einsum("kij,nj->kni", np.asarray(matrices), hom)[..., :3].reshape(-1, 3)

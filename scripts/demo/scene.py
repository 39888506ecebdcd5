"""Scenes for the demo's pictures: Workbench set-up, colours, keys, onion-skin ghosts, trails,
cameras, labels fixed to the camera, renders and saving.

Everything here is plain bpy, so the saved scenes hold only meshes, curves, text and keys (and
the point caches the bakes write): the .blend files play in any Blender.
"""

import json
import math
import os
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..common import blender as B

FRAME_START, FRAME_END = 1, 25
FRAMES = list(range(FRAME_START, FRAME_END + 1))
RESOLUTION = (640, 360)
TOP = 0.5 * RESOLUTION[1] / RESOLUTION[0]  # label v of the picture's top edge

# Colours, sRGB (the scenes use the Standard view transform).
BLENDER_EULER = (0.93, 0.48, 0.10)
BLENDER_QUAT = (0.85, 0.14, 0.20)
LOGEXP = (0.12, 0.38, 0.88)
SCREW = (0.05, 0.62, 0.42)
PURPLE = (0.55, 0.36, 0.72)
INK = (0.10, 0.10, 0.12)
GREY = (0.55, 0.55, 0.58)
LIGHT = (0.82, 0.82, 0.84)
BACKGROUND = (0.97, 0.97, 0.96)


def rgba(rgb):
    """sRGB to the scene-linear RGBA Blender stores in colours."""
    return tuple(c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb) + (1.0,)


def srgb(linear):
    return tuple(x * 12.92 if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055
                 for x in linear[:3])


def fade(rgb, amount):
    """``rgb`` mixed with white: 0 keeps the colour, 1 gives white."""
    return tuple(c + (1.0 - c) * amount for c in rgb)


# ----------------------------------------------------------------------------- scenes

def new_scene(name, light="STUDIO", materials=False):
    """A scene for Workbench renders: object colours ("STUDIO" shades by the normal, "FLAT"
    shows the colours as they are), or with ``materials`` the materials' colours."""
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
    shading.color_type = "MATERIAL" if materials else "OBJECT"
    shading.show_object_outline = True
    shading.object_outline_color = (0.25, 0.25, 0.28)
    shading.show_specular_highlight = False
    shading.show_cavity = False
    shading.show_shadows = False
    shading.use_world_space_lighting = False
    if materials:
        render.dither_intensity = 0.0  # flat areas without noise: a smaller PNG
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.world = bpy.data.worlds.new(name)
    scene.world.color = rgba(BACKGROUND)[:3]
    return scene


def fresh_file():
    """An empty file; returns its placeholder scene (remove it once another is active)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.window.scene


def collection(scene, name):
    coll = bpy.data.collections.new(name)
    scene.collection.children.link(coll)
    return coll


def activate(scene):
    """Make ``scene`` the window's scene (operators and frame changes act on it)."""
    bpy.context.window.scene = scene
    # Blender 4.5 builds a new scene's depsgraph lazily: until then frame_set does not
    # evaluate its animation.
    bpy.context.evaluated_depsgraph_get()


def select_only(scene, objects):
    B.select_only(objects, scene)


def add_object(name, data, coll, color=GREY, matrix=None):
    obj = bpy.data.objects.new(name, data)
    coll.objects.link(obj)
    obj.color = rgba(color)
    if matrix is not None:
        obj.matrix_world = matrix
    return obj


def translation(v):
    return Matrix.Translation(Vector(v))


class Materials:
    """One material per colour (Workbench's "Material" colouring reads diffuse_color)."""

    def __init__(self, prefix, roughness):
        self.prefix, self.roughness, self.cache = prefix, roughness, {}

    def __call__(self, rgb):
        key = tuple(round(c, 4) for c in rgb)
        if key not in self.cache:
            mat = bpy.data.materials.new(f"{self.prefix} {key}")
            mat.diffuse_color = rgba(rgb)
            mat.roughness = self.roughness
            self.cache[key] = mat
        return self.cache[key]

    def colour_the_rest(self, scene):
        """Objects without materials (labels) get one of their object colour."""
        for obj in scene.objects:
            data = obj.data
            if data is not None and hasattr(data, "materials") and not len(data.materials):
                data.materials.append(self(srgb(obj.color)))


# ----------------------------------------------------------------------------- meshes

def prism_mesh(name, outline, z0, z1):
    """A counter-clockwise polygon ``outline`` [(x, y), ...] extruded from z0 to z1."""
    n = len(outline)
    verts = [(x, y, z0) for x, y in outline] + [(x, y, z1) for x, y in outline]
    faces = [list(range(n))[::-1], list(range(n, 2 * n))]
    faces += [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    return B.mesh(name, verts, faces)


def boxes_mesh(name, boxes):
    """One mesh of axis-aligned boxes, each given by its (min, max) corners."""
    verts, faces = [], []
    for lo, hi in boxes:
        base = len(verts)
        verts += [(hi[0] if i & 1 else lo[0], hi[1] if i & 2 else lo[1],
                   hi[2] if i & 4 else lo[2]) for i in range(8)]
        faces += [tuple(base + k for k in q) for q in ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4),
                                                        (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))]
    return B.mesh(name, verts, faces)


def uv_sphere_mesh(name, radius, segments=24, rings=12):
    verts = [(0.0, 0.0, -radius)]
    for j in range(1, rings):
        phi = math.pi * j / rings - 0.5 * math.pi
        verts += [(radius * math.cos(phi) * math.cos(2.0 * math.pi * i / segments),
                   radius * math.cos(phi) * math.sin(2.0 * math.pi * i / segments),
                   radius * math.sin(phi)) for i in range(segments)]
    verts.append((0.0, 0.0, radius))
    top, last = len(verts) - 1, 1 + (rings - 2) * segments
    faces = [(0, 1 + (i + 1) % segments, 1 + i) for i in range(segments)]
    for j in range(rings - 2):
        a, b = 1 + j * segments, 1 + (j + 1) * segments
        faces += [(a + i, a + (i + 1) % segments, b + (i + 1) % segments, b + i)
                  for i in range(segments)]
    faces += [(last + i, last + (i + 1) % segments, top) for i in range(segments)]
    return B.mesh(name, verts, faces)


def mesh_points(obj, matrices):
    """World positions of ``obj``'s vertices under each matrix: (k * n, 3)."""
    co = np.array([v.co for v in obj.data.vertices])
    hom = np.concatenate([co, np.ones((len(co), 1))], axis=1)
    return np.einsum("kij,nj->kni", np.asarray(matrices), hom)[..., :3].reshape(-1, 3)


# ----------------------------------------------------------------------------- keys, sampling

def key_transform(obj, frame, location=None, euler=None, quaternion=None, scale=None):
    """Key the given channels of ``obj`` at ``frame`` (Euler angles in degrees)."""
    for path, value in (("location", location), ("rotation_quaternion", quaternion),
                        ("scale", scale),
                        ("rotation_euler", euler and [math.radians(a) for a in euler])):
        if value is not None:
            setattr(obj, path, value)
            obj.keyframe_insert(path, frame=frame)


def key_count(obj):
    return sum(len(fc.keyframe_points) for fc in B.fcurves(obj))


def run_inbetween(scene, objects, **settings):
    """``logexp.inbetween`` over frames 1-25 on ``objects`` (selected, the first active)."""
    activate(scene)
    select_only(scene, objects)
    B.op(bpy.ops.logexp.inbetween, frame_start=FRAME_START, frame_end=FRAME_END, **settings)
    select_only(scene, [])


def sample_matrices(scene, obj, frames):
    """``matrix_world`` of ``obj`` at each (possibly fractional) frame, (k, 4, 4)."""
    out = np.empty((len(frames), 4, 4))
    for i, f in enumerate(frames):
        scene.frame_set(math.floor(f), subframe=float(f - math.floor(f)))
        out[i] = np.array(obj.matrix_world)
    scene.frame_set(FRAME_START)
    return out


def sample_positions(scene, objects, frames=FRAMES):
    """Evaluated positions of each object at every frame: [(frames, n, 3)] in their order."""
    activate(scene)
    out = [[] for _ in objects]
    for f in frames:
        scene.frame_set(f)
        for track, obj in zip(out, objects):
            track.append(B.evaluated(obj))
    scene.frame_set(FRAME_START)
    return [np.stack(track) for track in out]


def dense_frames(per_frame=4):
    n = (FRAME_END - FRAME_START) * per_frame
    return [FRAME_START + i / per_frame for i in range(n + 1)]


def ghosts(obj, matrices, frames, color, coll, offsets=None, faded=0.65, lift=0.0):
    """Static copies of ``obj``'s mesh at ``matrices`` (onion skin), early ones paler;
    ``offsets`` (k, 3) translate each copy, ``lift`` raises each above the previous one."""
    k = len(matrices)
    for i, (M, f) in enumerate(zip(matrices, frames)):
        M = Matrix(M.tolist())
        if offsets is not None:
            M = Matrix.Translation(Vector(offsets[i])) @ M
        if lift:
            M = Matrix.Translation((0.0, 0.0, lift * i)) @ M
        add_object(f"{obj.name} f{f:g}", obj.data, coll,
                   fade(color, faded * (1.0 - i / max(k - 1, 1))), M)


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


# ----------------------------------------------------------------------------- cameras, text

def camera(scene, coll, location, rotation, ortho_scale=None, lens=50.0, shift=(0.0, 0.0),
           clip_end=200.0):
    """The scene's camera: orthographic ``ortho_scale`` wide, or perspective with ``lens``."""
    data = bpy.data.cameras.new(f"{scene.name} camera")
    if ortho_scale is not None:
        data.type, data.ortho_scale = "ORTHO", ortho_scale
    data.lens = lens
    data.shift_x, data.shift_y = shift
    data.clip_start, data.clip_end = 0.1, clip_end
    cam = add_object(f"{scene.name} camera", data, coll)
    cam.location, cam.rotation_euler = location, rotation
    scene.camera = cam
    return cam


def camera_look(scene, coll, location, target, lens=50.0, shift=(0.0, 0.0)):
    """Perspective camera at ``location`` aimed at ``target``, z up."""
    direction = Vector(target) - Vector(location)
    return camera(scene, coll, location, direction.to_track_quat("-Z", "Y").to_euler(),
                  lens=lens, shift=shift)


def fit_top_camera(scene, coll, points, margin=0.6, top_space=0.18, bottom_space=0.04):
    """Orthographic camera looking down, framing ``points`` (k, 2 or 3) with ``top_space`` and
    ``bottom_space`` (fractions of the height) free for labels."""
    pts = np.asarray(points, float)[:, :2]
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    aspect = RESOLUTION[0] / RESOLUTION[1]
    height = max((hi[1] - lo[1]) / (1.0 - top_space - bottom_space), (hi[0] - lo[0]) / aspect)
    cy = 0.5 * (lo[1] + hi[1]) + 0.5 * (top_space - bottom_space) * height
    return camera(scene, coll, (0.5 * (lo[0] + hi[0]), cy, 50.0), (0.0, 0.0, 0.0),
                  ortho_scale=height * aspect)


def _text(coll, text, size, color, align):
    curve = bpy.data.curves.new(f"text: {text[:24]}", "FONT")
    curve.body = text
    curve.size = size
    curve.align_x = align
    curve.align_y = "CENTER"
    return add_object(curve.name, curve, coll, color)


def label(cam, coll, text, u, v, size=0.035, color=INK, align="LEFT"):
    """Text fixed to the camera at picture position (u, v): u from -0.5 (left) to 0.5, v from
    -TOP to TOP, both fractions of the width, as is ``size`` (the letter height)."""
    data = cam.data
    width = data.ortho_scale if data.type == "ORTHO" else data.sensor_width / data.lens
    obj = _text(coll, text, size * width, color, align)
    obj.parent = cam
    obj.location = ((u + data.shift_x) * width, (v + data.shift_y) * width, -1.0)
    return obj


def text_at(coll, text, location, size, color=INK, align="CENTER", facing=None):
    """Text at world ``location`` (``size`` in world units), in the XY plane or turned to
    face the camera ``facing``."""
    obj = _text(coll, text, size, color, align)
    obj.location = location
    if facing is not None:
        obj.rotation_euler = facing.rotation_euler.copy()
    return obj


# ----------------------------------------------------------------------------- output

def viewport_shading(color_type="OBJECT"):
    """Solid shading in every 3D View, so the saved file looks like the renders."""
    for screen in bpy.data.screens:
        for area in screen.areas:
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    space.shading.type = "SOLID"
                    space.shading.color_type = color_type


def render(scene, path, frame=FRAME_END):
    activate(scene)
    scene.frame_set(frame)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path


def save_blend(path):
    """Save the file compressed, without a .blend1 backup of the one it replaces."""
    paths = bpy.context.preferences.filepaths
    versions = paths.save_version
    paths.save_version = 0
    try:
        bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False, compress=True)
    finally:
        paths.save_version = versions
    return path


def file_of_scenes(placeholder, scenes, path, color_type="OBJECT"):
    """Drop the placeholder scene, rewind ``scenes`` and save them as one file."""
    activate(scenes[0])
    if placeholder.name in bpy.data.scenes:
        bpy.data.scenes.remove(placeholder)
    for scene in scenes:
        scene.frame_set(FRAME_START)
    viewport_shading(color_type)
    return save_blend(path)


def write_json(out_dir, name, data, started=None):
    """``data`` as ``name`` in out_dir (with "_seconds" since ``started``); returns the path."""
    if started is not None:
        data["_seconds"] = round(time.perf_counter() - started, 2)
    path = os.path.join(out_dir, name)
    with open(path, "w") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")
    return path

"""Esc on long binds and bakes (test_cancel.py; issue 14 row 4).

There is no window in a background run, so Esc is simulated the way the modal operator's Esc
handler does it: ``job.cancel()``, here from a ``jobs.listeners`` callback at the k-th progress
step. Every k from the first step to the last is tried, each on a fresh copy of the file.
"""

import hashlib
import os
import time

import bpy
import numpy as np

from scenarios import addon, cage, edit, morph, scene
from scenarios.scene import run_op_reporting, select_only

MAX_STEPS = 40  # more progress steps than any operator here makes


def _digest(values):
    return hashlib.sha256(np.ascontiguousarray(values, dtype=np.float32).tobytes()).hexdigest()


def _dump(struct):
    """The values of a property group (its collections item by item, ID pointers by name)."""
    out = {}
    for prop in struct.bl_rna.properties:
        name = prop.identifier
        if name == "rna_type":
            continue
        value = getattr(struct, name)
        if prop.type == "COLLECTION":
            out[name] = [_dump(item) for item in value]
        elif prop.type == "POINTER":
            out[name] = getattr(value, "name", None) if isinstance(value, bpy.types.ID) \
                else (_dump(value) if value is not None else None)
        elif hasattr(value, "__len__") and not isinstance(value, (str, set)):
            out[name] = [round(float(v), 9) for v in value]
        elif isinstance(value, float):
            out[name] = round(value, 9)
        else:
            out[name] = value if not isinstance(value, set) else sorted(value)
    return out


def state(obj):
    """What a cancelled operator must leave as it was: the object's shape keys (names, mute,
    value, coordinates, drivers), its vertices, modifiers, custom properties, f-curves, its
    three tools' settings, the scene frame and the files of the .blend's folder."""
    keys = obj.data.shape_keys
    drivers = keys.animation_data.drivers if keys and keys.animation_data else []
    folder = bpy.path.abspath("//") if bpy.data.filepath else ""
    files = {}
    if folder:
        for name in sorted(os.listdir(folder)):
            path = os.path.join(folder, name)
            if os.path.isfile(path) and not name.endswith((".blend", ".blend1")):
                with open(path, "rb") as fh:
                    files[name] = hashlib.sha256(fh.read()).hexdigest()
    return {
        "keys": [(k.name, k.mute, round(k.value, 6), k.relative_key.name,
                  _digest(addon.bridge.shape_key_positions(k))) for k in keys.key_blocks]
        if keys else [],
        "drivers": sorted((fc.data_path, fc.driver.expression) for fc in drivers),
        "vertices": _digest(addon.bridge.vertex_positions(obj.data)),
        "modifiers": [(m.name, m.type) for m in obj.modifiers],
        "props": sorted(obj.keys()),
        "fcurves": sorted((fc.data_path, len(fc.keyframe_points)) for fc in scene.fcurves(obj)),
        "tools": {attr: _dump(getattr(obj, attr))
                  for attr in ("logexp_morph", "logexp_edit", "logexp_cage")},
        "frame": bpy.context.scene.frame_current,
        "files": files,
        "evaluated": _digest(scene.evaluated(obj)),
    }


def _cancel_at(step):
    """A listener that requests the cancel at progress step ``step`` (0: the first), as Esc
    does; it records every step it saw."""
    seen = []

    def listener(job):
        seen.append(round(job.fraction, 6))
        if len(seen) == step + 1:
            job.cancel()

    return listener, seen


def cancel_every_step(setup, operator, path, **options):
    """For k = 0, 1, ...: open the file ``setup`` saved at ``path``, run ``operator`` with a
    cancel at progress step k; stop at the first k the operator finishes before reaching.
    Each cancelled run: what it returned and reported, and whether the state is unchanged."""
    obj_name = setup(path)
    runs = []
    for k in range(MAX_STEPS):
        bpy.ops.wm.open_mainfile(filepath=path)
        obj = bpy.data.objects[obj_name]
        select_only(obj)
        bpy.context.scene.frame_set(3)
        before = state(obj)
        listener, seen = _cancel_at(k)
        addon.jobs.listeners.append(listener)
        try:
            ret, msg, printed = run_op_reporting(operator, **options)
        finally:
            addon.jobs.listeners.remove(listener)
        after = state(obj)
        runs.append({"step": k, "ret": ret, "msg": msg, "steps": seen,
                     "cancelled_report": "cancelled: nothing was changed" in printed,
                     "unchanged": before == after,
                     "diff": {key: (before[key], after[key]) for key in before
                              if before[key] != after[key]}})
        if len(seen) <= k:  # the cancel came after the last step: the operator finished
            break
    return {"runs": runs}


def _save(path):
    scene.save(path)


def morph_setup(bound=False, keyed=False):
    def setup(path):
        obj, _, _ = morph.make_bar(cuts=4)
        s = obj.logexp_morph
        s.source_key, s.target_key = "Basis", "Bend"
        s.factor = 0.4
        if bound or keyed:
            morph.bind(obj)
        if keyed:
            morph.key_factor(obj, frames=(1, 6), values=(0.0, 1.0))
            s.frame_start, s.frame_end, s.cache_path = 1, 6, "//bar.pc2"
            with open(os.path.join(os.path.dirname(path), "bar.pc2"), "wb") as fh:
                fh.write(b"an earlier cache")
        _save(path)
        return obj.name
    return setup


def cage_setup(bound=False):
    def setup(path):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, segments=32, ring_count=24)
        ball = bpy.context.active_object
        ball.name = "Ball"
        box = scene.subdivided_primitive(bpy.ops.mesh.primitive_cube_add, "Cage", 1, size=2.0)
        ball.logexp_cage.cage = box
        select_only(ball)
        if bound:
            cage.bind()
            box.location.x = 0.3
            box.keyframe_insert("location", frame=1)
            box.location.x = -0.3
            box.keyframe_insert("location", frame=5)
            ball.logexp_cage.frame_start, ball.logexp_cage.frame_end = 1, 5
        _save(path)
        return ball.name
    return setup


def edit_setup(bound=False):
    def setup(path):
        obj, _, _ = edit.make_bar(along=8)
        ctrl = edit.control()
        s = obj.logexp_edit
        s.anchor_group = "Anchor"
        item = s.handles.add()
        item.vertex_group, item.control = "Top", ctrl
        select_only(obj)
        if bound:
            bpy.ops.logexp.edit_bind()
            ctrl.keyframe_insert("location", frame=1)
            ctrl.location = (1.0, 0.0, 3.5)
            ctrl.keyframe_insert("location", frame=4)
            s.frame_start, s.frame_end = 1, 4
        _save(path)
        return obj.name
    return setup


def morph_bind(path):
    return cancel_every_step(morph_setup(), bpy.ops.logexp.morph_bind, path)


def morph_rebind(path):
    return cancel_every_step(morph_setup(bound=True), bpy.ops.logexp.morph_bind, path)


def cage_bind(path):
    return cancel_every_step(cage_setup(), bpy.ops.logexp.cage_bind, path)


def edit_bind(path):
    return cancel_every_step(edit_setup(), bpy.ops.logexp.edit_bind, path)


def morph_bake_inbetweens(path):
    return cancel_every_step(morph_setup(bound=True), bpy.ops.logexp.morph_bake, path,
                             target="INBETWEENS")


def morph_bake_point_cache(path):
    return cancel_every_step(morph_setup(keyed=True), bpy.ops.logexp.morph_bake, path,
                             target="POINTCACHE")


def cage_bake(path):
    return cancel_every_step(cage_setup(bound=True), bpy.ops.logexp.cage_bake, path)


def edit_bake(path):
    return cancel_every_step(edit_setup(bound=True), bpy.ops.logexp.edit_bake, path)


def case(name, path):
    """One of the cases above by name (test_cancel_at_every_step_changes_nothing)."""
    cases = {f.__name__: f for f in (morph_bind, morph_rebind, cage_bind, edit_bind,
                                     morph_bake_inbetweens, morph_bake_point_cache, cage_bake,
                                     edit_bake)}
    return cases[name](path)


def cancel_running_is_esc(path):
    """``jobs.cancel_running()`` (the public request, what Esc does) stops the running
    bind; with no job running it says so."""
    morph_setup()(path)
    obj = bpy.data.objects["Bar"]
    before = state(obj)
    idle = addon.jobs.cancel_running()
    addon.jobs.listeners.append(lambda job: addon.jobs.cancel_running())
    try:
        ret, msg, printed = run_op_reporting(bpy.ops.logexp.morph_bind)
    finally:
        addon.jobs.listeners.clear()
    return {"idle": idle, "ret": ret, "unchanged": state(obj) == before,
            "report": "cancelled: nothing was changed" in printed}


def invoke_without_a_window(path):
    """Invoked as the UI does ('INVOKE_DEFAULT'), in a background run (no window to show
    progress in, no events to send Esc): the bind and the bake run at once, the bind with
    progress lines on the console."""
    morph_setup()(path)
    obj = bpy.data.objects["Bar"]
    ret_bind, printed = scene.printed(
        lambda: sorted(bpy.ops.logexp.morph_bind("INVOKE_DEFAULT")))
    s = obj.logexp_morph
    morph.key_factor(obj, frames=(1, 4), values=(0.0, 1.0))
    s.frame_start, s.frame_end, s.cache_path = 1, 4, "//bar.pc2"
    ret_bake = sorted(bpy.ops.logexp.morph_bake("INVOKE_DEFAULT", target="POINTCACHE"))
    return {"background": bpy.app.background, "bind": ret_bind, "bake": ret_bake,
            "bound_then": s.bound, "lines": [ln for ln in printed.splitlines()
                                              if ln.startswith("LogExp Deform: Bind Morph")],
            "cache": os.path.isfile(bpy.path.abspath("//bar.pc2"))}


def stepwise_bind_on_a_worker(path, cancel):
    """The modal run's pieces without a window: the cage bind's job advanced by ``step`` as
    the timer does, its core on a worker thread; with ``cancel``, Esc (``job.cancel()``) while
    the worker runs. The plan equals the one built at once."""
    cage_setup()(path)
    ball = bpy.data.objects["Ball"]
    runtime = addon.cage_live.runtime
    whole = runtime.build_plan(ball)
    V, _ = cage.cage_now(ball)
    runtime._rest_cages.clear()  # what a finished build sets at its last step
    job = addon.jobs.Job(runtime.build_steps(ball, fresh=True), "test")
    steps, worker_seen, outcome = 0, False, "finished"
    started = time.perf_counter()
    try:
        while not job.step(0.001):
            steps += 1
            worker_seen = worker_seen or job._worker is not None
            if cancel and worker_seen:
                job.cancel()
            if time.perf_counter() - started > 120:
                raise AssertionError("the job did not end")
            time.sleep(0.001)
    except addon.jobs.Cancelled as err:
        outcome = str(err)
    out = {"outcome": outcome, "steps": steps, "worker": worker_seen,
           "rest_cages_set": len(runtime._rest_cages),
           "bound": ball.logexp_cage.bound}
    if not cancel:
        out["stepwise"] = job.result.evaluate(V * 1.1)
        out["whole"] = whole.evaluate(V * 1.1)
    return out


def morph_bind_in_the_interface(path):
    """Bind as in the interface (not headless): the path table is made inside the bind, with
    its progress; Esc while it is made cancels the bind and changes nothing."""
    morph_setup()(path)
    headless = addon.bridge.is_headless
    addon.bridge.is_headless = lambda: False
    try:
        out = {}
        for label, cancel_from in (("finished", None), ("cancelled", 0.8)):
            bpy.ops.wm.open_mainfile(filepath=path)
            obj = bpy.data.objects["Bar"]
            select_only(obj)
            before = state(obj)
            seen = []

            def listener(job, cancel_from=cancel_from):
                seen.append(job.fraction)
                if cancel_from is not None and job.fraction >= cancel_from:
                    job.cancel()

            addon.jobs.listeners.append(listener)
            try:
                ret, msg, printed = run_op_reporting(bpy.ops.logexp.morph_bind)
            finally:
                addon.jobs.listeners.remove(listener)
            plan = addon.morph_live.runtime.cached(obj) if obj.logexp_morph.bound else None
            out[label] = {"ret": ret, "steps": len(seen),
                          "table_steps": sum(0.64 < f < 1.0 for f in seen),
                          "tabulated": plan is not None and plan.tabulated,
                          "table": plan is not None and plan.table is not None,
                          "cancelled_report": "cancelled: nothing was changed" in printed,
                          "unchanged": state(obj) == before}
    finally:
        addon.bridge.is_headless = headless
    return out

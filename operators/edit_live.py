"""Live Poisson editing: control objects move handle regions, the mesh follows at once.

In ARAP mode a viewport update runs ``live_iterations`` ARAP iterations, continuing from the
previous update's result while the controls move a little per update (``warm=True``: over a
drag the updates add up to one converging iteration); once the controls have been still for ``SETTLE_SECONDS`` (the user let go, or playback stopped) the shown frame is
solved again at final quality, which Bake and Apply always use (the core iterates until the
result has converged). Renders use final quality.

Bind stores each control's world matrix (and its Euler channels); a handle's transform is
then, in the mesh's own space, ``W_now^-1 C_now C_bind^-1 W_bind`` (W the mesh's world matrix,
C the control's), so moving mesh and controls together changes nothing. The rotation branch
of each handle comes from the control's Euler channels when it has them (a control keyed
0 -> 720 deg twists two turns, at any frame, in any order), and otherwise from the previous
solve (a handle dragged past 180 deg keeps turning the same way).
"""

import math

import numpy as np

from ..core import inbetween as path_core
from ..core import poisson, polar
from . import bridge, jobs, live, plans

RESULT_KEY = "LogExp Edit"
BLEND = {"LOGEXP": "logexp", "LINEAR": "linear"}
MODE = {"ARAP": "arap", "HARMONIC": "harmonic"}
SETTLE_SECONDS = 0.3
# The add-on preference "Live Preview Quality" (ui/preferences.py): what a viewport update
# of an ARAP edit solves. FAST: at most one ARAP iteration; BALANCED: the object's Live
# Iterations; FINAL: every update iterated until converged (no settle pass needed).
PREVIEW_QUALITIES = ("FAST", "BALANCED", "FINAL")
_quality_source = None


def read_preview_quality_from(source):
    """Read the Live Preview Quality from ``source()`` (the preferences install it; None:
    BALANCED), at every live update, so a change or a reload of the preferences holds at once."""
    global _quality_source
    _quality_source = source


def preview_quality():
    """The Live Preview Quality now: one of PREVIEW_QUALITIES."""
    value = _quality_source() if _quality_source is not None else None
    return value if value in PREVIEW_QUALITIES else "BALANCED"
_EULER_STEP = math.radians(60.0)  # channel samples closer than 180 deg: no branch is skipped


def _matrix(values):
    return np.array(values, dtype=np.float64).reshape(4, 4)


def _check_control_scale(handle, matrix, at_bind=False):
    """ValueError naming the handle's control when ``matrix`` (its world matrix now, or at
    Bind) scales some axis to zero: a handle transform must be invertible."""
    sigma = np.linalg.svd(matrix[:3, :3], compute_uv=False)
    if sigma[0] == 0.0 or sigma[-1] <= 1e-9 * sigma[0]:
        name = handle.control.name if handle.control is not None else "?"
        when = "had a zero scale at Bind" if at_bind else "has a zero scale"
        fix = "give it a non-zero scale and press Bind again" if at_bind \
            else "give it a non-zero scale"
        raise ValueError(f'The control "{name}" of handle "{handle.vertex_group}" {when} on '
                         f"an axis, so its motion cannot be followed: {fix}")


class EditRuntime(live.Runtime):
    """The edit's runtime; besides the shared state it keeps, per object, what quality the
    shown result has and whether a final solve is due once the controls are still."""

    tool = "edit"
    attr = "logexp_edit"
    result_name = RESULT_KEY
    applied_name = "LogExp Edit Applied"
    select_message = "Select a mesh object to edit"

    def __init__(self):
        super().__init__()
        self._quality = {}
        self._settle_callback = self._settle  # one object, so a timer can be moved on
        self._frames = {}  # object id -> the world stretch the plan was built in

    def plan_key(self, obj):
        s = obj.logexp_edit
        return (s.anchor_group, tuple(h.vertex_group for h in s.handles), s.order) \
            + bridge.counts(obj)

    def build_steps(self, obj, fresh=False):
        """Weights and factorisation for the object's settings (``live.Runtime.build_steps``).
        Raises ValueError on bad input."""
        self.check_object(obj)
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
                raise ValueError(f'Handle "{h.vertex_group}": the mesh cannot be its own '
                                 "control")
        if len(set(names)) != len(names):
            raise ValueError("A vertex group is used by two handles: give each handle its own")
        for h in s.handles:
            _check_control_scale(h, bridge.world_matrix(h.control))
        anchor = (bridge.vertex_group_indices(obj, s.anchor_group) if s.anchor_group
                  else np.zeros(0, dtype=np.int64))
        if s.anchor_group and anchor.size == 0:
            raise ValueError(f'The anchor group "{s.anchor_group}" is empty: assign vertices '
                             "to it, or clear it to use two or more handles alone")
        handles = []
        for name in names:
            idx = bridge.vertex_group_indices(obj, name)
            if idx.size == 0:
                raise ValueError(f'Handle group "{name}" is empty: assign vertices to it')
            handles.append(idx)
        faces = bridge.triangles(obj.data)
        if len(faces) == 0:
            raise ValueError(f'"{obj.name}" has no faces to edit')
        # Bound in the mesh's world shape (the Poisson and ARAP solves measure lengths and
        # angles), so an unapplied scale edits it as the mesh with its scale applied: the
        # shape at Bind (saved with the file as bind_matrix) when rebuilt after a load.
        frame = bridge.world_stretch(obj) if fresh or not s.bound else polar.stretch(
            _matrix(s.bind_matrix)[:3, :3])
        rest = live.checked_positions(obj, bridge.rest_positions(obj))
        options = dict(order=int(s.order), blend=BLEND[s.blend], mode=MODE[s.mode],
                       live_iterations=s.live_iterations)
        yield 0.1
        plan = yield jobs.Offload(lambda _progress: poisson.bind(
            rest @ frame, faces, anchor, handles, **options), 0.1, 1.0)
        self._frames[bridge.object_id(obj)] = frame
        return plan

    def fingerprint_parts(self, obj):
        """The topology, the basis, and the anchor and handle groups."""
        s = obj.logexp_edit
        groups = [s.anchor_group] if s.anchor_group else []
        groups += [h.vertex_group for h in s.handles if h.vertex_group]
        parts = super().fingerprint_parts(obj) + [plans.basis_part(obj)]
        for group in groups:
            parts += plans.group_parts(obj, group)
        return parts

    def on_bind(self, obj, plan):
        """Save where the mesh and every control are now: handle motion counts from here."""
        s = obj.logexp_edit
        s.bind_matrix = bridge.world_matrix(obj).reshape(-1).tolist()
        for h in s.handles:
            h.bind_matrix = bridge.world_matrix(h.control).reshape(-1).tolist()
            h.bind_euler = bridge.rotation_euler(h.control)
        self.restart(obj, plan)

    def handle_transforms(self, obj, frame=None, depsgraph=None):
        """(h, 4, 4) transforms of the handles in the plan's space (the mesh's space mapped
        by ``frame``, (3, 3), default the identity), and their rotation references; mesh and
        controls as ``depsgraph`` evaluated them (a render's frame)."""
        s = obj.logexp_edit
        W_bind = _matrix(s.bind_matrix)
        F = np.eye(4)
        if frame is not None:
            F[:3, :3] = frame
        to_mesh = F @ np.linalg.inv(bridge.world_matrix(bridge.evaluated(obj, depsgraph)))
        transforms, references = [], []
        for h in s.handles:
            if not bridge.exists(h.control):
                raise ValueError(f'The control object of handle "{h.vertex_group}" was '
                                 "deleted: pick another control, or Unbind")
            control = bridge.evaluated(h.control, depsgraph)
            C_now, C_bind = bridge.world_matrix(control), _matrix(h.bind_matrix)
            _check_control_scale(h, C_bind, at_bind=True)
            _check_control_scale(h, C_now)
            T = to_mesh @ C_now @ np.linalg.inv(C_bind) @ W_bind @ np.linalg.inv(F)
            transforms.append(T)
            references.append(self._channel_reference(obj, h, F, depsgraph)
                              if bridge.rotates_in_euler(control)
                              else np.array(h.last_log, dtype=np.float64))
        return np.array(transforms), np.array(references)

    @staticmethod
    def _channel_reference(obj, handle, frame=np.eye(4), depsgraph=None):
        """Rotation vector of the handle's turn as its Euler channels tell it (whole turns
        kept), expressed in the mesh's space mapped by ``frame`` (4, 4); control and mesh as
        ``depsgraph`` evaluated them."""
        control = bridge.evaluated(handle.control, depsgraph)
        obj = bridge.evaluated(obj, depsgraph)
        start = np.array(handle.bind_euler, dtype=np.float64)
        end = np.array(bridge.rotation_euler(control), dtype=np.float64)
        steps = int(np.ceil(np.abs(end - start).max() / _EULER_STEP)) + 2
        rotations = bridge.euler_matrices(
            control, [start + s * (end - start) for s in np.linspace(0.0, 1.0, steps)])
        body = path_core.unwrap_rotations(rotations)[-1]
        # Channel rotations act in the control's parent frame: R_bind^T R_now in body terms,
        # i.e. R_bind body in the parent frame; carry that into world and then mesh space.
        parent = bridge.world_matrix(control) @ np.linalg.inv(bridge.basis_matrix(control))
        to_mesh = frame @ np.linalg.inv(bridge.world_matrix(obj)) @ parent
        R_frame = path_core.split(to_mesh)[0] if np.linalg.det(to_mesh[:3, :3]) > 0 \
            else np.eye(3)
        return R_frame @ (rotations[0] @ body)

    def inputs(self, obj, depsgraph=None):
        s = obj.logexp_edit
        controls = [bridge.evaluated(h.control, depsgraph) for h in s.handles]
        mats = [bridge.world_matrix(bridge.evaluated(obj, depsgraph))] + [
            bridge.world_matrix(c) if c else np.zeros((4, 4)) for c in controls]
        channels = [bridge.rotation_euler(c) if c else () for c in controls]
        return (np.array(mats), tuple(channels), s.blend, s.mode, s.live_iterations,
                preview_quality())

    @staticmethod
    def live_iterations(obj):
        """ARAP iterations of a viewport update of ``obj`` as the Live Preview Quality
        preference says, or None for a final (converged) solve."""
        s = obj.logexp_edit
        quality = preview_quality()
        if quality == "FINAL":
            return None
        return min(1, s.live_iterations) if quality == "FAST" else s.live_iterations

    def evaluate(self, obj, plan=None, inputs=None, live_quality=False, depsgraph=None):
        """Positions at final quality (Bake, Apply, renders), or at live quality; mesh and
        controls as ``depsgraph`` evaluated them (without one, as they are)."""
        plan = plan or self.get_plan(obj)
        s = obj.logexp_edit
        plan.blend = BLEND[s.blend]
        plan.mode = MODE[s.mode]
        plan.live_iterations = s.live_iterations
        frame = self._frames[bridge.object_id(obj)]
        bridge.check_world_stretch(obj, frame)
        transforms, references = self.handle_transforms(obj, frame, depsgraph)
        X = plan.evaluate(transforms, rotation_reference=references,
                          iterations=self.live_iterations(obj) if live_quality else None,
                          warm=live_quality)
        X = X @ np.linalg.inv(frame)
        for h, log in zip(s.handles, plan.handle_logs):
            h.last_log = tuple(float(v) for v in log)
        self._quality[bridge.object_id(obj)] = self._describe(plan, live_quality)
        return X

    def evaluate_live(self, obj, inputs, depsgraph=None):
        quick = obj.logexp_edit.mode == "ARAP" and not bridge.is_rendering() \
            and not bridge.is_render_depsgraph(depsgraph) \
            and self.live_iterations(obj) is not None
        X = self.evaluate(obj, inputs=inputs, live_quality=quick, depsgraph=depsgraph)
        self.shown_live(obj, quick)
        if quick:
            bridge.call_later(self._settle_callback, SETTLE_SECONDS)
        return X

    def _settle(self):
        """Timer: the controls have been still, so solve the shown frames at final quality.
        Objects whose inputs changed since are left to their next update."""
        uids, self._live_shown = self._live_shown, set()
        for uid in uids:
            obj = live.tracked(uid)
            if obj is None or not obj.logexp_edit.bound:
                continue
            try:
                if live.same_as_last(self.tool, obj, self.inputs(obj)):
                    self.write(obj, self.evaluate(obj))
            except ValueError as err:
                self.set_status(obj, str(err))
        return None  # once

    @staticmethod
    def _describe(plan, live_quality):
        if plan.mode != "arap":
            return ""
        if live_quality:
            return f"live, {plan.iterations} iteration(s)"
        state = "converged" if plan.converged else "stopped at the limit"
        return f"final, {state} after {plan.iterations} iteration(s)"

    def quality(self, obj):
        """What the shown result is (for the panel): live or final, and its iterations."""
        return self._quality.get(bridge.object_id(obj), "")

    def forget(self, obj=None):
        super().forget(obj)
        if obj is None:
            self._quality.clear()
        else:
            self._quality.pop(bridge.object_id(obj), None)

    def restart(self, obj, plan):
        """Forget the handles' last rotation vectors: turns are tracked afresh from Bind."""
        for h in obj.logexp_edit.handles:
            h.last_log = (0.0, 0.0, 0.0)

    def watched(self, obj):
        return {h.control.name for h in obj.logexp_edit.handles if h.control is not None}

    def sources(self, obj):
        return [h.control for h in obj.logexp_edit.handles if h.control is not None]


runtime = EditRuntime()
status, notes, get_plan, evaluate = runtime.status, runtime.notes, runtime.get_plan, \
    runtime.evaluate

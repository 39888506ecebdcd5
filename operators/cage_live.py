"""Live cage deformation: editing, moving or animating the cage deforms the mesh at once.

The cage is read from its evaluated mesh (its shape keys, armature and modifiers, and Edit
Mode changes) in the deformed mesh's own space, so moving the cage object carries the mesh
with it. The binding (weights over the rest cage) is rebuilt lazily after a load or an undo
from the rest cage saved at Bind.
"""

import numpy as np

from ..core import cage as cage_core
from ..core import mesh as mesh_core
from . import bridge, jobs, live, plans

RESULT_KEY = "LogExp Cage"
METHOD = {"MVC": "mvc", "GREEN": "green", "LOGEXP": "logexp"}
STRENGTHS = ("rotation", "scale", "stretch")


def world_frame(obj):
    """The (3, 3) map from ``obj``'s local space to the space the cage binds and evaluates
    in: the object's world shape (``bridge.world_stretch``). Green and log-exp measure
    lengths and angles, and mean value weights are invariant under similarities only (they
    reproduce a rigid or affine motion of the cage, but not a single moved cage vertex, under
    a non-uniform scale), so an unapplied scale of the object or a parent would otherwise
    deform it unlike the same mesh with its scale applied. The plan keeps the frame of Bind
    (saved with the file); a later change of scale is reported (``check_world_stretch``)."""
    return bridge.world_stretch(obj)


def current_cage(obj, depsgraph=None):
    """The cage of ``obj`` as it is now: (vertices, triangles) in ``obj``'s space."""
    return bridge.evaluated_mesh_in(obj.logexp_cage.cage, obj, depsgraph)


class CageRuntime(live.Runtime):
    tool = "cage"
    attr = "logexp_cage"
    result_name = RESULT_KEY
    applied_name = "LogExp Cage Applied"
    select_message = "Select the mesh object to deform"
    edit_mode_message = "Leave Edit Mode on the deformed mesh first"

    def __init__(self):
        super().__init__()
        self._rest_cages = {}  # object id -> (rest cage vertices, faces) of the Bind
        self._frames = {}  # object id -> the world_frame the plan was built in

    def check_object(self, obj):
        super().check_object(obj)
        s = obj.logexp_cage
        cage = s.cage
        if cage is None and s.bound:
            raise ValueError(f'The cage "{s.cage_name}" was deleted: choose another cage and '
                             "Bind again, or Unbind")
        if cage is None:
            raise ValueError("Choose a cage object")
        if not bridge.exists(cage):
            raise ValueError("The cage object was deleted: choose another cage, or Unbind")
        if cage == obj:
            raise ValueError("The cage and the deformed mesh are the same object: choose a "
                             "separate, closed cage mesh")
        if cage.type != "MESH":
            raise ValueError(f'The cage "{cage.name}" is a {cage.type.lower()}, not a mesh')

    def plan_key(self, obj):
        s = obj.logexp_cage
        # The cage by its session id: renaming it keeps the binding.
        return (bridge.object_id(s.cage) if s.cage else None, s.method,
                bridge.vertex_count(obj))

    def build_steps(self, obj, fresh=False, rest_cage=None, frame=None):
        """Bind the mesh to the cage as it is now (or to a given rest cage, in a given
        ``world_frame``); the rest cage and frame are kept for the frames to come
        (``live.Runtime.build_steps``)."""
        self.check_object(obj)
        s = obj.logexp_cage
        rest_cage = rest_cage if rest_cage is not None else current_cage(obj)
        frame = world_frame(obj) if frame is None else frame
        V_rest, F_rest = rest_cage
        rest = live.checked_positions(obj, bridge.rest_positions(obj))
        V_rest = mesh_core.check_positions(V_rest, f'the cage "{s.cage.name}"')
        method = METHOD[s.method]
        yield 0.05
        binding = yield jobs.Offload(lambda progress: cage_core.bind(
            rest @ frame, V_rest @ frame, F_rest, method=method, progress=progress), 0.05, 1.0)
        self._rest_cages[bridge.object_id(obj)] = rest_cage
        self._frames[bridge.object_id(obj)] = frame
        return binding

    def fingerprint_parts(self, obj):
        """The topology and the basis (the rest cage is saved with the binding)."""
        return super().fingerprint_parts(obj) + [plans.basis_part(obj)]

    def on_bind(self, obj, binding):
        s = obj.logexp_cage
        s.cage_name = s.cage.name
        # ID properties (saved with the file): the binding is rebuilt from them after a reload.
        V, F = self._rest_cages[bridge.object_id(obj)]
        s["rest_cage"] = np.asarray(V, dtype=np.float64).reshape(-1).tolist()
        s["rest_faces"] = np.asarray(F, dtype=np.int64).reshape(-1).tolist()
        s["bind_frame"] = np.asarray(self._frames[bridge.object_id(obj)]).reshape(-1).tolist()

    def rebuild(self, obj):
        s = obj.logexp_cage
        rest = self._rest_cages.get(bridge.object_id(obj))
        if rest is None:
            if "rest_cage" not in s or "rest_faces" not in s:
                raise ValueError("The rest cage of this binding is missing: press Bind again")
            rest = (np.array(s["rest_cage"], dtype=np.float64).reshape(-1, 3),
                    np.array(s["rest_faces"], dtype=np.int64).reshape(-1, 3))
        frame = self._frames.get(bridge.object_id(obj))
        if frame is None and "bind_frame" in s:
            frame = np.array(s["bind_frame"], dtype=np.float64).reshape(3, 3)
        return jobs.run(self.build_steps(obj, rest_cage=rest, frame=frame))

    def strengths(self, obj, n_cage, depsgraph=None):
        """Per-cage-vertex strengths of rotation, scale and stretch: the slider value (as
        animated in ``depsgraph``) inside its vertex group (by weight), 1 elsewhere; a plain
        number when no group is set."""
        s = obj.logexp_cage
        animated = bridge.evaluated(obj, depsgraph).logexp_cage
        out = {}
        for name in STRENGTHS:
            value = getattr(animated, f"{name}_strength")
            group = getattr(s, f"{name}_group")
            if group:
                w = bridge.vertex_group_weights(s.cage, group)
                if len(w) != n_cage:
                    raise ValueError("The cage's vertex count changed since Bind: press Bind "
                                     "again")
                out[name] = 1.0 + (value - 1.0) * w
            else:
                out[name] = float(value)
        return out

    def inputs(self, obj, depsgraph=None):
        self.check_object(obj)  # a deleted cage has no inputs: say so
        s = obj.logexp_cage
        V_cage, F_cage = current_cage(obj, depsgraph)
        # The strengths as they reach the core, so editing a region group's weights counts.
        strength = self.strengths(obj, len(V_cage), depsgraph) if s.method == "LOGEXP" else {}
        return (V_cage, F_cage, s.method, tuple((k, strength[k]) for k in sorted(strength)))

    def evaluate(self, obj, plan=None, inputs=None, depsgraph=None):
        """Deformed positions for the cage as it is now (in ``depsgraph``). ``inputs``: what
        ``inputs`` just read (the evaluated cage and the strengths), so a live frame reads
        them once."""
        inputs = inputs or self.inputs(obj, depsgraph)
        binding = plan or self.get_plan(obj)
        V_cage, F_cage, method, strength = inputs
        rest_faces = self._rest_cages[bridge.object_id(obj)][1]
        if len(F_cage) != len(rest_faces) or not np.array_equal(F_cage, rest_faces):
            raise ValueError(f'The cage "{obj.logexp_cage.cage.name}" changed its topology '
                             "since Bind: press Bind again")
        frame = self._frames[bridge.object_id(obj)]
        bridge.check_world_stretch(obj, frame)
        if method == "LOGEXP":
            X = binding.evaluate(V_cage @ frame, **dict(strength))
        else:
            X = binding.evaluate(V_cage @ frame)
        return X @ np.linalg.inv(frame)

    def note(self, obj):
        return "; ".join(getattr(self.cached(obj), "last_warnings", None) or [])

    def restart(self, obj, binding):
        binding.reset_tracking()

    def watched(self, obj):
        cage = obj.logexp_cage.cage
        return {cage.name} if cage is not None else set()

    def sources(self, obj):
        return [obj.logexp_cage.cage]


runtime = CageRuntime()
status, notes, get_plan, evaluate = runtime.status, runtime.notes, runtime.get_plan, \
    runtime.evaluate

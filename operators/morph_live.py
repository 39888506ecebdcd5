"""Live morphs: plans cached per object, evaluated into a result shape key on frame change.

The settings (``Object.logexp_morph``) are saved with the file; the prepared plans are not
(they hold factorisations), so they are rebuilt lazily the first time a bound object is
evaluated after a load or an undo. Evaluation writes the morphed positions into the result
shape key (value 1, relative to the basis) while the source and target keys are muted, so
the evaluated mesh is the morph and the user's other keys still add on top.
"""

import contextlib

import numpy as np

from ..core import curves
from ..core import morph as morph_core
from . import bridge, jobs, live, plans

RESULT_KEY = "LogExp Morph"
INTERPOLATION = {"LOGEXP": "logexp", "LINEAR_STRETCH": "linear_stretch"}


class MorphRuntime(live.Runtime):
    tool = "morph"
    attr = "logexp_morph"
    result_name = RESULT_KEY
    select_message = "Select a mesh object with shape keys"
    not_mesh_hint = ": morphing works on mesh shape keys"
    edit_mode_message = "Leave Edit Mode first: shape keys are written back when it ends"

    _solve_frames = False  # within ``solving_frames``

    @contextlib.contextmanager
    def solving_frames(self):
        """Within it no path table is made: a command-line bake solves every frame."""
        before, self._solve_frames = self._solve_frames, True
        try:
            yield
        finally:
            self._solve_frames = before

    def check_data(self, obj):
        if len(bridge.shape_key_names(obj)) < 2:
            raise ValueError(f'"{obj.name}" needs at least two shape keys (a basis and a '
                             "target)")
        if bridge.shape_keys_linked(obj):
            raise ValueError(f'the shape keys of "{obj.name}" are linked from a library')

    @staticmethod
    def _key(obj, name, role):
        if not name:
            raise ValueError(f"Choose a {role} shape key")
        if name not in bridge.shape_key_names(obj):
            raise ValueError(f'"{obj.name}" has no shape key "{name}" (the {role})')
        if name in live.result_keys(obj):
            raise ValueError(f'"{name}" holds a LogExp result; choose another {role} key')
        return name

    def chosen_keys(self, obj):
        """The names of the shape keys the settings name, validated: (source, target) or
        the blend keys."""
        settings = obj.logexp_morph
        if settings.mode == "TWO_KEY":
            source = self._key(obj, settings.source_key, "source")
            target = self._key(obj, settings.target_key, "target")
            if source == target:
                raise ValueError("Source and target are the same shape key: choose two "
                                 "different keys")
            return [source, target]
        if not len(settings.blend_keys):
            raise ValueError("Add at least one shape key to the blend list")
        names = [item.key for item in settings.blend_keys]
        if len(set(names)) != len(names):
            raise ValueError("A shape key is in the blend list twice: keep each once")
        reference = bridge.reference_key_name(obj)
        names = [self._key(obj, name, "blend") for name in names]
        if reference in names:
            raise ValueError(f'"{reference}" is the basis the blend is relative to; remove '
                             "it from the blend list")
        return names

    def plan_key(self, obj):
        """Everything the plan depends on, as one comparable value."""
        s = obj.logexp_morph
        constraints = tuple((c.vertex_group, c.curve.name if c.curve else "", c.hard,
                             c.weight) for c in s.constraints)
        blend = tuple(item.key for item in s.blend_keys)
        return (s.mode, s.source_key, s.target_key, s.interpolation, s.area_weighting,
                s.turns, constraints, blend) + bridge.counts(obj)

    def build_steps(self, obj, fresh=False):
        """Prepare the morph the object's settings describe (``live.Runtime.build_steps``).
        Raises ValueError on bad input."""
        self.check_object(obj)
        settings = obj.logexp_morph
        names = self.chosen_keys(obj)
        faces = bridge.triangles(obj.data)
        if len(faces) == 0:
            raise ValueError(f'"{obj.name}" has no faces to morph')
        # Keys as Blender shows them at value 1 (a key Relative To another key is the basis
        # plus its offset from that key), refused when a coordinate is not finite.
        def positions(name, shown=True):
            read = bridge.shown_key_positions if shown else bridge.key_positions
            return live.checked_positions(obj, read(obj, name), name)

        if settings.mode == "BLEND":
            basis = positions(bridge.reference_key_name(obj), shown=False)
            keys, relative_to = self._blend_keys(obj, names, positions)
            yield 0.1
            return (yield jobs.Offload(lambda _progress: morph_core.bind_blend(
                basis, keys, faces, relative_to=relative_to,
                area_weighting=settings.area_weighting), 0.1, 1.0))
        source, target = positions(names[0]), positions(names[1])
        constraints = [self._constraint(obj, item, source, target)
                       for item in settings.constraints]
        yield 0.1
        interpolation = INTERPOLATION[settings.interpolation]
        area_weighting, turns = settings.area_weighting, settings.turns
        # In the interface Bind also tabulates the path the viewport's frames read
        # (``MorphPlan.tabulate``: about a third of a bind more, with its progress; Esc stops it
        # like the bind). From the command line (bakes, renders) frames are solved, so the
        # table waits for the first viewport frame that would read it (``evaluate_live``).
        tabulate = not (bridge.is_headless() or bridge.is_rendering() or self._solve_frames)

        def prepare(progress):
            plan = morph_core.bind(source, target, faces, interpolation=interpolation,
                                   area_weighting=area_weighting, turns=turns,
                                   path_constraints=constraints)
            if tabulate:
                progress(0.6)
                plan.tabulate(progress=lambda f: progress(0.6 + 0.4 * f))
            return plan

        return (yield jobs.Offload(prepare, 0.1, 1.0))

    @staticmethod
    def _blend_keys(obj, names, positions):
        """The blend keys' positions and the index of the key each is Relative To (None: the
        basis). A key Relative To another key of the blend is a correction on that key,
        composed on top of its map: it is read as that key's positions plus its offset from
        it; any other key as Blender shows it (``positions(name, shown)``)."""
        parent = {n: bridge.relative_key_name(obj, n) for n in names}
        relative_to = [names.index(parent[n]) if parent[n] in names and parent[n] != n
                       else None for n in names]
        keys = []
        for k, name in enumerate(names):
            chain = [k]  # the key, then the keys it is Relative To, down to one on the basis
            while relative_to[chain[-1]] is not None:
                chain.append(relative_to[chain[-1]])
                if chain[-1] in chain[:-1]:
                    raise ValueError(
                        f'The shape keys "{name}" and "{names[chain[-1]]}" are Relative To '
                        "each other in a loop: make one of them Relative To the basis")
            P = positions(names[chain[-1]])
            for j, i in zip(chain[-2::-1], chain[::-1]):
                P = P + (positions(names[j], shown=False) - positions(names[i], shown=False))
            keys.append(P)
        return keys, relative_to

    @staticmethod
    def _constraint(obj, item, source, target):
        if not item.vertex_group or item.curve is None:
            raise ValueError("Every path constraint needs a vertex group and a curve object")
        if not bridge.exists(item.curve):
            raise ValueError(f'The curve of constraint "{item.vertex_group}" was deleted')
        idx = bridge.vertex_group_indices(obj, item.vertex_group)
        if idx.size == 0:
            raise ValueError(f'Vertex group "{item.vertex_group}" is empty: assign vertices '
                             "to it or remove the constraint")
        curve = curves.Polyline(bridge.curve_points(item.curve, obj))
        return morph_core.PathConstraint(idx, curves.locus(curve, source[idx], target[idx]),
                                         None if item.hard else item.weight)

    @staticmethod
    def _roles(obj):
        """(role, key name) of the keys the settings name, unvalidated."""
        s = obj.logexp_morph
        if s.mode == "BLEND":
            return [("blend", item.key) for item in s.blend_keys]
        return [("source", s.source_key), ("target", s.target_key)]

    def fingerprint_parts(self, obj):
        """The topology, the chosen keys (and the keys they are Relative To, with the basis
        then), and the vertex groups of the path constraints."""
        parts = super().fingerprint_parts(obj)
        reference = bridge.reference_key_name(obj)
        names = set(bridge.shape_key_names(obj))
        read_basis = obj.logexp_morph.mode == "BLEND"
        for role, name in self._roles(obj):
            parts += plans.key_part(obj, name, f'The {role} key "{name}"')
            if name not in names:
                continue
            relative = bridge.relative_key_name(obj, name)
            parts.append(plans.Part(
                f'relative "{name}"', lambda name=name: bridge.relative_key_name(obj, name)
                if name in bridge.shape_key_names(obj) else None,
                f'The {role} key "{name}" was made Relative To another key since Bind: '
                "press Bind again"))
            if relative not in (name, reference):
                read_basis = True
                parts += plans.key_part(obj, relative, f'The key "{relative}" (the {role} key '
                                        f'"{name}" is Relative To it)')
        if read_basis and reference is not None:
            parts += plans.key_part(obj, reference, f'The basis "{reference}"')
        for item in obj.logexp_morph.constraints:
            if item.vertex_group:
                parts += plans.group_parts(obj, item.vertex_group)
        return parts

    def inputs(self, obj, depsgraph=None):
        """What a frame's result depends on besides the plan: the factor or the weights (as
        animated in ``depsgraph``)."""
        settings = bridge.evaluated(obj, depsgraph).logexp_morph
        if settings.mode == "BLEND":
            return ("blend",) + tuple(item.weight for item in settings.blend_keys)
        return ("factor", settings.factor)

    def evaluate(self, obj, plan=None, inputs=None, depsgraph=None):
        """Morphed positions (n, 3) of a bound object at its current factor (or weights), or
        at those ``inputs`` holds."""
        plan = plan or self.get_plan(obj)
        inputs = inputs or self.inputs(obj, depsgraph)
        if inputs[0] == "blend":
            return plan.evaluate(np.array(inputs[1:], dtype=np.float64))
        return plan.evaluate(inputs[1])

    def evaluate_live(self, obj, inputs, depsgraph=None):
        """A viewport frame of a two-key morph reads the plan's path table where it holds the
        factor (``MorphPlan.preview``: within 1e-6 of the mesh's size of the solve, in the
        float32 Blender stores); renders, N-way blends and factors outside [0, 1] solve."""
        plan = self.get_plan(obj)
        viewport = (inputs[0] == "factor" and not bridge.is_rendering()
                    and not bridge.is_render_depsgraph(depsgraph))
        if viewport and not plan.tabulated and not self._solve_frames:
            plan.tabulate()  # the first viewport frame of a plan bound from the command line
        read = viewport and plan.table is not None and plan.table.covers(inputs[1])
        self.shown_live(obj, read)  # a render of a frame read from the table solves it
        if read:
            return plan.preview(inputs[1])
        return self.evaluate(obj, plan=plan, inputs=inputs, depsgraph=depsgraph)

    def playback(self, obj):
        """How the bound plan's viewport frames are made, for the panel ("" when unbound)."""
        plan = self.cached(obj) if self.settings(obj).bound else None
        if plan is None or not hasattr(plan, "tabulated"):
            return ""
        table = plan.table
        if table is None:
            if not plan.tabulated:
                return "Viewport: frames solved until the path table is made"
            return "Viewport: every frame solved (path constraints or a large mesh)"
        share = int(table.usable.sum())
        if share == table.count:
            return f"Viewport: read from {table.count + 1} solved factors; renders solve"
        return (f"Viewport: read from {table.count + 1} solved factors on {share} of "
                f"{table.count} intervals, solved on the rest; renders solve")

    def on_bind(self, obj, plan):
        """Mute the chosen keys (the result key plays them), remembering each one's mute and
        value state and a checksum of its coordinates (to find it again after a rename)."""
        settings = obj.logexp_morph
        settings.key_states.clear()
        names = self.chosen_keys(obj)
        for name, mute, value, crc in bridge.key_states(obj, names):
            state = settings.key_states.add()
            state.key, state.mute, state.value, state.checksum = name, mute, value, str(crc)
        bridge.mute_keys(obj, names)
        settings.muted = ""

    def unbind(self, obj):
        """Remove the result key and give the keys muted at Bind the mute and value state
        they had then (found by name, or by their coordinates when renamed)."""
        settings = obj.logexp_morph
        states = [(st.key, int(st.checksum) if st.checksum else None, st.mute, st.value)
                  for st in settings.key_states]
        muted = list(filter(None, settings.muted.split("\t")))  # files bound before 1.x
        super().unbind(obj)
        for state in states:
            bridge.restore_key_state(obj, *state)
        bridge.unmute_keys(obj, muted)
        settings.key_states.clear()
        settings.muted = ""


runtime = MorphRuntime()
status, notes, get_plan, evaluate = runtime.status, runtime.notes, runtime.get_plan, \
    runtime.evaluate

"""Poisson mesh editing with handles: handle transforms spread over the surface in the Lie algebra.

Yu et al. 2004, "Mesh editing with Poisson-based gradient field manipulation"; course section 29;
docs/formulas.md. The user fixes an anchor region H_0 and moves handle regions H_h, each by
an affine map ``x -> A_h x + b_h``:

1. ``bind``: per handle a harmonic (order 1) or biharmonic (order 2) field ``w_h``, 1 on H_h and 0
   on the other handles and on H_0; a face takes the mean of its corners. The Dirichlet system
   (cotangent Laplacian, every handle and anchor vertex fixed) is factored once.
2. ``PoissonPlan.evaluate``: each handle's linear part is split by the parametrization map into a
   rotation vector ``omega_h`` (on the branch nearest a reference, so a handle turned past 180 deg
   keeps turning the same way) and a stretch log ``Y_h``. Face f gets the target map
   ``L_f = exp(sum_h w_fh hat(omega_h)) exp(sum_h w_fh Y_h)``, and the surface whose gradients
   best match ``L_f P_f``, with the handles at ``A_h x + b_h`` and the anchor at rest, is one
   back-substitution. Blending the matrices linearly instead (``blend="linear"``) is kept to show
   the collapse it causes: half of a half turn, ``(I + R_pi) / 2``, is singular.

3. ``mode="arap"`` (the default) refines that solution by as-rigid-as-possible local/global
   iterations on the same factor (``core.arap``; ALGORITHMS.md section 7): the harmonic field
   bends a body smoothly from anchor to handle, ARAP bends it where it must. Starting from the
   log-exp solution keeps its whole turns. ``evaluate(..., iterations=k)`` runs k iterations
   (live quality; with ``warm=True`` continuing from the last solve while the handles move a
   little per update: temporal coherence); ``iterations=None`` iterates from the log-exp
   solution until converged (final quality).
   ``mode="harmonic"`` is the log-exp field alone, for stylised smooth bends.

The per-frame work is written per component over ``(3, 3, m)`` arrays. The common cases have closed
forms that reduce to one small dense product: one handle, or handles whose rotation axes are
parallel, rotate every face about the same axis; stretches that share eigenvectors (one handle,
uniform scales) are diagonal in one basis. Other combinations take the general per-face path.
"""

import numpy as np
import scipy.sparse as sp

from . import _checks, affine, arap, gradient_field, harmonic, kernels, mesh, polar, so3, solve

BLENDS = ("logexp", "linear")
MODES = ("arap", "harmonic")
ORDERS = (1, 2)
# ARAP refinement defaults: iterations per live update, and when a final solve has converged:
# no vertex moved by more than this fraction of the rest mesh's size in the last iteration.
# The size is twice the largest distance from the centroid: the bounding-box diagonal for a
# box, but unchanged by a rotation, so a turned copy of a mesh stops at the same iteration.
# The local steps of an iteration from the log-exp solution (a final solve, or a live update
# that starts again) each take ``ROTATION_STEPS`` steps of the rotation update
# (``arap.improve_rotations``; a warm live update's take one, over a drag they add up): with
# one, the rotations lag behind the positions and the iteration crawls. Measured on the
# ../shared/data lion, head turned 90 deg: median stretch after 100 / 200 / 400 iterations
# 0.0051 / 0.0042 / 0.0017 with one step, 0.00076 / 0.00004 / 0.00002 with three (libigl's
# ARAP after 30 iterations: 0.00115).
# With three steps and this tolerance, over the issue-12 head edits of the cat, lion and
# horse: median stretch 0.24-1.32 times libigl's (one step and 1e-4: up to 3.7 times, the
# lion's and the horse's turned heads over the 1.5 goal), in 21-188 iterations. A 720 deg
# twist of a bar then narrows to 0.892 of its cross-section, ARAP's own answer (libigl's
# ARAP started from it stays at 0.893 after 500 iterations); 0.905 with one step and 1e-4
# came from stopping after 2 iterations. The 100k-vertex benchmark bar bent 60 deg: 33-47
# iterations, 3.1-5.1 s, median stretch 0.054-0.058 (before: 12-15 iterations, 1.0-1.7 s,
# 0.068-0.069; two solves each, interleaved).
LIVE_ITERATIONS = 4
TOLERANCE = 3e-5
MAX_ITERATIONS = 200
ROTATION_STEPS = 3
# A live update continues from the last ARAP solve (a few more iterations of it) when every
# handle turned by at most WARM_TURN radians and moved by at most WARM_REACH times the mesh's
# size since; otherwise it starts again from the log-exp solution. Per viewport update a
# dragged handle moves far less; a scrub through an animation or a first update jumps.
WARM_TURN = np.radians(30.0)
WARM_REACH = 0.05

# Two handle rotations count as coaxial (two stretches as sharing eigenvectors) when they differ
# from that by less than this, relative to their size: the closed forms then differ from the
# general per-face path by about this much in the face maps, far below what a mesh shows.
_SHARED_TOL = 1e-12
# Stretch logs (and rotation vectors) smaller than this are exactly the identity for the blend.
_ZERO_TOL = 1e-14

_DIAGONAL_ROWS = (0, 4, 8)  # entries 00, 11, 22 of a 3x3 matrix flattened row-major


def bind(vertices, faces, anchor, handles, *, order=1, blend="logexp", mode="arap",
         live_iterations=LIVE_ITERATIONS, tolerance=TOLERANCE, max_iterations=MAX_ITERATIONS,
         backend="auto"):
    """Prepare Poisson editing of a mesh with fixed anchor vertices and moving handles.

    Parameters
    ----------
    vertices : (n, 3) float array, the rest positions
    faces : (m, 3) int array
    anchor : (k0,) int array, vertices that stay at rest (the region H_0); may be empty (or None)
        only when there are two or more handles
    handles : list of (k_h,) int arrays, the vertices of each handle region H_h; the regions may
        not overlap each other or the anchor
    order : 1 for harmonic weights, 2 for biharmonic weights (a smoother falloff)
    blend : ``"logexp"`` (blend rotation vectors and stretch logs) or ``"linear"`` (blend the
        3x3 matrices, a comparison mode that collapses a half turn)
    mode : ``"arap"`` (default): the log-exp solution refined by as-rigid-as-possible
        local/global iterations (``core.arap``), so the body bends where it must and stays
        rigid elsewhere; a handle's scale or stretch then moves its own vertices only.
        ``"harmonic"``: the handle transforms spread smoothly by the weights (a stylised bend)
    live_iterations : ARAP iterations of a live update, ``evaluate(..., iterations=
        plan.live_iterations)``; a final solve (``iterations=None``) iterates until no vertex
        moves by more than ``tolerance`` times the mesh's size, at most
        ``max_iterations`` times
    backend : factorisation of the Dirichlet system, passed to ``solve.DirichletSolver``
        (``"auto"``: Cholesky when cholespy is installed, SuperLU otherwise)

    Returns
    -------
    PoissonPlan, whose ``evaluate(transforms)`` returns the edited positions.

    Raises ValueError, in words that say what to change, for a single handle without anchor,
    empty or overlapping groups and indices out of range. Zero-area faces and islands without an
    anchor or handle vertex are not errors: they are reported in ``PoissonPlan.warnings`` (the
    faces are left out, the islands stay at rest).
    """
    return PoissonPlan(vertices, faces, anchor, handles, order=order, blend=blend, mode=mode,
                       live_iterations=live_iterations, tolerance=tolerance,
                       max_iterations=max_iterations, backend=backend)


class PoissonPlan:
    """A mesh bound for Poisson editing: weights and factorisation, ready for per-frame solves.

    Built by ``bind``. Attributes (read-only by convention):

    rest : (n, 3) rest positions; faces : (m, 3) the faces as given
    anchor : (k0,) and handles : list of (k_h,) sorted vertex indices
    order : 1 or 2; blend : ``"logexp"`` or ``"linear"`` (may be changed between solves)
    mode : ``"arap"`` or ``"harmonic"``; live_iterations, tolerance, max_iterations: the ARAP
        refinement's settings (all may be changed between solves)
    iterations : ARAP iterations of the last solve (0 in harmonic mode); converged : whether
        the last solve met the tolerance (True in harmonic mode)
    weights : (n, h) per-vertex weights, column h is w_h
    keep : (m,) bool, the faces used (zero-area faces are left out)
    face_weights : (m', h) per-face weights of the kept faces, the mean of their corners
    warnings : list of str, what was left out or held at rest and why
    handle_logs : (h, 3) rotation vectors of the handles used by the last solve (zeros before
        the first); pass them back as the next frame's ``rotation_reference`` to track turns
    """

    def __init__(self, vertices, faces, anchor, handles, *, order=1, blend="logexp",
                 mode="arap", live_iterations=LIVE_ITERATIONS, tolerance=TOLERANCE,
                 max_iterations=MAX_ITERATIONS, backend="auto"):
        V, F = mesh.check(vertices, faces)
        n = len(V)
        if order not in ORDERS:
            raise ValueError(f"order: expected 1 (harmonic) or 2 (biharmonic), got {order!r}")
        self.blend = blend
        self.mode = mode
        self.live_iterations = live_iterations
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.iterations, self.converged = 0, True
        anchor_set, handle_sets = _check_groups(anchor, handles, n)

        self.rest = V
        self.faces = F
        self.order = int(order)
        self.anchor = anchor_set
        self.handles = handle_sets
        self.warnings = []
        h = len(handle_sets)

        field = gradient_field.GradientField(V, F)
        self.keep = field.keep
        kept = field.faces
        if field.excluded:
            self.warnings.append(
                f"{field.excluded} zero-area face(s) left out of the solve: they have no "
                "gradient; their vertices follow the neighbouring faces")

        # Who fixes each vertex: -2 free, -1 held at rest (anchor, unconstrained islands),
        # h >= 0 moved by handle h.
        owner = np.full(n, -2, dtype=np.int64)
        owner[anchor_set] = -1
        for i, group in enumerate(handle_sets):
            owner[group] = i
        at_rest = self._hold_unconstrained_islands(kept, owner)

        fixed = np.flatnonzero(owner != -2)
        self._solver = solve.DirichletSolver(field.laplacian, fixed, backend=backend)
        fixed = self._solver.fixed
        fixed_owner = owner[fixed]
        self._rest_fixed = V[fixed]
        self._handle_slots = [np.flatnonzero(fixed_owner == i) for i in range(h)]

        boundary = np.zeros((len(fixed), h))
        for i, slots in enumerate(self._handle_slots):
            boundary[slots, i] = 1.0
        self.weights = self._harmonic_weights(field, kept, boundary, at_rest)
        # (h, m') so that the per-frame blend is one small dense product per quantity.
        self._face_weights = np.ascontiguousarray(
            ((self.weights[kept[:, 0]] + self.weights[kept[:, 1]] + self.weights[kept[:, 2]])
             / 3.0).T)

        # Right-hand side operator G^T M. GradientField.divergence multiplies the maps by the
        # tangent projector P_f first; every row of G is a gradient inside its face's plane, so
        # P_f leaves it unchanged and G^T M (L_f P_f) = G^T M L_f exactly. Skipping the product
        # saves most of the per-frame right-hand-side cost.
        if len(kept):
            G = mesh.gradient(V, kept)
            self._GtM = (G.T @ sp.diags(np.tile(field.areas, 3))).tocsr()
        else:
            self._GtM = sp.csr_matrix((n, 0))
        self.handle_logs = np.zeros((h, 3))
        # The local/global operators, built on the first ARAP solve: the harmonic mode never
        # needs them (a third of a 100k bind).
        self._arap_field, self._local_global = field, None
        self._laplacian = field.laplacian.tocsr()
        self._size = 2.0 * float(np.linalg.norm(V - V.mean(axis=0), axis=1).max()) if n else 0.0
        # The last ARAP solve's (3, 3, n) vertex rotations and (h, 3) handle rotation vectors
        # (for rotation_vectors()), and (the rotations to solve from next, handle rotation
        # vectors, fixed values) for a live update to continue from.
        self._rotations = self._rotation_logs = self._state = self._pending = None
        self._weights_t = None

    # ----------------------------------------------------------------------------------------
    # bind helpers

    def _hold_unconstrained_islands(self, kept, owner):
        """Mark every vertex of a part with no anchor or handle vertex as held at rest (owner
        -1) and report it; returns the (n,) mask of those vertices."""
        n = len(owner)
        count, labels = mesh.vertex_components(n, kept)
        constrained = np.zeros(count, dtype=bool)
        constrained[labels[owner != -2]] = True
        free_part = ~constrained[labels]
        if not free_part.any():
            return free_part
        in_face = np.zeros(n, dtype=bool)
        in_face[kept.ravel()] = True
        loose = free_part & ~in_face
        island_vertices = free_part & in_face
        islands = np.unique(labels[island_vertices]).size
        if islands:
            self.warnings.append(
                f"{islands} island(s) ({int(island_vertices.sum())} vertices) have no anchor or "
                "handle vertex and stay at rest: add them to the anchor or to a handle group to "
                "move them")
        if loose.any():
            self.warnings.append(
                f"{int(loose.sum())} vertex(es) belong to no face with area and stay at rest")
        owner[free_part] = -1
        return free_part

    def _harmonic_weights(self, field, kept, boundary, at_rest):
        """(n, h) weights: 1 on the handle's vertices, 0 on the other fixed ones, k-harmonic
        elsewhere (harmonic.harmonic, with zero-area faces left out and held islands at 0)."""
        n, h = field.n, boundary.shape[1]
        fixed = self._solver.fixed
        if self.order == 1:
            # The energy matrix is the cotangent Laplacian: the position system, already factored.
            return self._solver.solve(np.zeros((n, h)), boundary)
        # Biharmonic (minimise w^T L M^-1 L w, Voronoi mass): libigl's LDLT factors this denser
        # matrix 2.5x faster than SuperLU here. harmonic needs a constraint in every part
        # and no face without area, so it gets the constrained parts of the kept faces only.
        weights = np.zeros((n, h))
        weights[fixed] = boundary
        faces = kept[~at_rest[kept[:, 0]]]
        if len(faces):
            used = np.unique(faces)
            local = np.full(n, -1, dtype=np.int64)
            local[used] = np.arange(len(used))
            inside = local[fixed] >= 0
            weights[used] = harmonic.harmonic(self.rest[used], local[faces],
                                              local[fixed[inside]], boundary[inside], 2)
            weights[fixed] = boundary
        return weights

    # ----------------------------------------------------------------------------------------
    # public interface

    @property
    def blend(self):
        return self._blend

    @blend.setter
    def blend(self, value):
        if value not in BLENDS:
            raise ValueError(f"blend: expected 'logexp' or 'linear', got {value!r}")
        self._blend = value

    @property
    def mode(self):
        return self._mode

    @mode.setter
    def mode(self, value):
        if value not in MODES:
            raise ValueError(f"mode: expected 'arap' or 'harmonic', got {value!r}")
        self._mode = value

    @property
    def live_iterations(self):
        return self._live_iterations

    @live_iterations.setter
    def live_iterations(self, value):
        self._live_iterations = _count(value, "live_iterations")

    @property
    def max_iterations(self):
        return self._max_iterations

    @max_iterations.setter
    def max_iterations(self, value):
        self._max_iterations = _count(value, "max_iterations")

    @property
    def tolerance(self):
        return self._tolerance

    @tolerance.setter
    def tolerance(self, value):
        value = float(value)
        if not value > 0.0:
            raise ValueError(f"tolerance: expected a positive fraction of the mesh size, got "
                             f"{value!r}")
        self._tolerance = value

    @property
    def n_handles(self):
        return len(self.handles)

    @property
    def backend(self):
        """The factorisation used for the per-frame solve (``DirichletSolver.backend``)."""
        return self._solver.backend

    solver_backend = backend  # the name every tool's plan answers to

    @property
    def face_weights(self):
        return self._face_weights.T

    def same_topology(self, n_vertices, faces):
        """True when a mesh with ``n_vertices`` and ``faces`` is the one bound (same vertex count
        and identical faces): otherwise the plan no longer applies and must be bound again."""
        faces = np.asarray(faces)
        return (int(n_vertices) == len(self.rest) and faces.shape == self.faces.shape
                and bool(np.array_equal(faces, self.faces)))

    def evaluate(self, transforms, rotation_reference=None, iterations=None, warm=False):
        """Edited positions for one affine map per handle.

        Parameters
        ----------
        transforms : (h, 4, 4) float array, the affine map of each handle in mesh space
            (a control object's current matrix times the inverse of its matrix at bind time)
        rotation_reference : (h, 3) float array or None. Each handle's rotation vector is taken
            on the branch ``omega + 2 pi k u`` nearest to its reference (principal when None),
            so a handle at 270 deg is not read as -90 deg. Pass ``handle_logs`` of the previous
            frame, or the unwrapped rotation channels of an animation, to keep whole turns.
        iterations : int or None, ARAP mode only. None (final quality): iterate until no
            vertex moves by more than ``tolerance`` times the mesh's size, at most
            ``max_iterations`` times, from the log-exp solution (so the result depends on
            the transforms alone); an int: exactly that many iterations (a live update
            passes ``live_iterations``; 0 gives the log-exp solution the iteration starts
            from).
        warm : bool, with an int ``iterations`` only (a live update). True: when every handle
            moved little since the last ARAP solve of this plan (``WARM_TURN``,
            ``WARM_REACH``), continue that solve's iteration instead of starting again from
            the log-exp solution: over a drag the updates add up to a converging iteration,
            and one iteration per update costs about one back-substitution. The result then
            depends on the solves before; False (default): on the transforms alone.

        Returns
        -------
        (n, 3) positions: handle vertices exactly at ``A_h x + b_h``, the anchor and any
        unconstrained island at rest. Sets ``handle_logs`` to the rotation vectors used, and
        ``iterations`` and ``converged``.
        """
        if iterations is not None:
            iterations = _count(iterations, "iterations")
        A, b, omega, Y = self._handle_maps(transforms, rotation_reference)
        values = self._rest_fixed.copy()
        for i, slots in enumerate(self._handle_slots):
            values[slots] = self._rest_fixed[slots] @ A[i].T + b[i]
        if warm and self._mode == "arap" and iterations and self._state is not None:
            last = self._state
            if np.array_equal(omega, last[1]) and np.array_equal(values, last[2]):
                # The same handles again (a redraw, an undo, a cancelled bake): the same
                # result, or at another iteration count (a changed preference) a fresh one.
                if iterations == last[4]:
                    self.handle_logs = omega
                    self.iterations, self.converged = iterations, True
                    return last[3].copy()
            elif self._continues(omega, values):
                positions = self._continue(values, omega, iterations)
                self.handle_logs = omega
                return positions
        maps = self._maps(A, omega, Y)
        rhs = np.empty((len(self.rest), 3))
        for c in range(3):
            # Row c of every face map, laid out as all column 0, then 1, then 2: G's row order.
            rhs[:, c] = self._GtM @ maps[c].reshape(-1)
        positions = self._solver.solve(rhs, values, overwrite_rhs=True)
        self.handle_logs = omega
        self.iterations, self.converged = 0, True
        if self._mode == "arap":
            positions = self._refine(positions, omega, values, iterations)
        return positions

    def _system(self):
        if self._local_global is None:
            self._local_global = arap.LocalGlobal(self._arap_field)
        return self._local_global

    def _refine(self, positions, omega, values, iterations):
        """ARAP local/global iterations from the log-exp solution (``core.arap``); the first
        rotations are the field's, ``exp(sum_h w_vh hat(omega_h))`` at each vertex.

        Each iteration is a local step (rotations from the current positions), the energy of
        the pair, and a global step (one back-substitution). Anderson acceleration mixes the
        last global steps; a mixed point whose energy is higher than the last accepted one is
        dropped for the plain step (Peng et al. 2018), so the energy never grows."""
        system = self._system()
        R = kernels.rodrigues(*(self.weights @ omega).T)
        limit = self._max_iterations if iterations is None else iterations
        step_tol = self._tolerance * self._size
        laplacian = self._laplacian
        mixer = arap.Anderson()
        done, converged = 0, iterations is not None
        x, best = positions, np.inf
        image = None  # G(x) of the last accepted point
        while done < limit:
            M = system.covariances(x)
            R_x = arap.improve_rotations(M, R, ROTATION_STEPS)
            energy = system.energy(laplacian, x, M, R_x)
            if energy > best and image is not None:
                # The mixed point is worse: take the plain step from the last accepted point.
                mixer.reset()
                x = image
                M = system.covariances(x)
                R_x = arap.improve_rotations(M, R, ROTATION_STEPS)
                energy = system.energy(laplacian, x, M, R_x)
            best, R = energy, R_x
            image = self._solver.solve(system.right_hand_side(R), values, overwrite_rhs=True)
            done += 1
            step = float(np.sqrt(np.square(image - x).sum(axis=1).max(initial=0.0)))
            if iterations is None and step <= step_tol:
                x, converged = image, True
                break
            x = mixer.step(x, image) if done < limit else image
        self.iterations, self.converged = done, converged
        self._rotations, self._rotation_logs, self._pending = R, omega, None
        if iterations is not None:  # a final solve leaves the live updates' state alone
            self._state = (R, omega, values, x, iterations, None) if done else None
        return x

    def _continues(self, omega, values):
        """Whether a live update may continue from the last ARAP solve: every handle turned
        by at most ``WARM_TURN`` and moved by at most ``WARM_REACH`` times the mesh's size
        since (one step of a drag). A jump (a scrub, a branch change of a whole turn) starts
        again from the log-exp solution, which carries the handles' turns."""
        if self._state is None:
            return False
        _, last_omega, last_values = self._state[:3]
        if last_omega.shape != omega.shape or last_values.shape != values.shape:
            return False
        turn = np.sqrt(np.square(omega - last_omega).sum(axis=1).max(initial=0.0))
        reach = np.sqrt(np.square(values - last_values).sum(axis=1).max(initial=0.0))
        return bool(turn <= WARM_TURN and reach <= WARM_REACH * self._size)

    def _continue(self, values, omega, iterations):
        """A live update: ``iterations`` local/global steps on from the last ARAP solve
        (temporal coherence: over a drag the steps add up to a converging iteration).

        The last rotations are first turned on by the field's change since: each vertex by
        its weights times the handles' turns, the log-exp field's own step, so the body's
        slow, global mode follows the handles at once. Each step is then a global step (the
        positions for the rotations, handles at their new places) and a local step (the
        rotations refitted to those positions, a small turn from the last ones, so they stay
        on the branch they were on).

        The local step's turn is kept pending rather than applied: the next step applies it
        together with the field's turn as one turn (``arap.after``, to second order in the
        small turns), so an update costs one product of rotations, not two (with the field's
        turn from float32 weights, a warm update of the benchmark bar at 100k vertices took
        38.1 against 45.5 ms, interleaved in one process; the positions of a drag of 120
        updates stayed within 7e-7 of the mesh's size of the two-product iteration's)."""
        system = self._system()
        R, last_omega = self._state[:2]
        pending = self._state[5]
        # The rotations and the sparse products in float32 (half the memory traffic; one step
        # lands within ~1e-8 of the mesh's size of a float64 step, and 80 updates of a drag
        # of the benchmark bar within 4e-5, both iterations on their way to one solution);
        # the solve stays in float64. A warm update at 100k took 40.1 against 44.5 ms.
        R = R.astype(np.float32, copy=False)
        delta = (omega - last_omega).astype(np.float32)
        if np.any(delta):
            # einsum, not BLAS: for one handle this outer product took 0.09 against 0.60 ms
            # (BLAS's threads, on a machine running something else).
            turn = np.einsum("hc,hn->cn", delta, self._weights_t32())
            pending = turn if pending is None else arap.after(turn, pending)
        for _ in range(iterations):
            if pending is not None:
                R = arap.turned(pending, R)
            x = self._solver.solve(system.right_hand_side(R, np.float32), values)
            pending = arap.rotation_step(system.covariances(x, np.float32), R)
        self.iterations, self.converged = iterations, True
        self._rotations, self._rotation_logs, self._pending = R, omega, pending
        self._state = (R, omega, values, x, iterations, pending)
        return x

    def _weights_t32(self):
        """The harmonic weights transposed, (h, n) float32: a live update's field turn."""
        if self._weights_t is None:
            self._weights_t = np.ascontiguousarray(self.weights.T, dtype=np.float32)
        return self._weights_t

    def rotation_vectors(self):
        """(n, 3) rotation vectors of the last ARAP solve's vertex rotations, each on the
        branch nearest to the log-exp field's rotation there: a handle keyed to 720 deg gives
        4 pi near the handle, not 0. None before the first ARAP solve."""
        if self._rotations is None:
            return None
        R = self._rotations
        if self._pending is not None:
            R = arap.turned(self._pending, R)
        return arap.rotation_vectors(R, self.weights @ self._rotation_logs)

    def face_maps(self, transforms, rotation_reference=None):
        """The (m', 3, 3) target maps ``L_f`` of the kept faces that ``evaluate`` would use for
        these transforms (for inspection and tests; does not change ``handle_logs``)."""
        return np.moveaxis(self._targets(transforms, rotation_reference)[3], -1, 0)

    def _targets(self, transforms, rotation_reference):
        """``(A (h, 3, 3), b (h, 3), omega (h, 3), maps (3, 3, m'))`` for one set of transforms."""
        A, b, omega, Y = self._handle_maps(transforms, rotation_reference)
        return A, b, omega, self._maps(A, omega, Y)

    def _maps(self, A, omega, Y):
        """The (3, 3, m') target maps of the kept faces for the handles' parts."""
        if self._blend == "logexp":
            return _logexp_maps(self._face_weights, omega, Y)
        return _linear_maps(self._face_weights, A)

    def _handle_maps(self, transforms, rotation_reference):
        """``(A (h, 3, 3), b (h, 3), omega (h, 3), Y (h, 3, 3) or None)``: the handles' linear
        parts and offsets, rotation vectors (on the branch nearest to the reference) and
        stretch logs (None in the linear blend)."""
        h = self.n_handles
        M = _checks.batch(transforms, (4, 4), "transforms")
        if M.shape != (h, 4, 4):
            raise ValueError(f"transforms: expected shape ({h}, 4, 4), one affine matrix per "
                             f"handle, got {M.shape}")
        A, b = affine.from_matrix(M)
        if self._blend == "logexp":
            det = _checks.det(A)
            if np.any(det <= 0):
                i = int(np.flatnonzero(det <= 0)[0])
                raise ValueError(
                    f"handles[{i}]: its transform mirrors or flattens space (det = {det[i]:.3g}), "
                    "which has no logarithm to spread over the mesh: remove the negative or zero "
                    "scale from its control object")
            X, Y, _ = affine.psi(A, b)
            omega = so3.vee(X)
        else:
            # Linear blending needs no logarithm; the rotation vectors are still tracked so a
            # caller can switch modes without losing the turn count.
            omega = so3.log(polar.decompose(A)[0])
            Y = None
        if rotation_reference is not None:
            ref = _checks.batch(rotation_reference, (3,), "rotation_reference")
            if ref.shape != (h, 3):
                raise ValueError(f"rotation_reference: expected shape ({h}, 3), one rotation "
                                 f"vector per handle, got {ref.shape}")
            omega = so3.nearest_branch(omega, ref)
        return A, b, omega, Y

    def distortion(self, positions):
        """``mesh.face_distortion(rest, positions, faces)`` for this plan's mesh."""
        return mesh.face_distortion(self.rest, positions, self.faces)


# --------------------------------------------------------------------------------------------
# Input checks


def _vertex_set(indices, name, n):
    """Sorted unique int64 vertex indices, or ValueError naming the group and what is wrong."""
    if indices is None:
        return np.zeros(0, dtype=np.int64)
    arr = np.asarray(indices)
    if arr.dtype == bool:
        raise ValueError(f"{name}: expected vertex indices, got a boolean mask; pass "
                         "np.flatnonzero(mask)")
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name}: expected a 1-D array of integer vertex indices, got shape "
                         f"{arr.shape} of {arr.dtype}")
    arr = np.unique(arr.astype(np.int64))
    if arr[0] < 0 or arr[-1] >= n:
        bad = int(arr[0] if arr[0] < 0 else arr[-1])
        raise ValueError(f"{name}: vertex index {bad} is out of range 0..{n - 1}: the group does "
                         "not belong to this mesh (was its topology changed?)")
    return arr


def _count(value, name):
    """A non-negative int, or ValueError naming the setting."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name}: expected a whole number of iterations (0 or more), got "
                         f"{value!r}")
    return int(value)


def _check_groups(anchor, handles, n):
    if isinstance(handles, np.ndarray) and handles.dtype != object and handles.ndim == 1:
        raise ValueError("handles: expected a list of vertex-index arrays, one per handle; wrap "
                         "a single handle in a list: handles=[indices]")
    try:
        handles = list(handles)
    except TypeError:
        raise ValueError("handles: expected a list of vertex-index arrays, one per handle") \
            from None
    if not handles:
        raise ValueError("handles: no handle given: pass at least one vertex-index array")
    anchor_set = _vertex_set(anchor, "anchor", n)
    handle_sets = [_vertex_set(g, f"handles[{i}]", n) for i, g in enumerate(handles)]
    for i, group in enumerate(handle_sets):
        if group.size == 0:
            raise ValueError(f"handles[{i}] is empty: assign vertices to its group, or remove "
                             "the handle")
    if anchor_set.size == 0 and len(handle_sets) == 1:
        raise ValueError("no anchor and a single handle: the handle would only carry the whole "
                         "mesh along rigidly; add an anchor group or a second handle")
    for i, group in enumerate(handle_sets):
        shared = np.intersect1d(group, anchor_set, assume_unique=True).size
        if shared:
            raise ValueError(f"handles[{i}] and the anchor share {shared} vertex(es): a vertex "
                             "can be held by only one group; remove the overlap from one of them")
        for j in range(i):
            shared = np.intersect1d(group, handle_sets[j], assume_unique=True).size
            if shared:
                raise ValueError(f"handles[{j}] and handles[{i}] share {shared} vertex(es): a "
                                 "vertex can follow only one handle; remove the overlap from "
                                 "one of them")
    return anchor_set, handle_sets


# --------------------------------------------------------------------------------------------
# Per-face maps, per component: arrays (3, 3, m) or rows (9, m) / (6, m) over faces


def _identity_rows(m):
    rows = np.zeros((9, m))
    rows[list(_DIAGONAL_ROWS)] = 1.0
    return rows


def _linear_maps(W, A):
    """``sum_h w_fh A_h + (1 - sum_h w_fh) I``, (3, 3, m)."""
    h, m = W.shape
    offsets = (A - np.eye(3)).reshape(h, 9).T  # (9, h)
    rows = offsets @ W
    for r in _DIAGONAL_ROWS:
        rows[r] += 1.0
    return rows.reshape(3, 3, m)


def _logexp_maps(W, omega, Y):
    """``exp(sum_h w_fh hat(omega_h)) exp(sum_h w_fh Y_h)``, (3, 3, m).

    W : (h, m) face weights; omega : (h, 3) rotation vectors; Y : (h, 3, 3) stretch logs.
    Both factors come as ``None`` (identity), a few scalar fields times fixed matrices
    (``"fields"``: one rotation axis, or stretches with shared eigenvectors), or per-face
    entries; a product of two field forms is again one (9, 9) x (9, m) dense product.
    """
    m = W.shape[1]
    rotation = _blended_rotations(W, omega)
    stretch = _blended_stretches(W, Y)
    if rotation is None:
        if stretch is None:
            return _identity_rows(m).reshape(3, 3, m)
        kind, value = stretch[0], stretch[1:]
        if kind == "scale":
            return (_identity_rows(m) * value[0]).reshape(3, 3, m)
        if kind == "fields":
            return (value[0] @ value[1]).reshape(3, 3, m)
        return kernels.sym_full(value[0])

    if rotation[0] == "fields":
        basis, fields = rotation[1:]
        if stretch is None:
            return (basis @ fields).reshape(3, 3, m)
        if stretch[0] == "scale":
            fields *= stretch[1]
            return (basis @ fields).reshape(3, 3, m)
        if stretch[0] == "fields":
            # R S = sum_a sum_i r_a e_i (B_a C_i): products of the fields, products of the bases.
            s_basis, s_fields = stretch[1:]
            J, K = basis.shape[1], s_basis.shape[1]
            B = basis.T.reshape(J, 3, 3)
            C = s_basis.T.reshape(K, 3, 3)
            product_basis = (B[:, None] @ C[None]).reshape(J * K, 9).T
            product_fields = (fields[:, None, :] * s_fields[None, :, :]).reshape(J * K, m)
            return (product_basis @ product_fields).reshape(3, 3, m)
        R = (basis @ fields).reshape(3, 3, m)
        return _times_symmetric(R, stretch[1])

    R = rotation[1]
    if stretch is None:
        return R
    if stretch[0] == "scale":
        R *= stretch[1]
        return R
    if stretch[0] == "fields":
        s_basis, s_fields = stretch[1:]
        S = (s_basis[[3 * i + j for i, j in kernels.SYM_PAIRS]] @ s_fields)
        return _times_symmetric(R, S)
    return _times_symmetric(R, stretch[1])


def _blended_rotations(W, omega):
    """Rotations ``exp(hat(sum_h w_fh omega_h))``: None when all are the identity;
    ``("fields", basis (9, 3), fields (3, m))`` when every handle turns about one axis
    (``R = I + sin(t) K + (1 - cos t) K^2``, K = hat(axis), fields 1, sin t, 1 - cos t);
    otherwise ``("rows", R (3, 3, m))``."""
    m = W.shape[1]
    norms = np.linalg.norm(omega, axis=1)
    largest = int(np.argmax(norms))
    if norms[largest] <= _ZERO_TOL:
        return None
    axis = omega[largest] / norms[largest]
    along = omega @ axis
    across = np.linalg.norm(omega - along[:, None] * axis, axis=1)
    if np.all(across <= _SHARED_TOL * np.maximum(1.0, norms)):
        theta = along @ W
        K = so3.hat(axis)
        basis = np.stack([np.eye(3).ravel(), K.ravel(), (K @ K).ravel()], axis=1)
        fields = np.empty((3, m))
        fields[0] = 1.0
        fields[1], _, fields[2] = kernels.sin_cos(theta)
        return "fields", basis, fields
    return "rows", kernels.rodrigues(*(omega.T @ W))


def _blended_stretches(W, Y):
    """Stretches ``exp(sum_h w_fh Y_h)``: None when all are the identity; ``("scale", (m,))``
    a uniform factor per face; ``("fields", basis (9, 3), fields (3, m))`` when the Y_h share
    eigenvectors q_i (basis q_i q_i^T, fields exp of the blended eigenvalues); otherwise
    ``("sym", (6, m))`` symmetric rows (xx, yy, zz, xy, xz, yz)."""
    h = W.shape[0]
    size = np.abs(Y).max(initial=0.0)
    if size <= _ZERO_TOL:
        return None
    tol = _SHARED_TOL * max(1.0, size)
    log_scale = np.trace(Y, axis1=1, axis2=2) / 3.0
    if np.abs(Y - log_scale[:, None, None] * np.eye(3)).max() <= tol:
        return "scale", np.exp(log_scale @ W)
    # Shared eigenvectors: the eigenvectors of a generic combination diagonalise every Y_h when
    # they commute (always for one handle). If the combination happens to have a repeated
    # eigenvalue the check fails and the general path below gives the same answer, slower.
    mix = np.tensordot(1.0 + 0.618034 * np.arange(h), Y, axes=1)
    _, Q = np.linalg.eigh(mix)
    D = np.swapaxes(Q, 0, 1)[None] @ Y @ Q[None]
    diag = np.diagonal(D, axis1=1, axis2=2)  # (h, 3)
    if np.abs(D - diag[:, :, None] * np.eye(3)).max() <= tol:
        basis = np.stack([np.outer(Q[:, i], Q[:, i]).ravel() for i in range(3)], axis=1)
        return "fields", basis, np.exp(diag.T @ W)
    rows = np.array([Y[:, i, j] for i, j in kernels.SYM_PAIRS]) @ W  # (6, m)
    return "sym", kernels.sym_exp(rows)


def _times_symmetric(R, S):
    """Per-face products ``R_f S_f``: R (3, 3, m), S symmetric rows (6, m) -> (3, 3, m)."""
    out = np.empty_like(R)
    tmp = np.empty(R.shape[-1])
    for i in range(3):
        for j in range(3):
            np.multiply(R[i, 0], S[kernels.SYM_INDEX[0][j]], out=out[i, j])
            np.multiply(R[i, 1], S[kernels.SYM_INDEX[1][j]], out=tmp)
            out[i, j] += tmp
            np.multiply(R[i, 2], S[kernels.SYM_INDEX[2][j]], out=tmp)
            out[i, j] += tmp
    return out

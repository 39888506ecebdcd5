"""As-rigid-as-possible morphing between shape keys, by log-exp interpolation of face maps.

For each triangle the linear map ``A_f = E_target E_source^-1`` (fourth-vertex frames) is split
by the parametrization map into a rotation ``exp(X_f)`` and a stretch ``exp(Y_f)``. At time t
the face wants ``exp(t X_f) exp(t Y_f)`` ("logexp") or ``exp(t X_f) ((1 - t) I + t S_f)``
("linear_stretch", Alexa et al. 2000); one Poisson solve over the source mesh finds the
positions whose gradients match best (Xu et al. 2005). The matrix is the source's cotangent
Laplacian: it is factored once, so a frame costs per-face arithmetic plus a back-substitution.

Rotation vectors are made consistent over the face graph of each connected component before
anything is interpolated (course sections 18 and 26): a face that turned 270 deg reads as -90
deg in the principal log, so every face takes the ``2 pi k`` branch nearest its neighbour's,
along a shortest-path tree that follows the smallest rotation jumps. The component's branch is
then the one with the least area-weighted total rotation, plus the user's whole turns.

Translation is not in the energy: each connected component is placed so that its
area-weighted barycenter moves on ``(1 - t) c_source + t c_target`` (or a given curve), unless
path constraints pin it. Vertices in no usable face move linearly.

Rotations are split per face as ``R_f = R_a(phi_f) Q_f``, a turn about the component's main
axis and a small remainder (see ``consistent_twists``), and interpolated as
``R_a(t phi_f) exp(t log Q_f)``. Where faces turn about one axis this is exactly
``exp(t X_f)``; where they also tilt (a twisted bar), it keeps whole turns that no branch of
``log R_f`` can express.

N-way blending (``bind_blend``) uses the same machinery with the parameters of several
keys relative to the basis: each key's turn ``R_ak(w_k phi_fk)`` in key order, then
``exp(sum_k w_k log Q_fk) (I + sum_k w_k (S_fk - I))``: rotations in the Lie algebra,
stretches added linearly (see ``_BlendKernel``). A key relative to another key of the blend
(Blender's *Relative To*) is a correction on that key's shape, composed on top of its map
(``_correction_parameters``).

A live two-key morph's viewport frames can be read instead of solved (``MorphPlan.tabulate``,
``preview``): the path is solved once at evenly spaced factors of [0, 1] and read between them
by six-point Lagrange interpolation, where the table's sixth differences say it is within
``TABLE_TOLERANCE`` of the mesh's size (a reduced frame, with the full solve for renders and
bakes).
"""

import threading
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import _checks, facegraph, kernels, mesh, polar, quaternion, so3
from .gradient_field import GradientField
from .solve import DirichletSolver
from .threads import count as thread_count, pool as thread_pool

INTERPOLATIONS = ("logexp", "linear_stretch")
TWO_PI = 2.0 * np.pi
_PARALLEL_FACES = 20000  # below this the thread hand-off costs more than it saves
# From this many faces the per-frame products run in float32: measured 11.5 ms against 21.5 ms
# in float64 for the right-hand side of the 200k-face benchmark tube (two threads; one thread:
# 20 ms against 41 ms), positions within 4e-8 of the mesh size of the float64 result, below
# the float32 in which Blender stores them. Each half's sparse sum runs in float32 too; the
# halves are added and solved in float64.
_FLOAT32_FACES = 20000


@dataclass
class PathConstraint:
    """Vertices whose loci follow given curves.

    vertices : (k,) vertex indices
    path : callable ``t -> (k, 3)`` positions of those vertices at time t
    weight : None for a hard constraint (followed exactly), or a positive penalty weight
        for a soft one (followed as closely as the shape allows; larger follows closer)
    """

    vertices: np.ndarray
    path: object
    weight: float | None = None


# ----------------------------------------------------------------- rotation consistency

# Pairs per block in ``_rotation_jumps``: the 1M-vertex tube has 3M adjacent pairs, whose
# gathered matrices would take 650 MB at once.
_PAIR_BLOCK = 1 << 17


def _rotation_jumps(R, adjacency):
    """The angle of ``R_i^T R_j`` for each adjacent pair, from
    ``|R_i - R_j|_F = 2 sqrt(2) sin(angle / 2)``: exact, and no matrix product or log per pair.
    Blocks of pairs at a time, so the gathered matrices stay small."""
    gap = np.empty(len(adjacency))
    for lo in range(0, len(adjacency), _PAIR_BLOCK):
        block = adjacency[lo:lo + _PAIR_BLOCK]
        diff = R[block[:, 0]] - R[block[:, 1]]
        gap[lo:lo + _PAIR_BLOCK] = np.einsum("pab,pab->p", diff, diff)
    np.sqrt(gap, out=gap)
    gap /= 2.0 * np.sqrt(2.0)
    return 2.0 * np.arcsin(np.minimum(gap, 1.0, out=gap), out=gap)


def _dominant_axes(labels, count, weights, axis):
    """Per component, the top eigenvector of ``sum w_f u_f u_f^T`` (sign-free), (c, 3)."""
    scatter = np.zeros((count, 3, 3))
    for a in range(3):
        for b in range(3):
            scatter[:, a, b] = np.bincount(labels, weights=weights * axis[:, a] * axis[:, b],
                                           minlength=count)
    _, vecs = np.linalg.eigh(scatter)
    dominant = vecs[:, :, -1].copy()
    dominant[np.all(scatter == 0, axis=(1, 2))] = (0.0, 0.0, 1.0)
    return dominant


def _least_turns(labels, count, areas, angle, turns):
    """Whole turns per face: the k minimising sum a_f |angle_f + 2 pi k| per component, plus
    the user's ``turns``."""
    span = int(np.ceil(np.abs(angle).max() / TWO_PI)) + 1 if len(angle) else 1
    ks = np.arange(-span, span + 1)
    per_component = np.zeros((len(ks), count))
    for row, k in enumerate(ks):
        per_component[row] = np.bincount(labels, weights=areas * np.abs(angle + TWO_PI * k),
                                         minlength=count)
    best = ks[np.argmin(per_component, axis=0)]
    extra = np.broadcast_to(np.asarray(turns, dtype=np.int64), (count,))
    return (best + extra)[labels].astype(np.float64)


# Measured depths of the minimum spanning tree over real meshes: 461-2514 levels for 14k-85k
# faces (at most 8.7 sqrt(m)).
_TREE_DEPTH_BUDGET = 10.0


def _angle_axis(vectors):
    """Angles (m,) and unit axes (m, 3) of rotation vectors; zero vectors get axis z."""
    angle = np.linalg.norm(vectors, axis=1)
    axis = np.where((angle > 1e-12)[:, None], vectors / np.where(angle > 1e-12, angle, 1.0)[:, None],
                    [0.0, 0.0, 1.0])
    return angle, axis


def _nearest_turn(faces, parent, angle, axis, tiny):
    """``so3.nearest_branch`` of the faces' vectors ``angle * axis`` towards their parents',
    in place and with no input checks: it runs once per level of a deep tree. A face with no
    rotation takes its parent's axis, so a whole turn passes through it."""
    if tiny[faces].any():
        axis[faces] = np.where(tiny[faces, None], axis[parent], axis[faces])
    along = np.einsum("fd,fd->f", axis[faces], axis[parent]) * angle[parent]
    angle[faces] += TWO_PI * np.round((along - angle[faces]) / TWO_PI)


def consistent_twists(R, adjacency, areas, turns=0, reliable=None, overwrite_R=False):
    """Face rotations on branches consistent over the face graph, as turns about axes and a
    remainder: ``R_f = R_{a_f}(phi_f) exp(hat psi_f)``.

    Both liftings below walk one minimum spanning tree of the rotation jumps (each face takes
    the branch nearest to its parent's, the most similar neighbours first, so the pairs left
    out of the tree, where a branch cut can fall, are the least similar ones, as in
    quality-guided phase unwrapping). Faces marked unreliable (``reliable`` False: slivers and
    near-degenerate faces, whose rotation is ill-defined) cost an extra pi to cross, so a turn
    is carried through them only where no well-shaped path exists; they become leaves that
    follow their neighbours.

    * Twist lifting (Baxter et al.'s angle unwrapping about the component's dominant axis
      ``a``): ``phi_f`` the face's turn about ``a`` (the swing-twist split), ``psi_f`` the
      remainder. When faces also tilt (a twisted bar's sides become helicoids), no branch of
      ``log R_f`` lies near "a whole turn about the axis plus a tilt"; this split keeps both,
      so twists past a full turn do not fold.
    * Vector lifting: the rotation vector itself takes the nearest branch (``psi = 0``); right
      for bodies whose parts turn about many axes (a collapsing horse), where the twist about
      one axis is ill-conditioned for faces turning about a perpendicular one.

    Each component takes the lifting whose half-way rotations ``R_f(1/2)`` jump least between
    neighbours (summed over its reliable pairs): the interpolation the solve can follow with
    the least tearing. Components with extra ``turns`` keep the twist lifting (its axis is
    where the turns go). The twist lifting is then shifted to the least total turn plus the
    user's ``turns``.

    ``overwrite_R=True`` lets the half-way rotations reuse R's memory once the liftings no
    longer need it (R then holds no rotations of the caller's: 144 MB at 1M vertices).

    Returns
    -------
    phi : (m,) turn angles about the axes
    psi : (m, 3) remainder rotation vectors
    axes : (m, 3) each face's turn axis
    labels : (m,) component of each face
    """
    from . import quaternion

    m = len(R)
    if m == 0:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    omega = so3.log_trusted(R)
    theta = np.linalg.norm(omega, axis=-1)
    i, j = adjacency[:, 0], adjacency[:, 1]
    cost = _rotation_jumps(R, adjacency)
    if reliable is not None:
        cost = cost + np.pi * ((~reliable[i]).astype(np.float64) + ~reliable[j])
    # Rooted at each component's least rotated face: the natural reference.
    count, labels, pred, levels = facegraph.spanning_forest(m, adjacency, cost=cost,
                                                            root_key=theta, tree="minimum")
    if len(levels) > _TREE_DEPTH_BUDGET * np.sqrt(m):
        # A regular mesh whose jumps are all alike (the 200k-face benchmark tube: 22,867
        # levels) makes the minimum spanning tree a snake, and the walk below one step per
        # level. Shortest paths of the jumps' eighth powers prefer many small jumps to one
        # large one just as much, with a shortest-path tree's depth (936 levels there).
        count, labels, pred, levels = facegraph.spanning_forest(m, adjacency, cost=cost ** 8,
                                                                root_key=theta)
    del cost
    unit = np.divide(omega, np.where(theta > 1e-12, theta, 1.0)[:, None], out=omega)
    del omega  # unit took its memory: at 1M vertices each (m, 3) array here is 48 MB

    # Twist lifting.
    dominant = _dominant_axes(labels, count, areas * theta * theta, unit)
    axes = dominant[labels]
    q = quaternion.from_matrix(R)
    phi = 2.0 * np.arctan2(np.sum(q[:, 1:] * axes, axis=1), q[:, 0])
    del q
    psi = _checks.by_blocks(lambda f: so3.log_trusted(
        np.swapaxes(so3.exp(phi[f, None] * axes[f]), -1, -2) @ R[f]), np.arange(m), (3,))
    # Vector lifting (both vector fields as an axis and an angle that gains whole turns).
    psi_angle, psi_axis = _angle_axis(psi)
    del psi
    angle, lifted_axes = theta.copy(), unit
    del unit
    tiny = theta <= 1e-12
    psi_tiny = psi_angle <= 1e-12
    for faces in levels[1:]:  # a long chain: a minimum spanning tree can be 20,000 deep
        parent = pred[faces]
        phi[faces] += TWO_PI * np.round((phi[parent] - phi[faces]) / TWO_PI)
        _nearest_turn(faces, parent, psi_angle, psi_axis, psi_tiny)
        _nearest_turn(faces, parent, angle, lifted_axes, tiny)
    psi = np.multiply(psi_angle[:, None], psi_axis, out=psi_axis)
    lifted = np.multiply(angle[:, None], lifted_axes, out=lifted_axes)
    del psi_axis, lifted_axes
    # Orient each axis so its component turns positively about it: extra turns then add to
    # the turn the shapes show.
    heading = np.bincount(labels, weights=areas * phi, minlength=count)
    flip = np.where(heading < 0, -1.0, 1.0)[labels]
    phi *= flip
    axes *= flip[:, None]  # a gathered copy of the dominant axes: the function's own
    phi += TWO_PI * _least_turns(labels, count, areas, phi, turns)

    angle = np.linalg.norm(lifted, axis=1)
    lifted_axes = np.where((angle > 0)[:, None], lifted / np.where(angle > 0, angle, 1.0)[:, None],
                           axes)
    pair_weight = np.ones(len(adjacency)) if reliable is None else (reliable[i] & reliable[j])

    def tearing(half_rotations):
        return np.bincount(labels[i], weights=pair_weight * _rotation_jumps(half_rotations,
                                                                            adjacency),
                           minlength=count)

    half = R if overwrite_R and R.dtype == np.float64 and R.flags.c_contiguous else None
    del R
    half = _checks.by_blocks(lambda f: so3.exp(0.5 * phi[f, None] * axes[f])
                             @ so3.exp(0.5 * psi[f]), np.arange(m), (3, 3), out=half)
    twist_tear = tearing(half)
    half = _checks.by_blocks(lambda f: so3.exp(0.5 * lifted[f]), np.arange(m), (3, 3),
                             out=half)  # the twist's, done with
    vector_tear = tearing(half)
    del half
    extra = np.broadcast_to(np.asarray(turns, dtype=np.int64), (count,)) != 0
    vector = (vector_tear < twist_tear * (1.0 - 1e-9)) & ~extra
    if np.any(vector):
        use = vector[labels]
        phi = np.where(use, angle, phi)
        axes = np.where(use[:, None], lifted_axes, axes)
        psi = np.where(use[:, None], 0.0, psi)
    return phi, psi, axes, labels


# A face whose shape quality (``mesh.face_quality``, 1 for equilateral) is below this in either
# key, or whose map stretches one direction this many times more than another, has an
# ill-defined rotation: rotation consistency crosses it last.
_SLIVER_QUALITY = 0.05
_SLIVER_CONDITION = 50.0


def _twists(R, faces, rest, rotation_consistency, turns, reliable, adjacency=None,
            overwrite_R=False):
    """``consistent_twists`` of face rotations R over the faces of ``rest``; without rotation
    consistency the principal rotation vector is the turn (``psi = 0``): the variant shown to
    fold. ``adjacency``: the faces' ``mesh.face_adjacency`` when the caller has it (a blend
    binds every key over the same faces). ``overwrite_R``: as in ``consistent_twists``.
    Returns ``phi, psi, axes, labels``."""
    if rotation_consistency:
        if adjacency is None:
            adjacency = mesh.face_adjacency(faces)
        return consistent_twists(R, adjacency, mesh.face_areas(rest, faces), turns, reliable,
                                 overwrite_R)
    omega = so3.log_trusted(R)
    phi = np.linalg.norm(omega, axis=-1)
    axes = np.where((phi > 0)[:, None], omega / np.where(phi > 0, phi, 1.0)[:, None],
                    [0.0, 0.0, 1.0])
    return phi, np.zeros_like(omega), axes, np.zeros(len(faces), dtype=np.int64)


def face_twist_parameters(source, target, faces, rotation_consistency=True, turns=0,
                          before_svd=None, adjacency=None):
    """Per-face turn, remainder and stretch of the maps source -> target (two-key morph).

    Returns ``phi (m,)``, ``psi (m, 3)``, ``axes (m, 3)``, ``(mu (m, 3), Q (m, 3, 3))``,
    ``labels (m,)``, ``slivers (m,)`` bool (faces whose rotation is ill-defined) with
    ``A_f = R_axes(phi) exp(hat psi) Q diag(exp mu) Q^T``. Without rotation consistency the
    principal rotation vector is the turn (``psi = 0``): the variant shown to fold.
    ``adjacency``: the faces' ``mesh.face_adjacency``, when the caller has it already.
    """
    A = mesh.affine_maps(source, target, faces)
    if before_svd is not None:
        before_svd()  # e.g. start a factorisation that can run beside the SVD
    R, sigma, Q = polar.decompose_spectral(A)
    del A
    reliable = ((mesh.face_quality(source, faces) >= _SLIVER_QUALITY)
                & (mesh.face_quality(target, faces) >= _SLIVER_QUALITY)
                & (sigma[:, -1] * _SLIVER_CONDITION > sigma[:, 0]))
    phi, psi, axes, labels = _twists(R, faces, source, rotation_consistency, turns, reliable,
                                     adjacency, overwrite_R=True)
    # A direction collapsed in the target has sigma 0 (or -1e-17 from rounding).
    return phi, psi, axes, (np.log(np.maximum(sigma, 1e-300)), Q), labels, ~reliable


# ------------------------------------------------------------------ the shared solver

class _Rebuild:
    """Positions from per-face maps over the source mesh, with per-component placement."""

    def __init__(self, source, faces, keep, area_weighting, path_constraints):
        """The solver is built but not yet factored: callers start the factorisation right
        before their SVDs (``solver.factor_in_background``) and ``solver.wait()`` after."""
        n = len(source)
        self.n = n
        self.field = GradientField(source, faces, keep=keep, area_weighted=area_weighting)
        kept = self.field.faces
        # Vertex components over the usable faces; vertices in none of them are "loose".
        used = np.zeros(n, dtype=bool)
        used[kept.reshape(-1)] = True
        self.loose = np.flatnonzero(~used)
        count, labels = mesh.vertex_components(n, kept)
        comp_of_used = labels[used]
        uniq, self.vertex_component = np.unique(comp_of_used, return_inverse=True)
        self.vertex_component_full = np.full(n, -1, dtype=np.int64)
        self.vertex_component_full[used] = self.vertex_component
        self.components = len(uniq)
        self.used = np.flatnonzero(used)
        # Lumped vertex areas weigh the barycenters.
        mass = np.zeros(n)
        np.add.at(mass, kept.reshape(-1), np.repeat(self.field.areas / 3.0, 3))
        self.mass = mass
        self.component_mass = np.bincount(self.vertex_component, weights=mass[self.used],
                                          minlength=self.components)

        L = self.field.laplacian
        hard, soft = [], []
        for pc in path_constraints:
            idx = np.asarray(pc.vertices, dtype=np.int64).reshape(-1)
            if idx.size == 0:
                raise ValueError("a path constraint has no vertices: give it at least one")
            if idx.min() < 0 or idx.max() >= n:
                raise ValueError(f"path constraint vertex index out of range 0..{n - 1}")
            if pc.weight is None:
                hard.append((idx, pc))
            else:
                if not pc.weight > 0:
                    raise ValueError("a soft path constraint needs a positive weight")
                soft.append((idx, pc))
        self.hard, self.soft = hard, soft
        hard_idx = np.concatenate([h[0] for h in hard]) if hard else np.zeros(0, np.int64)
        if len(np.unique(hard_idx)) != len(hard_idx):
            raise ValueError("a vertex is in two hard path constraints: keep each in one")
        if soft:
            L = L.tolil()
            for idx, pc in soft:
                for v in idx:
                    L[v, v] += pc.weight
            L = L.tocsc()
        self.hard_idx = hard_idx
        # A hard constraint on a loose vertex simply moves it along its curve.
        self.loose = np.setdiff1d(self.loose, hard_idx)

        # Which components are placed by barycenter (no constraint touches them).
        pinned = np.zeros(self.components, dtype=bool)
        touched = [hard_idx] + [s[0] for s in soft]
        for idx in touched:
            comp = self.vertex_component_full[idx]
            pinned[comp[comp >= 0]] = True
        self.free_components = ~pinned
        soft_components = np.zeros(self.components, dtype=bool)
        for idx, _ in soft:
            comp = self.vertex_component_full[idx]
            soft_components[comp[comp >= 0]] = True
        hard_components = np.zeros(self.components, dtype=bool)
        comp = self.vertex_component_full[hard_idx]
        hard_components[comp[comp >= 0]] = True
        # One anchor vertex for each component that nothing else fixes.
        needs_anchor = ~(hard_components | soft_components)
        first_vertex = np.full(self.components, -1, dtype=np.int64)
        first_vertex[self.vertex_component[::-1]] = self.used[::-1]
        self.anchors = first_vertex[needs_anchor]
        self.anchor_component = np.flatnonzero(needs_anchor)
        fixed = np.concatenate([self.anchors, hard_idx, self.loose])
        soft_idx = np.concatenate([s[0] for s in soft]) if soft else None
        self.solver = DirichletSolver(L, fixed, grounded=soft_idx, factor=False)
        self.field.laplacian = None  # the solver has its own matrix (7M entries at 1M vertices)
        self._fixed_layout = (len(self.anchors), len(hard_idx))

    def barycenters(self, X):
        """Mass-weighted barycenter of every component, (c, 3)."""
        if self.components == 1:  # the common case: one product, no scatter
            return (self.mass @ X)[None] / self.component_mass[:, None]
        w = self.mass[self.used]
        out = np.empty((self.components, 3))
        for d in range(3):
            out[:, d] = np.bincount(self.vertex_component, weights=w * X[self.used, d],
                                    minlength=self.components)
        return out / self.component_mass[:, None]

    def positions(self, rhs, t, anchor_positions, component_targets, loose_positions):
        """Solve for positions given the right-hand side ``G^T M T`` (n, 3) float64, which
        is used as work space (callers pass a fresh array)."""
        for idx, pc in self.soft:
            target = _path_values(pc, t, len(idx))
            np.add.at(rhs, idx, pc.weight * target)
        hard_values = [_path_values(pc, t, len(idx)) for idx, pc in self.hard]
        fixed_values = np.concatenate(
            [anchor_positions] + hard_values + [loose_positions]
        ) if (len(self.anchors) + len(self.hard_idx) + len(self.loose)) else np.zeros((0, 3))
        X = self.solver.solve(rhs, fixed_values, overwrite_rhs=True)
        if np.any(self.free_components):
            shift = component_targets - self.barycenters(X)
            shift[~self.free_components] = 0.0
            if self.components == 1 and len(self.used) == self.n:
                X += shift[0]
            else:
                X[self.used] += shift[self.vertex_component]
        return X


def _path_values(constraint, t, k):
    values = np.asarray(constraint.path(t), dtype=np.float64)
    if values.shape == (3,):
        values = np.broadcast_to(values, (k, 3))
    if values.shape != (k, 3):
        raise ValueError(f"a path constraint's curve returned shape {values.shape}, "
                         f"expected ({k}, 3)")
    if not np.all(np.isfinite(values)):
        raise ValueError("a path constraint's curve returned NaN or infinite positions")
    return values


def _check_pair(source, target, faces):
    source = _checks.batch(source, (3,), "source")
    source, faces = mesh.check(source, faces)
    target = _checks.batch(target, (3,), "target")
    if target.shape != source.shape:
        raise ValueError(f"target: expected shape {source.shape} like the source, got "
                         f"{target.shape}")
    return source, target, faces


def _usable_faces(poses, faces, rel_tol):
    keep = np.ones(len(faces), dtype=bool)
    for V in poses:
        keep &= ~mesh.degenerate_faces(V, faces, rel_tol)
    return keep


# ------------------------------------------------------------------ per-frame products

class _PartedKernel:
    """A per-frame right-hand side ``G^T M T`` computed over the faces in parts.

    Large meshes are split into two halves of contiguous copies, each with its own part of
    the sparse sum, on two threads (numpy's arithmetic and scipy's sparse products release
    the GIL); few, large array operations per half keep the threads from queueing for it.
    Subclasses compute each part's products ``A_f h_fk`` as (3 coordinates, 2 corners, m').
    """

    def _groups(self, field, dtype, groups=None):
        """The parts' faces: halves of the face order, or the two index arrays ``groups``
        gives for them (one part for small meshes or one thread)."""
        m = len(field.faces)
        self.n, self.dtype = field.n, dtype
        self._lock = threading.Lock()
        count = 2 if m >= _PARALLEL_FACES and thread_count() > 1 else 1
        if count == 1:
            return [slice(0, m)]
        if groups is None:
            bounds = np.linspace(0, m, count + 1).astype(np.int64)
            groups = [slice(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:])]
        return groups

    def _split(self, field, dtype, arrays, groups=None):
        """Store contiguous per-part copies of ``arrays`` (name -> (..., m) array)."""
        self.groups = self._groups(field, dtype, groups)
        self.parts = []
        for faces in self.groups:
            part = {name: np.ascontiguousarray(a[..., faces], dtype=dtype)
                    for name, a in arrays.items()}
            part["scatter"] = field.corner_scatter(faces, dtype)
            self.parts.append(part)

    def _split_by_blocks(self, field, dtype, shapes, fill):
        """``_split`` of arrays made block by block of faces: ``fill(faces)`` gives, for a
        slice of the faces, name -> (..., k) array of the leading shape ``shapes[name]``.
        The parts are halves of the face order; only one block's temporaries (float64) are
        alive at a time, not arrays of every face (at 1M vertices they made the bind's peak:
        about 0.9 GB above what the kernel keeps)."""
        self.groups = self._groups(field, dtype)
        self.parts = []
        for faces in self.groups:
            size = faces.stop - faces.start
            part = {name: np.empty(tuple(shape) + (size,), dtype=dtype)
                    for name, shape in shapes.items()}
            for lo in range(faces.start, faces.stop, _checks.BLOCK):
                hi = min(lo + _checks.BLOCK, faces.stop)
                for name, block in fill(slice(lo, hi)).items():
                    part[name][..., lo - faces.start:hi - faces.start] = block
            part["scatter"] = field.corner_scatter(faces, dtype)
            self.parts.append(part)

    def _columns(self, value, part):
        products = self._products(value, part)
        scatter = part["scatter"]
        return [scatter @ products[c].reshape(-1) for c in range(3)]

    def _rhs(self, value):
        """``G^T M T``, (n, 3) float64, for the frame's ``value`` (a time or weights); one
        frame at a time (the parts keep work arrays between frames)."""
        with self._lock:
            return self._rhs_parts(value)

    def _rhs_parts(self, value):
        if len(self.parts) == 1:
            columns, others = self._columns(value, self.parts[0]), None
        else:
            job = thread_pool().submit(self._columns, value, self.parts[1])
            columns = self._columns(value, self.parts[0])
            others = job.result()
        b = np.empty((self.n, 3))
        for c in range(3):
            if others is None:
                b[:, c] = columns[c]
            else:
                np.add(columns[c], others[c], out=b[:, c], dtype=np.float64)
        return b


# Stretches beyond 8x along a direction (or below 1/8) start blending from the geometric
# ``sigma^t`` to the linear ``1 - t + t sigma``, fully linear beyond 32x: both move each
# principal length monotonically between its two keys, but sigma^t of a direction that
# collapses (a face flattened in the target, a mouth slit closing) is near 0 at once, and of a
# sliver that opens 40x it stays small until late, so the solve pulls the neighbours apart.
_LINEAR_FROM, _LINEAR_FULL = np.log(8.0), np.log(32.0)
# Log-stretches of directions collapsed in the target are clamped here (e^-60 ~ 1e-26); the
# linear branch carries them.
_LOG_STRETCH_FLOOR = -60.0


def _linear_share(mu):
    """The share of the linear stretch path per principal log-stretch, C1 in |mu|."""
    x = np.clip((np.abs(mu) - _LINEAR_FROM) / (_LINEAR_FULL - _LINEAR_FROM), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _stretch_path(mu, t):
    """Principal stretches at time t, (m, 3): ``sigma^t`` blended by ``_linear_share``."""
    geometric = np.exp(t * np.maximum(mu, _LOG_STRETCH_FLOOR))
    alpha = _linear_share(mu)
    return geometric + alpha * ((1.0 - t) + t * np.exp(mu) - geometric)


class _FrameKernel(_PartedKernel):
    """The right-hand side ``G^T M T(t)`` of a two-key morph at time t.

    On face f the map at time t is ``A_f(t) = R_a(t phi) exp(t psi) S(t)`` and the system
    needs ``A_f(t) h_fk`` for the face's weighted corner gradients (``GradientField``).
    Rotations are composed as unit quaternions: with ``psi = theta u``,
    ``(cos(t phi/2), sin(t phi/2) a) (cos(t theta/2), sin(t theta/2) u)`` is
    ``sum_j c_j(t) B_j`` for the four products ``c_j`` of those sines and cosines and the
    fixed quaternions ``B_j = 1, u, a, a u`` -- so one small sum per face gives the whole
    rotation, exact for any number of turns (the matrix of a quaternion is quadratic in it,
    so its sign does not matter). For "logexp" the stretch ``S(t) = E diag(f(t)) E^T``
    has a fixed rotation E too: ``B_j E`` is folded in when binding, and
    ``A_f(t) h_k = R(q(t)) (f(t) * (E^T h_k))`` with ``f = sigma^t`` blended towards
    ``1 - t + t sigma`` for extreme stretches (``_linear_share``). "linear_stretch" applies
    ``R(q(t))`` to ``(1 - t) h_k + t S h_k``.
    """

    def __init__(self, field, phi, axes, psi, mu, E, interpolation):
        from . import quaternion

        m = len(phi)
        self.linear = interpolation == "linear_stretch"
        # _linear_share(mu) > 0 exactly where |mu| > _LINEAR_FROM
        self.blended = bool(np.any(np.abs(mu) > _LINEAR_FROM))
        h = field.corner_gradients  # (2 corners, 3, m)

        def fill(f):
            phi_f, axes_f, mu_f = phi[f], axes[f], mu[f]
            k = len(phi_f)
            theta = np.linalg.norm(psi[f], axis=1)
            turning = theta > 0
            unit = np.where(turning[:, None], psi[f] / np.where(turning, theta, 1.0)[:, None],
                            axes_f)
            zero = np.zeros((k, 1))
            basis = np.stack([  # (4 terms, k, 4): 1, u, a, a u (pure quaternions as (0, v))
                np.broadcast_to([1.0, 0.0, 0.0, 0.0], (k, 4)),
                np.hstack([zero, unit]),
                np.hstack([zero, axes_f]),
                np.hstack([-np.einsum("md,md->m", axes_f, unit)[:, None],
                           np.cross(axes_f, unit)])])
            h_f = h[..., f]
            if self.linear:
                S = (E[f] * np.exp(mu_f)[:, None, :]) @ np.swapaxes(E[f], -1, -2)
                vectors = np.stack([h_f, np.einsum("mcd,kdm->kcm", S, h_f)])
            else:
                # E made proper (an eigenvector's sign is free), then folded into B_j as a
                # quaternion.
                E_f = E[f] * np.where(_checks.det(E[f]) < 0, -1.0, 1.0)[:, None, None]
                basis = quaternion.multiply(basis, quaternion.from_matrix(E_f)[None])
                vectors = np.einsum("mdi,kdm->ikm", E_f, h_f)  # E^T h_k, [eigen i, corner k]
            block = {"halves": np.stack([0.5 * phi_f, 0.5 * theta]),
                     "basis": np.transpose(basis, (0, 2, 1)),
                     "mu": np.maximum(mu_f, _LOG_STRETCH_FLOOR).T, "vectors": vectors}
            if self.blended and not self.linear:
                block.update(alpha=_linear_share(mu_f).T, sigma=np.exp(mu_f).T)
            return block

        shapes = {"halves": (2,), "basis": (4, 4), "mu": (3,),
                  "vectors": (2, 2, 3) if self.linear else (3, 2)}
        if self.blended and not self.linear:
            shapes.update(alpha=(3,), sigma=(3,))
        self._split_by_blocks(field, np.float32 if m >= _FLOAT32_FACES else np.float64,
                              shapes, fill)

    def _products(self, t, part):
        """(3 coordinates, 2 corners, m') products, in the part's own work arrays (made at its
        first frame and reused: a frame allocates no array of the faces' size but the
        quaternion's few rows)."""
        work = part.get("work")
        if work is None:
            size = part["halves"].shape[1]
            work = part["work"] = {
                "angles": np.empty((2, size), self.dtype),
                "sin": np.empty((2, size), self.dtype),
                "coef": np.empty((2, 2, size), self.dtype),  # [cos|sin phi, cos|sin theta]
                "q": np.empty((4, size), self.dtype),
                "R": np.empty((3, 3, size), self.dtype),
                "scaled": np.empty(part["vectors"].shape, self.dtype),
                "products": np.empty((3, 2, size), self.dtype)}
            if not self.linear:
                work["factor"] = np.empty((3, size), self.dtype)
        angles, sin, coef = work["angles"], work["sin"], work["coef"]
        np.multiply(part["halves"], t, out=angles)
        np.sin(angles, out=sin)
        cos = np.cos(angles, out=angles)
        np.multiply(cos[0], cos[1], out=coef[0, 0])
        np.multiply(cos[0], sin[1], out=coef[0, 1])
        np.multiply(sin[0], cos[1], out=coef[1, 0])
        np.multiply(sin[0], sin[1], out=coef[1, 1])
        q = np.einsum("jn,jqn->qn", coef.reshape(4, -1), part["basis"], out=work["q"])
        R = kernels.quaternion_matrix(q, out=work["R"])
        if self.linear:
            Sh = np.multiply(part["vectors"][0], 1 - t, out=work["scaled"][0])
            Sh += t * part["vectors"][1]
            return np.einsum("cjn,kjn->ckn", R, Sh, out=work["products"])
        factor = np.multiply(part["mu"], t, out=work["factor"])
        np.exp(factor, out=factor)
        if "alpha" in part:
            factor += part["alpha"] * ((1 - t) + t * part["sigma"] - factor)
        scaled = np.multiply(part["vectors"], factor[:, None], out=work["scaled"])
        return np.einsum("cjn,jkn->ckn", R, scaled, out=work["products"])

    def rhs(self, t):
        """``G^T M T(t)``, (n, 3) float64."""
        return self._rhs(self.dtype(t))


# Shapes that add (issue 10). Facial rigs are sculpted so that shapes on together add
# (mouthClose is a correction on top of jawOpen): where keys are on together, the blend
# takes the linear sum's own map G(w) = I + sum_k w_k (A_k - I) on every face where G keeps
# the face's in-plane stretches within the band of its inputs (each key's map, the identity
# and the blended stretch S(w)), and the rotation-aware map where G shrinks or swells a face
# beyond it (rotations that disagree, the linear sum's own fault: two keys turning 100 and
# 160 deg at weights (0.5, 0.5) shrink it by 13 %) or where a key turns the face past half a
# turn (whole turns, which the linear sum cannot follow; a lower bound let the spurious turns
# of the rig's sliver faces in: 12 of 14 hard pairs failed with 90 deg, 2 with 180 deg).
# The mistrust of G is 0 within 3 % of the band (``_TRUST``) and 1 past 13 %
# (``_TRUST_NONE``), then spread over the mesh (``_FaceSpread``: means over the vertices'
# edge neighbours, ``_SPREAD_ROUNDS`` times) and raised to ``_MISTRUST_POWER``: a share that
# jumps from one face to the next puts maps of the two kinds side by side, and that seam was
# where the blends tore; the power keeps the linear sum wherever mistrust is only scattered, and
# a region untrusted throughout keeps the full rotation-aware map (the rigid 130 deg turn).
# Measured on the ICT facial rig, all 351 pairs of its mouth and jaw shapes at weights (1, 1),
# against the goal (at most 10 edges over 50 % outside the band of the inputs and the linear
# sum, at most 0.5 % over 10 %): 61 pairs failed it with the rotation-aware map alone (worst
# 127 edges, jawForward + jawOpen); 9 with the mistrust per face, unspread (worst 52,
# mouthClose + mouthShrugLower); none with the spread (worst 6, the same pair, 0.15 %).
# Variants on its 16 hardest pairs (pairs over the goal / worst count), with 5 to 12 rounds of
# face-neighbour means (the first spread, about 2.5 times slower than 4 vertex rounds):
# ramp to 0.87 and 5 face rounds, power 1: 3 / 40; power 3, 8 face rounds: 1 / 18; 12 face
# rounds, power 5: 0 / 8; 3 to 5 vertex rounds, power 5: 0 / 6 (4 rounds and power 5 are
# these constants); a wider ramp (to 0.7) passes too but leaves the rigid turn 4 % short.
# The share is the weight added on top of the strongest key (the sum of the others, up to 1):
# one key alone, at any weight, keeps the rotation-aware map everywhere, so the one-key blend
# stays the two-key morph. Each part of the kernel spreads the mistrust over its own faces
# and the other part's within reach, on its own thread (``_FaceSpread.restricted``; the parts
# are halves in space, ``_halves_in_space``). On the 100k-vertex benchmark blend with two keys
# on, a frame takes 72.1 ms against 68.8 before the work on issue 10 (e015009: no check of
# the linear sum) and 80.0 with 12 rounds of face-neighbour means (medians of 21, interleaved
# in one run on a slow afternoon; CPU time 120.8, 116.8 and 135.4 ms); one key on, 42.4
# against 65.6 ms.
_TRUST = 0.97
_TRUST_NONE = 0.87
_SPREAD_ROUNDS = 4
_MISTRUST_POWER = 5
_TURN_FROM, _TURN_FULL = np.radians(180.0), np.radians(270.0)


def _plane_stretch(x0, x1, gram):
    """Smallest and largest in-plane stretch (m,) of per-face maps A from the images
    ``x0 = A h_0``, ``x1 = A h_1`` (3, m) of the corner gradients, with ``gram`` the (3, m)
    entries h0.h0, h0.h1, h1.h1: the generalised eigenvalues of (X^T X, H^T H)."""
    def dot(u, v):
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    # Squared stretches l solve l^2 - 2 m l + d = 0 with m half the trace and d the
    # determinant of (H^T H)^-1 X^T X. Both are formed divided by det(H^T H) first, so no
    # intermediate is of higher order than the fourth power of the edge length (the squared
    # trace was of the eighth, which float32 flushes to zero: a blend of a tube with edges of
    # 2.5e-6 to 5e-6 units was 8-9 % of its size off, now 6e-8 as at any other scale).
    a, b, c = dot(x0, x0), dot(x0, x1), dot(x1, x1)
    g00, g01, g11 = gram
    inv = 1.0 / (g00 * g11 - g01 * g01)
    mean = (0.5 * (a * g11 + c * g00) - b * g01) * inv
    det = (a * c - b * b) * inv
    root = np.sqrt(np.maximum(mean * mean - det, 0.0))
    return np.sqrt(np.maximum(mean - root, 0.0)), np.sqrt(mean + root)


def _added_weight(w, corrections=None):
    """How much weight is added on top of the strongest key: the sum of the others'. None
    while a correction key (a key relative to another key, ``corrections`` (K,) bool) is on:
    such a key composes on top of its parent's map instead of adding to it."""
    a = np.abs(np.asarray(w, dtype=np.float64))
    if corrections is not None and np.any(a[corrections] > 0):
        return 0.0
    return float(a.sum() - a.max()) if a.size else 0.0


def _mistrust(Gh, Sh, gram, band):
    """Per face (m,), how far the linear sum's map leaves the band of its inputs (see
    ``_TRUST``), before ``_FaceSpread``: 0 within ``_TRUST``, 1 past ``_TRUST_NONE``. From the
    products of the linear sum's map ``Gh`` and of the blended stretch ``Sh`` (3, 2, m), the
    Gram entries ``gram`` (3, m) and the band (2, k, m) of the keys that are on."""
    low_S, high_S = _plane_stretch(Sh[:, 0], Sh[:, 1], gram)
    low_G, high_G = _plane_stretch(Gh[:, 0], Gh[:, 1], gram)
    low = np.minimum(np.minimum(band[0].min(0), 1.0), low_S)
    high = np.maximum(np.maximum(band[1].max(0), 1.0), high_S)
    with np.errstate(divide="ignore", invalid="ignore"):
        fit = np.nan_to_num(np.minimum(low_G / low, high / high_G), nan=0.0)
    return np.clip((_TRUST - fit) / (_TRUST - _TRUST_NONE), 0.0, 1.0)


def _turned_share(added, mistrust, turns):
    """Per face (m,), the share of the rotation-aware map in a blend with ``added`` weight on
    top of its strongest key: the spread ``mistrust`` of the linear sum, or the turn angles
    (k, m) of the keys that are on past half a turn (see ``_TRUST``)."""
    turned = np.clip((turns.max(0) - _TURN_FROM) / (_TURN_FULL - _TURN_FROM), 0.0, 1.0)
    return 1.0 - min(added, 1.0) * (1.0 - np.maximum(_whole_power(mistrust, _MISTRUST_POWER),
                                                     turned))


def _whole_power(x, p):
    """``x ** p`` for a whole ``p >= 1`` by repeated squaring: ``np.power`` with the scalar
    exponent 5 took 2.0 ms for 100k float32 values here, the three products 0.09 ms."""
    result, base = None, x
    while p:
        if p & 1:
            result = base.copy() if result is None else np.multiply(result, base, out=result)
        p >>= 1
        if p:
            base = base * base
    return result


class _FaceSpread:
    """A smoothing of a per-face value over the mesh, (m,) -> (m,): the mean over the faces
    at each vertex, then ``rounds`` means over each vertex and its edge neighbours, then the
    mean of each face's three corners.

    On a vertex the mean gathers about six neighbours a step where a face has three, so a
    step reaches about two rings of faces and 4 steps smooth about as much as 12 rounds of
    face-neighbour means (the previous rule) at 0.37 of the cost: 7.9 against 21.1 ms for
    200k float32 values on one thread here. Measured on the ICT facial rig, all 351 pairs of
    its mouth and jaw shapes at (1, 1): 0 pairs over the goal, worst 6 edges over 50 % and
    0.15 % over 10 % (12 face rounds: worst 8, 0.20 %; 3 vertex rounds: worst 6, 0.18 %).

    ``around(faces)`` gives the other faces that reach a part's ``faces`` (an index array),
    and ``restricted`` the operator over those and the part's own: the value it gives the
    own faces is the whole mesh's (a vertex's value after k means depends on the vertices
    within k rings only), so each part of a kernel spreads on its own thread with no
    exchange between them."""

    def __init__(self, faces, rounds=None, dtype=np.float64):
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        m = len(faces)
        n = int(faces.max()) + 1 if m else 0
        self.faces, self.rounds = faces, _SPREAD_ROUNDS if rounds is None else rounds
        face = np.repeat(np.arange(m), 3)
        corner = faces.ravel()
        at = np.bincount(corner, minlength=n).astype(np.float64)  # faces at each vertex
        self._gather = sp.csr_matrix(((1.0 / at[corner]).astype(dtype), (corner, face)),
                                     shape=(n, m))
        self._corners = sp.csr_matrix((np.full(3 * m, 1.0 / 3.0, dtype=dtype),
                                       (face, corner)), shape=(m, n))
        edges = mesh.unique_edges(faces)  # (0, 2) for no faces
        rows = np.concatenate([edges[:, 0], edges[:, 1], np.arange(n)])
        cols = np.concatenate([edges[:, 1], edges[:, 0], np.arange(n)])
        count = np.bincount(rows, minlength=n).astype(np.float64)
        self._mean = sp.csr_matrix(((1.0 / count[rows]).astype(dtype), (rows, cols)),
                                   shape=(n, n))

    def __call__(self, x):
        return self._apply(self._gather, self._mean, self._corners, x)

    def _apply(self, gather, mean, corners, x):
        y = gather @ x
        for _ in range(self.rounds):
            y = mean @ y
        return corners @ y

    def around(self, faces):
        """Indices of the faces other than ``faces`` (an index array) whose values reach
        them: those with a corner within ``rounds`` rings of their corners."""
        reach = np.zeros(self._mean.shape[0], dtype=np.float32)
        reach[self.faces[faces].ravel()] = 1.0
        pattern = self._mean.astype(bool).astype(np.float32)
        for _ in range(self.rounds):
            reach = np.minimum(pattern @ reach, 1.0)
        hit = reach[self.faces].max(axis=1) > 0.0
        hit[faces] = False
        return np.flatnonzero(hit)

    def restricted(self, faces, ghost):
        """``spread(x)`` for ``faces`` from ``x`` over them and then ``ghost``: the vertices
        of the ghost's outer rim miss faces and neighbours, and their error moves one ring a
        round, so it never reaches the corners of ``faces``."""
        idx = np.concatenate([faces, ghost])
        verts = np.unique(self.faces[idx].ravel())
        gather = self._gather[verts][:, idx].tocsr()
        mean = self._mean[verts][:, verts].tocsr()
        corners = self._corners[faces][:, verts].tocsr()
        return lambda x: self._apply(gather, mean, corners, x)


def _halves_in_space(vertices, faces):
    """Two halves of ``faces`` split at the median of their centroids along the mesh's
    longest extent, for a kernel's parts: few faces of one then lie near the other
    (``_FaceSpread.around``), on any face order (a tube's triangles listed first of every
    quad, then second, put every face of one half of the order beside the other)."""
    if not len(faces):
        return None
    centroids = vertices[faces].mean(axis=1)
    axis = int(np.argmax(np.ptp(centroids, axis=0)))
    order = np.argsort(centroids[:, axis], kind="stable")
    half = len(order) // 2
    return [np.sort(order[:half]), np.sort(order[half:])]


def _weighted_sum(w, on, stack):
    """``sum_k w_k stack[k]`` over the keys ``on`` (the nonzero weights), zeros when none is."""
    if not len(on):
        return np.zeros(stack.shape[1:], dtype=stack.dtype)
    total = w[on[0]] * stack[on[0]]
    for k in on[1:]:
        total += w[k] * stack[k]
    return total


class _BlendKernel(_PartedKernel):
    """The right-hand side of an N-way blend at weights w.

    On face f the map is ``A_f(w) = R_a1(w_1 phi_1) ... R_aK(w_K phi_K) exp(psi) S(w)``
    with ``psi = sum_k w_k psi_k`` and ``S(w) = I + sum_k w_k (S_k - I)``: rotations blend in
    the Lie algebra (multiplied as quaternions), stretches add linearly, as the shapes of a
    facial rig are built to add. Adding stretch logs would multiply the stretches instead
    (two keys that each stretch a face 5x give 25x where the rig's linear sum gives about
    9x): on the ICT facial rig, jawOpen + mouthClose at weights (1, 1) left 862 edges more
    than 50 % outside the band of the inputs and the linear sum that way, 98 this way. One-hot
    weights give each key's map exactly. Large meshes run in float32 like the two-key morph.
    """

    def __init__(self, field, phi, axes, psi, dS, lin, band, turns, gram, corrections=None,
                 groups=None):
        """groups: the faces of the two parts (``_halves_in_space``), or None for halves of
        the face order."""
        self._corrections = corrections  # (K,) bool: keys relative to another key
        dtype = np.float32 if phi.shape[1] >= _FLOAT32_FACES else np.float64
        # What the share of keys on together needs (see _TRUST): (A_k - I) h (K, 3, 2, m),
        # each key's in-plane stretch band (2, K, m), the Gram entries of h (3, m); with S_k - I
        # and h, also for the faces of the other part within the spread's reach.
        mixing = {
            # Each key's stretch less the identity, S_k - I, as six entries (K, 6, m).
            "dS": dS,
            # The corner gradients in the products' layout (3 coordinates, 2 corners, m).
            "h": np.transpose(field.corner_gradients, (1, 0, 2)),
            "lin": lin, "band": band, "gram": gram}
        self._split(field, dtype, dict(mixing, **{
            "halves": 0.5 * phi,  # (K, m)
            "axes": np.transpose(axes, (0, 2, 1)),  # (K, 3, m)
            "psi": np.transpose(psi, (0, 2, 1)),  # (K, 3, m)
            "turns": turns}), groups)  # each key's turn angle (K, m)
        if len(phi) > 1:  # keys can be on together
            spread = _FaceSpread(field.faces, dtype=dtype)
            for part, faces in zip(self.parts, self.groups):
                own = np.arange(len(field.faces))[faces]
                ghost = spread.around(own)
                part["ghost"] = {name: np.ascontiguousarray(a[..., ghost], dtype=dtype)
                                 for name, a in mixing.items()}
                part["spread"] = spread.restricted(own, ghost)

    def _turned(self, w, on, part):
        """The rotation-aware products ``A_f(w) h`` and the blended stretch's ``S(w) h``, each
        (3 coordinates, 2 corners, m'); only the keys ``on`` are read, each once, and every
        (3, 2, m') array is made once and then updated in place."""
        size = part["halves"].shape[1]
        q = None
        for k in on:  # each key's turn, in key order
            angle = w[k] * part["halves"][k]
            turn = np.empty((4, size), dtype=self.dtype)
            np.cos(angle, out=turn[0])
            np.multiply(part["axes"][k], np.sin(angle), out=turn[1:])
            q = turn if q is None else kernels.quaternion_product(q, turn)
        psi = _weighted_sum(w, on, part["psi"])
        theta = np.sqrt(psi[0] * psi[0] + psi[1] * psi[1] + psi[2] * psi[2])
        half = 0.5 * theta
        scale = np.where(theta > 0, np.sin(half) / np.where(theta > 0, theta, 1.0), 0.5)
        remainder = np.empty((4, size), dtype=self.dtype)
        np.cos(half, out=remainder[0])
        np.multiply(psi, scale, out=remainder[1:])
        q = remainder if q is None else kernels.quaternion_product(q, remainder)
        R = kernels.quaternion_matrix(q)
        v = self._stretched(w, on, part)
        return np.einsum("cjn,jkn->ckn", R, v), v

    @staticmethod
    def _stretched(w, on, arrays):
        """``S(w) h`` (3, 2, m') for the keys ``on``."""
        h = arrays["h"]  # (3, 2, m')
        v = np.stack(kernels.sym_apply(_weighted_sum(w, on, arrays["dS"]), h))
        v += h
        return v

    @staticmethod
    def _mistrust(w, on, arrays, v):
        """The linear sum's map ``G(w) h`` and its ``_mistrust`` (m',) for ``v = S(w) h``."""
        Gh = arrays["h"].copy()
        for k in on:
            Gh += w[k] * arrays["lin"][k]
        return Gh, _mistrust(Gh, v, arrays["gram"], arrays["band"][:, on])

    def _products(self, w, part):
        """(3 coordinates, 2 corners, m') products. With keys on together, mixed with the
        linear sum's map by the spread mistrust (see ``_TRUST``): the part spreads it over
        its own faces and the other part's within reach (``_FaceSpread.restricted``), so
        the parts need not meet."""
        on = np.flatnonzero(w)
        turned, v = self._turned(w, on, part)
        added = _added_weight(w, self._corrections)
        if added <= 0.0:
            return turned
        Gh, mistrust = self._mistrust(w, on, part, v)
        ghost = part["ghost"]
        if ghost["gram"].shape[-1]:
            _, beyond = self._mistrust(w, on, ghost, self._stretched(w, on, ghost))
            mistrust = np.concatenate([mistrust, beyond])
        alpha = _turned_share(added, part["spread"](mistrust), part["turns"][on])
        turned -= Gh
        turned *= alpha
        turned += Gh
        return turned

    def rhs(self, w):
        """``G^T M T(w)``, (n, 3) float64."""
        return self._rhs(np.asarray(w, dtype=self.dtype))


# ------------------------------------------------------------------------ two-key morph

# A live morph's path table (``MorphPlan.tabulate``): positions solved at evenly spaced
# factors in [0, 1] and read between them by six-point Lagrange interpolation, which is exact
# for polynomials of degree five in t; its error on a face turning by theta over the path is
# about theta^6 h^6 / 200 of the face's distance from the turn's axis (h the spacing), so the
# spacing follows the largest turn: ``TABLE_SPAN`` radians per interval at most, between
# ``TABLE_INTERVALS`` and ``TABLE_MAX_INTERVALS`` intervals, and no more memory than
# ``TABLE_MAX_BYTES``. Every interval's error is estimated from the table's sixth differences
# (the seven nearest snapshots); an interval over ``TABLE_TOLERANCE`` of the mesh's size is
# solved at each factor instead, as is every factor outside [0, 1].
TABLE_INTERVALS = 32
TABLE_MAX_INTERVALS = 128
TABLE_SPAN = 0.1
TABLE_TOLERANCE = 1e-6
TABLE_MAX_BYTES = 256 * 2 ** 20
_STENCIL = 6  # points of the interpolation
# max over the interval of |prod_j (tau - j)| / 6!, for tau between stencil points k and k + 1
# (k = 0: an end interval; k = 2: a central one); with the sixth difference ~ f^(6) h^6 this
# bounds the interpolation error, and ``_TABLE_SAFETY`` covers the difference being taken
# beside the interval rather than in it.
_PI_BOUND = {0: 0.0235, 1: 0.0071, 2: 0.0049}
_TABLE_SAFETY = 4.0


def _lagrange_weights(tau):
    """The six weights of Lagrange interpolation through stencil points 0..5 at ``tau``."""
    nodes = np.arange(_STENCIL, dtype=np.float64)
    w = np.ones(_STENCIL)
    for j in range(_STENCIL):
        for k in range(_STENCIL):
            if k != j:
                w[j] *= (tau - nodes[k]) / (nodes[j] - nodes[k])
    return w


class PathTable:
    """Positions of a two-key morph at ``count + 1`` evenly spaced factors of [0, 1], as
    float32 offsets from the source, and which intervals interpolate within the tolerance.

    Attributes
    ----------
    count : number of intervals
    estimates : (count,) estimated largest interpolation error of each interval, as a
        fraction of the mesh's size
    usable : (count,) bool, the intervals read from the table
    checked_error : the error measured against a solve at the midpoint of the usable interval
        with the largest estimate, as a fraction of the mesh's size (None: no usable interval)
    """

    def __init__(self, source, offsets, estimates, tolerance):
        self.count = len(offsets) - 1
        self._source = np.ascontiguousarray(source, dtype=np.float32)
        self._offsets = offsets
        self.estimates = estimates
        self.usable = estimates <= tolerance
        self.checked_error = None

    @property
    def nbytes(self):
        return self._offsets.nbytes + self._source.nbytes

    def covers(self, t):
        """Whether factor t is read from the table."""
        if not 0.0 <= t <= 1.0:
            return False
        return bool(self.usable[min(int(t * self.count), self.count - 1)])

    def read(self, t, out=None):
        """Interpolated positions (n, 3) float32 at factor t (``covers(t)`` must hold), into
        ``out`` when given (``_frame_buffer``)."""
        i = min(int(t * self.count), self.count - 1)
        start = min(max(i - 2, 0), self.count + 1 - _STENCIL)
        w = _lagrange_weights(t * self.count - start).astype(np.float32)
        if out is None:
            out = np.empty_like(self._source)
        _frame_buffer(out, len(self._source))
        # One pass over the six snapshots: 0.9 ms at 100k vertices, 14.5 at 1M (six separate
        # scaled additions: 25 ms at 1M). einsum, not BLAS: np.dot took 0.5 ms on an idle
        # machine but 8.0 ms on a loaded one (its threads wait for a core), einsum 0.9.
        block = self._offsets[start:start + _STENCIL].reshape(_STENCIL, -1)
        np.einsum("j,jk->k", w, block, out=out.reshape(-1))
        out += self._source
        return out


def _frame_buffer(out, n):
    """``out`` if it is a C-contiguous (n, 3) float32 array to write a frame into, else
    ValueError."""
    if out.shape != (n, 3) or out.dtype != np.float32 or not out.flags.c_contiguous:
        raise ValueError(f"out: expected a C-contiguous float32 array of shape ({n}, 3), got "
                         f"{out.dtype} {out.shape}")
    return out


class MorphPlan:
    """A prepared morph; ``evaluate(t)`` gives the (n, 3) positions at any real t."""

    def __init__(self, source, target, faces, interpolation, area_weighting, turns,
                 rotation_consistency, path_constraints, barycenter_paths, rel_tol):
        self.source, self.target = source, target
        keep = _usable_faces((source,), faces, rel_tol)
        self.excluded_faces = int((~keep).sum())
        self.interpolation = interpolation
        self._rebuild = _Rebuild(source, faces, keep, area_weighting, path_constraints)
        kept = self._rebuild.field.faces
        phi, psi, axes, (mu, Q), self.face_components, slivers = face_twist_parameters(
            source, target, kept, rotation_consistency, turns,
            before_svd=self._rebuild.solver.factor_in_background)
        self.turn_angles, self.turn_axes, self.remainders = phi, axes, psi
        self._kernel = _FrameKernel(self._rebuild.field, phi, axes, psi, mu, Q,
                                    interpolation)
        self._rebuild.field.corner_gradients = None  # the kernel has its own copies
        # Log-stretch eigenvalues and eigenvectors, for face_maps: the eigenvectors as unit
        # quaternions of their proper rotation (4 numbers a face instead of 9; an eigenvector's
        # sign is free).
        Q *= np.where(_checks.det(Q) < 0, -1.0, 1.0)[:, None, None]
        self._stretch = (mu, quaternion.from_matrix(Q))
        del Q
        self._c0 = self._rebuild.barycenters(source)
        self._c1 = self._rebuild.barycenters(target)
        self._rebuild.solver.wait()
        self._barycenter_paths = barycenter_paths or {}
        self.table, self.tabulated = None, False  # the path table of a live morph (tabulate)
        self.warnings = []
        if self.excluded_faces:
            self.warnings.append(f"{self.excluded_faces} zero-area face(s) were left out")
        # What makes a pair risky, for the operator's report: faces whose rotation is
        # ill-defined, and faces carried past half a turn by rotation consistency (indices
        # into ``faces`` as given to ``bind``).
        kept_index = np.flatnonzero(keep)
        self.sliver_faces = kept_index[slivers]
        self.turned_faces = kept_index[np.linalg.norm(self.omega, axis=1) > np.pi]
        if len(self.sliver_faces):
            self.warnings.append(
                f"{len(self.sliver_faces)} sliver face(s) with no clear rotation follow their "
                "neighbours")
        if len(self.turned_faces):
            self.warnings.append(
                f"{len(self.turned_faces)} face(s) turn past 180 degrees (extra turns are "
                "kept; Show Distortion shows where)")

    @property
    def omega(self):
        """The per-face rotation vectors (m', 3), for inspection: exact where the remainder
        is zero."""
        return self.turn_angles[:, None] * self.turn_axes + self.remainders

    @property
    def components(self):
        """Number of connected components that move as shapes (loose vertices excluded)."""
        return self._rebuild.components

    @property
    def solver_backend(self):
        """The factorisation of the per-frame solve: "cholesky" (cholespy) or "superlu"."""
        return self._rebuild.solver.backend

    def face_maps(self, t):
        """Per-face maps ``A_f(t)`` at time t, (m, 3, 3), in float64 straight from their
        definition (for inspection; ``evaluate`` uses the faster per-frame products)."""
        R = so3.exp(t * self.turn_angles[:, None] * self.turn_axes) @ so3.exp(
            t * self.remainders)
        mu, q = self._stretch
        Q = quaternion.as_matrix(q)
        QT = np.swapaxes(Q, -1, -2)
        if self.interpolation == "linear_stretch":
            return R @ ((1.0 - t) * np.eye(3) + t * ((Q * np.exp(mu)[:, None, :]) @ QT))
        return R @ ((Q * _stretch_path(mu, t)[:, None, :]) @ QT)

    def rhs(self, t):
        """The right-hand side ``G^T M T(t)`` (n, 3) that ``evaluate`` solves with."""
        return self._kernel.rhs(t)

    def evaluate(self, t):
        """Positions (n, 3) at time t (0 = source, 1 = target; outside extrapolates)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError("t: expected a finite number")
        rb = self._rebuild
        targets = (1.0 - t) * self._c0 + t * self._c1
        for comp, curve in self._barycenter_paths.items():
            point = np.asarray(curve(t), dtype=np.float64)
            if point.shape != (3,) or not np.all(np.isfinite(point)):
                raise ValueError(f"barycenter path of component {comp} returned "
                                 f"{point.shape if point.shape != (3,) else 'non-finite'} "
                                 "values; expected a finite (3,) point")
            targets[comp] = point
        def lerp(idx):  # the straight path, only where it is needed
            return (1.0 - t) * self.source[idx] + t * self.target[idx]

        with np.errstate(over="ignore", invalid="ignore"):
            rhs = self._kernel.rhs(t)
            X = rb.positions(rhs, t, lerp(rb.anchors), targets, lerp(rb.loose))
        return _checks.finite_result(X, f"factor {t:g}")

    def tabulate(self, tolerance=TABLE_TOLERANCE, max_bytes=TABLE_MAX_BYTES, progress=None,
                 intervals=None):
        """Solve the path once at evenly spaced factors of [0, 1] so that ``preview`` reads a
        frame between them instead of solving it (a live morph's viewport frames).

        Plans with path constraints or barycenter curves are not tabulated (their curves can
        turn between two snapshots), nor a mesh whose table would take more than
        ``max_bytes``. ``tolerance``: the largest interpolation error allowed, as a fraction
        of the source's bounding-box diagonal; intervals estimated over it are solved at each
        factor. ``tabulated`` is True from the first call. ``progress(fraction)`` is called
        after each snapshot. ``intervals``: the number of intervals, instead of one for the
        largest turn (``TABLE_SPAN``). Returns the ``PathTable``, or None (and ``preview``
        solves every frame)."""
        self.table, self.tabulated = None, True
        rb = self._rebuild
        if rb.hard or rb.soft or self._barycenter_paths:
            return None
        n = len(self.source)
        turn = float(np.linalg.norm(self.omega, axis=1).max(initial=0.0))
        count = min(max(TABLE_INTERVALS, int(np.ceil(turn / TABLE_SPAN))), TABLE_MAX_INTERVALS)
        if intervals is not None:
            count = int(intervals)
        count = min(count, int(max_bytes // (12 * n)) - 2)
        if count < _STENCIL:
            return None
        size = float(np.linalg.norm(np.ptp(self.source, axis=0))) or 1.0
        offsets = np.empty((count + 1, n, 3), dtype=np.float32)
        window = []  # the last seven snapshots in float64, for the sixth differences
        sixth = np.zeros(count + 1 - _STENCIL)  # largest |D^6| of points j..j+6, over size
        binomial = np.array([1.0, -6.0, 15.0, -20.0, 15.0, -6.0, 1.0])
        for i in range(count + 1):
            offset = self.evaluate(i / count)
            offset -= self.source
            offsets[i] = offset
            window.append(offset)
            if len(window) > _STENCIL + 1:
                window.pop(0)
            if len(window) == _STENCIL + 1:
                d = sum(c * x for c, x in zip(binomial, window))
                sixth[i - _STENCIL] = np.sqrt(np.einsum("ij,ij->i", d, d).max()) / size
            if progress is not None:
                progress((i + 1) / (count + 2))
        estimates = np.empty(count)
        for i in range(count):
            start = min(max(i - 2, 0), count + 1 - _STENCIL)
            k = min(i - start, _STENCIL - 2 - (i - start))
            near = sixth[max(start - 1, 0):min(start + 1, len(sixth) - 1) + 1]
            estimates[i] = _TABLE_SAFETY * _PI_BOUND[k] * near.max()
        table = PathTable(self.source, offsets, estimates, tolerance)
        if table.usable.any():
            worst = int(np.argmax(np.where(table.usable, estimates, -1.0)))
            t = (worst + 0.5) / count
            exact = self.evaluate(t)
            table.checked_error = float(np.abs(table.read(t) - exact).max()) / size
            if table.checked_error > tolerance:  # the estimate missed: solve every frame
                table.usable[:] = False
        if progress is not None:
            progress(1.0)
        self.table = table
        return table

    def preview(self, t, out=None):
        """Positions (n, 3) at factor t for a viewport frame: read from the path table
        (``tabulate``) where it holds t, as float32 within the table's tolerance of
        ``evaluate(t)``; else ``evaluate(t)`` itself (float64, or rounded into ``out``).
        ``out``: a C-contiguous (n, 3) float32 array to read into; it is returned."""
        t = float(t)
        if self.table is not None and self.table.covers(t):
            return self.table.read(t, out)
        X = self.evaluate(t)
        if out is None:
            return X
        np.copyto(_frame_buffer(out, len(X)), X)
        return out


def bind(source, target, faces, *, interpolation="logexp", area_weighting=True,
                  turns=0, rotation_consistency=True, path_constraints=(),
                  barycenter_paths=None, rel_tol=1e-12):
    """Prepare an as-rigid-as-possible morph from ``source`` to ``target``.

    Parameters
    ----------
    source, target : (n, 3) positions of the two shape keys (same topology)
    faces : (m, 3) triangles (split n-gons first)
    interpolation : "logexp" (default) or "linear_stretch"
    area_weighting : weigh faces by area in the solve (default True)
    turns : whole turns added to every component's rotation (int, or (c,) per component of
        the face graph)
    rotation_consistency : False keeps principal angles (shown to fold past 180 deg)
    path_constraints : iterable of ``PathConstraint``
    barycenter_paths : {component index: callable t -> (3,)} curves for the barycenters

    Returns
    -------
    MorphPlan; ``plan.evaluate(t)`` -> (n, 3)
    """
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation: expected one of {INTERPOLATIONS}, got "
                         f"{interpolation!r}")
    source, target, faces = _check_pair(source, target, faces)
    if np.any(np.asarray(turns) != 0) and not rotation_consistency:
        raise ValueError("turns need rotation_consistency=True: principal angles have no "
                         "branch to add whole turns to")
    plan = MorphPlan(source, target, faces, interpolation, bool(area_weighting), turns,
                     bool(rotation_consistency), list(path_constraints), barycenter_paths,
                     rel_tol)
    for comp in plan._barycenter_paths:
        if not (isinstance(comp, (int, np.integer)) and 0 <= comp < plan.components):
            raise ValueError(f"barycenter_paths: no component {comp!r}; the mesh has "
                             f"{plan.components} (numbered 0..{plan.components - 1})")
    return plan


# ------------------------------------------------------------------------ N-way blend

def _depths(parents):
    """How many keys each key is relative to through its chain (0: relative to the basis)."""
    depth = np.zeros(len(parents), dtype=np.int64)
    for k in range(len(parents)):
        j = parents[k]
        while j >= 0:
            depth[k] += 1
            j = parents[j]
    return depth


def _correction_parameters(basis, parent, key, faces, rotation_consistency, turn, remainder,
                           adjacency=None):
    """Turn, remainder and stretch increment of a key made on its ``parent``'s shape.

    The key is a correction composed on top of the parent's map: with both at weight 1 each
    face shows the key's own map from the basis, ``R_k S_k``. The kernel multiplies every
    key's turn, then one summed remainder, then one summed stretch (``_BlendKernel``); so
    with ``turn`` (m, 3, 3) and ``remainder`` (m, 3) the product of the turns and the sum of
    the remainders of the parent's chain, the correction's rotation is ``turn^T R_k`` split
    into a turn (made consistent over the face graph like any key's) and a remainder less
    ``remainder``, and its stretch is ``S_k - S_p``: at weights 1 along the chain the
    products telescope to the key's own map exactly; at smaller weights each part scales.
    Returns ``phi (m,)``, ``psi (m, 3)``, ``axes (m, 3)``, ``dS (m, 3, 3)``."""
    _, sigma_p, V_p = polar.decompose_spectral(mesh.affine_maps(basis, parent, faces))
    R_k, sigma_k, V_k = polar.decompose_spectral(mesh.affine_maps(basis, key, faces))
    R = np.swapaxes(turn, -1, -2) @ R_k
    reliable = ((mesh.face_quality(parent, faces) >= _SLIVER_QUALITY)
                & (mesh.face_quality(key, faces) >= _SLIVER_QUALITY)
                & (sigma_p[:, -1] * _SLIVER_CONDITION > sigma_p[:, 0])
                & (sigma_k[:, -1] * _SLIVER_CONDITION > sigma_k[:, 0]))
    phi, psi, axes, _ = _twists(R, faces, basis, rotation_consistency, 0, reliable, adjacency,
                                overwrite_R=True)

    def stretch(sigma, V):
        return (V * sigma[:, None, :]) @ np.swapaxes(V, -1, -2)

    return phi, psi - remainder, axes, stretch(sigma_k, V_k) - stretch(sigma_p, V_p)


class BlendPlan:
    """A prepared N-way blend; ``evaluate(weights)`` gives (n, 3) positions."""

    def __init__(self, basis, keys, faces, area_weighting, rotation_consistency, rel_tol,
                 parents):
        self.basis, self.keys = basis, keys
        self.relative_to = parents  # (K,) the key each key is relative to, -1: the basis
        # Internal order: every key after the key it is relative to (stable, so keys relative
        # to the basis keep their order); the kernel multiplies turns in this order.
        self._order = np.argsort(_depths(parents), kind="stable")
        keep = _usable_faces((basis,) + tuple(keys), faces, rel_tol)
        self.excluded_faces = int((~keep).sum())
        self._rebuild = _Rebuild(basis, faces, keep, area_weighting, [])
        kept = self._rebuild.field.faces
        start = self._rebuild.solver.factor_in_background
        # Each key's turn, remainder and stretch less the identity: from the basis, or as a
        # correction on the key it is relative to.
        phi, psi, axes, dS = [], [], [], []
        position = np.empty_like(self._order)
        position[self._order] = np.arange(len(keys))
        chains = {}  # internal index of a parent -> its chain's turns and remainders
        adjacency = mesh.face_adjacency(kept) if rotation_consistency else None
        for i, k in enumerate(self._order):
            j = parents[k]
            if j < 0:
                p_, s_, a_, (mu, Q), _, _ = face_twist_parameters(
                    basis, keys[k], kept, rotation_consistency,
                    before_svd=start if i == 0 else None, adjacency=adjacency)
                d_ = (Q * np.exp(mu)[:, None, :]) @ np.swapaxes(Q, -1, -2) - np.eye(3)
            else:
                if i == 0:
                    start()
                turn, remainder = chains[int(position[j])]
                p_, s_, a_, d_ = _correction_parameters(basis, keys[j], keys[k], kept,
                                                        rotation_consistency, turn, remainder,
                                                        adjacency)
            if np.any(parents == k):
                own = so3.exp(p_[:, None] * a_)
                chains[i] = (own, s_) if j < 0 else (turn @ own, remainder + s_)
            phi.append(p_)
            psi.append(s_)
            axes.append(a_)
            dS.append(np.stack([d_[:, r, c] for r, c in kernels.SYM_PAIRS]))
        self._phi = np.stack(phi)  # (K, m)
        self._psi = np.stack(psi)  # (K, m, 3)
        self._axes = np.stack(axes)  # (K, m, 3)
        self._dS = np.stack(dS)  # (K, 6, m): each key's stretch less the identity
        # The keys as Blender shows them at value 1: a key relative to another key adds its
        # offset from that key to the basis. The linear parts (translation, loose vertices,
        # the linear sum of shapes that add) follow Blender's linear blend of these.
        shown = keys
        if np.any(parents >= 0):
            shown = keys.copy()
            child = np.flatnonzero(parents >= 0)
            shown[child] += basis - keys[parents[child]]
        self._shown = shown
        lin = self._bind_superposition(basis, keys, shown, kept)
        self._corrections = parents[self._order] >= 0
        self._kernel = _BlendKernel(self._rebuild.field, self._phi, self._axes, self._psi,
                                    self._dS, lin, self._band, self._turns, self._gram,
                                    self._corrections, _halves_in_space(basis, kept))
        self._spread = None  # face_maps' float64 spread of the mistrust
        self._c_basis = self._rebuild.barycenters(basis)
        self._c_keys = np.stack([self._rebuild.barycenters(k) for k in shown])
        self._rebuild.solver.wait()
        self.warnings = []
        if self.excluded_faces:
            self.warnings.append(f"{self.excluded_faces} zero-area face(s) were left out")

    def _bind_superposition(self, basis, keys, shown, kept):
        """What the blend of shapes that add needs (see ``_TRUST``), in the internal key
        order: each key's in-plane stretch band (of the key's own shape) and turn angle and
        the Gram entries of the corner gradients (kept, for ``face_maps`` too), and returns
        each key's shown map less the identity applied to the corner gradients, (K, 3, 2,
        m), which only the kernel keeps."""
        field = self._rebuild.field
        h = field.corner_gradients  # (2 corners, 3, m)
        hc = np.transpose(h, (1, 0, 2))  # (3, 2, m), the kernels' product layout
        self._gram = np.stack([np.einsum("dm,dm->m", h[0], h[0]),
                               np.einsum("dm,dm->m", h[0], h[1]),
                               np.einsum("dm,dm->m", h[1], h[1])])
        K, m = len(keys), len(kept)
        lin = np.empty((K, 3, 2, m))
        self._band = np.empty((2, K, m))
        for i, k in enumerate(self._order):
            Ah = np.einsum("mcd,jdm->cjm", mesh.affine_maps(basis, keys[k], kept), h)
            self._band[:, i] = _plane_stretch(Ah[:, 0], Ah[:, 1], self._gram)
            if shown is not keys:  # the corner gradients map linearly with the positions
                Ah = np.einsum("mcd,jdm->cjm", mesh.affine_maps(basis, shown[k], kept), h)
            lin[i] = Ah - hc
        self._turns = np.linalg.norm(self._phi[..., None] * self._axes + self._psi, axis=-1)
        return lin

    @property
    def solver_backend(self):
        """The factorisation of the per-frame solve: "cholesky" (cholespy) or "superlu"."""
        return self._rebuild.solver.backend

    def evaluate(self, weights):
        w = _checks.batch(weights, (len(self.keys),), "weights")
        if w.ndim != 1:
            raise ValueError(f"weights: expected shape ({len(self.keys)},), got {w.shape}")
        rb = self._rebuild
        with np.errstate(over="ignore", invalid="ignore"):
            rhs = self._kernel.rhs(w[self._order])

        def lerp(idx):  # the linear blend, only where it is needed
            return self.basis[idx] + np.tensordot(w, self._shown[:, idx] - self.basis[idx],
                                                  axes=1)

        with np.errstate(over="ignore", invalid="ignore"):
            targets = self._c_basis + np.tensordot(w, self._c_keys - self._c_basis[None],
                                                   axes=1)
            X = rb.positions(rhs, 0.0, lerp(rb.anchors), targets, lerp(rb.loose))
        return _checks.finite_result(
            X, "weights " + ", ".join(f"{float(v):g}" for v in w))

    def face_maps(self, weights):
        """Per-face maps ``A_f(w)``, (m, 3, 3), in float64 straight from their definition:
        each key's turn about its own axis in key order, then the blended remainder and
        stretch (one-hot weights give each key's map exactly); with keys on together, mixed
        with the linear sum's map as ``_TRUST`` says. For inspection; ``evaluate`` uses the
        faster per-frame products."""
        w = _checks.batch(weights, (len(self.keys),), "weights")[self._order]
        R = np.broadcast_to(np.eye(3), (self._phi.shape[1], 3, 3))
        for k in np.flatnonzero(w):
            R = R @ so3.exp((w[k] * self._phi[k])[:, None] * self._axes[k])
        psi = np.tensordot(w, self._psi, axes=1)
        S = np.eye(3) + np.moveaxis(kernels.sym_full(np.tensordot(w, self._dS, axes=1)), -1, 0)
        turned = R @ so3.exp(psi) @ S
        added = _added_weight(w, self._corrections)
        if added <= 0.0:
            return turned
        kept = self._rebuild.field.faces
        shown = self._shown[self._order]
        G = np.eye(3) + sum(w[k] * (mesh.affine_maps(self.basis, shown[k], kept) - np.eye(3))
                            for k in np.flatnonzero(w))
        h = self._rebuild.field.corner_gradients
        nz = np.flatnonzero(w)
        Sh = np.einsum("mcd,jdm->cjm", S, h)
        if self._spread is None:  # made on the first call, kept for the next
            self._spread = _FaceSpread(kept)
        mistrust = self._spread(_mistrust(np.einsum("mcd,jdm->cjm", G, h), Sh, self._gram,
                                          self._band[:, nz]))
        alpha = _turned_share(added, mistrust, self._turns[nz])
        return G + alpha[:, None, None] * (turned - G)

    def rhs(self, weights):
        """The right-hand side ``G^T M T(w)`` (n, 3) that ``evaluate`` solves with."""
        return self._kernel.rhs(_checks.batch(weights, (len(self.keys),), "weights")
                                [self._order])


def bind_blend(basis, keys, faces, *, area_weighting=True, rotation_consistency=True,
                  rel_tol=1e-12, relative_to=None):
    """Prepare an N-way, rotation-aware blend of shape keys relative to ``basis``.

    Parameters
    ----------
    basis : (n, 3) the basis (rest) positions
    keys : (K, n, 3) positions of K shape keys, or a sequence of (n, 3)
    faces : (m, 3) triangles
    relative_to : None, or K entries, each None (the key is relative to the basis) or the
        index of the key it is relative to (Blender's *Relative To*). Such a key is a
        correction made on that key's shape: its map from that shape is composed on top of
        that key's map, so both at weight 1 give the key's own shape and both at 0.5 turn
        half as far, without the linear blend's shrinking. Translation and loose vertices
        follow Blender's linear blend (a relative key adds its offset from its parent).

    Returns
    -------
    BlendPlan; ``plan.evaluate(weights (K,))`` -> (n, 3). One-hot weights reproduce a key
    relative to the basis; the two-key morph is the special case of one key and weight t.
    """
    basis, faces = mesh.check(basis, faces)
    keys = np.stack([_checks.batch(k, (3,), "keys") for k in keys]) if len(keys) else None
    if keys is None or keys.ndim != 3 or keys.shape[1:] != basis.shape:
        raise ValueError(f"keys: expected shape (K, {len(basis)}, 3) with K >= 1")
    return BlendPlan(basis, keys, faces, bool(area_weighting), bool(rotation_consistency),
                     rel_tol, _parents(relative_to, len(keys)))


def _parents(relative_to, count):
    """``relative_to`` checked, as (K,) int64 with -1 for the basis."""
    if relative_to is None:
        return np.full(count, -1, dtype=np.int64)
    relative_to = list(relative_to)
    if len(relative_to) != count:
        raise ValueError(f"relative_to: expected {count} entries (one per key), got "
                         f"{len(relative_to)}")
    parents = np.full(count, -1, dtype=np.int64)
    for k, j in enumerate(relative_to):
        if j is None or (isinstance(j, (int, np.integer)) and j < 0):
            continue
        if not isinstance(j, (int, np.integer)) or j >= count:
            raise ValueError(f"relative_to[{k}]: expected None or a key index below {count}, "
                             f"got {j!r}")
        if j == k:
            raise ValueError(f"relative_to[{k}]: key {k} cannot be relative to itself; use "
                             "None for the basis")
        parents[k] = j
    for k in range(count):  # a chain longer than the key count goes round a loop
        j, steps = parents[k], 0
        while j >= 0 and steps <= count:
            j, steps = parents[j], steps + 1
        if j >= 0:
            raise ValueError(f"relative_to: key {k} is relative to itself through a loop of "
                             "keys; make one of them relative to the basis")
    return parents

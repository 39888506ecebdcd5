"""Transform in-betweens: paths between two keyed transforms that neither wobble nor shrink.

A keyed transform ``M = [R | b] S`` (rotation R, translation b, symmetric stretch S, the
polar split of the linear part) moves from ``M0`` to ``M1`` as follows:

- rotation: the geodesic ``R0 exp(t omega)``, ``omega`` the log of ``R0^T R1`` on the branch
  that the animator's keys imply (``turn_reference``: 270 deg stays 270 deg, not -90 deg);
- stretch: log-linear, ``exp((1 - t) Y0 + t Y1)`` with ``Y = log S`` (the parametrization map:
  a scale of 1 -> 4 passes 2 at the middle, not 2.5);
- translation: ``"screw"`` moves the rigid part ``[R | b]`` along the screw motion
  ``G0 exp(t log(G0^-1 G1))``, computed as the ScLERP of their dual quaternions
  ``d0 (d0* d1)^t`` with the relative turn taken on the same branch as the rotation
  (``dual_quaternion.sclerp_on_branch``), so whole turns survive; ``"logexp"`` moves ``b``
  linearly.
"""

import numpy as np

from . import _checks, dual_quaternion, polar, so3, sym

METHODS = ("screw", "logexp")


def split(M):
    """Rotation, stretch log and translation of 4x4 affine matrices.

    Returns ``R (..., 3, 3)``, ``Y (..., 3, 3)`` symmetric with ``S = exp(Y)``, ``b (..., 3)``.
    Raises ValueError when det <= 0 (a mirror or a zero scale has no logarithm).
    """
    M = _checks.batch(M, (4, 4), "M")
    A = M[..., :3, :3]
    det = _checks.det(A)
    if np.any(det <= 0):
        raise ValueError(
            "transform has a negative or zero scale (det <= 0), which has no rotation-and-"
            "stretch logarithm: remove the mirror or the zero scale from the keys"
        )
    R, S = polar.decompose(A)
    return R, sym.log(S), M[..., :3, 3].copy()


def unwrap_rotations(R):
    """Continuous rotation vectors of ``R0^T R_k`` along a densely sampled rotation track.

    Parameters
    ----------
    R : (k, 3, 3) rotations sampled along the animation, R[0] the start

    Returns
    -------
    omega : (k, 3) rotation vectors, each on the branch nearest to the previous one, so a
        track that spins 720 deg ends at |omega| = 4 pi. Consecutive samples must differ by
        less than 180 deg.
    """
    R = _checks.batch(R, (3, 3), "R")
    if R.ndim != 3 or R.shape[0] < 1:
        raise ValueError(f"R: expected shape (k, 3, 3) with k >= 1, got {R.shape}")
    rel = np.swapaxes(R[0], -1, -2) @ R
    principal = so3.log(rel)
    out = np.empty_like(principal)
    prev = np.zeros(3)
    # A sequential scan: each branch depends on the previous one (k is frames, not vertices).
    for i in range(len(principal)):
        prev = so3.nearest_branch(principal[i], prev)
        out[i] = prev
    return out


def path(M0, M1, t, method="screw", turn_reference=None):
    """Transforms along the in-between path from ``M0`` (t = 0) to ``M1`` (t = 1).

    Parameters
    ----------
    M0, M1 : (4, 4) affine matrices with det > 0 (local/basis matrices of the keys)
    t : (k,) parameters
    method : "screw" or "logexp" (see the module docstring)
    turn_reference : (3,) rotation vector of ``R0^T R1`` the keys imply (from
        ``unwrap_rotations``); None takes the shortest turn

    Returns
    -------
    M : (k, 4, 4)
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    R0, Y0, b0 = split(_checks.batch(M0, (4, 4), "M0"))
    R1, Y1, b1 = split(_checks.batch(M1, (4, 4), "M1"))
    t = _checks.scalar_batch(t, "t").reshape(-1)
    rel_R = R0.T @ R1
    omega = so3.log(rel_R, reference=turn_reference)

    Y = (1.0 - t)[:, None, None] * Y0 + t[:, None, None] * Y1
    S = sym.exp(Y)

    theta = float(np.linalg.norm(omega))
    # A screw of a whole number of turns (theta = 2 pi k, k > 0) has its axis at infinity
    # unless the slide is along the spin axis: no screw joins such keys, so their translation
    # moves linearly instead, as in "logexp". (Along the axis the screw is that same straight
    # slide, and ScLERP gives it.)
    whole_turns = theta > np.pi and abs(np.sin(0.5 * theta)) < 1e-6
    if whole_turns:
        slide = R0.T @ (b1 - b0)  # in the frame of the first key, where omega lives
        sideways = slide - (slide @ omega) / theta**2 * omega
        no_screw = np.linalg.norm(sideways) > 1e-9 * (1.0 + np.linalg.norm(slide))
    else:
        no_screw = False
    if method == "screw" and not no_screw:
        G0 = np.eye(4)
        G0[:3, :3], G0[:3, 3] = R0, b0
        G1 = np.eye(4)
        G1[:3, :3], G1[:3, 3] = R1, b1
        d0, d1 = dual_quaternion.from_rigid(G0), dual_quaternion.from_rigid(G1)
        G = dual_quaternion.as_matrix(dual_quaternion.sclerp_on_branch(d0, d1, t, omega))
        rot, trans = G[:, :3, :3], G[:, :3, 3]
    else:
        rot = R0 @ so3.exp(t[:, None] * omega)
        trans = (1.0 - t)[:, None] * b0 + t[:, None] * b1

    M = np.zeros((len(t), 4, 4))
    M[:, :3, :3] = rot @ S
    M[:, :3, 3] = trans
    M[:, 3, 3] = 1.0
    return M


def to_channels(M):
    """Location, rotation and scale channels of 4x4 affine matrices, as Blender keys them.

    Blender's channels hold ``T R diag(s)``. The rotation is the polar rotation and the scale
    the diagonal of the stretch in the rotated frame, the best diagonal fit; ``shear``
    (...) is the largest off-diagonal stretch entry that the channels cannot hold. It is 0
    along a ``path`` between keys that carry none: stretches diagonal in their own frames
    (Blender's ``diag(s)``) stay diagonal when their logs are blended.

    Returns ``location (..., 3)``, ``rotation (..., 3, 3)``, ``scale (..., 3)``, ``shear (...)``.
    """
    M = _checks.batch(M, (4, 4), "M")
    R, S = polar.decompose(M[..., :3, :3])
    scale = np.diagonal(S, axis1=-2, axis2=-1).copy()
    off = S - scale[..., None] * np.eye(3)
    shear = np.abs(off).max(axis=(-2, -1))
    return M[..., :3, 3].copy(), R, scale, shear


def timing(t, mode="linear"):
    """Parameter along the path for normalised time ``t``: ``"linear"`` or ``"ease"``
    (smoothstep, the slow-in slow-out of Blender's default Bezier keys)."""
    t = _checks.scalar_batch(t, "t")
    if mode == "linear":
        return t
    if mode == "ease":
        return t * t * (3.0 - 2.0 * t)
    raise ValueError(f"timing: expected 'linear' or 'ease', got {mode!r}")

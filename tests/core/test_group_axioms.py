"""The group axioms of every core module, tested once and parametrised over the groups.

Each group below says how to draw its elements and tangent vectors (from numpy/scipy only, see
sampling.py) and which of its operations the module provides; an axiom runs on every group that
has what it needs. Batch shapes (), (1,) and (3, 1, 2); rotation angles of every kind (near the
identity, near and at pi, just past pi).

| group             | exp / log          | compose  | inverse          | adjoint | power |
| ----------------- | ------------------ | -------- | ---------------- | ------- | ----- |
| so2, so3          | exp, log           | R1 @ R2  | R^T              | yes     |       |
| se3               | exp, log           | T1 @ T2  | se3.inverse      | yes     |       |
| quaternion (H*)   | exp, log           | multiply | q* / abs(q)^2    | yes     |       |
| dual_quaternion   | (none: see power)  | multiply | conjugate        |         | power |
| sym (SPD), n=2, 3 | exp, log           | (no group product) | inv    |         | power |
| affine, n=2, 3    | phi, psi           | (not a homomorphism) |      |         |       |

The per-group files keep what is particular to each module (oracles such as expm/logm, hand
cases, branches, error messages).
"""

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import pytest
import scipy.linalg

from core import affine, quaternion, se3, so2, so3, sym
from core import dual_quaternion as dq
from sampling import (
    ANGLE_KINDS, BATCH_SHAPES, EXPM_ATOL, LOGM_ATOL, LOGM_KINDS, PRINCIPAL_KINDS, ROUND_TRIP_ATOL,
    angles, assert_close, dq_identity, dq_of_rigid, exp_series, eye, hat, map_matrices,
    quat_left_matrix, random_gl, random_orthogonal, random_rigid, random_spd, random_symmetric,
    real_logm, rotation_matrices, rotation_quaternions, rotation_vectors, rotations_2d,
    scipy_quat_wxyz_to_matrix, shape_id, signed_angles, skew2, skew_params, spd_from_eigen,
    twist_matrix, twists, unit_vectors,
)

# Products, inverses and identities of O(1) elements: a few roundings per entry.
GROUP_ATOL = 1e-13
# Composition through the chart (log of a product, then exp) and conjugation: two round trips
# of O(1) products, so ten times the single round-trip budget.
CHART_ATOL = 10 * ROUND_TRIP_ATOL


# --------------------------------------------------------------------------------------------
# The groups


@dataclass(frozen=True)
class Group:
    name: str
    element: Callable  # (rng, kind, shape) -> elements
    identity: Callable  # shape -> identity elements
    # Kinds of elements and of tangent vectors: rotation-angle kinds unless said otherwise
    # (spectra for sym); principal_kinds lie inside the domain where log(exp(x)) == x.
    kinds: tuple = ANGLE_KINDS
    tangent: Optional[Callable] = None  # (rng, kind, shape) -> tangent vectors
    tangent_kinds: tuple = ANGLE_KINDS
    principal_kinds: tuple = PRINCIPAL_KINDS
    exp: Optional[Callable] = None
    log: Optional[Callable] = None
    in_principal_domain: Optional[Callable] = None  # log value -> bool array
    compose: Optional[Callable] = None
    inverse: Optional[Callable] = None
    adjoint: Optional[Callable] = None  # (g, x) -> Ad_g x with g exp(x) g^-1 = exp(Ad_g x)
    power: Optional[Callable] = None  # (g, t) -> g^t
    # The product under which exp(s x) exp(t x) = exp((s + t) x) and g^s g^t = g^(s+t) hold:
    # the group's (the default), or (sym) the matrix product of commuting SPD matrices; None
    # where the law does not hold (affine: phi is not a homomorphism).
    law_product: Optional[Callable] = None
    as_matrix: Optional[Callable] = None  # a homomorphism into matrices
    # The matrix exponential: hat maps a tangent vector to its Lie algebra matrix, matrix maps
    # an element to its matrix (the identity map for matrix groups), so that
    # matrix(exp(x)) == expm(hat(x)) and hat(log(g)) == logm(matrix(g)).
    hat: Optional[Callable] = None
    matrix: Callable = lambda g: g
    logm_kinds: tuple = LOGM_KINDS  # element kinds where scipy's logm is an accurate oracle
    expm_atol: float = EXPM_ATOL
    same: Callable = assert_close  # (a, b, atol): equality of elements
    same_tangent: Callable = assert_close

    def __post_init__(self):
        if self.law_product is None and self.compose is not None:
            object.__setattr__(self, "law_product", self.compose)

    def __repr__(self):
        return self.name


def _transpose(M):
    return np.swapaxes(M, -1, -2)


def _apply(M, v):
    return np.einsum("...ij,...j->...i", M, v)


def _se3_adjoint(T, xi):
    R, p = T[..., :3, :3], T[..., :3, 3]
    R_omega = _apply(R, xi[..., :3])
    return np.concatenate([R_omega, np.cross(p, R_omega) + _apply(R, xi[..., 3:])], axis=-1)


def _quaternion_tangents(rng, kind, shape):
    """(w, v) with |v| of the kind (the log's vector part has length in [0, pi])."""
    w = rng.uniform(-1.0, 1.0, size=tuple(shape) + (1,))
    return np.concatenate([w, angles(rng, kind, shape)[..., None] * unit_vectors(rng, shape)], -1)


def _quaternion_elements(rng, kind, shape):
    """Non-unit quaternions (|q| in [0.5, 2]) whose rotation angle is of the kind."""
    scale = rng.uniform(0.5, 2.0, size=tuple(shape) + (1,))
    return rotation_quaternions(rng, kind, shape) * scale


def _quaternion_inverse(q):
    return quaternion.conjugate(q) / np.sum(q * q, axis=-1, keepdims=True)


def _quaternion_adjoint(q, x):
    # q (w, v) q^-1 = (w, R(q) v).
    return np.concatenate([x[..., :1], _apply(scipy_quat_wxyz_to_matrix(q), x[..., 1:])], -1)


def _identity_quaternion(shape):
    return np.broadcast_to([1.0, 0.0, 0.0, 0.0], tuple(shape) + (4,))


def _dq_elements(rng, kind, shape):
    d = dq_of_rigid(random_rigid(rng, kind, shape))
    return d * rng.choice([-1.0, 1.0], size=tuple(shape) + (1, 1))


def _dq_same(a, b, atol):
    """Equal up to the overall sign (d and -d are the same motion)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.all(np.isfinite(a))
    err = np.minimum(np.abs(a - b).max(axis=(-2, -1)), np.abs(a + b).max(axis=(-2, -1)))
    assert np.all(err <= atol), f"max error up to sign {np.max(err)} > {atol}"


# Spectra for the SPD "kinds": generic, and repeated / nearly repeated eigenvalues (where
# closed-form eigen solvers lose accuracy).
_SPECTRA = {"repeated": [0.4, 0.4, -0.9], "near_repeated": [-0.3, 0.8 - 1e-12, 0.8]}


def _sym_logs(n):
    def draw(rng, kind, shape):
        if kind == "generic":
            return random_symmetric(rng, shape, n)
        Q = random_orthogonal(rng, shape, n)
        return spd_from_eigen(Q, np.broadcast_to(_SPECTRA[kind][:n], tuple(shape) + (n,)))
    return draw


def _sym_group(n):
    logs = _sym_logs(n)
    return Group(
        name=f"sym{n}",
        element=lambda rng, kind, shape: (random_spd(rng, shape, n) if kind == "generic"
                                          else _spd_of(logs(rng, kind, shape))),
        kinds=tuple(["generic"] + list(_SPECTRA)),
        identity=lambda shape: eye(shape, n),
        tangent=logs,
        tangent_kinds=tuple(["generic"] + list(_SPECTRA)),
        principal_kinds=tuple(["generic"] + list(_SPECTRA)),
        exp=sym.exp,
        log=sym.log,
        in_principal_domain=lambda Y: np.all(np.abs(Y - _transpose(Y)) <= GROUP_ATOL,
                                             axis=(-2, -1)),
        inverse=np.linalg.inv,
        power=sym.power,
        law_product=np.matmul,
        hat=lambda Y: Y,
        logm_kinds=tuple(["generic"] + list(_SPECTRA)),
    )


def _spd_of(Y):
    lam, Q = np.linalg.eigh(Y)
    return spd_from_eigen(Q, np.exp(lam))


def _affine_group(n):
    def element(rng, kind, shape):
        return affine.to_matrix(random_gl(rng, shape, n), rng.normal(size=tuple(shape) + (n,)))

    def tangent(rng, kind, shape):
        return (skew_params(rng, kind, shape, n), random_symmetric(rng, shape, n),
                rng.normal(size=tuple(shape) + (n,)))

    def same_tangent(a, b, atol):
        for part_a, part_b in zip(a, b):
            assert_close(part_a, part_b, atol)

    def in_principal_domain(params):
        X = params[0]
        angle = np.sqrt(0.5 * np.sum(X * X, axis=(-2, -1)))  # |X|_F = sqrt(2) theta
        return angle <= np.pi + ROUND_TRIP_ATOL

    return Group(
        name=f"affine{n}",
        element=element,
        kinds=("generic",),
        identity=lambda shape: eye(shape, n + 1),
        tangent=tangent,
        exp=lambda params: affine.to_matrix(*affine.phi(*params)),
        log=lambda M: affine.psi(*affine.from_matrix(M)),
        in_principal_domain=in_principal_domain,
        same_tangent=same_tangent,
    )


GROUPS = [
    Group(
        name="so2",
        element=lambda rng, kind, shape: rotations_2d(signed_angles(rng, kind, shape)),
        identity=lambda shape: eye(shape, 2),
        tangent=signed_angles,
        exp=so2.exp,
        log=so2.log,
        in_principal_domain=lambda theta: (theta > -np.pi) & (theta <= np.pi),
        compose=np.matmul,
        inverse=_transpose,
        adjoint=lambda R, theta: theta,  # planar rotations commute
        hat=skew2,
    ),
    Group(
        name="so3",
        element=rotation_matrices,
        identity=lambda shape: eye(shape, 3),
        tangent=rotation_vectors,
        exp=so3.exp,
        log=so3.log,
        in_principal_domain=lambda w: np.linalg.norm(w, axis=-1) <= np.pi + ROUND_TRIP_ATOL,
        compose=np.matmul,
        inverse=_transpose,
        adjoint=_apply,  # R exp(w) R^T = exp(R w)
        hat=hat,
    ),
    Group(
        name="se3",
        element=lambda rng, kind, shape: random_rigid(rng, kind, shape, translation_scale=3.0),
        identity=lambda shape: eye(shape, 4),
        tangent=twists,
        exp=se3.exp,
        log=se3.log,
        in_principal_domain=lambda xi: (np.linalg.norm(xi[..., :3], axis=-1)
                                        <= np.pi + ROUND_TRIP_ATOL),
        compose=np.matmul,
        inverse=se3.inverse,
        adjoint=_se3_adjoint,
        hat=twist_matrix,
    ),
    Group(
        name="quaternion",
        element=_quaternion_elements,
        identity=_identity_quaternion,
        tangent=_quaternion_tangents,
        exp=quaternion.exp,
        log=quaternion.log,
        in_principal_domain=lambda L: (np.linalg.norm(L[..., 1:], axis=-1)
                                       <= np.pi + ROUND_TRIP_ATOL),
        compose=quaternion.multiply,
        inverse=_quaternion_inverse,
        adjoint=_quaternion_adjoint,
        as_matrix=quaternion.as_matrix,
        # L(q) p = q p maps quaternions onto 4x4 matrices (an algebra isomorphism), so
        # L(exp q) = expm(L(q)); |exp q| <= e^2 here, so ten times the expm budget.
        hat=quat_left_matrix,
        matrix=quat_left_matrix,
        # Elements carry a random sign: -q of a small rotation is near -|q|, where logm is
        # ill-conditioned (a whole turn on S^3); generic angles keep 5e-4 away from it.
        logm_kinds=("generic",),
        expm_atol=10 * EXPM_ATOL,
    ),
    Group(
        name="dual_quaternion",
        element=_dq_elements,
        identity=dq_identity,
        compose=dq.multiply,
        inverse=dq.conjugate,
        # dq^t follows the hemisphere given; -d of a motion near the identity is a whole turn,
        # which has no screw (dq.power refuses it), so powers are taken on the hemisphere w >= 0.
        power=lambda d, t: dq.power(np.where(d[..., :1, :1] < 0, -d, d), t),
        as_matrix=dq.as_matrix,
        same=_dq_same,
    ),
    _sym_group(2),
    _sym_group(3),
    _affine_group(2),
    _affine_group(3),
]


def groups_with(*operations):
    return [g for g in GROUPS if all(getattr(g, op) is not None for op in operations)]


def cases(groups, kinds_of):
    """(group, kind) parameters, each group with its own kinds."""
    return [pytest.param(g, k, id=f"{g.name}-{k}") for g in groups for k in kinds_of(g)]


shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)


def axiom(*operations, kinds="kinds"):
    """Run the test on (group, kind) for every group with ``operations``, each with its own
    ``kinds`` (a Group field), over every batch shape."""
    params = cases(groups_with(*operations), lambda g: getattr(g, kinds))

    def decorate(test):
        return pytest.mark.parametrize("group, kind", params)(shapes(test))

    return decorate


# --------------------------------------------------------------------------------------------
# exp and log


@axiom("exp", "log")
def test_exp_inverts_log(rng, group, kind, shape):
    # Every element, angles at and past pi included: log lands in the principal domain and exp
    # brings the element back.
    g = group.element(rng, kind, shape)
    x = group.log(g)
    assert np.all(group.in_principal_domain(x)), "log left the principal domain"
    group.same(group.exp(x), g, ROUND_TRIP_ATOL)


@axiom("exp", "log", kinds="principal_kinds")
def test_log_inverts_exp_in_the_principal_domain(rng, group, kind, shape):
    x = group.tangent(rng, kind, shape)
    group.same_tangent(group.log(group.exp(x)), x, ROUND_TRIP_ATOL)


@axiom("hat", kinds="tangent_kinds")
def test_exp_is_the_matrix_exponential(rng, group, kind, shape):
    # Against scipy.linalg.expm of the Lie algebra matrix (so(2), so(3), se(3), symmetric, the
    # quaternion's left multiplication), and against the Taylor series of course section 12
    # (its 40th term is below 1e-27 for these |x| <= 3.5, far below the tolerance).
    x = group.tangent(rng, kind, shape)
    E = group.matrix(group.exp(x))
    assert_close(E, map_matrices(scipy.linalg.expm, group.hat(x)), group.expm_atol)
    assert_close(E, exp_series(group.hat(x)), group.expm_atol)


@axiom("hat", kinds="logm_kinds")
def test_log_is_the_matrix_logarithm(rng, group, kind, shape):
    # Away from pi (where logm is accurate) the principal log is scipy.linalg.logm.
    g = group.element(rng, kind, shape)
    assert_close(group.hat(group.log(g)), map_matrices(real_logm, group.matrix(g)), LOGM_ATOL)


@axiom("exp", "compose")
def test_exp_of_log_of_a_product(rng, group, kind, shape):
    # Closure: the product of two elements is an element the chart reaches.
    a = group.element(rng, kind, shape)
    b = group.element(rng, "generic", shape)
    group.same(group.exp(group.log(group.compose(a, b))), group.compose(a, b), ROUND_TRIP_ATOL)


@axiom("exp", "law_product", kinds="tangent_kinds")
def test_exponential_law(rng, group, kind, shape):
    # Course section 12: exp(s x) exp(t x) = exp((s + t) x) (one-parameter subgroups).
    x = group.tangent(rng, kind, shape)
    s, t = rng.uniform(-1.5, 1.5, size=2)
    group.same(group.law_product(group.exp(s * x), group.exp(t * x)), group.exp((s + t) * x),
               ROUND_TRIP_ATOL)


# --------------------------------------------------------------------------------------------
# inverse, identity, associativity


@axiom("inverse", "compose")
def test_composing_with_the_inverse_gives_the_identity(rng, group, kind, shape):
    g = group.element(rng, kind, shape)
    g_inv = group.inverse(g)
    one = group.identity(shape)
    group.same(group.compose(g_inv, g), one, GROUP_ATOL)
    group.same(group.compose(g, g_inv), one, GROUP_ATOL)
    group.same(group.inverse(g_inv), g, GROUP_ATOL)


@axiom("inverse", "exp", kinds="tangent_kinds")
def test_inverse_of_exp_is_exp_of_minus(rng, group, kind, shape):
    x = group.tangent(rng, kind, shape)
    group.same(group.inverse(group.exp(x)), group.exp(-x), ROUND_TRIP_ATOL)


@pytest.mark.parametrize("group", groups_with("compose"), ids=repr)
@shapes
def test_identity_is_neutral(rng, group, shape):
    g = group.element(rng, "generic", shape)
    one = group.identity(shape)
    group.same(group.compose(one, g), g, 0.0)
    group.same(group.compose(g, one), g, 0.0)
    if group.exp is not None:
        zero = group.log(one)
        group.same(group.exp(zero), one, 0.0)


@pytest.mark.parametrize("group", groups_with("compose"), ids=repr)
@pytest.mark.parametrize("kind", ["generic", "near_zero", "near_pi"])
@shapes
def test_associativity(rng, group, kind, shape):
    a, b, c = (group.element(rng, kind, shape) for _ in range(3))
    left = group.compose(group.compose(a, b), c)
    right = group.compose(a, group.compose(b, c))
    group.same(left, right, 10 * GROUP_ATOL)
    if group.exp is not None:
        # Through the chart as well: exp(log(ab)) c = a exp(log(bc)).
        left = group.compose(group.exp(group.log(group.compose(a, b))), c)
        right = group.compose(a, group.exp(group.log(group.compose(b, c))))
        group.same(left, right, CHART_ATOL)


# --------------------------------------------------------------------------------------------
# adjoint, homomorphisms, powers


@pytest.mark.parametrize("group", groups_with("adjoint"), ids=repr)
@pytest.mark.parametrize("kind", ["generic", "near_zero", "near_pi"])
@shapes
def test_conjugation_is_the_adjoint_action(rng, group, kind, shape):
    # g exp(x) g^-1 = exp(Ad_g x).
    g = group.element(rng, "generic", shape)
    x = group.tangent(rng, kind, shape)
    conjugated = group.compose(group.compose(g, group.exp(x)), group.inverse(g))
    group.same(conjugated, group.exp(group.adjoint(g, x)), CHART_ATOL)


@axiom("as_matrix")
def test_as_matrix_is_a_homomorphism(rng, group, kind, shape):
    a = group.element(rng, kind, shape)
    b = group.element(rng, "generic", shape)
    assert_close(group.as_matrix(group.compose(a, b)),
                 group.as_matrix(a) @ group.as_matrix(b), GROUP_ATOL * 10)


@axiom("power")
def test_power_law(rng, group, kind, shape):
    # g^0 = 1, g^1 = g, g^s g^t = g^(s+t): the power is a one-parameter subgroup through g.
    g = group.element(rng, kind, shape)
    group.same(group.power(g, 0.0), group.identity(shape), ROUND_TRIP_ATOL)
    group.same(group.power(g, 1.0), g, ROUND_TRIP_ATOL)
    s, t = 0.35, 0.9
    group.same(group.law_product(group.power(g, s), group.power(g, t)), group.power(g, s + t),
               ROUND_TRIP_ATOL)

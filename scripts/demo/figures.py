"""The core's measured figures: round-trip errors of the Lie-group maps, their agreement with
``scipy.linalg.expm`` and their throughput (core_figures.txt / .json).

Inputs come from numpy and scipy and the references (hat, twist, quaternion matrices, expm)
are written out here, so no figure checks the core against itself.
"""

import os
import platform
import time

import numpy as np

SEED = 20260514
ROUND_TRIP_SAMPLES = 100_000
EXPM_SAMPLES = 1_000
BATCH = 100_000
REPEATS = 5
# Share of the samples per rotation-angle kind (see _angles).
ANGLE_MIX = {"generic": 0.6, "zero": 0.05, "near_zero": 0.15, "near_pi": 0.15, "pi": 0.05}


def _angles(rng, n, kinds=ANGLE_MIX):
    """Rotation angles: generic in (0, pi), exactly 0, 1e-18..1e-8, pi - (1e-12..1e-8), pi."""
    parts = []
    weights = np.array(list(kinds.values()))
    counts = np.floor(weights / weights.sum() * n).astype(int)
    counts[0] += n - counts.sum()
    for kind, k in zip(kinds, counts):
        if kind == "generic":
            parts.append(rng.uniform(1e-3, np.pi - 1e-3, k))
        elif kind == "zero":
            parts.append(np.zeros(k))
        elif kind == "near_zero":
            parts.append(10.0 ** rng.uniform(-18, -8, k))
        elif kind == "near_pi":
            parts.append(np.pi - 10.0 ** rng.uniform(-12, -8, k))
        elif kind == "pi":
            parts.append(np.full(k, np.pi))
    return rng.permutation(np.concatenate(parts))


def _below_pi(kinds=ANGLE_MIX):
    return {k: v for k, v in kinds.items() if k != "pi"}


def _units(rng, n, dim=3):
    v = rng.normal(size=(n, dim))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _rotvecs(rng, n, kinds=ANGLE_MIX):
    return _angles(rng, n, kinds)[:, None] * _units(rng, n)


def _hat(w):
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return K


def _twist(xi):
    M = np.zeros(xi.shape[:-1] + (4, 4))
    M[..., :3, :3] = _hat(xi[..., :3])
    M[..., :3, 3] = xi[..., 3:]
    return M


def _left(q):
    """4x4 matrix of left multiplication by q (w first): expm(L(q)) = L(exp q)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    rows = [[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def _rigid(R, t):
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, t, 1.0
    return T


def _spd(rng, n, spread=1.0):
    from scipy.spatial.transform import Rotation

    Q = Rotation.random(n, random_state=rng).as_matrix()
    lam = np.exp(rng.uniform(-spread, spread, (n, 3)))
    return (Q * lam[:, None, :]) @ np.swapaxes(Q, 1, 2)


def _symmetric(rng, n, scale=0.5):
    M = rng.normal(scale=scale, size=(n, 3, 3))
    return 0.5 * (M + np.swapaxes(M, 1, 2))


def _max(x):
    return float(np.max(np.abs(x)))


def _round_trips(core, rng, n):
    from scipy.spatial.transform import Rotation

    so3, se3, quat, dq, affine = (core.so3, core.se3, core.quaternion, core.dual_quaternion,
                                  core.affine)
    out = {}
    w = _rotvecs(rng, n, _below_pi())
    out["so3 log(exp(w)) - w, angle < pi"] = _max(so3.log(so3.exp(w)) - w)
    R = Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix()
    out["so3 exp(log(R)) - R, angle <= pi"] = _max(so3.exp(so3.log(R)) - R)

    xi = np.concatenate([_rotvecs(rng, n, _below_pi()), rng.normal(size=(n, 3))], axis=1)
    out["se3 log(exp(xi)) - xi, angle < pi"] = _max(se3.log(se3.exp(xi)) - xi)
    T = _rigid(Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix(), rng.normal(size=(n, 3)))
    out["se3 exp(log(T)) - T, angle <= pi"] = _max(se3.exp(se3.log(T)) - T)

    v = _rotvecs(rng, n, _below_pi())
    q = np.concatenate([rng.uniform(-1.0, 1.0, (n, 1)), v], axis=1)
    out["quaternion log(exp(q)) - q, |vector| < pi"] = _max(quat.log(quat.exp(q)) - q)
    phi = _angles(rng, n)  # angle of q in the 4D sense: q = |q| (cos phi, sin phi u)
    r = np.exp(rng.uniform(-1.0, 1.0, n))
    q = r[:, None] * np.concatenate([np.cos(phi)[:, None],
                                     np.sin(phi)[:, None] * _units(rng, n)], axis=1)
    out["quaternion |exp(log(q)) - q| / |q|, q near -1 included"] = _max(
        np.linalg.norm(quat.exp(quat.log(q)) - q, axis=1) / r)

    T = _rigid(Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix(), rng.normal(size=(n, 3)))
    d = dq.from_rigid(T)
    out["dual quaternion as_matrix(from_rigid(T)) - T"] = _max(dq.as_matrix(d) - T)
    t = rng.uniform(-1.0, 2.0, n)
    split = dq.multiply(dq.power(d, t), dq.power(d, 1.0 - t))
    out["dual quaternion d^t d^(1-t) - d (exp of t log d), t in [-1, 2]"] = _max(split - d)
    # ScLERP against the SE(3) screw G0 exp(t log(G0^-1 G1)): two independent routes.
    G0 = _rigid(Rotation.random(n, random_state=rng).as_matrix(), rng.normal(size=(n, 3)))
    rel = _rigid(Rotation.from_rotvec(_rotvecs(rng, n, _below_pi())).as_matrix(),
                 rng.normal(size=(n, 3)))
    G1 = G0 @ rel
    t = rng.uniform(0.0, 1.0, n)
    via_se3 = G0 @ se3.exp(t[:, None] * se3.log(rel))
    via_dq = dq.as_matrix(dq.sclerp(dq.from_rigid(G0), dq.from_rigid(G1), t))
    out["dual quaternion sclerp vs se3 screw, relative angle < pi"] = _max(via_dq - via_se3)

    A = Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix() @ _spd(rng, n)
    b = rng.normal(size=(n, 3))
    A2, b2 = affine.phi(*affine.psi(A, b))
    out["affine phi(psi(A, b)) - (A, b), rotation angle <= pi"] = max(_max(A2 - A),
                                                                      _max(b2 - b))
    X = _hat(_rotvecs(rng, n, _below_pi()))
    Y = _symmetric(rng, n)
    X2, Y2, b2 = affine.psi(*affine.phi(X, Y, b))
    out["affine psi(phi(X, Y, b)) - (X, Y, b), angle < pi"] = max(_max(X2 - X), _max(Y2 - Y),
                                                                  _max(b2 - b))
    return out


def _expm_agreement(core, rng, n):
    from scipy.linalg import expm

    so3, se3, quat, dq, affine, sym = (core.so3, core.se3, core.quaternion,
                                       core.dual_quaternion, core.affine, core.sym)
    out = {}
    # exp has no branch, so expm is a reference at any angle; beyond pi both lose a little
    # (expm scales and squares a larger matrix), hence two bins.
    w = _rotvecs(rng, n)
    far = rng.uniform(np.pi, 3.0 * np.pi, n)[:, None] * _units(rng, n)
    out["so3.exp(w) vs expm(hat w), angle <= pi"] = _max(so3.exp(w) - expm(_hat(w)))
    out["so3.exp(w) vs expm(hat w), angle pi..3 pi"] = _max(so3.exp(far) - expm(_hat(far)))
    for label, ww in (("angle <= pi", w), ("angle pi..3 pi", far)):
        xi = np.concatenate([ww, rng.normal(size=(n, 3))], axis=1)
        out[f"se3.exp(xi) vs expm(twist), {label}"] = _max(se3.exp(xi) - expm(_twist(xi)))
    w = np.concatenate([w[: n // 2], far[n // 2:]])
    q = np.concatenate([rng.uniform(-1.0, 1.0, (n, 1)), w], axis=1)
    out["quaternion.exp(q) vs expm(L(q)) e, |vector| up to 3 pi"] = _max(
        quat.exp(q) - expm(_left(q))[..., :, 0])
    X = _hat(_rotvecs(rng, n))
    Y = _symmetric(rng, n)
    A, _ = affine.phi(X, Y, np.zeros((n, 3)))
    out["affine.phi(X, Y) vs expm(X) expm(Y)"] = _max(A - expm(X) @ expm(Y))
    out["sym.exp(Y) vs expm(Y)"] = _max(sym.exp(Y) - expm(Y))
    xi = np.concatenate([_rotvecs(rng, n, _below_pi()), rng.normal(size=(n, 3))], axis=1)
    t = rng.uniform(-1.0, 2.0, n)
    d = dq.from_rigid(expm(_twist(xi)))
    out["dual_quaternion.power(dq(expm xi), t) vs expm(t xi)"] = _max(
        dq.as_matrix(dq.power(d, t)) - expm(_twist(t[:, None] * xi)))
    return out


def _time(fn, repeats):
    fn()  # warm-up
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return float(np.median(runs))


def _throughput(core, rng, n, repeats):
    from scipy.spatial.transform import Rotation

    so3, affine, dq = core.so3, core.affine, core.dual_quaternion
    w = _rotvecs(rng, n)
    R = Rotation.from_rotvec(w).as_matrix()
    A = R @ _spd(rng, n)
    b = rng.normal(size=(n, 3))
    X, Y, _ = affine.psi(A, b)
    B = rng.normal(size=(n, 3, 3))
    d0 = dq.from_rigid(_rigid(R, b))
    d1 = dq.from_rigid(_rigid(Rotation.random(n, random_state=rng).as_matrix(),
                              rng.normal(size=(n, 3))))
    t = rng.uniform(0.0, 1.0, n)
    cases = {
        "np.matmul (n, 3, 3) @ (n, 3, 3) [baseline]": lambda: np.matmul(A, B),
        "so3.exp": lambda: so3.exp(w),
        "so3.log": lambda: so3.log(R),
        "affine.psi": lambda: affine.psi(A, b),
        "affine.phi": lambda: affine.phi(X, Y, b),
        "dual_quaternion.sclerp": lambda: dq.sclerp(d0, d1, t),
    }
    out = {}
    for name, fn in cases.items():
        out[name] = _time(fn, repeats) / n * 1e6
    return out


def core_figures(core):
    rng = np.random.default_rng(SEED)
    t0 = time.perf_counter()
    figures = {
        "seed": SEED,
        "environment": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": __import__("scipy").__version__,
            "machine": platform.machine(),
            "cpu": _cpu_name(),
            "cpus": os.cpu_count(),
        },
        "round_trip_max_abs_error": {"samples": ROUND_TRIP_SAMPLES,
                                     "angle_mix": ANGLE_MIX,
                                     "errors": _round_trips(core, rng, ROUND_TRIP_SAMPLES)},
        "expm_max_abs_difference": {"samples": EXPM_SAMPLES,
                                    "differences": _expm_agreement(core, rng, EXPM_SAMPLES)},
    }
    per_element = _throughput(core, rng, BATCH, REPEATS)
    base = per_element["np.matmul (n, 3, 3) @ (n, 3, 3) [baseline]"]
    figures["throughput"] = {
        "batch": BATCH, "runs": REPEATS, "statistic": "median",
        "microseconds_per_element": per_element,
        "times_matmul": {k: v / base for k, v in per_element.items()},
    }
    figures["seconds"] = round(time.perf_counter() - t0, 2)
    return figures


def _cpu_name():
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def figures_text(fig):
    env = fig["environment"]
    lines = [
        "LogExp Deform: the core's figures",
        (f"python {env['python']}, numpy {env['numpy']}, scipy {env['scipy']}, "
         f"{env['cpu']} ({env['cpus']} cpus); seed {fig['seed']}"),
        "",
    ]
    rt = fig["round_trip_max_abs_error"]
    mix = ", ".join(f"{k} {v:.0%}" for k, v in rt["angle_mix"].items())
    lines += [f"Round trips, max abs error over {rt['samples']:,} samples each",
              f"  (rotation angles: {mix}; near_zero 1e-18..1e-8, near_pi pi - 1e-12..1e-8)"]
    lines += [f"  {err:9.2e}  {name}" for name, err in rt["errors"].items()]
    ex = fig["expm_max_abs_difference"]
    lines += ["", (f"Agreement with scipy.linalg.expm, max abs difference over "
                   f"{ex['samples']:,} samples")]
    lines += [f"  {err:9.2e}  {name}" for name, err in ex["differences"].items()]
    th = fig["throughput"]
    lines += ["", f"Throughput on batches of {th['batch']:,}, median of {th['runs']} runs",
              f"  {'us/element':>10}  {'x matmul':>8}  function"]
    for name, us in th["microseconds_per_element"].items():
        lines.append(f"  {us:10.3f}  {th['times_matmul'][name]:8.1f}  {name}")
    lines += ["", f"({fig['seconds']:.1f} s)"]
    return "\n".join(lines) + "\n"


def write(core, out_dir):
    """Measure, print and write core_figures.txt and core_figures.json; returns the paths."""
    import json

    fig = core_figures(core)
    text = figures_text(fig)
    print(text, end="")
    paths = []
    for ext, payload in (("txt", text), ("json", json.dumps(fig, indent=2) + "\n")):
        paths.append(os.path.join(out_dir, f"core_figures.{ext}"))
        with open(paths[-1], "w") as fh:
            fh.write(payload)
    return paths

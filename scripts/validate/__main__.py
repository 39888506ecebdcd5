"""``make validate DATA=../shared/data``: the morph on every pose pair of real meshes.

For every ``.npz`` in the folder that holds ``V (k, n, 3)`` and ``F (m, 3)`` (pose 0 the rest),
and every pair rest -> pose i, the morph at t = 1/2 beside Blender's linear blend
``(S + T) / 2`` and the morph with principal angles (no rotation consistency): the share of
edges more than 10 % out of the band of their key lengths and the count more than 50 % out
(``core.mesh.edge_band_excess``). A pair meets the goal when the morph's share is at most the
linear blend's + 0.5 points and its count at most twice the linear blend's + 10. The pair
where the morph does worst against the linear blend is drawn to ``<out>/worst.png``, its
out-of-band edges coloured; every figure goes to ``<out>/report.json``. The data never enters
the project: the tool only reads the folder it is given.
"""

import argparse
import json
import os
import struct
import sys
import time
import zlib

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from core import mesh, morph  # noqa: E402


def out_of_band(S, T, X, F):
    """(share in %, count over 50 %, per-edge excess) of X against the band of S and T."""
    excess = mesh.edge_band_excess((S, T), X, F)
    return 100.0 * float(np.mean(excess > 0.1)), int(np.count_nonzero(excess > 0.5)), excess


def meets_goal(ours, linear):
    return ours[0] <= linear[0] + 0.5 and ours[1] <= 2 * linear[1] + 10


def pose_sets(folder):
    """``(name, V (k, n, 3) float64, F (m, 3) int64, labels)`` of every usable archive."""
    for entry in sorted(os.listdir(folder)):
        if not entry.endswith(".npz"):
            continue
        archive = np.load(os.path.join(folder, entry))
        if "V" not in archive or "F" not in archive or archive["V"].ndim != 3:
            continue
        V = archive["V"].astype(np.float64)
        labels = ([str(n) for n in archive["names"]] if "names" in archive
                  else [str(i) for i in range(len(V))])
        yield entry[:-4], V, archive["F"].astype(np.int64), labels


def draw(path, S, X, F, excess, size=900):
    """A PNG of X seen along the axis in which S is thinnest: every edge grey, edges out of
    band by 10 % orange and by 50 % red (drawn last, on top)."""
    E = mesh.unique_edges(F)
    centred = S - S.mean(axis=0)
    _, _, axes = np.linalg.svd(centred[:: max(1, len(S) // 20000)], full_matrices=False)
    P = (X - S.mean(axis=0)) @ axes[:2].T
    lo, hi = P.min(axis=0), P.max(axis=0)
    scale = (size - 20) / max(float((hi - lo).max()), 1e-300)
    P = (P - lo) * scale + 10
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    order = np.argsort(excess)  # worst last
    colours = np.where((excess > 0.5)[:, None], [[220, 30, 30]],
                       np.where((excess > 0.1)[:, None], [[250, 150, 0]], [[190, 190, 190]]))
    for k in order:
        a, b = P[E[k, 0]], P[E[k, 1]]
        steps = int(max(2, np.abs(b - a).max()))
        s = np.linspace(0.0, 1.0, steps)
        pts = np.clip(np.round(a + s[:, None] * (b - a)).astype(int), 0, size - 1)
        image[size - 1 - pts[:, 1], pts[:, 0]] = colours[k]
    raw = b"".join(b"\0" + row.tobytes() for row in image)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    with open(path, "wb") as fh:
        fh.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", size, size, 8, 2,
                                                                   0, 0, 0))
                 + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m scripts.validate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("data", help="folder of .npz pose sets (V (k, n, 3), F (m, 3))")
    parser.add_argument("--out", default=os.path.join(REPO, "out", "validate"))
    parser.add_argument("--only", action="append", default=[], metavar="SET",
                        help="only these sets (file names without .npz; repeatable)")
    args = parser.parse_args(argv)
    if not os.path.isdir(args.data):
        parser.error(f"{args.data}: no such folder")
    os.makedirs(args.out, exist_ok=True)
    rows, worst = [], None
    print(f"{'set':18} {'pair':28} {'morph %':>8} {'>50%':>6} {'linear %':>9} {'>50%':>6} "
          f"{'principal %':>12} {'>50%':>6}  goal")
    for name, V, F, labels in pose_sets(args.data):
        if args.only and name not in args.only:
            continue
        S = V[0]
        for i in range(1, len(V)):
            T = V[i]
            start = time.perf_counter()
            X = morph.bind(S, T, F).evaluate(0.5)
            seconds = time.perf_counter() - start
            ours = out_of_band(S, T, X, F)
            linear = out_of_band(S, T, 0.5 * (S + T), F)
            principal = out_of_band(
                S, T, morph.bind(S, T, F, rotation_consistency=False).evaluate(0.5), F)
            ok = meets_goal(ours, linear)
            pair = f"{labels[0]} -> {labels[i]}"
            print(f"{name:18} {pair[:28]:28} {ours[0]:8.2f} {ours[1]:6d} {linear[0]:9.2f} "
                  f"{linear[1]:6d} {principal[0]:12.2f} {principal[1]:6d}  "
                  f"{'ok' if ok else 'FAIL'}", flush=True)
            rows.append({"set": name, "pair": pair, "morph": ours[:2], "linear": linear[:2],
                         "principal": principal[:2], "goal_met": ok, "bind_evaluate_s": seconds})
            gap = ours[0] - linear[0]
            if worst is None or gap > worst[0]:
                worst = (gap, name, pair, S, X, F, ours[2])
    failed = [r for r in rows if not r["goal_met"]]
    print(f"{len(rows)} pairs, {len(rows) - len(failed)} meet the goal, {len(failed)} do not")
    with open(os.path.join(args.out, "report.json"), "w") as fh:
        json.dump({"pairs": rows}, fh, indent=1)
    if worst is not None:
        picture = os.path.join(args.out, "worst.png")
        draw(picture, worst[3], worst[4], worst[5], worst[6])
        print(f"worst pair against the linear blend: {worst[1]} {worst[2]} -> {picture}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

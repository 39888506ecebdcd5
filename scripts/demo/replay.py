"""The demo's check that its .blend files play without the extension: a fresh Blender (bpy)
with no add-ons opens the file and replays every recorded object frame by frame.

``check(blend, expected)`` runs this module in a new process; ``expected`` maps
"scene/object" to {"frames", and "positions" (frames, n, 3) or "matrices" (frames, 4, 4);
optionally "live" and "samples": the live result and the frames to compare it at}.
"""

import os
import subprocess
import sys
import tempfile

import numpy as np

from ..common.process import child_env


def check(blend, expected, live_key="max_gap_to_live_at_samples"):
    """{"scene/object": {"frames", "max_gap_to_this_session"[, live_key]}}."""
    with tempfile.TemporaryDirectory(prefix="logexp_replay_") as tmp:
        want, got_path = os.path.join(tmp, "expected.npz"), os.path.join(tmp, "got.npz")
        payload = {}
        for name, item in expected.items():
            kind = "matrices" if "matrices" in item else "positions"
            payload[f"{name}|{kind}"] = np.asarray(item[kind])
            payload[f"{name}|frames"] = np.asarray(item["frames"])
        np.savez(want, **payload)
        proc = subprocess.run([sys.executable, "-m", __name__, blend, want, got_path],
                              env=child_env(tmp), capture_output=True, text=True, check=False,
                              timeout=300, cwd=tmp)
        if proc.returncode != 0 or not os.path.isfile(got_path):
            raise RuntimeError("reopening the .blend without the extension failed:\n"
                               + proc.stdout[-3000:] + proc.stderr[-3000:])
        got = dict(np.load(got_path))
    report = {}
    for name, item in expected.items():
        recorded = np.asarray(item.get("positions", item.get("matrices")))
        entry = {"frames": len(item["frames"]),
                 "max_gap_to_this_session": float(np.abs(got[name] - recorded).max())}
        if "live" in item:
            idx = [list(item["frames"]).index(f) for f in item["samples"]]
            entry[live_key] = float(
                np.abs(got[name][idx] - np.asarray(item["live"])[idx]).max())
        report[name] = entry
    return report


def worst(report, key):
    return max((r[key] for r in report.values() if key in r), default=0.0)


def summary(report, live_name):
    """Objects, frames and the worst gaps: to this session, and (``live_name``) to live."""
    return {"objects": len(report), "frames": max(r["frames"] for r in report.values()),
            "max_gap_to_this_session": worst(report, "max_gap_to_this_session"),
            live_name: worst(report, "max_gap_to_live_at_samples")}


def _replay(blend, want, out):
    import bpy

    assert not hasattr(bpy.types, "LOGEXP_OT_inbetween"), "the extension is loaded"
    assert "logexp_deform" not in sys.modules
    bpy.ops.wm.open_mainfile(filepath=blend)
    data = np.load(want)
    got = {}
    for key in data.files:
        name, kind = key.rsplit("|", 1)
        if kind == "frames":
            continue
        scene_name, obj_name = name.split("/", 1)
        scene, obj = bpy.data.scenes[scene_name], bpy.data.objects[obj_name]
        bpy.context.window.scene = scene
        bpy.context.evaluated_depsgraph_get()  # 4.5 builds a new scene's depsgraph lazily
        track = []
        for f in data[f"{name}|frames"]:
            scene.frame_set(int(f))
            if kind == "matrices":
                track.append(np.array(obj.matrix_world))
            else:
                ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
                me = ev.to_mesh()
                buf = np.empty(3 * len(me.vertices), dtype=np.float32)
                me.attributes["position"].data.foreach_get("vector", buf)
                ev.to_mesh_clear()
                track.append(buf.reshape(-1, 3))
        got[name] = np.stack(track)
    np.savez(out, **got)


if __name__ == "__main__":
    _replay(*sys.argv[1:4])

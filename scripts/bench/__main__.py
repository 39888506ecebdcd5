"""`make bench`: ``python -m scripts.bench [--only NAME] [--timeout SECONDS]``.

Runs the modules morph (required), poisson, edit_blender, cage, cage_blender,
pointcache_blender and handlers_blender one after the other (``scale``, the production-scale
table, only when named: `make bench-scale`), each in a fresh interpreter, so
that one's imports,
threads and heap do not colour another's timings or memory (the machine has two shared
cores). A module that does not import, raises, returns something else than a mapping of
numbers or overruns the timeout is reported and the others still count.

Writes .bench/results.json (every module's metrics in one flat mapping, plus
``openblas_coretype_set`` = 1 when OPENBLAS_CORETYPE is set) and .bench/run.json (what ran, how
long, the machine's state: load, OpenBLAS settings and kernel, versions, and a speed reading
before each module), then prints one table of each metric, its goal and the baselines of the
same run. Goals are reported, never enforced: the exit code is 0 exactly when morph ran.
"""

import argparse
import ctypes
import glob
import importlib
import importlib.metadata
import json
import math
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
import traceback

from ..common.process import BENCH_DIR, REPO_ROOT, machine_speed

RESULTS_FILE = os.path.join(BENCH_DIR, "results.json")
RUN_FILE = os.path.join(BENCH_DIR, "run.json")
# The labels in run.json; module scripts.bench.<name>
MODULES = ("bench_morph", "bench_poisson", "bench_edit_blender", "bench_cage",
           "bench_cage_blender", "bench_pointcache_blender",
           "bench_handlers_blender")  # labels in run.json; module
# scripts.bench.<name without "bench_">
# Run only when named (``--only scale``: `make bench-scale`), as they take long.
ON_REQUEST = ("bench_scale",)
REQUIRED = MODULES[0]
DEFAULT_TIMEOUT = 1800.0  # seconds per module
OPENBLAS_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS",
                      "OMP_NUM_THREADS")

GOALS = {
    "morph_frame_ms_100k": [("<=", 33.0)],
    "morph_blender_frame_ms_100k": [("<=", 40.0)],
    # Issue 15: the live morph frame in Blender within 13 times Blender's linear frame.
    "morph_blender_frame_over_linear_100k": [("<=", 13.0)],
    "morph_prepare_s_100k": [("<=", 3.0)],
    "morph_prepare_peak_mb_100k": [("<=", 500.0)],
    "edit_update_ms_100k": [("<=", 33.0)],
    "edit_bind_s_100k": [("<=", 3.0)],
    "edit_stretch_p95": [("<", "laplacian_deform_stretch_p95")],
    "cage_bind_s_100k": [("<=", 10.0), ("<", "meshdeform_bind_s_100k")],
    "cage_frame_ms_100k": [("<=", 15.0)],
    "cage_green_frame_ms_100k": [("<=", 15.0)],
    "cage_logexp_frame_ms_100k": [("<=", 50.0)],
    # Issue 11: Make Cage on a 100k-vertex mesh.
    "cage_make_s_100k": [("<=", 5.0)],
    # Issue 15's cage rows: 200k points, the ~250-vertex cage.
    "cage_bind_s_200k": [("<=", 5.0)],
    "cage_frame_ms_200k": [("<=", 15.0)],
    "cage_logexp_frame_ms_200k": [("<=", 30.0)],
    "cage_bind_peak_mb_100k": [("<=", 600.0)],
    # The bind goal, for Bind as a user presses it (bench_cage_blender).
    "cage_blender_bind_s_100k": [("<=", 10.0), ("<", "meshdeform_bind_s_100k")],
    # Issue 13 row 11: a streamed bake does not grow with the frame count.
    "pointcache_bake_peak_mb_90k_400": [("<=", 300.0),
                                        ("<", "pointcache_inmemory_peak_mb_90k_400")],
    # Issue 13: nothing bound costs nothing, whatever the file's size.
    "handlers_frame_change_extra_ms_20k_unbound": [("<=", 1.0)],
    # Issue 15, production scale (bench_scale).
    "morph_bind_s_1m": [("<=", 10.0)],
    "morph_bind_peak_mb_1m": [("<=", 1500.0)],
    "morph_frame_ms_1m": [("<=", 100.0)],
    "pointcache_bake_peak_mb_1m_20": [("<=", 2048.0)],
    "cage_bind_s_200k": [("<=", 5.0), ("<", "meshdeform_bind_s_200k")],
    "cage_frame_ms_200k": [("<=", 15.0)],
    "cage_logexp_frame_ms_200k": [("<=", 30.0)],
    "edit_update_ms_300k": [("<=", 33.0)],
}
BASELINES = {
    "morph_frame_ms_100k": ["linear_core_frame_ms_100k"],
    "morph_blender_frame_ms_100k": ["linear_blender_frame_ms_100k",
                                    "morph_blender_solved_frame_ms_100k"],
    "morph_preview_frame_ms_100k": ["morph_frame_ms_100k", "linear_core_frame_ms_100k"],
    "morph_blender_plan_check_ms_100k": ["morph_blender_frame_ms_100k"],
    "edit_update_ms_100k": ["laplacian_deform_ms_100k", "igl_arap_solve_ms_100k"],
    "edit_blender_update_ms_100k": ["laplacian_deform_ms_100k", "edit_update_ms_100k"],
    "edit_stretch_p95": ["laplacian_deform_stretch_p95"],
    "cage_bind_s_100k": ["meshdeform_bind_s_100k"],
    "cage_frame_ms_100k": ["meshdeform_frame_ms_100k"],
    "cage_logexp_frame_ms_100k": ["meshdeform_frame_ms_100k"],
    "cage_green_frame_ms_100k": ["meshdeform_frame_ms_100k"],
    "cage_blender_bind_s_100k": ["meshdeform_bind_s_100k", "cage_bind_s_100k"],
    "cage_blender_frame_ms_100k": ["meshdeform_frame_ms_100k", "cage_frame_ms_100k"],
    "pointcache_bake_peak_mb_90k_400": ["pointcache_inmemory_peak_mb_90k_400"],
    "handlers_frame_change_ms_20k_unbound": ["blender_frame_change_ms_20k"],
    "handlers_depsgraph_update_ms_20k_unbound": ["blender_depsgraph_update_ms_20k"],
    "morph_bind_s_1m": ["morph_bind_s_1m_baseline"],
    "morph_bind_cpu_s_1m": ["morph_bind_cpu_s_1m_baseline"],
    "morph_bind_peak_mb_1m": ["morph_bind_peak_mb_1m_baseline"],
    "morph_bind_retained_mb_1m": ["morph_bind_retained_mb_1m_baseline"],
    "morph_frame_ms_1m": ["linear_blender_frame_ms_1m", "morph_frame_ms_1m_baseline"],
    "morph_preview_frame_ms_1m": ["morph_frame_ms_1m", "linear_blender_frame_ms_1m"],
    "pointcache_bake_peak_mb_1m_20": ["pointcache_bake_peak_mb_1m_20_baseline"],
    "cage_bind_s_200k": ["meshdeform_bind_s_200k"],
    "cage_green_bind_s_200k": ["meshdeform_bind_s_200k"],
    "cage_logexp_bind_s_200k": ["meshdeform_bind_s_200k"],
    "cage_frame_ms_200k": ["meshdeform_frame_ms_200k"],
    "cage_green_frame_ms_200k": ["meshdeform_frame_ms_200k"],
    "cage_logexp_frame_ms_200k": ["meshdeform_frame_ms_200k"],
    "edit_update_ms_300k": ["laplacian_deform_ms_300k"],
    "edit_blender_update_ms_300k": ["laplacian_deform_ms_300k", "edit_update_ms_300k"],
}
OPERATORS = {"<=": lambda a, b: a <= b, "<": lambda a, b: a < b,
             ">=": lambda a, b: a >= b, ">": lambda a, b: a > b}


def _number(value):
    """``value`` as a finite float, or None (bools are not metrics)."""
    if isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def child(label, answer_path):
    """Import the module, call its run(), write the answer; exit code 0 when it returned a
    mapping of metrics."""
    answer = {"module": label, "status": "failed"}
    started = time.perf_counter()
    try:
        try:
            module = importlib.import_module(f"{__package__}.{label[len('bench_'):]}")
        except BaseException as err:  # noqa: BLE001 - anything a broken module raises
            traceback.print_exc()
            answer.update(status="import failed", error=_one_line(err))
            return 3
        try:
            results = module.run()
        except BaseException as err:  # noqa: BLE001
            traceback.print_exc()
            answer.update(status="failed", error=_one_line(err))
            return 4
        if not isinstance(results, dict):
            answer["error"] = f"run() returned {type(results).__name__}, not a dict"
            return 5
        clean, dropped = {}, []
        for key, value in results.items():
            if isinstance(key, str) and _number(value) is not None:
                clean[key] = _number(value)
            else:
                dropped.append(f"{key!r}: {value!r}"[:120])
        answer.update(status="ok", results=clean, dropped=dropped)
        return 0
    finally:
        answer["seconds"] = time.perf_counter() - started
        with open(answer_path, "w", encoding="utf-8") as fh:
            json.dump(answer, fh)
        sys.stdout.flush()


def _one_line(err):
    text = f"{type(err).__name__}: {err}".strip()
    return text.splitlines()[0][:300]


def run_module(label, timeout):
    """Run one module in a fresh interpreter; its output goes straight to the terminal."""
    speed = machine_speed()
    print(f"\n=== {label} " + "=" * max(0, 66 - len(label)), flush=True)
    print(f"machine speed before: 24 MB sum {speed['stream_24mb_ms']:.2f} ms, sin of 100k "
          f"float32 {speed['sin_100k_us']:.0f} us", flush=True)
    with tempfile.TemporaryDirectory(prefix="logexp_bench_") as tmp:
        answer_path = os.path.join(tmp, "answer.json")
        started = time.perf_counter()
        # A session of its own, so a timeout ends the module and the processes it started.
        proc = subprocess.Popen([sys.executable, "-m", __package__, "--child", label,
                                 "--answer", answer_path], cwd=REPO_ROOT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            print(f"=== {label}: timed out after {timeout:.0f} s", flush=True)
            return {"module": label, "status": "timed out", "seconds": timeout,
                    "error": f"no answer within {timeout:.0f} s", "speed": speed}
        except BaseException:
            _kill_group(proc)
            raise
        seconds = time.perf_counter() - started
        try:
            with open(answer_path, encoding="utf-8") as fh:
                answer = json.load(fh)
        except (OSError, ValueError):
            answer = {"module": label, "status": "failed",
                      "error": f"exited with code {code} and left no answer"}
    answer.update(exit_code=code, seconds=seconds, speed=speed)
    if answer.get("status") == "ok" and code != 0:
        answer.update(status="failed", error=f"exited with code {code} after answering")
    print(f"=== {label}: {answer['status']} in {seconds:.1f} s", flush=True)
    return answer


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def machine_info():
    """What colours the figures: load, OpenBLAS variables and kernel, versions."""
    info = {"python": platform.python_version(), "platform": platform.platform(),
            "cpus": os.cpu_count(), "loadavg_before": list(os.getloadavg())}
    info["environment"] = {k: os.environ[k] for k in OPENBLAS_VARIABLES if k in os.environ}
    versions = {}
    for package in ("numpy", "scipy", "libigl", "bpy"):
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            pass
    info["versions"] = versions
    info["openblas"] = _openblas_kernel()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            info["cpu"] = next((ln.split(":", 1)[1].strip() for ln in fh
                                if ln.startswith("model name")), "")
    except OSError:
        pass
    return info


def _openblas_kernel():
    """The core type numpy's OpenBLAS chose and its thread count (threadpoolctl's answer,
    without threadpoolctl: the library numpy loaded is asked directly)."""
    try:
        import numpy

        folder = os.path.join(os.path.dirname(os.path.dirname(numpy.__file__)), "numpy.libs")
        libraries = sorted(glob.glob(os.path.join(folder, "*openblas*.so*")))
        if not libraries:
            return {}
        lib = ctypes.CDLL(libraries[0])
        out = {"library": os.path.basename(libraries[0])}
        for suffix in ("64_", ""):
            for prefix in ("scipy_openblas", "openblas"):
                corename = getattr(lib, f"{prefix}_get_corename{suffix}", None)
                threads = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                if corename is not None:
                    corename.restype = ctypes.c_char_p
                    out["corename"] = corename().decode()
                    if threads is not None:
                        threads.restype = ctypes.c_int
                        out["threads"] = threads()
                    return out
        return out
    except (ImportError, OSError, AttributeError):
        return {}


def fmt(value, name):
    words = name.lower().split("_")
    unit = next((u for w, u in (("ms", "ms"), ("mb", "MB"), ("s", "s")) if w in words), "")
    return f"{value:.0f} {unit}".strip() if abs(value) >= 1000 else f"{value:.3g} {unit}".strip()


def goal_status(name, results):
    """The goals of ``name`` as text, and whether the value meets them all (None: no goal, or
    one against a metric this run lacks)."""
    texts, met = [], True if name in GOALS else None
    for op, target in GOALS.get(name, ()):
        other = results.get(target) if isinstance(target, str) else target
        texts.append(f"{op} {target if isinstance(target, str) else fmt(target, name)}"
                     + (" (not measured)" if other is None else ""))
        if other is None:
            met = None if met else met
        elif not OPERATORS[op](results[name], other):
            met = False
    return ", ".join(texts), met


def print_table(answers, results, order):
    rows = [("module", "metric", "value", "goal", "", "baseline in this run")]
    for module, name in order:
        goal, met = goal_status(name, results)
        base = "; ".join(
            f"{o} = {fmt(results[o], o)} (x{results[name] / (results[o] or math.nan):.3g})"
            if o in results else f"{o}: not measured" for o in BASELINES.get(name, ()))
        rows.append((module.replace("bench_", ""), name, fmt(results[name], name), goal,
                     {True: "met", False: "MISSED", None: ""}[met], base))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    print()
    for i, row in enumerate(rows):
        print("  ".join([row[0].ljust(widths[0]), row[1].ljust(widths[1]),
                         row[2].rjust(widths[2]), row[3].ljust(widths[3]),
                         row[4].ljust(widths[4]), row[5]]).rstrip())
        if i == 0:
            print("  ".join("-" * w for w in widths) + "  " + "-" * 20)
    for answer in answers:
        if answer.get("status") == "ok":
            for dropped in answer.get("dropped", []):
                print(f"note: {answer['module']} returned a non-number, left out: {dropped}")
        else:
            print(f"FAILED: {answer['module']}: {answer['status']}: {answer.get('error', '')}")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m scripts.bench",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="run only this module (e.g. morph or bench_morph); repeatable")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT,
                        help=f"seconds per module (default {DEFAULT_TIMEOUT:.0f})")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--answer", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        return child(args.child, args.answer)

    started = time.perf_counter()
    wanted = {n if n.startswith("bench_") else "bench_" + n for n in args.only}
    info = machine_info()
    unknown = wanted - set(MODULES + ON_REQUEST)
    if unknown:
        parser.error(f"no bench module {', '.join(sorted(unknown))}; choose from "
                     f"{', '.join(m[len('bench_'):] for m in MODULES + ON_REQUEST)}")
    answers = [run_module(m, args.timeout) for m in MODULES + ON_REQUEST
               if m in wanted or (not wanted and m in MODULES)]
    results, order, clashes = {}, [], []
    for answer in answers:
        for key, value in answer.get("results", {}).items() if answer["status"] == "ok" else ():
            if key in results:
                clashes.append(f"{key} (from {answer['module']}, kept the earlier value)")
            else:
                results[key] = value
                order.append((answer["module"], key))
    if "OPENBLAS_CORETYPE" in os.environ:
        results["openblas_coretype_set"] = 1
        order.append(("bench", "openblas_coretype_set"))

    os.makedirs(BENCH_DIR, exist_ok=True)
    with open(RESULTS_FILE, "w", encoding="utf-8") as fh:
        json.dump(results, fh, indent=1)
        fh.write("\n")
    info["loadavg_after"] = list(os.getloadavg())
    info["seconds"] = time.perf_counter() - started
    info["modules"] = {a["module"]: {k: a[k] for k in ("status", "error", "seconds",
                                                       "exit_code", "dropped", "speed")
                                     if k in a}
                       for a in answers}
    info["clashes"] = clashes
    with open(RUN_FILE, "w", encoding="utf-8") as fh:
        json.dump(info, fh, indent=1)
        fh.write("\n")

    print_table(answers, results, order)
    for clash in clashes:
        print(f"note: metric named twice: {clash}")
    env, blas = info["environment"], info["openblas"]
    kernel = (f"OpenBLAS kernel {blas['corename']}, {blas.get('threads', '?')} threads"
              if blas.get("corename") else "OpenBLAS kernel unknown")
    print(f"\n{kernel}; " + (", ".join(f"{k}={v}" for k, v in env.items())
                              or "no OPENBLAS_*/OMP_* variables set")
          + f"; load average {info['loadavg_before'][0]:.2f} before, "
            f"{info['loadavg_after'][0]:.2f} after; {info['cpus']} CPUs")
    print(f"wrote {os.path.relpath(RESULTS_FILE, REPO_ROOT)} ({len(results)} metrics) and "
          f"{os.path.relpath(RUN_FILE, REPO_ROOT)} in {info['seconds']:.0f} s")
    required = next((a for a in answers if a["module"] == REQUIRED), None)
    if required is None:  # --only left it out: judge by what ran
        return 0 if all(a.get("status") == "ok" for a in answers) else 1
    return 0 if required.get("status") == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())

"""`make bench`: run the benchmark modules, each in a process of its own, and report.

    .venv/bin/python scripts/bench.py [--only NAME] [--timeout SECONDS]

The modules are scripts/bench_morph.py (always) and scripts/bench_poisson.py,
scripts/bench_edit_blender.py, scripts/bench_cage.py and scripts/bench_cage_blender.py when
they exist. Each exposes ``run() -> {metric name: number}`` and prints its own table; it may
also define ``GOALS = {metric: (op, value)}`` (op one of <=, <, >=, >; value a number or
another metric's name; a list of such pairs for several goals) and ``BASELINES = {metric:
other metric or list of them}``, which take precedence over the goals the issues name
(``KNOWN_GOALS`` and ``KNOWN_BASELINES`` below).

Every module runs in a fresh interpreter (``bench.py --child NAME``) so that one module's
imports, threads and heap do not colour another's timings or memory figures; they run one
after the other, never side by side (two cores, shared). A module that is missing, does not
import, raises, returns something else than a mapping of numbers or overruns the timeout is
reported and the others still count.

Writes .bench/results.json, one flat JSON mapping of metric name to number (all modules
merged, plus ``openblas_coretype_set`` = 1 when OPENBLAS_CORETYPE is set), and .bench/run.json
with what ran, how long it took and the machine's state (load, OpenBLAS settings and the
kernel it picked, package versions, and a speed reading taken before each module:
``machine_speed``). Then prints one table: each metric, its value, its goal
and the baselines measured in the same run beside it. Goals are reported, never enforced: the
exit code is 0 exactly when bench_morph ran and returned its metrics.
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

SCRIPTS_DIR = os.path.dirname(os.path.abspath(__file__))
REPO_ROOT = os.path.dirname(SCRIPTS_DIR)
BENCH_DIR = os.path.join(REPO_ROOT, ".bench")
RESULTS_FILE = os.path.join(BENCH_DIR, "results.json")
RUN_FILE = os.path.join(BENCH_DIR, "run.json")

REQUIRED = "bench_morph"
MODULES = (REQUIRED, "bench_poisson", "bench_edit_blender", "bench_cage", "bench_cage_blender")
DEFAULT_TIMEOUT = 1800.0  # seconds per module
OPENBLAS_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS",
                      "OMP_NUM_THREADS")

# Goals and baselines as the issues state them (issue 3: morph, 4: Poisson editing, 5: cages).
KNOWN_GOALS = {
    "morph_frame_ms_100k": [("<=", 33.0)],
    "morph_blender_frame_ms_100k": [("<=", 40.0)],
    "morph_prepare_s_100k": [("<=", 3.0)],
    "morph_prepare_peak_mb_100k": [("<=", 500.0)],
    "edit_update_ms_100k": [("<=", 33.0)],
    "edit_bind_s_100k": [("<=", 3.0)],
    "edit_stretch_p95": [("<", "laplacian_deform_stretch_p95")],
    "cage_bind_s_100k": [("<=", 10.0), ("<", "meshdeform_bind_s_100k")],
    "cage_frame_ms_100k": [("<=", 15.0)],
    "cage_logexp_frame_ms_100k": [("<=", 50.0)],
    "cage_bind_peak_mb_100k": [("<=", 600.0)],
    # The bind goal, for Bind as a user presses it (bench_cage_blender).
    "cage_blender_bind_s_100k": [("<=", 10.0), ("<", "meshdeform_bind_s_100k")],
}
KNOWN_BASELINES = {
    "morph_frame_ms_100k": ["linear_core_frame_ms_100k"],
    "morph_blender_frame_ms_100k": ["linear_blender_frame_ms_100k"],
    "edit_update_ms_100k": ["laplacian_deform_ms_100k", "igl_arap_solve_ms_100k"],
    "edit_blender_update_ms_100k": ["laplacian_deform_ms_100k", "edit_update_ms_100k"],
    "edit_stretch_p95": ["laplacian_deform_stretch_p95"],
    "cage_bind_s_100k": ["meshdeform_bind_s_100k"],
    "cage_frame_ms_100k": ["meshdeform_frame_ms_100k"],
    "cage_logexp_frame_ms_100k": ["meshdeform_frame_ms_100k"],
    "cage_blender_bind_s_100k": ["meshdeform_bind_s_100k", "cage_bind_s_100k"],
    "cage_blender_frame_ms_100k": ["meshdeform_frame_ms_100k", "cage_frame_ms_100k"],
}
OPERATORS = {"<=": lambda a, b: a <= b, "<": lambda a, b: a < b,
             ">=": lambda a, b: a >= b, ">": lambda a, b: a > b}


# ============================================================================ child side

def _number(value):
    """``value`` as a finite float, or None (bools are not metrics)."""
    if isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _normalise_goals(raw):
    """A module's GOALS as {metric: [(op, number or metric name)]}; unusable entries dropped."""
    goals = {}
    if not isinstance(raw, dict):
        return goals
    for name, spec in raw.items():
        if _number(spec) is not None:
            spec = [("<=", spec)]
        elif isinstance(spec, (tuple, list)) and len(spec) == 2 and isinstance(spec[0], str):
            spec = [spec]
        pairs = []
        for item in spec if isinstance(spec, (tuple, list)) else ():
            if (isinstance(item, (tuple, list)) and len(item) == 2 and item[0] in OPERATORS
                    and (isinstance(item[1], str) or _number(item[1]) is not None)):
                pairs.append([item[0], item[1] if isinstance(item[1], str)
                              else _number(item[1])])
        if pairs:
            goals[str(name)] = pairs
    return goals


def _normalise_baselines(raw):
    baselines = {}
    if isinstance(raw, dict):
        for name, other in raw.items():
            others = [other] if isinstance(other, str) else other
            if isinstance(others, (tuple, list)):
                baselines[str(name)] = [o for o in others if isinstance(o, str)]
    return baselines


def child(name, answer_path):
    """Import ``name`` from scripts/, call its run(), write the answer JSON. Exit code 0 when
    it returned a mapping of metrics."""
    answer = {"module": name, "status": "failed"}
    started = time.perf_counter()
    try:
        sys.path.insert(0, SCRIPTS_DIR)
        try:
            module = importlib.import_module(name)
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
            answer.update(status="failed",
                          error=f"run() returned {type(results).__name__}, not a dict")
            return 5
        clean, dropped = {}, []
        for key, value in results.items():
            number = _number(value)
            if isinstance(key, str) and number is not None:
                clean[key] = number
            else:
                dropped.append(f"{key!r}: {value!r}"[:120])
        answer.update(status="ok", results=clean, dropped=dropped,
                      goals=_normalise_goals(getattr(module, "GOALS", {})),
                      baselines=_normalise_baselines(getattr(module, "BASELINES", {})))
        return 0
    finally:
        answer["seconds"] = time.perf_counter() - started
        with open(answer_path, "w", encoding="utf-8") as fh:
            json.dump(answer, fh)
        sys.stdout.flush()


def _one_line(err):
    text = f"{type(err).__name__}: {err}".strip()
    return text.splitlines()[0][:300] if text else type(err).__name__


# ============================================================================ driver side

def machine_speed():
    """A quick reading of how fast the (shared) machine is right now: best of 5 for
    streaming a 24 MB float64 sum and for ``np.sin`` of 100k float32. Over one day here the
    readings ranged 0.84-1.17 ms and 49-99 us while a morph frame measured 16-31 ms: the
    reading shows a busy host, though not every slow spell shows in it."""
    import timeit

    import numpy as np

    big = np.ones(3_000_000)
    small = np.linspace(0.0, 1.0, 100_000, dtype=np.float32)
    stream = min(timeit.repeat(big.sum, number=10, repeat=5)) / 10
    trig = min(timeit.repeat(lambda: np.sin(small), number=100, repeat=5)) / 100
    return {"stream_24mb_ms": 1e3 * stream, "sin_100k_us": 1e6 * trig}


def run_module(name, timeout):
    """Run one module in a fresh interpreter; its output goes straight to the terminal."""
    path = os.path.join(SCRIPTS_DIR, name + ".py")
    if not os.path.isfile(path):
        return {"module": name, "status": "absent"}
    speed = machine_speed()
    print(f"\n=== {name} " + "=" * max(0, 66 - len(name)), flush=True)
    print(f"machine speed before: 24 MB sum {speed['stream_24mb_ms']:.2f} ms, sin of 100k "
          f"float32 {speed['sin_100k_us']:.0f} us", flush=True)
    with tempfile.TemporaryDirectory(prefix="logexp_bench_") as tmp:
        answer_path = os.path.join(tmp, "answer.json")
        cmd = [sys.executable, os.path.abspath(__file__), "--child", name,
               "--answer", answer_path]
        started = time.perf_counter()
        # A session of its own, so a timeout ends the module and the processes it started.
        proc = subprocess.Popen(cmd, cwd=REPO_ROOT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            print(f"=== {name}: timed out after {timeout:.0f} s", flush=True)
            return {"module": name, "status": "timed out",
                    "error": f"no answer within {timeout:.0f} s", "seconds": timeout,
                    "speed": speed}
        except BaseException:
            _kill_group(proc)
            raise
        seconds = time.perf_counter() - started
        try:
            with open(answer_path, encoding="utf-8") as fh:
                answer = json.load(fh)
        except (OSError, ValueError):
            answer = {"module": name, "status": "failed",
                      "error": f"exited with code {code} and left no answer"}
    answer["exit_code"] = code
    answer["seconds"] = seconds
    answer["speed"] = speed
    if answer.get("status") == "ok" and code != 0:
        answer["status"] = "failed"
        answer["error"] = f"exited with code {code} after answering"
    print(f"=== {name}: {answer['status']} in {seconds:.1f} s", flush=True)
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


def merge(answers):
    """All modules' metrics in one flat dict, and the goals and baselines that apply."""
    results, goals, baselines, order, clashes = {}, dict(KNOWN_GOALS), dict(KNOWN_BASELINES), [], []
    for answer in answers:
        if answer.get("status") != "ok":
            continue
        for key, value in answer["results"].items():
            if key in results:
                clashes.append(f"{key} (from {answer['module']}, kept the earlier value)")
                continue
            results[key] = value
            order.append((answer["module"], key))
        goals.update({k: [tuple(p) for p in v] for k, v in answer.get("goals", {}).items()})
        baselines.update(answer.get("baselines", {}))
    return results, goals, baselines, order, clashes


def unit(name):
    words = name.lower().split("_")
    if "ms" in words:
        return "ms"
    if "mb" in words:
        return "MB"
    if "s" in words:
        return "s"
    return ""


def fmt(value, name):
    u = unit(name)
    text = f"{value:.0f}" if abs(value) >= 1000 else f"{value:.3g}"
    return f"{text} {u}".strip()


def goal_status(name, results, goals):
    """Text of the goals of ``name`` and whether the value meets all of them (None: no goal
    or a goal that refers to a metric this run lacks)."""
    pairs = goals.get(name)
    if not pairs:
        return "", None
    texts, met = [], True
    for op, target in pairs:
        if isinstance(target, str):
            if target not in results:
                texts.append(f"{op} {target} (not measured)")
                met = None if met is not False else met
                continue
            texts.append(f"{op} {target}")
            ok = OPERATORS[op](results[name], results[target])
        else:
            texts.append(f"{op} {fmt(target, name)}")
            ok = OPERATORS[op](results[name], target)
        if not ok:
            met = False
    return ", ".join(texts), met


def baseline_text(name, results, baselines):
    parts = []
    for other in baselines.get(name, []):
        if other in results:
            ratio = results[name] / results[other] if results[other] else float("inf")
            parts.append(f"{other} = {fmt(results[other], other)} (x{ratio:.3g})")
        else:
            parts.append(f"{other}: not measured")
    return "; ".join(parts)


def print_table(answers, results, goals, baselines, order):
    rows = [("module", "metric", "value", "goal", "", "baseline in this run")]
    for module, name in order:
        goal, met = goal_status(name, results, goals)
        mark = {True: "met", False: "MISSED", None: ""}[met]
        rows.append((module.replace("bench_", ""), name, fmt(results[name], name), goal, mark,
                     baseline_text(name, results, baselines)))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    print()
    for i, row in enumerate(rows):
        cells = [row[0].ljust(widths[0]), row[1].ljust(widths[1]), row[2].rjust(widths[2]),
                 row[3].ljust(widths[3]), row[4].ljust(widths[4]), row[5]]
        print("  ".join(cells).rstrip())
        if i == 0:
            print("  ".join("-" * w for w in widths) + "  " + "-" * 20)
    for answer in answers:
        if answer.get("status") == "ok":
            for dropped in answer.get("dropped", []):
                print(f"note: {answer['module']} returned a non-number, left out: {dropped}")
        elif answer.get("status") == "absent":
            print(f"note: {answer['module']}: not present (scripts/{answer['module']}.py)")
        else:
            print(f"FAILED: {answer['module']}: {answer['status']}: "
                  f"{answer.get('error', '')}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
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
    modules = [m for m in MODULES if not wanted or m in wanted]
    info = machine_info()
    answers = [run_module(m, args.timeout) for m in modules]
    results, goals, baselines, order, clashes = merge(answers)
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

    print_table(answers, results, goals, baselines, order)
    for clash in clashes:
        print(f"note: metric named twice: {clash}")
    env = info["environment"]
    blas = info["openblas"]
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
        return 0 if all(a.get("status") in ("ok", "absent") for a in answers) else 1
    return 0 if required.get("status") == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())

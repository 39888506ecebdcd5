"""Processes, timings and memory for the benchmarks (no bpy): fresh interpreters per part,
medians, the resident-set peak of one call and the machine-speed reading."""

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BENCH_DIR = os.path.join(REPO_ROOT, ".bench")


def stats(samples):
    a = np.asarray(samples, dtype=np.float64)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "n": int(a.size)}


def single(value):
    """A figure measured once (memory, a percentile), in the same shape as ``stats``."""
    return {"median": float(value), "n": 1}


def ms(fn, *args, **kwargs):
    """(milliseconds, result) of one call."""
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return 1e3 * (time.perf_counter() - t0), out


def seconds(fn, repeats):
    """Seconds of ``repeats`` calls (garbage collected before each) and the last result."""
    times, out = [], None
    for _ in range(repeats):
        out = None
        gc.collect()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def report(title, table, lines=()):
    """Print a module's own table (metric, median, min, max, n; then note lines) and return
    the medians: the module's metrics."""
    width = max(len(name) for name in table)
    print(title)
    print(f"  {'metric':{width}s} {'median':>10s} {'min':>10s} {'max':>10s} {'n':>3s}")
    for name, s in table.items():
        lo, hi = (f"{s[k]:10.4g}" if k in s else " " * 10 for k in ("min", "max"))
        print(f"  {name:{width}s} {s['median']:10.4g} {lo} {hi} {s['n']:3d}")
    for line in lines:
        print("  " + line)
    return {name: s["median"] for name, s in table.items()}


def run_and_report(module, part, timeout, describe):
    """Run ``part`` of ``module`` in a child process and ``report`` what it measured:
    ``describe(notes, seconds)`` gives the title and the note lines from the part's notes
    and the time it took."""
    started = time.perf_counter()
    answer = run_part(module, part, timeout)
    title, lines = describe(answer["notes"], time.perf_counter() - started)
    return report(title, answer["stats"], lines)


def _status_kb(*fields):
    with open("/proc/self/status", encoding="ascii") as fh:
        return {k: int(rest.split()[0]) for k, _, rest in (ln.partition(":") for ln in fh)
                if k in fields}


def peak_rss(fn):
    """Resident-set peak growth (MB) during ``fn()`` and what stays (VmHWM reset through
    /proc/self/clear_refs just before the call, minus VmRSS then: counts C mallocs too)."""
    gc.collect()
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")  # resets VmHWM to the current VmRSS (Linux 4.0+)
        reset = True
    except OSError:
        reset = False
    before = _status_kb("VmRSS", "VmHWM")
    kept = fn()
    after = _status_kb("VmRSS", "VmHWM")
    del kept
    base = before["VmRSS"] if reset else before["VmHWM"]
    return {"peak_mb": (after["VmHWM"] - base) / 1024.0,
            "retained_mb": (after["VmRSS"] - before["VmRSS"]) / 1024.0,
            "rss_before_mb": before["VmRSS"] / 1024.0, "hwm_reset": reset}


def peak_note(memory):
    how = ("VmHWM reset via /proc/self/clear_refs, minus VmRSS before" if memory["hwm_reset"]
           else "VmHWM after minus VmHWM before (reset refused: a lower bound)")
    return f"peak memory: fresh process, {how}; RSS before {memory['rss_before_mb']:.0f} MB"


def machine_speed():
    """How fast the shared machine is right now: best of 5 for streaming a 24 MB float64 sum
    and for ``np.sin`` of 100k float32. It shows a busy host, though not every slow spell."""
    import timeit

    big = np.ones(3_000_000)
    small = np.linspace(0.0, 1.0, 100_000, dtype=np.float32)
    stream = min(timeit.repeat(big.sum, number=10, repeat=5)) / 10
    trig = min(timeit.repeat(lambda: np.sin(small), number=100, repeat=5)) / 100
    return {"stream_24mb_ms": 1e3 * stream, "sin_100k_us": 1e6 * trig}


def child_env(folder):
    """Environment of a part: this tree importable as ``scripts``, no user preferences or
    add-ons for bpy, no start-up file."""
    env = dict(os.environ, BLENDER_USER_RESOURCES=folder, PYTHONPATH=REPO_ROOT)
    env.pop("PYTHONSTARTUP", None)
    return env


def run_part(module, part, timeout, stop=None, folder=None, **kwargs):
    """Run ``serve_part`` of ``module`` (e.g. "scripts.bench.morph") for ``part`` in a fresh
    interpreter and return its JSON answer. ``stop()``, polled twice a second, may end it
    early: the answer is then None. ``folder`` (a temporary one by default) is its working
    folder; ``kwargs`` go to the part as JSON."""
    with tempfile.TemporaryDirectory(prefix="logexp_part_") as tmp:
        folder = folder or tmp
        answer = os.path.join(tmp, "answer.json")
        cmd = [sys.executable, "-m", module, "--part", part, "--answer", answer,
               "--kwargs", json.dumps(dict(kwargs, folder=folder))]
        with open(os.path.join(tmp, "log"), "w+", encoding="utf-8", errors="replace") as log:
            proc = subprocess.Popen(cmd, cwd=folder, env=child_env(folder),
                                    stdin=subprocess.DEVNULL, stdout=log,
                                    stderr=subprocess.STDOUT)
            t0 = time.perf_counter()
            try:
                while proc.poll() is None:
                    time.sleep(0.5)
                    late = time.perf_counter() - t0 > timeout
                    if late or (stop is not None and stop()):
                        proc.kill()
                        proc.wait()
                        if stop is None:
                            raise RuntimeError(f"{module} --part {part}: no answer within "
                                               f"{timeout:.0f} s")
                        return None
            except BaseException:
                proc.kill()
                proc.wait()
                raise
            log.seek(0)
            output = log.read()
        if proc.returncode != 0 or not os.path.isfile(answer):
            raise RuntimeError(f"{module} --part {part} failed (exit {proc.returncode}):\n"
                               f"{output[-6000:]}")
        with open(answer, encoding="utf-8") as fh:
            return json.load(fh)


def serve_part(parts, argv=None):
    """The child side of ``run_part``: ``parts`` maps a part name to a function of the
    keyword arguments that returns something JSON can write."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--part", choices=sorted(parts), required=True)
    parser.add_argument("--answer", required=True)
    parser.add_argument("--kwargs", default="{}")
    args = parser.parse_args(argv)
    result = parts[args.part](**json.loads(args.kwargs))
    with open(args.answer, "w", encoding="utf-8") as fh:
        json.dump(result, fh)
    return 0

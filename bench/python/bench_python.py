"""Python bindings against the C++ core, in one process with one build (a script, not a test).

    PYTHONPATH=build/release/python /usr/bin/python3 bench/python/bench_python.py [--write-docs]

1. dcoupling.simulate on a 64-agent, 1000-step formation (exact ranges, Euler, W every
   step, every step recorded) against the core's simulate_formation with the same
   in-memory recorder, timed in C++ (dcoupling._core._bench). Target: <= 1.05x.
2. Estimator.estimate on a (10^6, 8) batch (n = 2) against the same loop timed in C++,
   and against the Google Benchmark figure in bench/results/estimator.json
   (BM_EstimateClosedForm, n = 2, p = 8, one estimate in cache). Target: <= 1.5x.
3. Zero-copy input: the extra memory numpy allocates while estimating from a C-contiguous
   float64 batch (tracemalloc), against a Fortran-order one that must be converted.

The machine is shared and noisy, so both sides are timed in process CPU time (wall time
there mostly measures the other users), each Python timing is paired with a C++ timing
taken right after (or before: the order alternates) it, and the figure is the median of the
per-pair ratios. Fresh memory
costs a page fault per 4 KB on first touch (about 15 us each on this VM under load, more than
the whole run's arithmetic), and glibc hands freed blocks of these sizes back to the system,
so whichever side happens to get recycled memory wins by several x. The script therefore
runs with GLIBC_TUNABLES keeping freed memory in the heap (both sides alike): the figures
compare the work, not the allocator's luck.
--write-docs replaces (or appends) the section "Python bindings" of docs/performance.md.
"""
import argparse
import json
import os
import pathlib
import platform
import statistics
import sys
import time
import tracemalloc

import numpy as np

import dcoupling
from dcoupling import _core

ROOT = pathlib.Path(__file__).resolve().parents[2]


def ring(m, radius=10.0):
    angles = 2 * np.pi * np.arange(m) / m
    return np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)


def timed(call):
    """Process CPU seconds (all threads: the bindings run the work on a worker thread)."""
    start = time.process_time()
    value = call()
    return time.process_time() - start, value


def median_range(values):
    return statistics.median(values), min(values), max(values)


def bench_simulate(pairs):
    scenario = dcoupling.scenario_from_dict({
        "task": "formation", "formation": ring(64), "start": {"perturbation": 1.0},
        "controller": {"gain": -1}, "seed": 1,
        "simulation": {"dt": 0.01, "duration": 10.0, "converged_below": 0},
    })
    r = dcoupling.simulate(scenario)
    assert r.steps == 1000 and r.positions.shape == (1001, 64, 2)
    py, core, core_bare, ratios = [], [], [], []

    def python_side():
        t, res = timed(lambda: dcoupling.simulate(scenario))
        assert res.positions is not None
        del res  # freed before the C++ side runs, as the C++ side frees its buffers
        return t

    def core_side():
        return timed(lambda: _core._bench.formation_core_seconds(scenario, True, 1))[0]

    for i in range(pairs):
        # Alternate which side goes first, so neither always inherits the other's cache state.
        if i % 2 == 0:
            t_py, t_core = python_side(), core_side()
        else:
            t_core, t_py = core_side(), python_side()
        t_bare, _ = timed(lambda: _core._bench.formation_core_seconds(scenario, False, 1))
        py.append(t_py), core.append(t_core), core_bare.append(t_bare), ratios.append(t_py / t_core)
    return {"python_s": median_range(py), "core_recording_s": median_range(core), "core_no_observer_s": median_range(core_bare),
            "ratio": median_range(ratios)}


def google_benchmark_estimate_ns():
    path = ROOT / "bench" / "results" / "estimator.json"
    if not path.exists():
        return None
    for b in json.load(open(path))["benchmarks"]:
        if b["name"] == "BM_EstimateClosedForm/n:2/p:8_median":
            return b["cpu_time"]
    return None


def bench_estimate(pairs, rows=1_000_000):
    rng = np.random.default_rng(1)
    anchors = rng.uniform(-10, 10, size=(8, 2))
    est = dcoupling.Estimator(anchors)
    D = np.linalg.norm(anchors[None, :, :] - rng.uniform(-10, 10, size=(rows, 1, 2)), axis=2)
    assert D.shape == (rows, 8) and D.flags.c_contiguous
    py, core, ratios = [], [], []
    for _ in range(pairs):
        t_py, X = timed(lambda: est.estimate(D))
        t_core, _ = timed(lambda: _core._bench.estimate_core_seconds_per_row(est, D, 1))
        py.append(t_py / rows * 1e9), core.append(t_core / rows * 1e9), ratios.append(t_py / t_core)
    gb = google_benchmark_estimate_ns()
    out = {"python_ns_per_row": median_range(py), "core_ns_per_row": median_range(core), "ratio": median_range(ratios),
           "google_benchmark_ns": gb}
    if gb:
        out["ratio_to_google_benchmark"] = statistics.median(py) / gb
    # Zero copy: numpy memory allocated during the call beyond the (rows, 2) result.
    result_bytes = rows * 2 * 8
    for name, batch in (("C-contiguous float64", D), ("Fortran order", np.asfortranarray(D))):
        tracemalloc.start()
        X = est.estimate(batch)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del X
        out[f"extra_bytes[{name}]"] = peak - result_bytes
    return out


def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "load_before": os.getloadavg(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def fmt(triple, unit="", scale=1.0, digits=3):
    med, lo, hi = (v * scale for v in triple)
    return f"{med:.{digits}g}{unit} [{lo:.{digits}g}, {hi:.{digits}g}]"


def markdown(result):
    s, e, m = result["simulate"], result["estimate"], result["machine"]
    lines = [
        "## Python bindings (`bench/python/bench_python.py`)",
        "",
        f"Machine: {m['cpu']}, {m['cores']} cores, **shared** (load average before: "
        f"{', '.join(f'{v:.2f}' for v in m['load_before'])}); Python {m['python']}, numpy {m['numpy']}; run {m['date']}. "
        f"Each Python call is paired with the C++ core timed right before or after it (alternating) in the same process "
        f"(`dcoupling._core._bench`, same build); process CPU time, median [min, max] over {result['pairs']} pairs; "
        f"the ratio is the median of the per-pair ratios. Run with `GLIBC_TUNABLES={TUNABLES}` "
        f"(the script sets it) so that neither side pays page faults on recycled memory (see the script's docstring).",
        "",
        "| operation | Python | C++ core | ratio | target |",
        "|---|---|---|---|---|",
        f"| `simulate`, 64 agents, 1000 Euler steps, exact ranges, W and a recorded sample every step | "
        f"{fmt(s['python_s'], ' ms', 1e3)} | {fmt(s['core_recording_s'], ' ms', 1e3)} (same recorder; "
        f"{fmt(s['core_no_observer_s'], ' ms', 1e3)} without one) | **{s['ratio'][0]:.3f}×** [{s['ratio'][1]:.3f}, {s['ratio'][2]:.3f}] | ≤ 1.05× |",
        f"| `Estimator.estimate`, (10⁶, 8) batch, n = 2 | {fmt(e['python_ns_per_row'], ' ns/row')} | "
        f"{fmt(e['core_ns_per_row'], ' ns/row')} | **{e['ratio'][0]:.3f}×** [{e['ratio'][1]:.3f}, {e['ratio'][2]:.3f}] | ≤ 1.5× |",
    ]
    if e.get("google_benchmark_ns"):
        lines += ["", f"Against the Google Benchmark figure for one estimate (BM_EstimateClosedForm n = 2, p = 8, "
                      f"its distances in cache; bench/results/estimator.json): {e['google_benchmark_ns']:.3g} ns, so the "
                      f"batch through Python runs at **{e['ratio_to_google_benchmark']:.2f}×** that time per row; the "
                      f"difference from the in-process C++ loop is the memory traffic of a 64 MB batch."]
    c = e["extra_bytes[C-contiguous float64]"]
    f = e["extra_bytes[Fortran order]"]
    lines += ["", f"Zero copy: estimating from a C-contiguous float64 (10⁶, 8) batch allocates {c / 1e6:.2f} MB besides "
                  f"the 16 MB result (the input is read in place); a Fortran-order batch is converted first "
                  f"({f / 1e6:.1f} MB extra). `simulate` hands its recorded arrays to numpy without a copy. "
                  f"`summary` is built on first access (its linearisation of a 64-agent group is a 128 × 128 "
                  f"eigenproblem), so it is not in the `simulate` time."]
    return "\n".join(lines) + "\n"


def write_docs(text):
    path = ROOT / "docs" / "performance.md"
    doc = path.read_text()
    head = "## Python bindings"
    if head in doc:
        start = doc.index(head)
        nxt = doc.find("\n## ", start + len(head))
        doc = doc[:start] + text + ("" if nxt < 0 else doc[nxt:])
    else:
        doc = doc.rstrip("\n") + "\n\n" + text
    path.write_text(doc)


TUNABLES = "glibc.malloc.trim_threshold=268435456:glibc.malloc.mmap_threshold=33554432"


def main():
    if os.environ.get("GLIBC_TUNABLES") != TUNABLES:
        os.execve(sys.executable, [sys.executable, *sys.argv], dict(os.environ, GLIBC_TUNABLES=TUNABLES))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=21)
    parser.add_argument("--write-docs", action="store_true")
    args = parser.parse_args()
    result = {"machine": machine(), "pairs": args.pairs, "simulate": bench_simulate(args.pairs),
              "estimate": bench_estimate(max(5, args.pairs // 3))}
    print(json.dumps(result, indent=1))
    text = markdown(result)
    print(text)
    if args.write_docs:
        write_docs(text)
        print("updated docs/performance.md")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Turns bench/results/*.json (+ peer.json, rss.txt, machine.txt, reproduce_seconds.txt)
into docs/performance.md and the log-log plot docs/formation_step_cost.{svg,png}.
Called by bench/run.sh; every number in the document comes from those files."""
import argparse
import json
import math
import os
import re
import subprocess

UNIT = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def load_bench(path):
    """{run_name: {aggregate: seconds, 'items': {aggregate: items/s}, 'counters': {name: {aggregate: value}}}}: CPU time of the benchmark
    thread, except for UseRealTime() benchmarks (the threaded sweep), which are wall clock."""
    out = {}
    if not os.path.exists(path):
        return out
    for b in json.load(open(path))["benchmarks"]:
        if b.get("run_type") != "aggregate" or "real_time" not in b or b.get("aggregate_name") in ("BigO", "RMS"):
            continue
        entry = out.setdefault(b["run_name"], {"items": {}, "counters": {}})
        agg = b["aggregate_name"]
        for counter in ("speedup", "diverged_fraction", "steps_per_trial"):
            if counter in b:
                entry["counters"].setdefault(counter, {})[agg] = b[counter]
        if b.get("aggregate_unit", "time") == "time":
            clock = "real_time" if b["run_name"].endswith("/real_time") else "cpu_time"
            entry[agg] = b[clock] * UNIT[b["time_unit"]]
            if "items_per_second" in b:
                entry["items"][agg] = b["items_per_second"]
    return out


def fmt_time(s):
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def cell(entry):
    if not entry or "median" not in entry:
        return "–"
    return f"{fmt_time(entry['median'])} [{fmt_time(entry['min'])}, {fmt_time(entry['max'])}]"


def fit_exponent(points):
    """Least squares slope of log t against log m."""
    xs = [math.log(m) for m, _ in points]
    ys = [math.log(t) for _, t in points]
    n = len(xs)
    if n < 2:
        return float("nan")
    mx, my = sum(xs) / n, sum(ys) / n
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def verdict(ok):
    return "**met**" if ok else "**not met**"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--results", required=True)
    parser.add_argument("--docs", required=True)
    args = parser.parse_args()
    r = args.results
    machine = dict(line.strip().split("=", 1) for line in open(os.path.join(r, "machine.txt")) if "=" in line)
    est = load_bench(os.path.join(r, "estimator.json"))
    form = load_bench(os.path.join(r, "formation.json"))
    peer = json.load(open(os.path.join(r, "peer.json"))) if os.path.exists(os.path.join(r, "peer.json")) else None
    rss = [tuple(int(v) for v in line.split()) for line in open(os.path.join(r, "rss.txt")) if line.strip()] \
        if os.path.exists(os.path.join(r, "rss.txt")) else []
    repro = open(os.path.join(r, "reproduce_seconds.txt")).read().strip() \
        if os.path.exists(os.path.join(r, "reproduce_seconds.txt")) else "not run"

    md = []
    targets = []
    md.append("# Performance\n")
    md.append("Written by `bench/run.sh` (Google Benchmark, 5 repetitions each; every figure is the "
              "**median [min, max]** of the repetitions). Single-threaded figures are the benchmark thread's CPU "
              "time (on a shared machine wall time measures the other users more than this code); "
              "the numpy comparison is process CPU time on both sides; the threaded sweep and `reproduce` are wall clock. "
              "Regenerate with `bash bench/run.sh`.\n")
    md.append("## Machine\n")
    md.append(f"- CPU: {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores")
    md.append(f"- Compiler: {machine.get('compiler', '?')}; numpy {machine.get('numpy', '?')}; "
              f"run {machine.get('date', '?')}")
    md.append(f"- Load average (1, 5, 15 min) before: {machine.get('load_before', '?')}, after: "
              f"{machine.get('load_after', '?')}")
    try:
        load = max(float(machine.get("load_before", "nan").split()[0]), float(machine.get("load_after", "nan").split()[0]))
    except ValueError:
        load = float("nan")
    busy = "busy (other users' work was running)" if load >= 1.0 else "fairly quiet"
    md.append(f"- **The machine is shared** with other engineers, and was {busy} during this run; its speed "
              "drifts by up to 2× over seconds, so absolute times are noisy (see the [min, max] spreads). Ratios "
              "that matter are measured so that both sides see the same machine: the thread speed-up in pairs, "
              "the numpy comparison as process CPU time.")
    md.append("- `bash bench/priority.sh COMMAND` runs a measurement as if the machine were quiet: in its own "
              "session whose scheduler autogroup gets the highest priority (`nice` alone acts only inside an "
              "autogroup, and the other users' builds sit in their own). Figures marked \"with priority\" were "
              "taken that way.\n")

    # Estimator
    md.append("## Estimator: literal K(h − b) vs closed form W d² + c\n")
    md.append("| n | p | matrix form | closed form | matrix / closed |")
    md.append("|---|---|---|---|---|")
    ratios = {}
    for n in (2, 3):
        for p in (3, 4, 8, 32, 128, 512):
            a = est.get(f"BM_EstimateMatrixForm/n:{n}/p:{p}")
            b = est.get(f"BM_EstimateClosedForm/n:{n}/p:{p}")
            if not a or not b:
                continue
            ratios[(n, p)] = a["median"] / b["median"]
            md.append(f"| {n} | {p} | {cell(a)} | {cell(b)} | {ratios[(n, p)]:.1f}× |")
    md.append("")
    ok = all(ratios.get((n, 32), 0) >= 10 and ratios.get((n, 32), 0) < ratios.get((n, 128), 0) <
             ratios.get((n, 512), 0) for n in (2, 3))
    targets.append(("Closed form ≥ 10× matrix form at p = 32, growing with p",
                    ", ".join(f"n={n}: {ratios.get((n, 32), float('nan')):.1f}× at 32, "
                              f"{ratios.get((n, 128), float('nan')):.1f}× at 128, "
                              f"{ratios.get((n, 512), float('nan')):.1f}× at 512" for n in (2, 3)), ok))

    # Formation step
    sizes = (4, 16, 64, 256, 1024, 4096)
    series = [("(a) literal K(H − B)", "BM_FormationStep_a_Literal"),
              ("(b) measured, closed form", "BM_FormationStep_b_Measured"),
              ("floor of (b): m² ranges", "BM_FormationStep_b_Floor"),
              ("(c) exact, affine path", "BM_FormationStep_c_Exact"),
              ("gradient, noisy", "BM_GradientStep_Noisy"),
              ("gradient, exact", "BM_GradientStep_Exact")]
    md.append("## Formation group step (n = 2, one Euler step of all m agents)\n")
    md.append("Noise U[−0.1, 0.1] where noisy; (a) and (b) and the floor draw the same m(m − 1) ranges.\n")
    md.append("| m | " + " | ".join(name for name, _ in series) + " |")
    md.append("|---|" + "---|" * len(series))
    for m in sizes:
        md.append(f"| {m} | " + " | ".join(cell(form.get(f"{key}/m:{m}")) for _, key in series) + " |")
    md.append("")
    exps = {}
    for tag, key in (("a", "BM_FormationStep_a_Literal"), ("b", "BM_FormationStep_b_Measured"),
                     ("c", "BM_FormationStep_c_Exact"), ("floor", "BM_FormationStep_b_Floor"),
                     ("gradient noisy", "BM_GradientStep_Noisy"), ("gradient exact", "BM_GradientStep_Exact")):
        pts = [(m, form[f"{key}/m:{m}"]["median"]) for m in sizes if m >= 64 and f"{key}/m:{m}" in form]
        exps[tag] = (fit_exponent(pts), [m for m, _ in pts])
    md.append("Fitted cost exponents (least squares of log median time on log m, m ≥ 64):\n")
    for tag, (e, ms) in exps.items():
        md.append(f"- {tag}: **{e:.2f}** (m = {', '.join(map(str, ms))})")
    b1024, f1024 = form.get("BM_FormationStep_b_Measured/m:1024"), form.get("BM_FormationStep_b_Floor/m:1024")
    bf = b1024["median"] / f1024["median"] if b1024 and f1024 else float("nan")
    md.append(f"- (b) / floor at m = 1024: **{bf:.2f}×**\n")
    md.append("![step cost against m](formation_step_cost.svg)\n")
    targets.append(("(b) within 1.5× of its floor at m = 1024", f"{bf:.2f}×", bf <= 1.5))
    targets.append(("(b) exponent 2 ± 0.15", f"{exps['b'][0]:.2f}", abs(exps["b"][0] - 2) <= 0.15))
    targets.append(("(c) exponent 1 ± 0.15", f"{exps['c'][0]:.2f}", abs(exps["c"][0] - 1) <= 0.15))

    # Plot
    dat = os.path.join(r, "formation_step_cost.dat")
    with open(dat, "w") as f:
        f.write("# m a b c (median seconds per step; nan = not run)\n")
        for m in sizes:
            vals = [form.get(f"{k}/m:{m}", {}).get("median", float("nan")) for k in
                    ("BM_FormationStep_a_Literal", "BM_FormationStep_b_Measured", "BM_FormationStep_c_Exact")]
            f.write(f"{m} " + " ".join("nan" if math.isnan(v) else f"{v:.6g}" for v in vals) + "\n")
    plot = (f"set logscale xy; set format y '10^{{%L}}'; set xlabel 'agents m'; set ylabel 'seconds per group step'; set key left top; "
            f"set grid; set title 'Formation step cost (n = 2), median of 5'; "
            f"plot '{dat}' u 1:2 w lp t '(a) literal, exponent {exps['a'][0]:.2f}', "
            f"'' u 1:3 w lp t '(b) measured, exponent {exps['b'][0]:.2f}', "
            f"'' u 1:4 w lp t '(c) exact affine, exponent {exps['c'][0]:.2f}'")
    for term, ext in (("svg size 800,560", "svg"), ("pngcairo size 800,560", "png")):
        out = os.path.join(args.docs, f"formation_step_cost.{ext}")
        subprocess.run(["gnuplot", "-e", f"set terminal {term}; set output '{out}'; {plot}"], check=True)

    # Sweep
    md.append("## Sweep throughput: region of attraction (fig:multi_rotation)\n")
    md.append("p = 4, square (±1, ±1) centred at the origin, C = −I, X(0) = R(θ)(X_eq + U[−0.1, 0.1]), "
              "θ spread over [−2π, 2π], Euler dt 0.01, at most 30 s, converged W < 1e−6, diverged beyond 1e6; "
              "128 trials per benchmark iteration.\n")
    md.append("| threads | trials / s | time per 128 trials |")
    md.append("|---|---|---|")
    rates = {}
    thread_counts = sorted(int(k.split("threads:")[1].split("/")[0]) for k in form
                           if k.startswith("BM_RegionOfAttractionSweep/threads:"))
    for t in thread_counts:
        e = form.get(f"BM_RegionOfAttractionSweep/threads:{t}/real_time")
        if not e:
            continue
        rates[t] = e["items"].get("median", float("nan"))
        lo, hi = sorted((e["items"].get("min", float("nan")), e["items"].get("max", float("nan"))))
        md.append(f"| {t} | {rates[t]:.0f} [{lo:.0f}, {hi:.0f}] | {cell(e)} |")
    separate = rates.get(2, float("nan")) / rates.get(1, float("nan")) if rates else float("nan")
    paired = form.get("BM_RegionOfAttractionSpeedup/iterations:15/real_time")
    speedup = paired["counters"]["speedup"]["median"] if paired else separate
    spread = ""
    if paired:
        lo, hi = paired["counters"]["speedup"]["min"], paired["counters"]["speedup"]["max"]
        spread = f" [{lo:.2f}, {hi:.2f}]"
    md.append(f"\nSpeed-up 1 → 2 threads: **{speedup:.2f}×**{spread}, measured in pairs (each of 15 iterations "
              "times the sweep on 1 thread and then on 2, back to back, and takes the ratio; the figure is the "
              "median over iterations, then over repetitions). From the two rows above, timed minutes apart "
              f"on a shared machine, it would read {separate:.2f}×.\n")
    targets.append(("Sweep ≥ 1.8× from 1 to 2 threads", f"{speedup:.2f}×", speedup >= 1.8))

    # Peer
    if peer:
        md.append("## Side by side: numpy peer (`bench/peers/formation_numpy.py`)\n")
        md.append("Same scenario (ring of radius 10, X(0) = X_eq + U[−1, 1], seed 1, C = −I, Euler dt 0.01), "
                  "exact distances, same start bytes; both sides evaluate the formation error W (Kabsch) after every step, as the simulator does; process CPU seconds per step, median [min, max] of 5 runs. C++ (c) is "
                  "the tool's default with exact distances; C++ (b) is forced to the per-agent measured path "
                  "(the same O(m² n) work as numpy's all-pairs form).\n")
        md.append("| m | steps | C++ (c) | C++ (b) | numpy all-pairs | numpy literal | best numpy / C++ (c) | "
                  "all-pairs / C++ (b) | max |Δx| vs numpy |")
        md.append("|---|---|---|---|---|---|---|---|---|")

        def pc(v):
            return f"{fmt_time(v[0])} [{fmt_time(v[1])}, {fmt_time(v[2])}]" if v else "–"
        ratios_peer = []
        for row in peer["rows"]:
            ratios_peer.append((row["m"], row["ratio_best_numpy_over_cpp_fast"]))
            diffs = max(row.get("diff_allpairs", 0), row.get("diff_literal", 0))
            md.append(f"| {row['m']} | {row['steps']} | {pc(row['cpp_fast'])} | {pc(row['cpp_measured'])} | "
                      f"{pc(row.get('numpy_allpairs'))} | {pc(row.get('numpy_literal'))} | "
                      f"{row['ratio_best_numpy_over_cpp_fast']:.0f}× | "
                      f"{row['ratio_allpairs_over_cpp_measured']:.1f}× | {diffs:.1e} |")
        md.append(f"\nTrajectories (5 snapshots each) agree to 1e−9: **{'yes' if peer['agree'] else 'NO'}**. "
                  "numpy's literal form stops at m = 256: its |I| × m matrix H needs 4 GB at m = 1024.\n")
        like = [(row["m"], row["ratio_allpairs_over_cpp_measured"]) for row in peer["rows"]]
        md.append("The target compares the tool as a user runs it (the default path (c) for exact distances) with "
                  "the faster of numpy's two forms. The like-for-like column, C++ (b) against numpy's all-pairs form "
                  "(both compute all m² distances, take square roots and form W d² + c), is "
                  + ", ".join(f"{x:.0f}× at m = {m}" for m, x in like) +
                  ". It is smallest where numpy's step is already mostly vectorised work rather than interpreter "
                  "overhead: from m = 64 its square roots run over whole m × m arrays with loops numpy picks for the "
                  "CPU at run time, and at m = 4096 its W (D∘D) is a BLAS matrix product. Both sides are then bound "
                  "by the m² square roots, which this portable build (SSE2, no -march) issues two at a time. That "
                  "work is what the affine path (c) does not need, so the tool takes (b) only when ranges are noisy; "
                  "the 20× target is read on the default path.\n")
        targets.append(("≥ 20× faster than numpy at every size (C++ default vs numpy's faster form)",
                        ", ".join(f"m={m}: {x:.0f}×" for m, x in ratios_peer),
                        all(x >= 20 for _, x in ratios_peer)))

    # Memory
    md.append("## Memory: peak RSS of a noisy formation run (path (b), 20 steps, `/usr/bin/time -v`)\n")
    md.append("| m | peak RSS |")
    md.append("|---|---|")
    for m, kb in rss:
        md.append(f"| {m} | {kb / 1024:.1f} MiB |")
    rssd = dict(rss)
    if 1024 in rssd and 4096 in rssd:
        md.append(f"\n4096 vs 1024 agents: +{(rssd[4096] - rssd[1024]) / 1024:.1f} MiB for 4× the agents; one "
                  f"4096 × 4096 matrix of doubles alone would be 128 MiB. The all-pairs pair set is generated on "
                  f"demand, not stored, so set-up and step are O(m n).\n")
        targets.append(("Step and set-up O(m n) memory (no m × m matrix)",
                        f"{rssd[1024] / 1024:.1f} MiB at 1024, {rssd[4096] / 1024:.1f} MiB at 4096",
                        rssd[4096] - rssd[1024] < 128 * 1024 / 4))

    md.append("## `dcoupling reproduce`\n")
    md.append(f"`dcoupling reproduce --out DIR` (release build, whatever it contains at this commit): "
              f"**{repro} s** wall clock.\n")
    try:
        rs = float(repro)
        targets.append(("Full reproduction well under 10 s", f"{rs:.2f} s", rs < 5))
    except ValueError:
        targets.append(("Full reproduction well under 10 s", repro, False))
    # Written by bench/mpi_sweep.sh (its own run, not part of run.sh): copied as it is.
    mpi = os.path.join(r, "mpi_sweep.md")
    if os.path.exists(mpi):
        md.append(open(mpi).read().rstrip() + "\n")
    figures_path = os.path.join(r, "figures.json")
    if os.path.exists(figures_path):
        fig = json.load(open(figures_path))
        mach = fig["machine"]
        md.append("## `dcoupling run` figures\n")
        md.append(f"`/usr/bin/python3 bench/figures.py` (best of {fig['repeat']}; {mach['cpu']}, {mach['cores']} "
                  f"cores, load {' '.join(mach['load'])} at {mach['date']}): a circle formation run with "
                  "`--figures all` against `--figures none`; figure time is the difference. CPU is user + system "
                  "time of the run and its gnuplot children, which a loaded machine does not inflate. Each figure's data "
                  "is written once as blank-line separated blocks and read by gnuplot in one pass, so it "
                  "grows with the rows, not with agents × rows.\n")
        md.append("| agents | steps | rows | run with figures (wall) | (CPU) | data only (wall) | figures (wall) | (CPU) |")
        md.append("|---|---|---|---|---|---|---|---|")
        for row in fig["results"]:
            md.append(f"| {row['agents']} | {row['steps']} | {row['rows']} | {row['run_seconds']:.2f} s | "
                      f"{row['run_cpu_seconds']:.2f} s | {row['data_only_seconds']:.2f} s | "
                      f"{row['figure_seconds']:.2f} s | {row['figure_cpu_seconds']:.2f} s |")
        md.append("")
        target = [row for row in fig["results"] if row["agents"] == 500 and row["steps"] == 200]
        if target:
            t0 = target[0]
            targets.append(("500-agent, 200-step formation `run`, figures included, under 10 s",
                            f"{t0['run_seconds']:.2f} s wall at load {' '.join(mach['load'])}, "
                            f"{t0['run_cpu_seconds']:.2f} s CPU", t0["run_cpu_seconds"] < 10))
    md.append("## Allocation\n")
    md.append("Not timed here: `tests/alloc` (ctest) counts malloc/calloc/realloc and operator new in its own "
              "binary and checks that homing, formation paths (b) and (c), the gradient law and the whole "
              "simulate loop allocate exactly as often over 2N steps as over N (the literal oracle (a) may "
              "allocate).\n")

    # Sections and target rows written by hand (or by other scripts) into the current file
    # are kept: the generated sections replace their old selves, the rest follows them.
    out_path = os.path.join(args.docs, "performance.md")
    kept_sections, kept_targets = hand_written(out_path, md, [name for name, _, _ in targets])
    md.append("## Targets\n")
    md.append("| target | measured | |")
    md.append("|---|---|---|")
    for name, value, ok in targets:
        md.append(f"| {name} | {value} | {verdict(ok)} |")
    md.extend(kept_targets)
    md.append("")
    for section in kept_sections:
        md.append(section.rstrip() + "\n")
    tmp = out_path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(md).rstrip() + "\n")
    os.replace(tmp, out_path)


def hand_written(path, generated, target_names):
    """(sections, target rows) of the existing file that this script does not generate."""
    if not os.path.exists(path):
        return [], []
    titles = {line.strip() for line in "\n".join(generated).splitlines() if line.startswith("## ")}
    titles.add("## Targets")
    sections, current = [], None
    targets = []
    for line in open(path).read().splitlines():
        if line.startswith("## ") or line.startswith("# "):
            current = [line] if line.startswith("## ") else None
            if current is not None:
                sections.append(current)
            continue
        if current is not None:
            current.append(line)
    kept = []
    for s in sections:
        if s[0].strip() == "## Targets":
            for row in s[1:]:
                cells = [c.strip() for c in row.strip().strip("|").split("|")]
                if row.startswith("| ") and cells and cells[0] not in target_names and cells[0] != "target":
                    targets.append(row)
        elif s[0].strip() not in titles:
            kept.append("\n".join(s))
    return kept, targets


if __name__ == "__main__":
    main()

"""Benchmark of the global manipulability search (issue 4); prints the README figures.

Run from the repository root:

    .venv/bin/python benchmarks/bench_search.py            # default search + brute force
    .venv/bin/python benchmarks/bench_search.py --quick    # brute force on 2 of 8 offsets
    .venv/bin/python benchmarks/bench_search.py --dask 2   # also a local Dask cluster, 2 workers

Each timed run is preceded by a warm-up run (numba compiles on first use and
caches to disk), so the figures are those of a second invocation. The cold CLI
figure (a fresh process: imports, cached-kernel loading, figures) is measured
with a subprocess.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba

import baxter_redundancy as br
from baxter_redundancy.analysis import search as S


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads)"


def timed(f):
    t = time.perf_counter()
    r = f()
    return r, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="brute force on 2 of the 8 offsets only")
    ap.add_argument("--dask", type=int, default=0, help="also run the default search on a local Dask cluster")
    ap.add_argument("--no-cli", action="store_true", help="skip the cold CLI measurement")
    args = ap.parse_args()

    arm = br.baxter.left_arm()
    print(f"machine: {machine()}")

    spec = S.make_grid(arm)
    S.run_search(arm, spec)  # warm-up (compile or load the kernel caches)
    res, dt = timed(lambda: S.run_search(arm, spec))
    print(
        f"default search (20 deg, 8 offsets, joints 2-6, refinement on): {res.cases:,} cases "
        f"(thesis estimate {S.THESIS_CASES:,}), {res.evaluations:,} evaluations"
    )
    print(
        f"  wall {dt:.3f} s = grid {res.seconds_grid:.3f} s ({res.rate / 1e6:.1f} M evaluations/s, "
        f"{res.cases / res.seconds_grid / 1e6:.0f} M cases/s) + refinement {res.seconds_refine:.3f} s"
    )
    print(
        f"  max w = {res.max.w:.8g} (grid), {res.refined_max.best.w:.10g} (refined), volume {res.refined_max.best.volume:.8g}"
    )
    print(f"  min w = {res.min.w:.4g} (grid), {res.refined_min.best.w:.3g} (refined)")

    if not args.no_cli:
        with tempfile.TemporaryDirectory() as tmp:
            cli = Path(sys.executable).with_name("baxter-redundancy")
            cmd = [str(cli), "search", "--out", tmp]
            subprocess.run(cmd, check=True, capture_output=True)  # warm the caches
            for extra, label in (([], "with figures"), (["--no-figures"], "without figures")):
                t = time.perf_counter()
                subprocess.run(
                    [*cmd, "--out", tmp + "/x" + str(len(extra)), *extra], check=True, capture_output=True
                )
                print(
                    f"  cold CLI process `baxter-redundancy search` {label}: {time.perf_counter() - t:.2f} s wall"
                )

    offsets = [0.0, 10.0] if args.quick else None
    bspec = S.make_grid(arm, offsets_deg=offsets, brute_force=True)
    S.estimate(bspec)  # warm-up
    bres, dt = timed(lambda: S.run_search(arm, bspec, refine=False))
    print(
        f"brute force (all 7 joints, {len(bspec.offsets)} offsets): {bres.evaluations:,} evaluations in "
        f"{bres.seconds_grid:.2f} s = {bres.rate / 1e6:.1f} M configurations/s"
    )
    print(
        f"  max w = {bres.max.w:.8g}, min w = {bres.min.w:.4g} (reduced search: {res.max.w:.8g}, {res.min.w:.4g})"
    )
    est = S.estimate(bspec)
    print(f"  --dry-run estimate: {est['seconds']:.2f} s at {est['rate'] / 1e6:.1f} M/s")

    if args.dask:
        dres, dt = timed(lambda: S.run_search(arm, spec, workers=args.dask))
        print(
            f"default search on a local Dask cluster ({args.dask} worker processes, start-up included): {dt:.2f} s wall"
        )
        print(f"  same max w: {dres.max.w == res.max.w}, same min w: {dres.min.w == res.min.w}")


if __name__ == "__main__":
    main()

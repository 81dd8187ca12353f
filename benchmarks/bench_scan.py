"""Step time of the reactive self-motion scan beside QP + clearance (``[controller] scan = true``).

Runs both methods of ``bench_families.py`` (``qp-clearance``, ``qp-scan``) on the first planner-feasible
scenes of each family of a seed and prints, per family and method, the median, mean and 99th percentile
of the step time (us) over all their steps: the scan runs once per 50 ms (every fifth 10 ms step), so
its cost shows in the mean and the tail more than in the median.

Usage::

    python benchmarks/bench_scan.py --seed 1 --scenes 4
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_families as B
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.robots import baxter
from bench_avoidance import machine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=B.TUNING_SEED)
    ap.add_argument("--scenes", type=int, default=4, help="planner-feasible scenes per family")
    args = ap.parse_args()
    arm = baxter.left_arm()
    plan_cfg = B.config("plan+track")
    methods = ("qp-clearance", "qp-scan")
    print(f"{machine()}; load average {os.getloadavg()[0]:.1f}")
    print(f"{'family':10s} {'method':14s} {'median':>8s} {'mean':>8s} {'p99':>8s}  (us per step)")
    for fam in B.FAMILIES:
        steps: dict[str, list[float]] = {m: [] for m in methods}
        found = 0
        for i in range(40):
            if found >= args.scenes:
                break
            try:
                s = B.generate(arm, fam, i, args.seed)
            except RuntimeError:
                continue
            if not B.plan_of(arm, s, plan_cfg)[0].feasible:
                continue
            found += 1
            for m in methods:
                run = A.run_scene(arm, s, B._factory(B.config(m), s.scene, None, []))
                steps[m].extend(run.step_s[1:].tolist())  # (the first step warms the caches)
        for m in methods:
            t = 1e6 * np.asarray(steps[m])
            print(f"{fam:10s} {m:14s} {np.median(t):8.1f} {t.mean():8.1f} {np.percentile(t, 99):8.1f}")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

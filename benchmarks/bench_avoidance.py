"""Benchmark of obstacle avoidance: every method on the same seeded random scenes.

The scenes are those of :mod:`baxter_redundancy.experiments.avoidance` (documented there): the
thesis start posture of the left arm, a 20 cm line or arc of the hand at 5 cm/s, 1 to 5 spheres on
the uncontrolled arm's swept volume, clear of the start and of the wrist and hand along the path.
Every method runs on a SimulatedBaxter with the same start, dt (10 ms) and speed caps (Table 1.4);
its joint trajectory is then measured with our capsules (``geometry/capsules.py``), whatever
geometry the method itself used. Per method:

* success rate: no penetration (every signed link-sphere distance >= 0 at every step), the tool's
  position error below 5 mm at every step, no command past a speed cap or a joint limit (and no
  command the robot rejected, capped or clipped), no exception;
* the minimum clearance and the maximum path error over all scenes;
* the median and the 99th percentile of the time of one control step (the method's computation of
  the command from q: what a real-time loop waits for), over every step of every scene.

Methods (``--methods``, comma-separated keys):

* ``k1=0``: qdot = J+ rdot_M (the thesis's (3.3) without null-space term);
* ``taught``: the thesis's taught posture (4.1)-(4.2), taught automatically at the first contact;
* ``gradient``: gradient projection (3.3) of a distance objective (``control.Clearance``);
* ``mk``: Maciejewski & Klein (1985), closed-form task priority on the closest point;
* ``qp``: our QP resolver with velocity dampers (d_i = 0.3 m, d_s = 5 mm, xi = 1 m/s);
* ``qp-clearance``: that QP with the clearance gradient in its cost (k1 = 30);
* ``qp-default``, ``qp-clearance-default``: the same two on the default ``ProximityModel(arm, scene)``
  (the spheres, the robot's body, the arm's own links) instead of the spheres alone, as a user's
  controller sees the scene (``experiments.avoidance.default_model``);
* ``neo``: NEO through the Robotics Toolbox's code and QP, as rtb ships it (``neo_baxter.py``);
* ``neo-world``: the same NEO with its collision damper written in the world frame (the rtb
  damper's frames are mixed; see ``neo_baxter.py``);
* ``neo-world-ds``: that NEO with d_s = 2 cm (our QP's stopping distance before 5 mm; NEO's example: 5 cm);
* ``neo-world-ours``: that NEO with our QP's stopping distance d_s = ``STOP_DISTANCE`` (5 mm).

Usage::

    .venv/bin/python benchmarks/bench_avoidance.py [--scenes 200] [--methods k1=0,taught,qp,neo]
        [--seed 0] [--json benchmarks/avoidance.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from baxter_redundancy._io import atomic_write_text
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.robots import baxter

sys.path.insert(0, str(Path(__file__).resolve().parent))


EARLIER_STOP_DISTANCE = 0.02  # m: our QP's d_s before 5 mm (the JSON's neo-world-ds entry was run with it)


def machine() -> str:
    """CPU model, CPUs and Python version (from lscpu)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        info = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        return (
            f"{info['Model name'].strip()}, {info['CPU(s)'].strip()} CPUs, Python {platform.python_version()}"
        )
    except Exception:  # pragma: no cover - no lscpu
        return f"{platform.processor()}, Python {platform.python_version()}"


def _neo(damper: str, solver: str, ds: float | None = None) -> A.MethodFactory | None:
    try:
        import neo_baxter
    except ImportError as exc:  # the bench extra is not installed
        print(f"NEO skipped: {exc} (pip install '.[bench]')", file=sys.stderr)
        return None
    return neo_baxter.neo(solver=solver, damper=damper, ds=ds)  # type: ignore[arg-type]


def methods(solver: str) -> dict[str, tuple[str, Callable[[], A.MethodFactory | None]]]:
    """key -> (name in the table, a function giving the factory or None if not available)."""
    return {
        "k1=0": ("k1 = 0", lambda: A.uncontrolled),
        "taught": ("taught posture", lambda: A.taught_posture),
        "gradient": ("gradient projection (Clearance)", lambda: A.clearance_gradient),
        "mk": ("Maciejewski & Klein", lambda: A.maciejewski_klein),
        "qp": ("QP (ours)", lambda: A.qp_resolver),
        "qp-clearance": ("QP + clearance (ours)", lambda: A.qp_clearance),
        "qp-default": ("QP, default model (ours)", lambda: partial(A.qp_resolver, model=A.default_model)),
        "qp-clearance-default": (
            "QP + clearance, default model (ours)",
            lambda: partial(A.qp_clearance, model=A.default_model),
        ),
        "neo": ("NEO (rtb as shipped)", lambda: _neo("rtb", solver)),
        "neo-world": ("NEO (world-frame damper)", lambda: _neo("world", solver)),
        "neo-world-ds": (
            f"NEO (world-frame damper, d_s = {100 * EARLIER_STOP_DISTANCE:g} cm)",
            lambda: _neo("world", solver, EARLIER_STOP_DISTANCE),
        ),
        "neo-world-ours": (
            f"NEO (world-frame damper, d_s = {1000 * A.STOP_DISTANCE:g} mm as ours)",
            lambda: _neo("world", solver, A.STOP_DISTANCE),
        ),
    }


def summarise(per_scene: list[dict[str, Any]], step_s: np.ndarray) -> dict[str, Any]:
    """The table row of one method."""
    n = len(per_scene)
    ok = sum(r["success"] for r in per_scene)
    return {
        "scenes": n,
        "success": ok,
        "success_rate": ok / n,
        "penetrations": sum(r["penetration"] for r in per_scene),
        # everything the arm can hit (spheres, body, own links, the other arm): issue 20's honest score
        "success_all": sum(r.get("success_all", False) for r in per_scene),
        "hits_anything": sum(r.get("hit_anything", False) for r in per_scene),
        "limit_violations": sum(not r["limits_ok"] for r in per_scene),
        "path_error_over_5mm": sum(r["max_path_error_m"] >= A.SUCCESS_PATH_ERROR for r in per_scene),
        "errors": sum(bool(r["error"]) for r in per_scene),
        "min_clearance_m": min(r["min_clearance_m"] for r in per_scene),
        "median_min_clearance_m": float(np.median([r["min_clearance_m"] for r in per_scene])),
        "max_path_error_m": max(r["max_path_error_m"] for r in per_scene),
        "step_median_us": float(np.median(step_s) * 1e6),
        "step_p99_us": float(np.percentile(step_s, 99) * 1e6),
        "steps": int(step_s.size),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=A.N_SCENES, help="the first N scenes of the seed")
    ap.add_argument("--seed", type=int, default=A.SEED)
    ap.add_argument(
        "--robot", default="baxter", choices=sorted(A.PROFILES), help="the arm (Baxter: its left)"
    )
    ap.add_argument(
        "--methods",
        default="k1=0,taught,gradient,mk,qp,qp-clearance,neo,neo-world,neo-world-ds,neo-world-ours",
    )
    ap.add_argument("--neo-solver", default="quadprog", help="qpsolvers solver for NEO")
    ap.add_argument("--json", default=None, help="write the results here (default: none)")
    ap.add_argument(
        "--update",
        action="store_true",
        help="keep the other methods of an existing --json of the same seed and scenes (the table shows all)",
    )
    ap.add_argument(
        "--merge",
        nargs="*",
        default=[],
        help="JSON files of other runs (same seed and scenes) whose methods join the table",
    )
    args = ap.parse_args()
    table = methods(args.neo_solver)
    keys = [k.strip() for k in args.methods.split(",") if k.strip()]
    unknown = [k for k in keys if k not in table]
    if unknown:
        ap.error(f"--methods: unknown {unknown}; expected some of {', '.join(table)}")
    if args.scenes < 1:
        ap.error(f"--scenes must be >= 1, got {args.scenes}")

    from baxter_redundancy import robots

    arm = baxter.left_arm() if args.robot == "baxter" else robots.load(args.robot)
    t0 = time.perf_counter()
    scenes = A.generate_scenes(args.scenes, args.seed, arm)
    t_gen = time.perf_counter() - t0
    print(f"{machine()}\n{len(scenes)} scenes of seed {args.seed} generated in {t_gen:.1f} s")
    results: dict[str, Any] = {
        "machine": machine(),
        "seed": args.seed,
        **({} if args.robot == "baxter" else {"robot": args.robot}),
        "scenes": len(scenes),
        "dt_s": A.DT,
        "success_path_error_m": A.SUCCESS_PATH_ERROR,
        "methods": {},
    }
    sources = ([args.json] if args.update and args.json else []) + list(args.merge)
    for src in sources:  # earlier results of the same seed and scenes, for the other methods
        if Path(src).exists():
            old = json.loads(Path(src).read_text())
            if old.get("seed") == args.seed and old.get("scenes") == len(scenes):
                results["methods"].update({k: v for k, v in old["methods"].items() if k not in keys})
    for k, row in results["methods"].items():  # a kept row takes the method's current label
        if k in table:
            row["name"] = table[k][0]
    for key in keys:
        name, get = table[key]
        factory = get()
        if factory is None:
            print(f"{name}: not available on this branch (see the marked place in this script)")
            results["methods"][key] = {"name": name, "available": False}
            continue
        per_scene, times = [], []
        t1 = time.perf_counter()
        for s in scenes:
            run = A.run_scene(arm, s, factory)
            sc = A.score(arm, s, run)
            times.append(run.step_s)
            per_scene.append(
                {
                    "scene": s.index,
                    "success": sc.success,
                    "min_clearance_m": sc.min_clearance,
                    "max_path_error_m": sc.max_path_error,
                    "limits_ok": sc.limits_ok,
                    "penetration": sc.penetration,
                    "min_clearance_all_m": sc.min_clearance_all,
                    "hit_anything": sc.hit_anything,
                    "success_all": sc.success_all,
                    "error": run.error,
                }
            )
        wall = time.perf_counter() - t1
        row = summarise(per_scene, np.concatenate(times))
        row.update({"name": name, "available": True, "wall_s": wall, "per_scene": per_scene})
        results["methods"][key] = row
        print(
            f"{name}: {row['success']}/{row['scenes']} ({wall:.0f} s)",
            file=sys.stderr,
        )
        if args.json:  # after every method: a long run keeps what it has measured
            atomic_write_text(args.json, json.dumps(results, indent=1) + "\n")

    print()
    print(
        "| method | success | min clearance (mm) | max path error (mm) | step median (us) | step p99 (us) |"
        "\n|---|---|---|---|---|---|"
    )
    order = [k for k in table if k in results["methods"]]
    for row in (results["methods"][k] for k in order):
        if not row["available"]:
            print(f"| {row['name']} | not available | | | | |")
            continue
        print(
            f"| {row['name']} | {100 * row['success_rate']:.1f} % ({row['success']}/{row['scenes']}) "
            f"| {1e3 * row['min_clearance_m']:.1f} | {1e3 * row['max_path_error_m']:.2f} "
            f"| {row['step_median_us']:.1f} | {row['step_p99_us']:.1f} |"
        )
    print("\nscored on everything the arm can hit (spheres, the robot's body, own links, the other arm):")
    for row in (results["methods"][k] for k in order):
        if row["available"] and "success_all" in row:
            print(
                f"  {row['name']}: {row['success_all']}/{row['scenes']} succeed, "
                f"{row['hits_anything']} hit something"
            )
    ran = [k for k in order if results["methods"][k]["available"]]
    if ran:
        solved = np.array([[r["success"] for r in results["methods"][k]["per_scene"]] for k in ran])
        results["solved_by_none"] = [int(i) for i in np.flatnonzero(~solved.any(axis=0))]
        print(f"\nscenes no method solves: {len(results['solved_by_none'])} {results['solved_by_none']}")
        for k in ran:
            others = [j for j in ran if j != k]
            if others:
                i = ran.index(k)
                only = int(np.sum(solved[i] & ~solved[[ran.index(j) for j in others]].any(axis=0)))
                print(f"  solved by {results['methods'][k]['name']} alone: {only}")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    if args.json:
        atomic_write_text(args.json, json.dumps(results, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

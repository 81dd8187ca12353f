"""Path-planner benchmark (planning.plan_path): the goal of issue 20 is a 5 s path at 100 Hz with 64
self-motion samples per instant planned in <= 1 s on this 2-core machine.

Protocol: scene 172 of seed 1 of the avoidance benchmark (``experiments/avoidance.py``: the
thesis start posture, a 5 cm/s line or arc, orientation held, spheres cutting into the arm; this one
the benchmark's QP + clearance fails, slipping 58 mm off the path), its path run for 5 s instead of
4 (501 instants at 100 Hz), the default ``ProximityModel`` (its spheres, Baxter's body, the own
links; influence 0.3 m), 64 samples per instant. The planner
runs once to compile (numba, cached on disk after the first run), then ``--repeats`` times; reported:
the median and the spread of the wall time, the CPU time of the process (all threads) per plan, the
phases (self-motion trace, continuation, clearance and w, DP, dense plan), the verdict, and the load
average (the machine is shared: the wall time grows with the load, the CPU time much less).

Run: ``python benchmarks/bench_planner.py`` (``--repeats 10``, ``--samples 64``, ``--rate 100``,
``--scene 172 --seed 1``, ``--json out.json``). ``--sweep N``: plan + track the first N scenes of
``--seed`` instead (4 s paths; the planner's verdict, plan + track on the feasible ones scored on
everything the model holds, QP + clearance beside it). ``--stops``: time the plan with stops of
``tests/test_planning_stops.py`` instead (the thesis sphere passed at 0.6 m/s with a second sphere by
the lower elbow postures: no continuous plan, one stop), beside its verdict without stops.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import os
import platform
import pstats
import time

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere
from baxter_redundancy.loop.trajectory import Trajectory
from baxter_redundancy.planning import plan_path

PHASES = {
    "trace_self_motion": "self-motion trace at t_0",
    "continue_nodes": "continuation of the samples",
    "measures": "clearance and w of every sample",
    "_dp": "dynamic programming",
    "_dense": "dense plan (re-projection, measures)",
}


def scene(arm: br.Arm, index: int, seed: int) -> tuple[Trajectory, np.ndarray, ProximityModel]:
    """The benchmark's path, start posture and proximity model (see the module docstring)."""
    s = dataclasses.replace(A.generate_scene(index, seed, arm), duration=5.0)
    balls = [Obstacle(f"sphere{j}", Sphere(c, float(R))) for j, (c, R) in enumerate(zip(s.centers, s.radii, strict=True))]  # fmt: skip
    return s.trajectory(arm), s.q0, ProximityModel(arm, Scene(balls), influence=A.INFLUENCE)


def sweep(arm: br.Arm, n: int, seed: int) -> dict:
    """Plan + track on the first n avoidance scenes of ``seed`` (4 s paths, the default model: spheres,
    body, own links): per scene the planner's verdict, and for the feasible ones whether the QP
    tracking the plan (d_s = 5 mm dampers on the same model, at ``tracking_gain``) keeps the path (< 5 mm) and stays clear
    of everything (scored by the model's distances); QP + clearance (the benchmark's, spheres only)
    beside it."""
    from baxter_redundancy.control import Controller
    from baxter_redundancy.planning import tracking_gain, tracking_objective

    rows = []
    k1 = 5.0  # 1/s: the pull towards the plan
    for i in range(n):
        s = A.generate_scene(i, seed, arm)
        balls = [Obstacle(f"sphere{j}", Sphere(c, float(R))) for j, (c, R) in enumerate(zip(s.centers, s.radii, strict=True))]  # fmt: skip
        model = ProximityModel(arm, Scene(balls), influence=A.INFLUENCE)
        t0 = time.perf_counter()
        plan = plan_path(arm, s.trajectory(arm), s.q0, model)
        t_plan = time.perf_counter() - t0
        reactive = A.score(arm, s, A.run_scene(arm, s, A.qp_clearance))
        row = {"scene": i, "feasible": plan.feasible, "plan_s": t_plan, "qp_clearance": reactive.success}
        if plan.feasible:

            def factory(arm, scene, traj, dt, plan=plan, model=model):  # type: ignore[no-untyped-def]
                ctl = Controller(arm, tracking_objective(plan, k1), k1=k1, kp=A.KP, ko=A.KO, dt=dt, resolver="qp",
                                 proximity=model, d_i=A.INFLUENCE, d_s=A.STOP_DISTANCE,
                                 xi=tracking_gain(plan, A.DAMPER_GAIN, d_i=A.INFLUENCE, dt=dt), predict=None)  # fmt: skip
                return A.observing_step(ctl, traj, dt)

            run = A.run_scene(arm, s, factory)
            d = min(float(model.compute(q, t=k * A.DT).d.min(initial=np.inf)) for k, q in enumerate(run.q))
            sc = A.score(arm, s, run)
            row.update(
                tracked=bool(sc.success and d >= 0.0), path_error_m=sc.max_path_error, min_clearance_m=d
            )
        else:
            row.update(reason=plan.reason, t=plan.t)
        rows.append(row)
    feas = [r for r in rows if r["feasible"]]
    return {
        "scenes": n, "seed": seed, "feasible": len(feas),
        "tracked_ok": sum(r["tracked"] for r in feas),
        "qp_clearance_ok_on_feasible": sum(r["qp_clearance"] for r in feas),
        "qp_clearance_ok": sum(r["qp_clearance"] for r in rows),
        "plan_s_median": float(np.median([r["plan_s"] for r in rows])), "rows": rows,
    }  # fmt: skip


def stops_scene(arm: br.Arm) -> tuple[Trajectory, np.ndarray, ProximityModel]:
    """The scene of ``tests/test_planning_stops.py``: the thesis start, a 0.2 m line along y of {B} at
    0.6 m/s, the thesis sphere and a 4 cm sphere by the lower elbow postures."""
    from baxter_redundancy.loop import Line

    q0 = arm.pose("thesis_start")
    balls = [Obstacle("thesis", Sphere([0.5, 0.45, 0.52], 0.05)), Obstacle("elbow", Sphere([0.381, -0.032, 0.447], 0.04))]  # fmt: skip
    return (
        Line.along(arm, q0, axis="y", frame="body", speed=0.6, duration=0.2 / 0.6),
        q0,
        ProximityModel(arm, Scene(balls)),
    )


def time_stops(arm: br.Arm, repeats: int) -> None:
    """Print the stopped plan's wall time beside the verdict's (no stops), alternated."""
    path, q0, model = stops_scene(arm)
    plan_path(arm, path, q0, model, allow_stops=True)  # compile
    walls: dict[bool, list[float]] = {False: [], True: []}
    load0 = os.getloadavg()
    for _ in range(repeats):
        for allow in (False, True):
            w0 = time.perf_counter()
            p = plan_path(arm, path, q0, model, allow_stops=allow)
            walls[allow].append(time.perf_counter() - w0)
    s = p.stops[0]
    print(f"stopped plan: {len(p.stops)} stop at path time {s.path_time:.2f} s (run time {s.t:.2f} s), pause "
          f"{s.duration:.2f} s + ramps {s.ramp:.2f} s, run {p.run_duration:.2f} s for a {p.duration:.2f} s path, "
          f"smallest clearance {1e3 * p.min_clearance:.1f} mm")  # fmt: skip
    print(f"  wall per plan: with stops median {np.median(walls[True]):.3f} s, verdict without stops "
          f"{np.median(walls[False]):.3f} s (over {repeats}); load {load0[0]:.1f} / {os.getloadavg()[0]:.1f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--scene", type=int, default=172, help="avoidance scene index")
    ap.add_argument("--seed", type=int, default=1, help="avoidance scene seed")
    ap.add_argument("--json", default=None, help="write the figures here")
    ap.add_argument("--sweep", type=int, default=0, help="also plan + track the first N scenes of --seed")
    ap.add_argument("--stops", action="store_true", help="time the plan with stops of test_planning_stops")
    args = ap.parse_args()
    arm = br.baxter.left_arm()
    if args.stops:
        time_stops(arm, args.repeats)
        return
    if args.sweep:
        out = sweep(arm, args.sweep, args.seed)
        for r in out["rows"]:
            what = (f"tracked {'ok' if r['tracked'] else 'FAILED'} (path {1e3 * r['path_error_m']:.1f} mm, clearance "
                    f"{1e3 * r['min_clearance_m']:.1f} mm)" if r["feasible"] else f"infeasible: {r['reason']} at {r['t']:.2f} s")  # fmt: skip
            print(
                f"  scene {r['scene']}: plan {r['plan_s']:.2f} s, {what}; QP + clearance {'ok' if r['qp_clearance'] else 'fails'}"
            )
        print(f"sweep of seed {args.seed}, scenes 0-{args.sweep - 1}: {out['feasible']} feasible, plan + track "
              f"succeeds on {out['tracked_ok']} of them; QP + clearance on {out['qp_clearance_ok_on_feasible']} of "
              f"them ({out['qp_clearance_ok']} of all); plan median {out['plan_s_median']:.2f} s")  # fmt: skip
        if args.json:
            tmp = args.json + ".tmp"
            with open(tmp, "w") as f:
                json.dump(out, f, indent=1)
            os.replace(tmp, args.json)
        return
    path, q0, model = scene(arm, args.scene, args.seed)
    t0 = time.perf_counter()
    plan = plan_path(arm, path, q0, model, samples=args.samples, rate=args.rate)
    first = time.perf_counter() - t0
    wall, cpu = [], []
    load0 = os.getloadavg()
    for _ in range(args.repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        plan = plan_path(arm, path, q0, model, samples=args.samples, rate=args.rate)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    load1 = os.getloadavg()
    prof = cProfile.Profile()
    prof.enable()
    plan_path(arm, path, q0, model, samples=args.samples, rate=args.rate)
    prof.disable()
    st = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    phases = {label: sum(v[3] for k, v in st.items() if k[2] == fn) for fn, label in PHASES.items()}
    instants = round(path.duration * args.rate) + 1
    verdict = (
        f"feasible: stride {plan.stride}, bottleneck score {plan.cost:.3f}, smallest clearance "
        f"{1e3 * plan.clearance.min():.1f} mm, largest speed fraction {plan.speed_ratio:.2f}"
        if plan.feasible
        else f"infeasible: {plan.message}"
    )
    print(f"planner: {path.duration:.0f} s path at {args.rate:.0f} Hz ({instants} instants) x {args.samples} "
          f"samples = {instants * args.samples} postures; scene {args.scene} of seed {args.seed}: "
          f"{len(model.scene)} spheres + body + own links")  # fmt: skip
    print(f"  {verdict}")
    print(f"  first call (compiles or loads the numba cache): {first:.2f} s")
    print(f"  wall per plan: median {np.median(wall):.3f} s (min {min(wall):.3f}, max {max(wall):.3f}) "
          f"over {args.repeats}; CPU per plan (all threads): median {np.median(cpu):.3f} s")  # fmt: skip
    print("  phases (one profiled run, wall): " + ", ".join(f"{k} {v:.3f} s" for k, v in phases.items()))
    print(f"  load average before/after: {load0[0]:.1f} / {load1[0]:.1f} (1 min), {os.cpu_count()} CPUs, "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")  # fmt: skip
    if args.json:
        out = {"wall_median_s": float(np.median(wall)), "wall_s": wall, "cpu_median_s": float(np.median(cpu)),
               "phases_s": phases, "load_average": [load0[0], load1[0]], "cpus": os.cpu_count(),
               "instants": instants, "samples": args.samples, "verdict": verdict}  # fmt: skip
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(out, f, indent=1)
        os.replace(tmp, args.json)


if __name__ == "__main__":
    main()

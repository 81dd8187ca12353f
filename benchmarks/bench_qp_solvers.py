"""Which dense QP solver for the QP resolver: measured on the resolver's own problems.

The problems are those ``control.resolvers.QPResolver`` builds (the slack-eliminated NEO QP,
7 variables: the joint box from the speed caps, the acceleration bound and the joint limits
with braking, plus one damper row per capsule-sphere pair within d_i = 0.3 m): ``--states``
random states, each a random configuration within the joint limits, a random previous command
within 20 % of the speed caps, a random tool velocity (0.1 m/s scale) and 1 to 3 spheres (radius 3-15 cm)
placed about random links, some overlapping them. Every solver gets the same (H, f, box, G, h).

Per solver: median and p99 solve time, the share solved (a solution within the box and the
rows to 1e-7), the share declared infeasible, other failures, and the largest difference from
the command of the solver that solved most (on the states all solved). Then the whole
``QPResolver.step_into`` with DAQP: median and p99, the geometry excluded (the dampers' proximity
is cached for the state; the real ``geometry.proximity`` adds its few us).

``--part step`` (or ``all``): the reactive QP step a user gets, measured on closed-loop runs. Per arm
(Baxter's left arm, Panda) ``--scenes`` scenes of the avoidance benchmark (``experiments.avoidance``,
seed 0: a 20 cm line or arc of the hand, 1 to 5 spheres on the elbow's swept volume) with the
default ``ProximityModel(arm, scene)`` (the spheres, the robot's body, the arm's own links) and
``Controller(resolver="qp", proximity=model)`` with the benchmark's d_i, d_s, xi and gains (and
the same with ``Clearance`` in the cost, the benchmark's QP + clearance). Each scene runs on the
simulator; its states (q, t, reference, previous command) are then replayed ``--rounds`` times,
every step timed as a real-time loop calls it: ``observe(t)`` then ``step_into`` (median and p99
over every step of every scene, the median of the rounds' medians). Then where the microseconds
go, each piece timed on its own on the same states: the geometry (the proximity kernel), the
cost and box (``qp_setup``), the damper rows (geometry included), the solve (DAQP), the check
(``qp_finish``), ``observe``, and the rest (Python between them). Beside it, on the same states:
the same QPs solved by quadprog and proxsuite (the peers of the solver comparison), and on
Baxter NEO's step through the Robotics Toolbox (``neo_baxter.py``, world-frame damper, quadprog;
its own runs of the same scenes, spheres only) when the ``bench`` extra is installed.

Usage::

    .venv/bin/python benchmarks/bench_qp_solvers.py [--states 3000] [--seed 0] [--part solvers|step|all]
        [--scenes 10] [--rounds 3] [--no-neo]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Manipulability, pack_reference
from baxter_redundancy.control.limits import (
    AccelerationLimit,
    JointPositionLimit,
    ObstacleDamper,
    VelocityLimit,
)
from baxter_redundancy.control.resolvers import N_DIAG, QPResolver
from baxter_redundancy.control.resolvers import qp as qpmod
from baxter_redundancy.control.tasks import PoseTask
from baxter_redundancy.geometry import link_capsules, sphere_distance_gradient


class Pairs(NamedTuple):
    """The fields of the geometry.proximity contract the dampers read."""

    d: np.ndarray
    grad: np.ndarray
    ddt: np.ndarray
    kind: np.ndarray


class Spheres:
    """Capsule-sphere pairs (d < influence) from the compiled capsule distances."""

    def __init__(self, arm, centers, radii, influence=0.3):
        self.arm, self.c, self.r, self.influence = arm, np.atleast_2d(centers), np.asarray(radii), influence

    def compute(self, q, t=0.0, q_other=None, qdot_other=None):
        ds, gs = [], []
        for c, r in zip(self.c, self.r, strict=True):
            d, g = sphere_distance_gradient(self.arm, q, c, float(r), frame="body", check_limits=False)
            keep = d < self.influence
            ds.append(d[keep])
            gs.append(g[keep])
        d = np.concatenate(ds)
        return Pairs(
            d, np.concatenate(gs).reshape(-1, self.arm.n), np.zeros(d.shape), np.zeros(d.shape, np.int64)
        )


def problems(states: int, seed: int):
    """(resolver, q, ref, prev, (H, f, lo, hi, G, h)) for random states."""
    arm = br.baxter.left_arm()
    vmax = np.asarray(arm.velocity_limits)
    amax = vmax / 0.25
    gen = np.random.default_rng(seed)
    out = []
    for _ in range(states):
        q = gen.uniform(arm.lower, arm.upper)
        caps = link_capsules(arm, q, frame="body", check_limits=False)
        k = int(gen.integers(1, 4))
        links = gen.integers(1, 7, size=k)
        radii = gen.uniform(0.03, 0.15, size=k)
        dirs = gen.normal(size=(k, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        centers = (
            caps.b[links] + dirs * (radii + caps.radius[links] + gen.uniform(-0.05, 0.2, size=k))[:, None]
        )
        prox = Spheres(arm, centers, radii)
        limits = [
            VelocityLimit(vmax),
            AccelerationLimit(amax),
            JointPositionLimit(arm.lower, arm.upper, 1e-6, amax),
            ObstacleDamper(prox),
        ]
        R = QPResolver(arm, PoseTask(), Manipulability(), limits, k1=2.0)
        T = arm.fk(q, check_limits=False)
        ref = pack_reference(T[:3, 3], T[:3, :3], gen.normal(0, 0.1, 3), gen.normal(0, 0.1, 3))
        prev = gen.uniform(-0.2, 0.2, arm.n) * vmax
        R.reset(prev)
        buf = np.empty(arm.n + N_DIAG)
        R.step_into(q, ref, buf)  # builds H, f, the box and the rows (and caches the proximity)
        G, h, _ = R._rows(q)
        qp = (R._H.copy(), R._f.copy(), R._lo.copy(), R._hi.copy(), G.copy(), h.copy())
        out.append((R, q, ref, prev, qp))
    return out


def valid(x, qp) -> bool:
    _, _, lo, hi, G, h = qp
    return (
        x is not None
        and bool(np.isfinite(x).all())
        and bool(np.all(x >= lo - 1e-7) and np.all(x <= hi + 1e-7))
        and bool(len(h) == 0 or np.all(G @ x <= h + 1e-7 * np.maximum(1.0, np.abs(h))))
    )


def qpsolvers_daqp(H, f, lo, hi, G, h):
    """DAQP through qpsolvers (its generic interface), for the interface's cost."""
    import qpsolvers

    x = qpsolvers.solve_qp(H, f, G if len(h) else None, h if len(h) else None, lb=lo, ub=hi, solver="daqp")
    return (None, qpmod.FAILED) if x is None else (np.asarray(x), qpmod.SOLVED)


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


def load() -> str:
    """The load averages (1, 5, 15 min), as ``uptime`` prints them."""
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def _controller(arm, scene, clearance: bool):
    from baxter_redundancy.control import Clearance, Controller
    from baxter_redundancy.experiments import avoidance as A
    from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere

    spheres = [
        Obstacle(f"sphere{j}", Sphere(c, float(r)))
        for j, (c, r) in enumerate(zip(scene.centers, scene.radii, strict=True))
    ]
    model = ProximityModel(arm, Scene(spheres))  # the default: the spheres, the body, own links
    kw = dict(kp=A.KP, ko=A.KO, dt=A.DT, resolver="qp", proximity=model, d_i=A.INFLUENCE,
              d_s=A.STOP_DISTANCE, xi=A.DAMPER_GAIN)  # fmt: skip
    if clearance:
        return Controller(arm, Clearance(model, beta=A.CLEARANCE_BETA), k1=A.QP_CLEARANCE_K1, **kw), model
    return Controller(arm, **kw), model


def closed_loop_states(arm, scene, clearance: bool):
    """Run the scene on the simulator with the default QP; its controller, model and states
    ``(q, t, ref, previous command)`` per step."""
    from baxter_redundancy.experiments import avoidance as A
    from baxter_redundancy.sim import SimulatedBaxter, SimulatedRobot

    ctl, model = _controller(arm, scene, clearance)
    traj = scene.trajectory(arm)
    steps = round(traj.duration / A.DT)
    refs = traj.sample(np.arange(steps + 1) * A.DT).packed()
    if arm.robot == "baxter":
        robot = SimulatedBaxter({"left": scene.q0}, arms={"left": arm})
    else:
        robot = SimulatedRobot({"left": arm}, {"left": scene.q0})
    out = np.empty(arm.n + N_DIAG)
    ctl.reset()
    states = []
    for k in range(steps):
        q = np.array(robot.joint_positions("left"))
        prev = ctl.resolver.params.prev.copy()
        ctl.observe(k * A.DT)
        ctl.step_into(q, refs[k], out)
        states.append((q, k * A.DT, np.ascontiguousarray(refs[k]), prev))
        robot.command_velocity("left", np.ascontiguousarray(out[: arm.n]), horizon=A.DT)
        robot.step(A.DT)
    return ctl, model, states


def _pieces(ctl, model, states, clock=time.perf_counter_ns):
    """Each piece of the step timed on its own at every state (ns arrays), and the step's QPs."""
    import daqp

    from baxter_redundancy.geometry import _distance_kernels as dk

    R, cf = ctl.resolver, ctl.resolver.fallback
    n = R.arm.n
    out = np.empty(n + N_DIAG)
    static, rows, key = model.compiled
    scratch = np.empty_like(rows)
    zero = np.zeros(n)
    fast = getattr(R, "_fast_rows", None)
    t = {k: [] for k in ("observe", "step", "geometry", "setup", "rows", "solve", "finish")}
    qps = []
    for q, tt, ref, prev in states:
        R.reset(prev)
        c0 = clock()
        ctl.observe(tt)
        c1 = clock()
        ctl.step_into(q, ref, out)
        c2 = clock()
        t["observe"].append(c1 - c0)
        t["step"].append(c2 - c1)
        c0 = clock()
        dk.proximity(q, static, tt, False, zero, zero, model.influence, scratch)
        t["geometry"].append(clock() - c0)
        R.reset(prev)
        key[0] = 0.0  # the rows computed again below
        c0 = clock()
        if cf.python_path:
            cf._python_inputs(q)
        R._setup(q, ref, cf._data, R._cfg, R.weights, R._want_gw, R._J, R._rdot, R._xi, R._gw, R._H, R._f,
                 R._lo, R._hi, R._diag)  # fmt: skip
        c1 = clock()
        fr = fast(q) if fast is not None else None
        if fr is not None:
            G, h, _, k = fr
        else:
            G, h, _ = R._rows(q)
        c2 = clock()
        if fr is not None:
            m = n + k
            x = daqp.solve(R._H, R._f, G, R._bu[:m], R._bl[:m], R._sense[:m])[0]
        else:
            x = R._solve(R._H, R._f, R._lo, R._hi, G, h)[0]
        c3 = clock()
        if x is not None:
            R._finish(
                np.ascontiguousarray(x), G, h, R._lo, R._hi, qpmod.ROW_TOL, cf._data, R._J, R._rdot, out
            )
        c4 = clock()
        t["setup"].append(c1 - c0)
        t["rows"].append(c2 - c1)
        t["solve"].append(c3 - c2)
        t["finish"].append(c4 - c3)
        qps.append((R._H.copy(), R._f.copy(), R._lo.copy(), R._hi.copy(), np.array(G), np.array(h)))
    return {k: np.array(v, dtype=np.float64) for k, v in t.items()}, qps


def _neo_steps(scenes) -> np.ndarray | None:
    """NEO's step times (ns) through the Robotics Toolbox on the scenes (Baxter), or None."""
    try:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import neo_baxter
        from baxter_redundancy.experiments import avoidance as A
    except ImportError:
        return None
    factory = neo_baxter.neo(solver="quadprog", damper="world")
    ts = [A.run_scene(br.baxter.left_arm(), sc, factory).step_s[5:] for sc in scenes]
    return np.concatenate(ts) * 1e9


def step_benchmark(n_scenes: int, rounds: int, neo: bool = True) -> None:
    """The reactive QP step on the default setup (module doc, ``--part step``)."""
    from baxter_redundancy.experiments import avoidance as A

    print(f"machine: {machine()}; load average {load()}")
    print(
        f"the reactive QP step, default ProximityModel(arm, scene) (spheres, body, own links), "
        f"{n_scenes} avoidance scenes per arm (seed 0), observe + step_into, median of {rounds} rounds:"
    )
    us = 1e-3
    for name in ("baxter", "panda"):
        arm = br.baxter.left_arm() if name == "baxter" else br.robots.load(name)
        scenes = A.generate_scenes(n_scenes, 0, arm)
        for clearance in (False, True):
            runs = [closed_loop_states(arm, sc, clearance) for sc in scenes]
            med, p90, p99, parts = [], [], [], []
            for _ in range(rounds):
                got = [_pieces(ctl, model, st[5:]) for ctl, model, st in runs]
                tot = np.concatenate([g[0]["observe"] + g[0]["step"] for g in got])
                med.append(np.median(tot))
                p90.append(np.percentile(tot, 90))
                p99.append(np.percentile(tot, 99))
                parts.append({k: np.concatenate([g[0][k] for g in got]) for k in got[0][0]})
            qps = [qp for g in got for qp in g[1]]
            rows = np.array([len(qp[5]) for qp in qps])
            label = f"{name} {'QP + clearance' if clearance else 'QP (dampers)'}"
            print(
                f"  {label:<24} median {np.median(med) * us:6.1f} us  p90 {np.median(p90) * us:6.1f} us  "
                f"p99 {np.median(p99) * us:7.1f} us  "
                f"({len(tot)} steps, rows per QP median {np.median(rows):.0f}, max {rows.max()}; "
                f"load {load()})"
            )
            last = parts[-1]
            pieces = {k: float(np.median(last[k])) for k in last}
            rest = (
                pieces["observe"]
                + pieces["step"]
                - sum(pieces[k] for k in ("setup", "rows", "solve", "finish"))
            )
            rest -= pieces["observe"]
            print(
                "      where (medians, us): "
                + ", ".join(
                    f"{k} {pieces[k] * us:.1f}"
                    for k in ("observe", "geometry", "setup", "rows", "solve", "finish")
                )
                + f", the step less these (Python between them) {rest * us:.1f}   (rows include the geometry; the "
                "fused step's two compiled calls can cost less than these pieces called one by one: < 0)"
            )
            peers = {}
            for solver in ("quadprog", "proxsuite"):
                solve = qpmod.SOLVERS[solver]
                mine = qps if solver == "quadprog" else qps[:: max(1, len(qps) // 200)]
                ts = []
                try:
                    for qp in mine:
                        c0 = time.perf_counter_ns()
                        solve(*qp)
                        ts.append(time.perf_counter_ns() - c0)
                except ImportError:  # not installed
                    continue
                peers[solver] = (np.median(ts), np.percentile(ts, 99), len(mine))
            print(
                "      the same QPs, solved by the peers: "
                + ", ".join(
                    f"{k} median {v[0] * us:.1f} us p99 {v[1] * us:.1f} us ({v[2]} QPs)"
                    for k, v in peers.items()
                )
                + f"; ours (DAQP, the solve above) median {pieces['solve'] * us:.1f} us"
            )
        if name == "baxter" and neo:
            neo_ts = _neo_steps(scenes)
            if neo_ts is None:
                print("  NEO (Robotics Toolbox): not installed (pip install '.[bench]'), skipped")
            else:
                print(
                    f"  NEO through the Robotics Toolbox (world damper, quadprog, spheres only, its own runs): "
                    f"median {np.median(neo_ts) * us:.1f} us  p99 {np.percentile(neo_ts, 99) * us:.1f} us"
                )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--proxsuite-states", type=int, default=100, help="proxsuite takes up to seconds per state"
    )
    ap.add_argument("--part", choices=("solvers", "step", "all"), default="all")
    ap.add_argument("--scenes", type=int, default=10, help="avoidance scenes per arm (--part step)")
    ap.add_argument("--rounds", type=int, default=3, help="replays of the states (--part step)")
    ap.add_argument(
        "--no-neo", action="store_true", help="skip NEO's runs (--part step; about 1 min per scene)"
    )
    args = ap.parse_args()
    if args.part in ("step", "all"):
        step_benchmark(args.scenes, args.rounds, neo=not args.no_neo)
    if args.part == "step":
        return
    probs = problems(args.states, args.seed)
    rows = np.array([len(p[4][5]) for p in probs])
    print(f"{len(probs)} states, damper rows per state: median {np.median(rows):.0f}, max {rows.max()}")
    solvers = {**qpmod.SOLVERS, "daqp (qpsolvers)": qpsolvers_daqp}
    results = {}
    for name, solve in solvers.items():
        mine = probs[: args.proxsuite_states] if name == "proxsuite" else probs
        for p in mine[:5]:  # warm-up (imports, first calls)
            solve(*p[4])
        ts, xs, stat = [], [], []
        for p in mine:
            t0 = time.perf_counter_ns()
            try:
                x, st = solve(*p[4])
            except Exception:  # a solver error counts as a failure
                x, st = None, qpmod.FAILED
            ts.append(time.perf_counter_ns() - t0)
            ok = st == qpmod.SOLVED and valid(x, p[4])
            xs.append(x if ok else None)
            stat.append(
                qpmod.SOLVED if ok else (qpmod.INFEASIBLE if st == qpmod.INFEASIBLE else qpmod.FAILED)
            )
        results[name] = (np.array(ts) / 1e3, xs, np.array(stat))
    best = max(results, key=lambda k: int(np.sum(results[k][2] == qpmod.SOLVED)))
    print(f"{'solver':<18} {'states':>6} {'median us':>9} {'p99 us':>8} {'solved %':>8} {'infeas. %':>9} {'failed %':>8} "
          f"{'max |x - ' + best + '|':>18}")  # fmt: skip
    for name, (ts, xs, st) in results.items():
        diffs = [
            np.abs(a - b).max()
            for a, b in zip(xs, results[best][1], strict=False)
            if a is not None and b is not None
        ]
        print(
            f"{name:<18} {len(ts):6d} {np.median(ts):9.1f} {np.percentile(ts, 99):8.1f} {100 * np.mean(st == 0):8.2f} "
            f"{100 * np.mean(st == 1):9.2f} {100 * np.mean(st == 2):8.2f} {max(diffs, default=np.nan):18.2e}"
        )
    # the whole step with DAQP (proximity cached for the state)
    ts = []
    for R, q, ref, prev, _ in probs:
        buf = np.empty(R.arm.n + N_DIAG)
        R.reset(prev)
        R.step_into(q, ref, buf)
        R.reset(prev)
        t0 = time.perf_counter_ns()
        R.step_into(q, ref, buf)
        ts.append(time.perf_counter_ns() - t0)
        assert np.isfinite(buf[: R.arm.n]).all()
    ts = np.array(ts) / 1e3
    print(
        f"QPResolver.step_into (daqp, geometry excluded): median {np.median(ts):.1f} us, p99 {np.percentile(ts, 99):.1f} us"
    )


if __name__ == "__main__":
    main()

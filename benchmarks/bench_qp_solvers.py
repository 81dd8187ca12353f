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

Usage::

    .venv/bin/python benchmarks/bench_qp_solvers.py [--states 3000] [--seed 0]
"""

from __future__ import annotations

import argparse
import time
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--proxsuite-states", type=int, default=100, help="proxsuite takes up to seconds per state"
    )
    args = ap.parse_args()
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

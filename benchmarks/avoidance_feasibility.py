"""Is an avoidance scene solvable at all? A coarse check by sweeping the self-motion along the path.

At a tool pose the arm's postures form a one-dimensional self-motion (``analysis.selfmotion``); we
parametrise it by the swivel angle phi of the elbow o4 about the fixed axis from o1 (the s1 joint)
to o6 (the wrist, fixed by the pose), in 1 degree bins. Every 50 ms of the path (the uncontrolled
run's posture there starts the trace) a bin is free if a traced posture in it is clear of every
sphere (signed distance >= 0, our capsules) and within the joint limits. Starting from the start
posture's bin, the reachable set moves by at most ``DPHI`` bins per sample (20 degrees per 50 ms,
7 rad/s: far more than the arm's joint speeds give) through free bins. A scene whose reachable set
empties is infeasible for every redundancy resolution that follows the path exactly (up to the
sampling); a non-empty set does not prove a method can do it (speeds, margins).

The sweep over-approximates what a method can reach (any clear posture in a bin frees it; the
bins between two clear samples count; 20 degrees per 50 ms), so INFEASIBLE is the strong verdict.
What it does not see: (1) other self-motion components of the same pose (other IK branches within
the joint limits), which ``--detail`` finds by IK from 64 random starts
(``analysis.self_motion_family``) and measures (their best clearance, and their joint-space
distance from the traced one: a method tracking the pose cannot jump between components at one
instant); (2) the benchmark scores the tool's position only (< 5 mm) while every method holds the
path's orientation too: the verdict is about following the pose. ``--detail`` also prints, at the time the reachable set empties, the clear swivel intervals
the arm could still reach one sample before, the clear intervals then, and the best clearance on
the traced component.

Usage::

    .venv/bin/python benchmarks/avoidance_feasibility.py 5,7,14   # scene indices of seed 0
    .venv/bin/python benchmarks/avoidance_feasibility.py 5,7,156,167,176 --detail
"""

from __future__ import annotations

import argparse
import time
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.analysis.selfmotion import self_motion_family, trace_self_motion
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.kinematics.transforms import to_body
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()
EVERY = 5  # control steps between samples (50 ms)
NB = 360  # swivel bins (1 degree)
DPHI = 20  # bins the swivel may move per sample


def swivel(Q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Swivel angle (deg, [0, 360)) of the elbow o4 about o1 -> o6 for postures (K, 7) of one pose."""
    Q = np.atleast_2d(Q)
    F = ARM.frames(Q, check_limits=False)
    o1, o4, o6 = (to_body(ARM.T_body_base, F[..., i, :3, 3]) for i in (1, 4, 6))
    u = o6 - o1
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    r0 = np.array([0.0, 0.0, 1.0]) - u[0, 2] * u[0]  # body z across the axis: phi = 0
    r0 /= np.linalg.norm(r0)
    v = o4 - o1
    v -= np.sum(v * u, -1, keepdims=True) * u
    return np.degrees(np.arctan2(np.sum(u * np.cross(r0, v), -1), v @ r0)) % 360.0


def free_bins(Q: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Bins holding a clear posture; the bins between two consecutive clear samples count too."""
    phi = swivel(Q)
    free = np.zeros(NB, bool)
    for i in range(len(phi)):
        if d[i] < 0:
            continue
        free[int(phi[i]) % NB] = True
        if i + 1 < len(phi) and d[i + 1] >= 0:
            step = (phi[i + 1] - phi[i] + 180.0) % 360.0 - 180.0
            if abs(step) < 30.0:
                for x in np.linspace(phi[i], phi[i] + step, int(abs(step)) + 2):
                    free[int(x) % NB] = True
    return free


def intervals(bins: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """The runs of True bins as (first, last) degrees, a run through 359/0 joined (last < first)."""
    runs: list[list[int]] = []
    for j in np.flatnonzero(bins):
        if runs and j == runs[-1][1] + 1:
            runs[-1][1] = int(j)
        else:
            runs.append([int(j), int(j)])
    if len(runs) > 1 and runs[0][0] == 0 and runs[-1][1] == NB - 1:
        runs[0][0] = runs.pop()[0]
    return [(a, b) for a, b in runs]


class Block(NamedTuple):
    """Where the reachable set empties (see :func:`explain`).

    Attributes:
        t: the time (s). reach_before: the reachable clear intervals one sample before (deg).
        free: the clear intervals at t (deg). best: the best clearance on the traced component at
        t (m) and its swivel (deg). others: per other self-motion component at that pose, (its
        smallest joint-space distance from the traced one (rad), its best clearance (m)).
    """

    t: float
    reach_before: list[tuple[int, int]]
    free: list[tuple[int, int]]
    best: tuple[float, float]
    others: list[tuple[float, float]]


def feasible(scene: A.AvoidanceScene) -> tuple[bool, float | None]:
    """(True, None) if a swivel path stays clear; else (False, the time (s) where none is left)."""
    b = explain(scene, components=False)
    return b is None, None if b is None else b.t


def explain(scene: A.AvoidanceScene, components: bool = True) -> Block | None:
    """None if a swivel path stays clear; else where and how the reachable set empties."""
    run = A.run_scene(ARM, scene, A.uncontrolled)
    reach: NDArray[np.bool_] | None = None
    prev = np.zeros(NB, bool)
    for k in range(0, run.q.shape[0], EVERY):
        sm = trace_self_motion(ARM, run.q[k])
        d = A.clearance(ARM, sm.q, scene)
        free = free_bins(sm.q, d)
        before = reach
        if reach is None:
            reach = np.zeros(NB, bool)
            p0 = int(swivel(run.q[0])[0]) % NB
            reach[p0] = free[p0]
        else:
            grown, front = reach.copy(), reach.copy()
            for _ in range(DPHI):  # move within the previous sample's free bins
                front = (np.roll(front, 1) | np.roll(front, -1)) & prev & ~grown
                if not front.any():
                    break
                grown |= front
            reach = grown & free
        prev = free
        if not reach.any():
            others: list[tuple[float, float]] = []
            if components:
                for c in self_motion_family(ARM, sm.T_target, n_starts=64, rng=k):
                    gap = float(np.min(np.linalg.norm(c.q[:, None, :] - sm.q[None, ::5, :], axis=-1)))
                    if gap > 0.1:  # not the traced component
                        others.append((gap, float(A.clearance(ARM, c.q, scene).max())))
            j = int(np.argmax(d))
            reach_before = [] if before is None else intervals(before)
            return Block(
                k * A.DT, reach_before, intervals(free), (float(d[j]), float(swivel(sm.q[j])[0])), others
            )
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", help="comma-separated scene indices")
    ap.add_argument("--seed", type=int, default=A.SEED)
    ap.add_argument("--detail", action="store_true", help="how the set empties; other IK components")
    args = ap.parse_args()
    for i in (int(x) for x in args.scenes.split(",")):
        t0 = time.perf_counter()
        s = A.generate_scene(i, args.seed, ARM)
        b = explain(s, components=args.detail)
        where = "" if b is None else f", no clear swivel left at t = {b.t:.2f} s"
        print(f"scene {i}: {len(s.radii)} spheres, {'feasible' if b is None else 'INFEASIBLE'}{where} "
              f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip
        if b is not None and args.detail:
            print(f"  reachable clear swivel 50 ms before (deg): {b.reach_before}; clear at t: {b.free}")
            print(f"  best clearance on this component at t: {1e3 * b.best[0]:.1f} mm at {b.best[1]:.0f} deg")
            for gap, best in b.others:
                print(
                    f"  another IK component of the pose, {gap:.2f} rad away: best clearance {1e3 * best:.1f} mm"
                )


if __name__ == "__main__":
    main()

"""Geometry benchmark: one ProximityModel step (both arms, Baxter's body, 5 obstacles) beside coal.

Run: ``python benchmarks/bench_geometry.py`` (coal, in the ``test`` extra, is measured beside us).
The scene: the left arm at the thesis start, the right arm at neutral as the other arm (its qdot given),
Baxter's body, and 5 obstacles near the left arm (2 spheres, a capsule, 2 oriented boxes, 2 of them moving).
Timed:

* ``compute``: :meth:`ProximityModel.compute` from Python (input checks, both arms' kinematics, every
  pair's signed distance, closest points, normal, grad and ddt; the pairs within 0.3 m kept);
* the same with every pair kept (influence 10 m);
* coal: the same pairs' signed distances with closest points (``coal.distance``, shapes and placements
  built beforehand, so coal is charged for the distance queries only, without kinematics or Jacobians).

Prints the median of repeated timing rounds and the best round; on a shared, loaded machine the best
round is the nearer to an idle machine's figure (the calibration line, ``arm.state``, shows the load).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import timeit

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.geometry import (
    Box,
    Capsule,
    Obstacle,
    ProximityModel,
    Scene,
    Sphere,
    body_obstacles,
    link_capsules,
)
from baxter_redundancy.geometry.proximity import _BODY_LINKS, _ENV_LINKS, OWN_PAIRS


class Timing(float):
    """The median time of one call (us), with the best round's beside it (``.best``)."""

    best: float

    def __format__(self, spec: str) -> str:
        return f"{float(self):{spec}} us (best round {self.best:{spec}})"


def median_us(fn, number: int, repeat: int) -> Timing:
    """Median time of one call (us) over ``repeat`` rounds of ``number`` calls (and the best round's)."""
    fn()
    times = [t / number * 1e6 for t in timeit.repeat(fn, number=number, repeat=repeat)]
    out = Timing(statistics.median(times))
    out.best = min(times)
    return out


def scene_near(arm: br.Arm, q: np.ndarray) -> Scene:
    """5 obstacles 5-15 cm from the arm's links at q."""
    c = link_capsules(arm, q, frame="body")
    mid = (c.a + c.b) / 2
    return Scene(
        [
            Obstacle("ball", Sphere(mid[4] + [0.0, 0.15, 0.0], 0.05), velocity=(0.0, -0.05, 0.0)),
            Obstacle("ball2", Sphere(mid[2] + [0.0, 0.0, 0.15], 0.04)),
            Obstacle("pole", Capsule(mid[3] + [0.2, -0.1, -0.3], mid[3] + [0.2, -0.1, 0.3], 0.03)),
            Obstacle("table", Box(c.b[6] + [0.0, 0.0, -0.2], (0.4, 0.6, 0.02), rpy=(0.0, 0.0, 0.2))),
            Obstacle(
                "crate",
                Box(mid[5] + [0.1, -0.15, 0.0], (0.05, 0.05, 0.08), quaternion=(0.9, 0.1, 0.2, 0.3)),
                waypoints=[[0.0, *(mid[5] + [0.1, -0.15, 0.0])], [2.0, *(mid[5] + [0.1, -0.05, 0.0])]],
            ),
        ]
    )


def coal_pairs(arm, q, other, q_o, scene: Scene, t: float):
    """(geometry 1, placement 1, geometry 2, placement 2) of every pair ProximityModel tests."""
    import coal

    def capsule(a, b, r):
        L = float(np.linalg.norm(b - a))
        z = (b - a) / L
        x = np.cross(z, [1.0, 0.0, 0.0])
        x /= np.linalg.norm(x)
        return coal.Capsule(r, L), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (a + b) / 2)

    def shape(s):
        if isinstance(s, Sphere):
            return coal.Sphere(s.radius), coal.Transform3s(np.eye(3), s.center)
        if isinstance(s, Capsule):
            return capsule(s.a, s.b, s.radius)
        return coal.Box(*(2 * s.half_extents)), coal.Transform3s(s.rotation, s.center)

    c = link_capsules(arm, q, frame="body")
    co = link_capsules(other, q_o, frame="body")
    links = [capsule(c.a[k], c.b[k], c.radius[k]) for k in range(7)]
    links_o = [capsule(co.a[k], co.b[k], co.radius[k]) for k in range(7)]
    pairs = []
    for s in scene.at(t).shapes:
        pairs += [(*links[k], *shape(s)) for k in _ENV_LINKS]
    for o in body_obstacles():
        pairs += [(*links[k], *shape(o.shape)) for k in _BODY_LINKS]
    pairs += [(*links[j], *links[i]) for i, j in OWN_PAIRS]
    pairs += [(*links[k], *links_o[j]) for k in _ENV_LINKS for j in range(7)]
    return pairs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=2000, help="calls per timing round")
    ap.add_argument("--repeat", type=int, default=15, help="timing rounds")
    args = ap.parse_args()
    left, right = br.baxter.left_arm(), br.baxter.right_arm()
    q, q_o = left.pose("thesis_start"), right.pose("neutral")
    qd_o = np.full(7, 0.1)
    scene = scene_near(left, q)
    t = 0.5
    near = ProximityModel(left, scene, other_arm=right, influence=0.3)
    full = ProximityModel(left, scene, other_arm=right, influence=10.0)
    p_near = near.compute(q, t, q_other=q_o, qdot_other=qd_o)
    p_full = full.compute(q, t, q_other=q_o, qdot_other=qd_o)
    us_near = median_us(lambda: near.compute(q, t, q_other=q_o, qdot_other=qd_o), args.number, args.repeat)
    us_full = median_us(lambda: full.compute(q, t, q_other=q_o, qdot_other=qd_o), args.number, args.repeat)
    us_state = median_us(lambda: left.state(q), args.number, args.repeat)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print(f"calibration: arm.state(q) (FK + J + w, README: 3.4 us on an idle machine): {us_state:6.2f}")
    print("scene: left arm at the thesis start, right arm at neutral (moving), body (5 shapes), 5 obstacles")
    print(f"ProximityModel.compute, pairs within 0.3 m ({len(p_near.d)} of {len(p_full.d)}): {us_near:6.2f}")
    print(f"ProximityModel.compute, every pair ({len(p_full.d)}):            {us_full:6.2f}")
    try:
        import coal
    except ImportError:  # pragma: no cover - coal is in the test extra
        print("coal: not installed (pip install coal)")
        return
    pairs = coal_pairs(left, q, right, q_o, scene, t)
    assert len(pairs) == len(p_full.d)
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    d = np.empty(len(pairs))

    def run_coal() -> None:
        for i, (g1, T1, g2, T2) in enumerate(pairs):
            res.clear()
            d[i] = coal.distance(g1, T1, g2, T2, req, res)

    us_coal = median_us(run_coal, max(1, args.number // 20), args.repeat)
    err = float(np.abs(np.sort(d) - np.sort(p_full.d)).max())
    print(f"coal.distance, the same {len(pairs)} pairs (distances and points only): {us_coal:6.2f}")
    print(f"  (largest difference of the sorted distances: {err:.1e} m)")


if __name__ == "__main__":
    main()

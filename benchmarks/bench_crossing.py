"""Held-out scenes for the reactive QP: a ball crossing the arm at 0.1-0.5 m/s (issue 20, a first family).

Each scene (seeded): the left arm at the thesis start, the tool on a 20 cm line at 5 cm/s along a
random horizontal direction; a ball (radius 3-8 cm) whose straight path at a random speed in
[0.1, 0.5] m/s passes through the middle of the upper arm, elbow or forearm (as placed at the
start) 1-3 s into the run, from a random direction (a third of them from below). The tool path
itself is never blocked by construction: the ball's path keeps 10 cm from the tool along the path,
and the same controller follows the path within 5 mm without the ball (redrawn otherwise). No feasibility check is made: a ball crossing along a link can be
impossible to evade within the speed caps, so the figures are a lower bound of the success on the
feasible scenes.

Methods: QP + clearance (``Controller(resolver="qp", proximity=ProximityModel(arm, scene),
objective=Clearance, k1=30, d_s=5 mm)``) with the predictive rows (default) and without
(``predict=None``). Success: nothing the arm can hit entered (the scene, Baxter's body, its own
links, scored with ``ProximityModel.compute`` at each sample's time), the tool within 5 mm of the
path during the task, the run ``ok``.

Usage::

    .venv/bin/python benchmarks/bench_crossing.py [--scenes 30] [--seed 1]
"""

from __future__ import annotations

import argparse

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Clearance, Controller
from baxter_redundancy.experiments.avoidance import CLEARANCE_BETA, QP_CLEARANCE_K1
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.geometry.capsules import link_capsules
from baxter_redundancy.geometry.scene import Obstacle, Scene
from baxter_redundancy.geometry.shapes import Sphere
from baxter_redundancy.loop import run
from baxter_redundancy.loop.trajectory import Line
from baxter_redundancy.sim import SimulatedBaxter

LINKS = (2, 3, 4)  # upper_arm, elbow, forearm


def scene(arm, q0, rng):
    """(Scene, Line) of one crossing."""
    caps0 = link_capsules(arm, q0, "body")
    while True:
        a = rng.uniform(0, 2 * np.pi)
        line_dir = np.array([np.cos(a), np.sin(a), 0.0])
        traj = Line(arm.fk(q0), line_dir, 0.05, 4.0)
        link = int(rng.choice(LINKS))
        target = 0.5 * (caps0.a[link] + caps0.b[link])
        u = rng.normal(size=3)
        if rng.uniform() < 1 / 3:
            u[2] = abs(u[2]) + 1.0  # from below
        u /= np.linalg.norm(u)
        speed, r, t_hit = rng.uniform(0.1, 0.5), rng.uniform(0.03, 0.08), rng.uniform(1.0, 3.0)
        start = target - u * speed * t_hit
        # the tool path is not blocked: the ball's path keeps 10 cm from the tool path's points
        ts = np.linspace(0, 4.0, 41)
        tool = (arm.T_body_base @ traj.sample(ts).poses())[:, :3, 3]
        ball = start + np.outer(ts, u * speed)
        if np.min(np.linalg.norm(tool - ball, axis=1)) <= r + 0.10:
            continue
        # nor by the arm's own limits, body or links: the same controller follows it without the ball
        free = ProximityModel(arm)
        ctl = Controller(
            arm, Clearance(free, beta=CLEARANCE_BETA), k1=QP_CLEARANCE_K1, resolver="qp", proximity=free,
            d_s=0.005,
        )  # fmt: skip
        if run(SimulatedBaxter(q0={"left": q0}), ctl, traj, position_tolerance=5e-3).ok:
            return Scene([Obstacle("ball", Sphere(start, r), velocity=u * speed)]), traj


def score(arm, prox, res):
    d = [prox.compute(q, t).d for t, q in zip(res.t, res.q, strict=True)]
    dmin = min((x.min() for x in d if len(x)), default=np.inf)
    return bool(res.ok and dmin >= 0.0), dmin


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    rng = np.random.default_rng(args.seed)
    tally = {"predictive": [0, 0], "present rate only": [0, 0]}
    for i in range(args.scenes):
        sc, traj = scene(arm, q0, rng)
        prox = ProximityModel(arm, sc)
        row = []
        for name, predict in (("predictive", 0.25), ("present rate only", None)):
            ctl = Controller(
                arm, Clearance(prox, beta=CLEARANCE_BETA), k1=QP_CLEARANCE_K1, resolver="qp",
                proximity=prox, d_s=0.005, predict=predict,
            )  # fmt: skip
            res = run(SimulatedBaxter(q0={"left": q0}), ctl, traj, position_tolerance=5e-3)
            ok, dmin = score(arm, prox, res)
            tally[name][0] += ok
            tally[name][1] += dmin < 0.0
            row.append(f"{name}: {'ok' if ok else 'FAIL'} {dmin * 1e3:6.1f} mm")
        print(f"scene {i:3d}: " + " | ".join(row))
    for name, (ok, hit) in tally.items():
        print(f"QP + clearance, {name}: {ok}/{args.scenes} succeed, {hit} entered something")


if __name__ == "__main__":
    main()

"""Held-out avoidance benchmark by scene family (issue 20's "honest benchmark").

The scenes come from a generator of their own (below), not from ``experiments/avoidance.py``'s: a
method tuned there is scored here on scenes it was not tuned on. Five families, each drawn from
``numpy.random.default_rng([SALT, seed, family, i])`` alone (scene i of a family and seed is the same
whatever the count asked for):

* ``clutter``: fixed clutter (3-5 spheres, capsules and boxes, each cutting 1-4 cm into the
  uncontrolled run) from a *random start posture*: a random point of the self-motion of a reachable
  start (the thesis start with every joint moved by up to 0.2 rad);
* ``shapes``: 1-2 capsules and boxes (no spheres) cutting 1-4 cm into the upper arm, elbow or forearm
  of the uncontrolled run (k1 = 0);
* ``p2p``: a point-to-point move (15-25 cm, quintic timing, 4 s) turning the hand by 0.3-0.8 rad
  about a random axis, with 1-3 mixed shapes cut into the uncontrolled run;
* ``crossing``: one shape crossing the upper arm, elbow or forearm at 0.1-0.5 m/s (perpendicular to
  the link), reaching it 1-3 s into the run, cutting 1-4 cm into the uncontrolled run there;
* ``below``: one shape rising from below (5-15 cm/s) to 1-4 cm into the elbow of the uncontrolled
  run, then staying.

Starts of ``shapes`` to ``below``: the reachable start above (no self-motion step). Paths of all
but ``p2p``: a line (random direction of {0}) or an arc (radius 5-12 cm) at 4-8 cm/s for 4 s,
orientation held. **Excluded by construction**: a path the uncontrolled arm does not follow within
1 mm without a limit event; a start within 2 cm of the body or its own links, within 5 cm of an
obstacle; any obstacle coming within 5 cm of the wrist or hand (which the tool pose fixes) along the
uncontrolled run at the run's time; the wrist or hand within 2 cm of the body along it. So the tool
path itself is never blocked; what remains is for the redundancy to solve.

Every method is built by the project's own config path (``experiments.runner.build_controller`` of a
validated config: the ``[controller]`` defaults, i.e. ``Controller``'s: d_i = 0.3 m, d_s = 5 mm,
xi = 1 m/s, kp = ko = 10 /s, the default ``ProximityModel(arm, scene)``: scene, body and own links),
with the k1 the project recommends per method (``experiments/avoidance.py``) and runs on
``experiments.avoidance.run_scene`` (a fresh SimulatedBaxter, dt = 10 ms, speed caps).

**Score** (``success_all``): nothing the arm can hit entered (the scene's obstacles where their
motion puts them at each sample's time, Baxter's body, the arm's own links, the other arm at rest:
``ProximityModel.compute``), the tool within 5 mm of the path at every step, no speed or joint limit
exceeded, no command rejected, no exception (``experiments.avoidance.score`` for the limits).

Per scene the planner's verdict (``planning.plan_path`` on the same default model, rate 1 / dt, the
config's ``plan_samples`` and ``plan_d_min``): Plan or Infeasible (with its reason), and plan + track
(``[controller] plan = true``: PlannedPosture in the QP + clearance) on the feasible ones.

Usage::

    python benchmarks/bench_families.py --seed 1 --scenes 20 --json benchmarks/families_ds5.json
    python benchmarks/bench_families.py --seed 2 --scenes 20 --json benchmarks/families_ds5_heldout.json
    python benchmarks/bench_families.py --seed 1 --scenes 5 --families crossing --methods qp-clearance
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy import robots
from baxter_redundancy._io import atomic_write_text
from baxter_redundancy.analysis.selfmotion import trace_self_motion
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.experiments.config import validate
from baxter_redundancy.experiments.runner import build_controller
from baxter_redundancy.geometry import ProximityModel, Scene, link_capsules
from baxter_redundancy.kinematics.so3 import so3_exp
from baxter_redundancy.loop.trajectory import Circle, Line, PointToPoint, Trajectory
from baxter_redundancy.robots import baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.sim import SimulatedBaxter

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_avoidance import machine

SALT = 20  # issue 20: keeps these streams apart from experiments/avoidance.py's
FAMILIES = ("clutter", "shapes", "p2p", "crossing", "below")
TUNING_SEED, HELDOUT_SEED = 1, 2
LINKS = {"upper_arm": 2, "elbow": 3, "forearm": 4}
PATH_LINKS = (5, 6)  # wrist, hand: fixed by the tool pose
# Per robot: (start pose, the capsules obstacles cut into, the capsules the tool pose fixes, the elbow's)
ROBOTS: dict[str, tuple[str, dict[str, int], tuple[int, ...], str]] = {
    "baxter": ("thesis_start", LINKS, PATH_LINKS, "elbow"),
    "panda": ("ready", {"link3": 3, "link4": 4, "link5": 5}, (7, 8), "link4"),
}
DEPTH = (0.01, 0.04)  # m: how deep the uncontrolled run goes into each shape
PATH_CLEARANCE = 0.05  # m: every obstacle this far from the wrist and hand along the uncontrolled run
START_CLEARANCE = 0.05  # m: every obstacle this far from every link at the start
START_FREE = 0.02  # m: the start this far from the body and its own links (and the wrist/hand path)
TRIES = 60

# The methods: the config's [controller] defaults plus the k1 the project recommends for each.
METHODS: dict[str, tuple[str, dict[str, Any]]] = {
    "k1=0": ("k1 = 0", {"resolver": "closed_form", "objective": "none"}),
    "gradient": ("gradient projection (Clearance)", {"objective": "clearance", "k1": A.CLEARANCE_K1}),
    "mk": ("Maciejewski & Klein", {"resolver": "mk", "objective": "none"}),
    "qp": ("QP", {"resolver": "qp", "objective": "none"}),
    "qp-clearance": (
        "QP + clearance",
        {"resolver": "qp", "objective": "clearance", "k1": A.QP_CLEARANCE_K1},
    ),
    "qp-scan": (
        "QP + clearance + self-motion scan",
        {"resolver": "qp", "objective": "clearance", "k1": A.QP_CLEARANCE_K1, "scan": True},  # xi: 2 m/s
    ),
    "plan+track": (
        "plan + track (QP + clearance)",
        {"resolver": "qp", "objective": "clearance", "k1": A.QP_CLEARANCE_K1, "plan": True},
    ),
}
KINDS = ("obstacle", "body", "own link", "other arm")
MOVING = ("crossing", "below")  # the families whose obstacle moves


@dataclass(frozen=True, eq=False)
class FamilyScene:
    """One scene: the start q0 (7,) (rad), the tool path (in {0}) and the obstacles as ``[[obstacle]]``
    tables (in {B}); duck-types ``AvoidanceScene`` for ``experiments.avoidance.run_scene``."""

    family: str
    index: int
    seed: int
    q0: NDArray[np.float64]
    path: Trajectory
    obstacles: list[dict[str, Any]] = field(default_factory=list)

    def trajectory(self, arm: Arm) -> Trajectory:
        return self.path

    @property
    def scene(self) -> Scene:
        return Scene.from_mappings(self.obstacles) if self.obstacles else Scene()

    def to_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "index": self.index,
            "q0": self.q0.tolist(),
            "path": self.path.describe(),
            "obstacles": self.obstacles,
        }


# ---- the generator ------------------------------------------------------------------------------


def _unit(rng: np.random.Generator) -> NDArray[np.float64]:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _perp(rng: np.random.Generator, e: NDArray[np.float64]) -> NDArray[np.float64]:
    """A random unit vector perpendicular to the unit vector e."""
    v = _unit(rng)
    v -= (v @ e) * e
    return v / np.linalg.norm(v)


def _quat_wxyz(R: NDArray[np.float64]) -> list[float]:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return [float(w), float(x), float(y), float(z)]


def _start(arm: Arm, rng: np.random.Generator, self_motion: bool) -> NDArray[np.float64] | None:
    """A reachable start: the thesis start, every joint moved by up to 0.2 rad; with ``self_motion``, a
    random point (0.1 rad from the limits) of its self-motion."""
    q = np.clip(
        np.array(arm.pose(ROBOTS[arm.robot][0])) + rng.uniform(-0.2, 0.2, 7), arm.lower + 0.1, arm.upper - 0.1
    )
    if self_motion:
        try:
            sm = trace_self_motion(arm, q, step=0.05, max_steps=400)
        except Exception:
            return None
        ok = np.flatnonzero(sm.margin > 0.1)
        if not ok.size:
            return None
        q = sm.q[int(rng.choice(ok))]
    return q


def _path(arm: Arm, q0: NDArray[np.float64], rng: np.random.Generator, family: str) -> Trajectory:
    T0 = arm.fk(q0)
    if family == "p2p":
        goal = T0.copy()
        goal[:3, 3] += rng.uniform(0.15, 0.25) * _unit(rng)
        goal[:3, :3] = so3_exp(rng.uniform(0.3, 0.8) * _unit(rng)) @ T0[:3, :3]
        return PointToPoint(T0, goal, 4.0)
    speed = rng.uniform(0.04, 0.08)
    d = _unit(rng)
    if rng.random() < 0.5:
        return Line(T0, d, speed, 4.0)
    return Circle(T0, rng.uniform(0.05, 0.12), d, speed, 4.0, toward=_perp(rng, d))


def _shape(
    rng: np.random.Generator, kinds: tuple[str, ...], P: NDArray[np.float64], e: NDArray[np.float64],
    u: NDArray[np.float64], r_link: float, depth: float, name: str,
) -> dict[str, Any]:  # fmt: skip
    """An ``[[obstacle]]`` table whose surface is ``r_link - depth`` from the link axis point P along u
    (the axis along e): it cuts ``depth`` into the link there."""
    kind = str(rng.choice(kinds))
    if kind == "sphere":
        R = rng.uniform(0.03, 0.08)
        return {
            "name": name,
            "shape": "sphere",
            "center": (P + (r_link + R - depth) * u).tolist(),
            "radius": R,
        }
    if kind == "capsule":
        R, half = rng.uniform(0.02, 0.05), rng.uniform(0.05, 0.15)
        c = P + (r_link + R - depth) * u
        w = _perp(rng, u)
        return {"name": name, "shape": "capsule", "a": (c - half * w).tolist(), "b": (c + half * w).tolist(),
                "radius": R}  # fmt: skip
    h = np.array([rng.uniform(0.02, 0.05), rng.uniform(0.04, 0.12), rng.uniform(0.04, 0.12)])
    v = _perp(rng, u)
    R = np.column_stack([u, v, np.cross(u, v)])
    c = P + (r_link + h[0] - depth) * u
    return {"name": name, "shape": "box", "center": c.tolist(), "half_extents": h.tolist(), "quat_wxyz": _quat_wxyz(R)}  # fmt: skip


def _moved(table: dict[str, Any], dp: NDArray[np.float64]) -> dict[str, Any]:
    out = dict(table)
    for k in ("center", "a", "b"):
        if k in out:
            out[k] = (np.asarray(out[k]) + dp).tolist()
    return out


def _reference_point(table: dict[str, Any]) -> NDArray[np.float64]:
    if "center" in table:
        return np.asarray(table["center"])
    return 0.5 * (np.asarray(table["a"]) + np.asarray(table["b"]))


def _pair_min(model: ProximityModel, Q: NDArray[np.float64], ts: NDArray[np.float64]) -> dict[tuple, float]:
    """The smallest distance over the samples per (kind, other, link)."""
    out: dict[tuple, float] = {}
    for q, t in zip(Q, ts, strict=True):
        p = model.compute(q, float(t))
        for d, kind, other, link in zip(p.d, p.kind, p.other, p.link, strict=True):
            key = (int(kind), int(other), int(link))
            if d < out.get(key, np.inf):
                out[key] = float(d)
    return out


def generate(arm: Arm, family: str, index: int, seed: int) -> FamilyScene:
    """Scene ``index`` of ``family`` and ``seed`` (module doc)."""
    rng = np.random.default_rng([SALT, seed, FAMILIES.index(family), index])
    free = ProximityModel(arm, influence=0.3)
    for _ in range(TRIES):
        q0 = _start(arm, rng, self_motion=family == "clutter")
        if q0 is None:
            continue
        p0 = free.compute(q0)
        if len(p0.d) and p0.d.min() < START_FREE:
            continue
        probe = FamilyScene(family, index, seed, q0, _path(arm, q0, rng, family))
        run = A.run_scene(arm, probe, A.uncontrolled)
        if (
            run.error
            or run.position_error.max() >= A.PATH_TOLERANCE
            or any(k in A.LIMIT_EVENTS for _, k, _ in run.events)
        ):
            continue
        ts = np.arange(len(run.q)) * A.DT
        sub = slice(None, None, 5)
        Qs, tss = run.q[sub], ts[sub]
        body_near = _pair_min(free, Qs, tss)  # the wrist and hand must not meet the body on the path
        if any(d < START_FREE for (kind, _, link), d in body_near.items() if link in ROBOTS[arm.robot][2]):
            continue
        caps = link_capsules(arm, run.q, frame="body", check_limits=False)
        n_obs = {"clutter": (3, 5), "shapes": (1, 2), "p2p": (1, 3)}.get(family, (1, 1))
        n = int(rng.integers(n_obs[0], n_obs[1] + 1))
        kinds = ("capsule", "box") if family == "shapes" else ("sphere", "capsule", "box")
        tables = []
        for j in range(n):
            table = _place(arm, rng, family, kinds, caps, run.q, ts, f"{family}{j}")
            if table is None:
                break
            tables.append(table)
        if len(tables) == n:
            return FamilyScene(family, index, seed, q0, probe.path, tables)
    raise RuntimeError(f"{family} scene {index} of seed {seed}: nothing admissible in {TRIES} draws")


def _place(
    arm: Arm, rng: np.random.Generator, family: str, kinds: tuple[str, ...], caps: Any,
    Q: NDArray[np.float64], ts: NDArray[np.float64], name: str,
) -> dict[str, Any] | None:  # fmt: skip
    """One obstacle of the family cut into the uncontrolled run (Q at times ts), clear of the tool path
    and the start; None if 40 draws find none."""
    steps = len(Q)
    for _ in range(40):
        _, links, path_links, elbow = ROBOTS[arm.robot]
        link = links[elbow] if family == "below" else int(rng.choice(list(links.values())))
        if family in ("crossing", "below"):
            k = int(rng.integers(round(1.0 / A.DT), round(3.0 / A.DT) + 1))
        else:
            k = int(rng.integers(steps // 3, steps))
        a, b = caps.a[k, link], caps.b[k, link]
        e = (b - a) / np.linalg.norm(b - a)
        P = a + rng.uniform(0.1, 0.9) * (b - a)
        if family == "below":
            u = np.array([0.0, 0.0, -1.0]) + 0.3 * _unit(rng)
            u -= (u @ e) * e
            u /= np.linalg.norm(u)
        else:
            u = _perp(rng, e)
        depth = rng.uniform(*DEPTH)
        table = _shape(rng, kinds, P, e, u, float(caps.radius[link]), depth, name)
        t_hit = ts[k]
        if family == "crossing":
            speed = rng.uniform(0.1, 0.5)
            v = speed * _perp(rng, e)
            table = _moved(table, -v * t_hit)  # at t_hit it is where it was placed
            table["velocity"] = v.tolist()
        elif family == "below":
            rise = rng.uniform(0.05, 0.15)
            top = _reference_point(table)
            lift = rise * t_hit
            table = _moved(table, np.array([0.0, 0.0, -lift]))
            bottom = _reference_point(table)
            table["waypoints"] = [[0.0, *bottom.tolist()], [float(t_hit), *top.tolist()]]
        try:
            scene = Scene.from_mappings([table])
        except Exception:
            continue
        model = ProximityModel(arm, scene, body=False, self_collision=False, influence=1.0)
        near = _pair_min(model, Q[::2], ts[::2])
        d_path = min((d for (_, _, lk), d in near.items() if lk in path_links), default=np.inf)
        d_arm = min((d for (_, _, lk), d in near.items() if lk in links.values()), default=np.inf)
        p0 = model.compute(Q[0], 0.0)
        d_start = float(p0.d.min()) if len(p0.d) else np.inf
        if d_path < PATH_CLEARANCE or d_start < START_CLEARANCE:
            continue
        if not -DEPTH[1] - 0.01 <= d_arm <= -DEPTH[0] + 0.002:
            continue  # it must cut 1-4 cm (+1 cm elsewhere on the run) into the uncontrolled run
        return table
    return None


# ---- the runs -----------------------------------------------------------------------------------


def config(method: str, d_s: float | None = None) -> dict[str, Any]:
    """The validated config of a method (``[controller]`` defaults and the method's keys)."""
    ctl = dict(METHODS[method][1])
    if d_s is not None:
        ctl["d_s"] = d_s
    return validate({"controller": ctl})


def _factory(cfg: dict[str, Any], scene: Scene, plan: Any, log: list[int]) -> A.MethodFactory:
    def make(arm: Arm, s: Any, traj: Trajectory, dt: float) -> A.StepFn:
        c = dict(cfg)
        c["obstacle"] = s.obstacles or None
        if c["obstacle"] is None:
            del c["obstacle"]
        ctl = build_controller(arm, c, plan=plan)
        inner = A.observing_step(ctl, traj, dt)
        res = ctl.resolver

        def step(q: NDArray[np.float64], k: int) -> NDArray[np.float64]:
            out = inner(q, k)
            log.append(int(getattr(res, "last_outcome", 0)))
            return out

        return step

    return make


def plan_of(arm: Arm, s: FamilyScene, cfg: dict[str, Any]) -> tuple[Any, float]:
    """The planner's answer on the default model (``[controller]`` plan settings) and its wall time (s)."""
    from baxter_redundancy.planning import plan_path

    c = cfg["controller"]
    model = ProximityModel(arm, s.scene, influence=c["d_i"])
    t0 = time.perf_counter()
    plan = plan_path(
        arm,
        s.path,
        s.q0,
        model,
        rate=1.0 / cfg["run"]["dt"],
        samples=c["plan_samples"],
        d_min=c["plan_d_min"],
        damper_gain=c["xi"],
        damper_stop=c["d_s"],
    )
    return plan, time.perf_counter() - t0


def score(arm: Arm, s: FamilyScene, run: A.SceneRun, outcomes: list[int]) -> dict[str, Any]:
    """success_all and what failed (the first entry, its kind, the path error, the QP's outcomes)."""
    empty = type("NoSpheres", (), {"centers": np.zeros((0, 3)), "radii": np.zeros(0)})()
    sc = A.score(arm, empty, run)  # type: ignore[arg-type]  # limits, path error, body/own/other arm at rest
    other = baxter.right_arm() if arm.robot == "baxter" else None  # the other arm at rest (Baxter's)
    model = ProximityModel(arm, s.scene, other_arm=other, influence=10.0)
    q_other = SimulatedBaxter().joint_positions(other.name) if other is not None else None
    moving = {i for i, ob in enumerate(s.obstacles) if "velocity" in ob or "waypoints" in ob}
    dmin = {k: np.inf for k in KINDS}
    first_hit: dict[str, Any] | None = None
    for i, q in enumerate(run.q):
        p = model.compute(q, i * A.DT, q_other)
        for kind_i, kind in enumerate(KINDS):
            m = p.kind == kind_i
            if m.any():
                dmin[kind] = min(dmin[kind], float(p.d[m].min()))
        if first_hit is None and len(p.d) and p.d.min() < 0:
            j = int(np.argmin(p.d))
            kind = KINDS[int(p.kind[j])]
            if kind == "obstacle":
                kind = "moving obstacle" if int(p.other[j]) in moving else "fixed obstacle"
            first_hit = {
                "t": i * A.DT,
                "kind": kind,
                "d_m": float(p.d[j]),
                "after_relaxed_qp": bool(any(o != 0 for o in outcomes[:i])),
            }
    hit = first_hit is not None
    path_ok = sc.max_path_error < A.SUCCESS_PATH_ERROR
    ok = bool(path_ok and sc.limits_ok and not run.error and not hit)
    k_err = int(np.argmax(run.position_error >= A.SUCCESS_PATH_ERROR)) if not path_ok else -1
    oc = np.bincount(np.asarray(outcomes, dtype=int), minlength=4) if outcomes else np.zeros(4, int)
    if ok:
        category = ""
    elif run.error:
        category = "error"
    elif hit:
        category = f"entered {first_hit['kind']}"  # type: ignore[index]
    elif not sc.limits_ok:
        category = "limits"
    else:
        category = "gave up the path"
    near = None
    if k_err >= 0:  # the nearest pair when the path error first reached 5 mm
        p = model.compute(run.q[k_err], k_err * A.DT, q_other)
        if len(p.d):
            j = int(np.argmin(p.d))
            near = {"kind": KINDS[int(p.kind[j])], "d_m": float(p.d[j]), "link": int(p.link[j])}
    return {
        "scene": s.index,
        "success_all": ok,
        "category": category,
        "first_hit": first_hit,
        "min_clearance_m": {k: (v if np.isfinite(v) else None) for k, v in dmin.items()},
        "max_path_error_m": float(sc.max_path_error),
        "path_error_at_s": None if k_err < 0 else k_err * A.DT,
        "nearest_at_path_error": near,
        "limits_ok": bool(sc.limits_ok),
        "error": run.error,
        "qp_steps": {"relaxed": int(oc[1]), "fallback": int(oc[2]), "stopped": int(oc[3])},
    }


def run_family(
    arm: Arm, family: str, seed: int, n: int, methods: list[str], d_s: float | None, out: dict[str, Any],
    write: Any,
) -> None:  # fmt: skip
    """Generate the family's n scenes, plan them and run every method; fills ``out`` as it goes."""
    cfgs = {m: config(m, d_s) for m in methods}
    plan_cfg = config("plan+track", d_s)
    fam = out.setdefault("families", {}).setdefault(family, {"scenes": [], "verdicts": [], "methods": {}})
    for i in range(n):
        t0 = time.perf_counter()
        try:
            s = generate(arm, family, i, seed)
        except RuntimeError as exc:  # no admissible scene at this index: recorded, and the next one is run
            print(exc, flush=True)
            fam.setdefault("not_generated", []).append(i)
            continue
        t_gen = time.perf_counter() - t0
        plan, t_plan = plan_of(arm, s, plan_cfg)
        verdict = {
            "scene": i,
            "feasible": bool(plan.feasible),
            "reason": None if plan.feasible else plan.reason,
            "t_s": None if plan.feasible else plan.t,
            "cost": float(plan.cost) if plan.feasible else None,
            "plan_s": t_plan,
            "generate_s": t_gen,
        }
        fam["scenes"].append(s.to_dict())
        fam["verdicts"].append(verdict)
        row = []
        for m in methods:
            rec = fam["methods"].setdefault(m, {"name": METHODS[m][0], "per_scene": [], "step_s": []})
            if m == "plan+track" and not plan.feasible:
                rec["per_scene"].append({"scene": i, "success_all": None, "category": "not planned"})
                row.append(f"{m}: -")
                continue
            outcomes: list[int] = []
            run = A.run_scene(
                arm, s, _factory(cfgs[m], s.scene, plan if m == "plan+track" else None, outcomes)
            )
            r = score(arm, s, run, outcomes)
            rec["per_scene"].append(r)
            rec["step_s"].append(float(np.median(run.step_s)) if len(run.step_s) else None)
            row.append(f"{m}: {'ok' if r['success_all'] else r['category'] or 'FAIL'}")
        print(
            f"{family} {i:2d} [{'Plan' if plan.feasible else 'Infeasible ' + str(plan.reason)} "
            f"{t_plan:.1f} s] " + " | ".join(row),
            flush=True,
        )
        summarise(fam, plan_cfg["controller"]["d_s"], family in MOVING)
        write()


def why(r: dict[str, Any], d_s: float, moving: bool) -> str:
    """A failure's category: what went wrong first, and for a path given up the nearest pair then (held
    at d_s by its damper, 3 mm tolerance; or farther, where a moving obstacle's rows held or pushed it)."""
    cat = r["category"]
    if cat != "gave up the path":
        return cat
    n = r.get("nearest_at_path_error")
    if n is None:
        return cat + ": nothing near"
    if n["d_m"] <= d_s + 0.003:
        return f"{cat}: held at d_s ({n['kind']})"
    if moving:
        return f"{cat}: {n['kind']} above d_s, a moving obstacle near"
    return f"{cat}: {n['kind']} above d_s"


def summarise(fam: dict[str, Any], d_s: float, moving: bool) -> None:
    """Per method: success of all scenes and of the planner-feasible ones, the failure categories
    (:func:`why`; ``moving``: the family's obstacles move)."""
    feas = [v["feasible"] for v in fam["verdicts"]]
    fam["n"] = len(feas)
    fam["feasible"] = int(sum(feas))
    for rec in fam["methods"].values():
        per = rec["per_scene"]
        ok = [bool(r["success_all"]) for r in per]
        rec["success"] = int(sum(ok))
        rec["success_feasible"] = int(sum(o for o, f in zip(ok, feas, strict=False) if f))
        cats: dict[str, int] = {}
        for r, f in zip(per, feas, strict=False):
            if r["category"] and r["category"] != "not planned":
                key = why(r, d_s, moving) + ("" if f else " (infeasible)")
                cats[key] = cats.get(key, 0) + 1
        rec["categories"] = dict(sorted(cats.items(), key=lambda kv: -kv[1]))
        rec["entered_after_relaxed_qp"] = sum(
            1
            for r in per
            if r.get("first_hit") and r["first_hit"]["after_relaxed_qp"]
            and r["first_hit"]["kind"] in ("fixed obstacle", "body")
        )  # fmt: skip
        steps = [x for x in rec["step_s"] if x is not None]
        rec["step_median_us"] = float(np.median(steps) * 1e6) if steps else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=TUNING_SEED)
    ap.add_argument("--scenes", type=int, default=20, help="per family")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--robot", default="baxter", choices=sorted(ROBOTS), help="the arm (Baxter: its left)")
    ap.add_argument("--d-s", type=float, default=None, help="override [controller].d_s (m) for every method")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    fams = [f for f in args.families.split(",") if f]
    methods = [m for m in args.methods.split(",") if m]
    bad = [f for f in fams if f not in FAMILIES] + [m for m in methods if m not in METHODS]
    if bad:
        ap.error(f"unknown {bad}; families {FAMILIES}, methods {tuple(METHODS)}")
    arm = baxter.left_arm() if args.robot == "baxter" else robots.load(args.robot)
    out: dict[str, Any] = {
        "machine": machine(),
        "seed": args.seed,
        "role": "tuning" if args.seed == TUNING_SEED else "held-out",
        "robot": "baxter left" if args.robot == "baxter" else args.robot,
        "dt_s": A.DT,
        "success_path_error_m": A.SUCCESS_PATH_ERROR,
        "controller": {k: v for k, v in config("qp")["controller"].items() if k in ("d_i", "d_s", "xi", "kp", "ko")}
        | ({"d_s": args.d_s} if args.d_s is not None else {}),
        "load_average_start": os.getloadavg()[0],
    }  # fmt: skip
    if args.json and Path(args.json).exists():  # keep the other families of the same seed
        old = json.loads(Path(args.json).read_text())
        if (old.get("seed"), old.get("robot"), old.get("controller")) == (
            args.seed,
            out["robot"],
            out["controller"],
        ):
            out["families"] = {k: v for k, v in old.get("families", {}).items() if k not in fams}

    def write() -> None:
        out["load_average_end"] = os.getloadavg()[0]
        if args.json:
            atomic_write_text(args.json, json.dumps(out, indent=1) + "\n")

    for f in fams:
        out.setdefault("families", {}).pop(f, None)
        run_family(arm, f, args.seed, args.scenes, methods, args.d_s, out, write)
    write()
    for f, fam in out["families"].items():
        print(f"{f}: {fam['n']} scenes, {fam['feasible']} feasible")
        for rec in fam["methods"].values():
            print(f"  {rec['name']}: {rec['success']}/{fam['n']}, {rec['success_feasible']}/{fam['feasible']} of "
                  f"feasible; {rec['categories']}")  # fmt: skip


if __name__ == "__main__":
    main()

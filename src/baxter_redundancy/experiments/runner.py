"""Run validated experiment configurations and write run folders.

A run folder holds ``summary.json`` (one entry per run), one sub-folder per run
with ``timeseries.csv`` and ``meta.json``, the figures, and the marker
``.baxter-redundancy-run`` by which the program recognises its own folders
(:class:`RunFolder`, from :mod:`baxter_redundancy._io`). It is written into a
temporary sibling folder and renamed at the end: an interrupted or failed
experiment leaves nothing half-written, and only a folder carrying the marker (or
an empty one) is ever replaced.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy._io import RunFolder, atomic_write_text, check_component, json_text  # noqa: F401 (RunFolder re-exported)
from baxter_redundancy.control import Controller, JointLimits, Manipulability, Objective, Posture, WeightedSum
from baxter_redundancy.errors import (
    BaxterRedundancyError,
    ConfigError,
    InputError,
    JointLimitError,
    digits_apart,
)
from baxter_redundancy.experiments.backends import open_robot
from baxter_redundancy.experiments.config import (
    MAX_SAMPLES,
    RESERVED_NAMES,
    arm_key,
    config_arm,
    is_baxter,
    record_every,
    validate,
)
from baxter_redundancy.kinematics.transforms import to_base
from baxter_redundancy.loop import Circle, Line, PointToPoint, Result, Trajectory, Waypoints, run
from baxter_redundancy.loop.result import TIMESERIES, TimeseriesWriter
from baxter_redundancy.robots import baxter
from baxter_redundancy.robots.arm import Arm

Progress = Callable[[int, int], None]
DistanceFn3 = Callable[[Arm, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


def _to_base(arm: Arm, x: Sequence[float], frame: str, point: bool) -> NDArray[np.float64]:
    """A point (or direction) given in {B} or {0}, expressed in {0}."""
    v = np.asarray(x, dtype=np.float64)
    return v if frame == "base" else to_base(arm.T_body_base, v, point=point)


def initial_configuration(arm: Arm, run_cfg: dict[str, Any], table: str = "[run]") -> NDArray[np.float64]:
    """q0 (rad) of a run table: ``q0_deg`` if given, else the named pose ``q0``.

    ``table`` names the table in the messages (``"[second_arm]"``); the limits are printed
    with the digits that show the value apart from them.
    """
    key = f"{table}.q0_deg" if "q0_deg" in run_cfg else f"{table}.q0"
    try:
        if "q0_deg" in run_cfg:
            q0 = arm.snap_to_limits(np.radians(run_cfg["q0_deg"]))  # a limit written in degrees
        else:
            q0 = arm.pose(run_cfg["q0"])
        return arm.check(q0)
    except JointLimitError as exc:
        # in the file's units, without the library's advice (check_limits=False is no TOML key)
        side = "below the lower" if exc.value < exc.lower else "above the upper"
        v, lo, hi = math.degrees(exc.value), math.degrees(exc.lower), math.degrees(exc.upper)
        n = digits_apart(v, lo, hi)
        nr = digits_apart(exc.value, exc.lower, exc.upper)
        raise ConfigError(
            f"{key}: joint {exc.joint} = {v:.{n}g} deg ({exc.value:.{nr}g} rad) is {side} "
            f"limit; the limits are [{lo:.{n}g}, {hi:.{n}g}] deg"
        ) from None
    except (BaxterRedundancyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{key}: {exc}") from None


def build_trajectory(arm: Arm, q0: NDArray[np.float64], t: dict[str, Any]) -> Trajectory:
    """The trajectory of a validated ``[trajectory]`` table."""
    T0 = arm.fk(q0)
    frame = t["frame"]
    if t["kind"] == "line":
        return Line.along(arm, q0, t["axis"], frame, t["speed"], t["duration"])
    if t["kind"] == "point_to_point":
        goal = T0.copy()
        goal[:3, 3] = _to_base(arm, t["goal"], frame, point=True)
        if "goal_rpy_deg" in t:
            from scipy.spatial.transform import Rotation

            goal[:3, :3] = (
                T0[:3, :3] @ Rotation.from_euler("xyz", t["goal_rpy_deg"], degrees=True).as_matrix()
            )
        return PointToPoint(T0, goal, t["duration"], t["orientation"], t["timing"])
    if t["kind"] == "circle":
        normal = _to_base(arm, t.get("normal", [0.0, 0.0, 1.0]), frame, point=False)
        return Circle(T0, t["radius"], normal, t["speed"], t["duration"])
    pts = [_to_base(arm, p, frame, point=True) for p in t["points"]]
    return Waypoints(T0, pts, t["duration"] / len(pts), t["timing"])


def build_objective(
    arm: Arm, c: dict[str, Any], theta_r: NDArray[np.float64] | None = None
) -> Objective | None:
    """The objective of a validated ``[controller]`` table (theta_r overrides theta_r_deg)."""
    kind = c["objective"]
    obj: Objective | None
    if kind == "manipulability":
        obj = Manipulability()
    elif kind == "posture":
        th = theta_r if theta_r is not None else np.radians(c["theta_r_deg"])
        obj = Posture(th, c.get("h2", 1.0))
    elif kind == "joint_limits":
        obj = JointLimits()
    else:
        obj = None
    if c.get("limits_weight", 0.0) > 0:
        parts = [(1.0, obj)] if obj is not None else []
        obj = WeightedSum([*parts, (c["limits_weight"], JointLimits())])
    return obj


def scene_of(cfg: dict[str, Any], arm: Arm) -> Any:
    """The obstacles of a validated config as a :class:`~baxter_redundancy.geometry.Scene` in {B}.

    ``[[obstacle]]`` tables give the scene; the thesis's single ``[obstacle]`` sphere (centre in
    ``frame``: {B}, or the arm's {0}) gives a scene of that sphere; no obstacle, an empty scene.
    """
    from baxter_redundancy.geometry import Obstacle, Scene, Sphere

    ob = cfg.get("obstacle")
    if ob is None:
        return Scene()
    if isinstance(ob, list):
        return Scene.from_mappings(ob)
    c = np.asarray(ob["center"], dtype=np.float64)
    if ob["frame"] == "base":
        from baxter_redundancy.kinematics.transforms import to_body

        c = to_body(arm.T_body_base, c)
    return Scene([Obstacle("obstacle", Sphere(c, ob["radius"]))])


def proximity_of(cfg: dict[str, Any], arm: Arm, other_arm: Arm | None = None) -> Any:
    """The ProximityModel the controller of a validated config needs, or None (the thesis's closed form).

    The ``qp`` and ``mk`` resolvers and the ``clearance`` objective see the scene, Baxter's body
    (``[controller].avoid_body``), the arm's own links and the other arm (``avoid_self``), within
    ``[controller].d_i``.
    """
    c = cfg["controller"]
    if c["resolver"] == "closed_form" and c["objective"] != "clearance":
        return None
    from baxter_redundancy.robots.capsules import model_of

    if model_of(arm) is None:  # validated: no obstacle, no avoid_self, no clearance (the QP's limits only)
        return None
    from baxter_redundancy.geometry import ProximityModel

    return ProximityModel(
        arm,
        scene_of(cfg, arm),
        body=c["avoid_body"],
        self_collision=c["avoid_self"],
        other_arm=other_arm if c["avoid_self"] else None,
        influence=c["d_i"],
    )


START_TOUCH = 1e-6  # m: a start posture this far inside a shape counts as touching it, not in collision


def check_start_clear(cfg: dict[str, Any], arm: Arm, q0: NDArray[np.float64]) -> None:
    """Refuse an avoidance run (``qp``, ``mk``, ``clearance``) that starts with its links in each other.

    The avoidance keeps a distance from growing negative; it cannot undo a penetration it starts
    in, and the run's results measure the scene's obstacles only: a self-colliding start posture ran
    to an ``ok`` with the Panda's hand 17 cm inside its link0. So a start whose own links (or
    Baxter's body) overlap is refused; a start inside a scene obstacle runs and its negative
    obstacle distance is reported (MuJoCo refuses any start in contact). Touching (d = 0, to
    :data:`START_TOUCH` = 1 um of rounding) is allowed.

    Raises:
        ConfigError: an own-link or body pair of the controller's proximity model has a negative
            signed distance at q0; the message names the deepest one.
    """
    model = proximity_of(cfg, arm)
    if model is None:
        return
    prox = model.compute(q0, 0.0)
    inside = np.flatnonzero((prox.kind != 0) & (prox.d < -START_TOUCH))
    if inside.size == 0:
        return
    i = int(inside[np.argmin(prox.d[inside])])
    raise ConfigError(
        f"[run]: the start posture is in collision: {model.pair_name(prox, i)} "
        f"d = {1e3 * float(prox.d[i]):.4g} mm (< 0); start the avoidance run from a clear posture"
    )


def clearance_function(scene: Any) -> DistanceFn3 | None:
    """``f(arm, Q, t) -> (N,)``: the smallest signed distance of the arm's links to the scene's
    obstacles at the samples' times (the obstacles move), or None for an empty scene."""
    if not len(scene):
        return None
    from baxter_redundancy.geometry import KIND_OBSTACLE, ProximityModel

    models: dict[int, Any] = {}

    def distance(arm: Arm, Q: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
        model = models.get(id(arm))
        if model is None:
            model = models[id(arm)] = ProximityModel(
                arm, scene, body=False, self_collision=False, influence=10.0
            )
        out = np.full(len(Q), np.inf)
        for i in range(len(Q)):
            px = model.compute(Q[i], float(t[i]))
            d = px.d[px.kind == KIND_OBSTACLE]
            if d.size:
                out[i] = d.min()
        return out

    return distance


def obstacle_function(
    cfg: dict[str, Any],
) -> Callable[..., NDArray[np.float64]] | None:
    """``f(arm, Q) -> (N,)`` minimum signed link-sphere distance, or None without obstacle.

    For ``[[obstacle]]`` scenes, ``f(arm, Q, t)`` of :func:`clearance_function`.
    """
    ob = cfg.get("obstacle")
    if ob is None:
        return None
    if isinstance(ob, list):
        from baxter_redundancy.geometry import Scene

        return clearance_function(Scene.from_mappings(ob))
    from baxter_redundancy.geometry import sphere_distance

    center, radius, frame = np.asarray(ob["center"], dtype=np.float64), ob["radius"], ob["frame"]

    def distance(arm: Arm, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        return sphere_distance(arm, Q, center, radius, frame=frame, check_limits=False).min(axis=-1)

    return distance


def plan_of(cfg: dict[str, Any], arm: Arm, q0: NDArray[np.float64], traj: Trajectory) -> Any:
    """``[controller].plan``: the postures planned along the path (:func:`baxter_redundancy.planning.plan_path`).

    The planner sees the scene, Baxter's body (``avoid_body``) and the arm's own links (``avoid_self``)
    within ``d_i``, at the run's rate (1 / ``[run].dt``), with ``plan_samples`` samples per instant and
    ``plan_d_min`` of clearance. When no continuous plan exists but stops for reconfiguration pass the
    path (fixed obstacles), the plan with the fewest stops is returned: the run tracks
    ``plan.retimed(trajectory)`` (the path with its pauses) and records an event per stop.

    Raises:
        ConfigError: no plan exists, with or without stops (the message names the first instant and
            the reason).
    """
    from baxter_redundancy.geometry import ProximityModel
    from baxter_redundancy.planning import plan_path

    c = cfg["controller"]
    model = ProximityModel(
        arm, scene_of(cfg, arm), body=c["avoid_body"], self_collision=c["avoid_self"], influence=c["d_i"]
    )
    try:
        plan = plan_path(
            arm,
            traj,
            q0,
            model,
            rate=1.0 / cfg["run"]["dt"],
            samples=c["plan_samples"],
            d_min=c["plan_d_min"],
            damper_gain=c["xi"],
            damper_stop=c["d_s"],
            allow_stops=True,
        )
    except InputError as e:  # e.g. a path too long to plan at this rate
        raise ConfigError(f"[controller].plan: {e}") from None
    if not plan.feasible:
        raise ConfigError(f"[controller].plan: the path cannot be planned: {plan.message}")
    return plan


PLAN_RECORD = 600  # most planned postures kept in a run's metadata (evenly thinned, for the report)


def plan_meta(plan: Any, dt: float | None = None, d_i: float | None = None) -> dict[str, Any]:
    """A plan's summary for run metadata; with ``dt`` (the run's period, s) also the planned postures
    at most :data:`PLAN_RECORD` of the run's times (``t`` (s), ``q`` (rad), 1e-5 rad), for the report.
    ``damper_gain_m_s``: the gain it was planned for (``[controller].xi``); ``tracking_xi_m_s``: the
    dampers' gain the run tracks it with (:func:`~baxter_redundancy.planning.tracking_gain` of that, with
    the dampers' influence ``d_i`` (m) and ``dt`` when given, as :func:`build_controller` computes it)."""
    from baxter_redundancy.planning import tracking_gain

    xi = plan.options.damper_gain
    extra: dict[str, Any] = {}
    if dt is not None:
        t, q = plan.sampled(dt)
        k = np.unique(np.round(np.linspace(0, len(t) - 1, min(len(t), PLAN_RECORD))).astype(np.intp))
        extra = {"t": np.round(t[k], 6).tolist(), "q": np.round(q[k], 5).tolist()}
    return {
        "samples": plan.samples,
        "stride": plan.stride,
        "rate_hz": plan.options.rate,
        "cost": plan.cost,
        "within_dampers": plan.within_dampers,
        "damper_shortfall_m": plan.damper_shortfall,
        "approach_gain_m_s": plan.approach_gain if math.isfinite(plan.approach_gain) else None,
        "damper_gain_m_s": xi,
        "tracking_xi_m_s": None if xi is None else tracking_gain(plan, xi, d_i=d_i, dt=dt),
        "min_clearance_m": plan.min_clearance,
        "min_w": float(plan.w.min()),
        "min_limit_margin_rad": float(plan.limit_margin.min()),
        "speed_ratio": plan.speed_ratio,
        "stops": len(plan.stops),
        "stop_times_s": [s.t for s in plan.stops],
        "stop_durations_s": [s.duration for s in plan.stops],
        "run_duration_s": plan.run_duration,
        **extra,
    }


def run_config(
    data: dict[str, Any],
    progress: Progress | None = None,
    theta_r: NDArray[np.float64] | None = None,
    stream_to: str | Path | None = None,
    backend: str = "kinematic",
    backend_options: dict[str, Any] | None = None,
) -> Result:
    """One closed-loop run on a fresh robot of ``backend`` (a SimulatedBaxter by default) from a config.

    Args:
        data: the config (validated here).
        progress: ``progress(step, steps)``.
        theta_r: a taught posture (overrides ``[controller].theta_r_deg``).
        stream_to: a run's folder: the recorded samples are streamed to its ``timeseries.csv``
            as the run goes and the returned Result keeps at most ``MAX_SAMPLES`` of them
            (:meth:`Result.save` into that folder keeps the streamed file).
        backend, backend_options: the robot (:func:`baxter_redundancy.experiments.backends.open_robot`):
            ``"kinematic"``, ``"mujoco"`` (options ``video``, ``viewer``) or ``"ros"``.
    """
    cfg = validate(data)
    if "second_arm" in cfg:
        raise ConfigError("a config with [second_arm] runs both arms: use run_experiment (or `track`)")
    r, c = cfg["run"], cfg["controller"]
    if not is_baxter(cfg) and backend == "ros":  # before any work
        raise ConfigError(
            f"--backend ros runs Baxter only; {arm_key(cfg)} runs on --backend kinematic or mujoco"
        )
    arm = config_arm(cfg)
    key = arm_key(cfg)
    q0 = initial_configuration(arm, r)
    traj = build_trajectory(arm, q0, cfg["trajectory"])
    if c["teach"] and theta_r is None:
        theta_r = teach(arm, cfg)["theta_r"]
    check_start_clear(cfg, arm, q0)
    plan = plan_of(cfg, arm, q0, traj) if c["plan"] else None
    ctl = build_controller(arm, cfg, theta_r, plan=plan)
    meta: dict[str, Any] = {"config": cfg}
    duration = r.get("duration")
    if plan is not None:
        meta["plan"] = plan_meta(plan, r["dt"], c["d_i"])
        if plan.stops:  # the path with its pauses; a set duration grows by them
            traj = plan.retimed(traj)
            duration = None if duration is None else duration + plan.run_duration - plan.duration
    path = None if stream_to is None else Path(stream_to) / TIMESERIES
    with (
        open_robot(
            backend,
            {key: arm},
            {key: q0},
            backend_options,
            spheres=obstacle_spheres(cfg),
            scene=scene_or_none(cfg),
        ) as robot,
        TimeseriesWriter(path) if path is not None else nullcontext() as sink,
    ):
        res = run(
            robot,
            ctl,
            traj,
            duration,
            arm=key,
            record_every=record_every(cfg),
            obstacle_distance=obstacle_function(cfg),
            name=r["name"],
            meta=meta,
            seed=r["seed"],
            progress=progress,
            position_tolerance=r["position_tolerance_m"],
            orientation_tolerance=r["orientation_tolerance_rad"],
            sink=sink,
            keep=MAX_SAMPLES,
        )
        timing = getattr(robot, "timing", None)  # a real-time robot (BaxterROS): its step timing
    if timing is not None:
        res.stats.update(timing_stats(timing))
    if plan is not None and plan.stops:
        _record_stops(res, plan, key)
    res.timeseries = path
    if backend != "kinematic":
        res.meta["backend"] = backend
    return res


def _record_stops(res: Result, plan: Any, arm_name: str) -> None:
    """A planned run's stops: one ``plan_stop`` event each (in time order with the robot's) and
    ``plan_stops`` (their number) in the stats, beside the run's outcome."""
    from baxter_redundancy.robots.robot import Event

    for s in plan.stops:
        what = (f"planned stop for reconfiguration at path time {s.path_time:.3f} s: the tool holds its pose for "
                f"{s.duration:.2f} s while the arm moves along its self-motion (samples {s.from_sample} -> "
                f"{s.to_sample})")  # fmt: skip
        res.events.append(Event(s.t, arm_name, "plan_stop", -1, what))
    res.events.sort(key=lambda e: e.t)
    res.stats["plan_stops"] = len(plan.stops)


def build_controller(
    arm: Arm,
    cfg: dict[str, Any],
    theta_r: NDArray[np.float64] | None = None,
    other_arm: Arm | None = None,
    plan: Any = None,
) -> Controller:
    """The Controller of a validated config's ``[controller]`` and ``[run].dt`` for ``arm``.

    ``other_arm``: the other arm of a two-arm run (a moving obstacle for ``qp``/``mk``/``clearance``).
    ``plan``: a feasible :class:`~baxter_redundancy.planning.Plan` (``[controller].plan``): its postures
    become the null-space objective (:func:`~baxter_redundancy.planning.tracking_objective`, with the
    clearance gradient too for objective ``'clearance'``); the QP's and M-K's dampers get the gain the
    plan needs (:func:`~baxter_redundancy.planning.tracking_gain`, at least ``xi``), and no predictive
    rows: the plan has looked ahead along the obstacles' known motion for the whole path, and the
    rows' straight-line extrapolation of the arm for 0.25 s (a plan turns it around an obstacle) held
    it off a passage the plan used (family benchmark, seed 2 ``below`` 6).

    ``[controller] scan = true`` (objective ``'clearance'``, no plan): the clearance gradient plus
    :class:`~baxter_redundancy.planning.SelfMotionScan` on the same model; the predictive rows stay
    (without them the family benchmark's tuning seed passed one scene more, 84 of 85, the held-out
    seed none more, and one more infeasible scene entered a moving obstacle: they are a safety layer).
    """
    c = cfg["controller"]
    proximity = proximity_of(cfg, arm, other_arm)
    if plan is not None:
        from baxter_redundancy.control import Clearance
        from baxter_redundancy.planning import tracking_objective

        clear = Clearance(proximity) if c["objective"] == "clearance" else None
        objective: Objective | None = tracking_objective(plan, c["k1"], clearance=clear)
    elif c["objective"] == "clearance" and c.get("scan"):
        from baxter_redundancy.control import Clearance, WeightedSum
        from baxter_redundancy.planning import SelfMotionScan

        objective = WeightedSum([(1.0, Clearance(proximity)), (1.0, SelfMotionScan(arm, proximity))])
    elif c["objective"] == "clearance":
        from baxter_redundancy.control import Clearance

        objective = Clearance(proximity)
    elif c["resolver"] != "closed_form":
        objective = None  # qp: 'manipulability' is NEO's term (manipulability_weight), not k1 xi
    else:
        objective = build_objective(arm, c, theta_r)
    extra: dict[str, Any] = {}
    if c["resolver"] != "closed_form":
        extra = {
            "resolver": c["resolver"],
            "proximity": proximity,
            "d_i": c["d_i"],
            "d_s": c["d_s"],
            "xi": c["xi"],
            "manipulability": c["manipulability_weight"] if c["objective"] == "manipulability" else 0.0,
        }
        if plan is not None:  # the plan looked ahead: dampers at the gain it needs, no predictive rows
            from baxter_redundancy.planning import tracking_gain

            extra["xi"] = tracking_gain(plan, c["xi"], d_i=c["d_i"], dt=cfg["run"]["dt"])
            extra["predict"] = None
    return Controller(
        arm,
        objective,
        k1=c["k1"],
        kp=c["kp"],
        ko=c["ko"],
        task=c["task"],
        dt=cfg["run"]["dt"],
        method=c["method"],
        lam_max=c["lam_max"],
        eps=c["eps"],
        gain_bound=tuple(c["gain_bound"]) if "gain_bound" in c else None,
        max_acceleration=c.get("max_acceleration"),
        **extra,
    )


def run_experiment(
    data: dict[str, Any],
    progress: Progress | None = None,
    stream_to: str | Path | None = None,
    backend: str = "kinematic",
    backend_options: dict[str, Any] | None = None,
) -> list[Result]:
    """The runs of a config: one (:func:`run_config`), or both arms' with a ``[second_arm]`` table.

    With ``[second_arm]`` both arms run in one loop (:func:`~baxter_redundancy.loop.run_arms`), each
    with the ``[controller]``'s parameters (for ``qp``/``mk``/``clearance`` the other arm is a moving
    obstacle); the results are named ``<name>_<arm>``, and each one's stats give the smallest
    distance between the two arms' links over the run (``min_arm_distance_m``).

    ``stream_to`` (the run's folder ``<parent>/<name>``): the samples are streamed as the run
    goes to ``timeseries.csv`` in it, or with ``[second_arm]`` in each arm's folder beside it,
    ``<parent>/<name>_<arm>``; each Result keeps at most ``MAX_SAMPLES`` of them.
    """
    cfg = validate(data)
    if "second_arm" not in cfg:
        return [
            run_config(cfg, progress, stream_to=stream_to, backend=backend, backend_options=backend_options)
        ]
    from baxter_redundancy.loop import ArmPlan, Relative, run_arms

    r, sa = cfg["run"], cfg["second_arm"]
    if cfg["controller"]["plan"]:
        raise ConfigError(
            "[controller].plan = true plans one arm's path; a run with [second_arm] is not planned yet"
        )
    first = baxter.arm(r["arm"], tool=r["tool"])
    side2 = "right" if r["arm"] == "left" else "left"
    second = baxter.arm(side2, tool=r["tool"])
    q1 = initial_configuration(first, r)
    q2 = initial_configuration(second, {k: v for k, v in sa.items() if k in ("q0", "q0_deg")})
    traj1 = build_trajectory(first, q1, cfg["trajectory"])
    duration = r.get("duration", traj1.duration)
    if sa["task"] == "relative":
        traj2: Any = Relative.hold(r["arm"], first, q1, second, q2, duration)
    elif sa["task"] == "trajectory":
        traj2 = build_trajectory(second, q2, sa["trajectory"])
    else:
        from baxter_redundancy.loop import PointToPoint

        T2 = second.fk(q2)
        traj2 = PointToPoint(T2, T2, duration)  # hold: the hand stays where it starts
    fn = obstacle_function(cfg)
    streams = None
    if stream_to is not None:  # each arm's samples to its folder <parent>/<name>_<arm> as the run goes
        folders = {a: Path(stream_to).parent / f"{r['name']}_{a}" for a in (r["arm"], side2)}
        streams = _PairedStreams({r["arm"]: first, side2: second}, folders, MAX_SAMPLES)
    plans = [
        ArmPlan(
            r["arm"], build_controller(first, cfg, other_arm=second), traj1, fn, f"{r['name']}_{r['arm']}"
        ),
        ArmPlan(side2, build_controller(second, cfg, other_arm=first), traj2, fn, f"{r['name']}_{side2}"),
    ]
    with open_robot(
        backend, {r["arm"]: first, side2: second}, {r["arm"]: q1, side2: q2}, backend_options,
        spheres=obstacle_spheres(cfg), scene=scene_or_none(cfg),
    ) as robot:  # fmt: skip
        out = run_arms(
            robot,
            plans,
            r.get("duration"),
            record_every=record_every(cfg),
            position_tolerance=r["position_tolerance_m"],
            orientation_tolerance=r["orientation_tolerance_rad"],
            meta={"config": cfg},
            seed=r["seed"],
            **({} if streams is None else {"sinks": streams.sinks(), "keep": 2, "done": streams.done}),
        )
    if streams is not None:
        return streams.results(out, plans, backend)
    a, b = out[r["arm"]], out[side2]
    # at every sample time of either arm, the other arm at its latest sample (past its end: where
    # it rests), so that the arm still moving is measured against the one that stopped
    T = np.union1d(a.t, b.t)
    d = arm_distance(first, a.q[_held(a.t, T)], second, b.q[_held(b.t, T)])
    for res in (a, b):
        res.stats["min_arm_distance_m"] = float(d.min()) if d.size else None
        # the clearance: to the scene's obstacles and the other arm (held at its last sample)
        dd = d[np.searchsorted(T, res.t)]
        res.obstacle_distance = dd if res.obstacle_distance is None else np.minimum(res.obstacle_distance, dd)
        if backend != "kinematic":
            res.meta["backend"] = backend
    return [a, b]


def _held(t: NDArray[np.float64], at: NDArray[np.float64]) -> NDArray[np.intp]:
    """For each time of ``at`` (s), the index of the latest sample of ``t`` (s, sorted) at or before it."""
    return np.maximum(np.searchsorted(t, at, side="right") - 1, 0)


class _PairedStreams:
    """Both arms' recorded samples streamed to their ``timeseries.csv`` as a two-arm run goes.

    Each arm's clearance column is the smaller of its scene clearance and the distance between
    the two arms' links at the sample's time, the other arm at its latest sample then (past its
    last sample: where it rests), as :func:`run_experiment` computes it after an unstreamed run. Each arm's Result
    keeps at most ``keep`` samples in memory: every s-th (s = 1, doubled whenever they would
    exceed ``keep``) and the last; a run of at most ``keep`` samples keeps them all, and then gives
    the unstreamed run's Results exactly.

    Args:
        arms: the two arms by name (the first plan's first).
        folders: each arm's run folder (its ``timeseries.csv`` is written there).
        keep: the most samples an arm's Result keeps (>= 2).
    """

    def __init__(self, arms: dict[str, Arm], folders: dict[str, Path], keep: int) -> None:
        self.arms, self.names, self.keep = arms, list(arms), max(2, int(keep))
        self.writers = {n: TimeseriesWriter(folders[n] / TIMESERIES) for n in arms}
        self.pending: dict[str, list[Result]] = {n: [] for n in arms}
        self.off = dict.fromkeys(arms, 0)  # samples of the first pending block already written
        self.index = dict.fromkeys(arms, 0)  # samples written so far
        self.kept: dict[str, list[tuple[NDArray[np.intp], Result]]] = {n: [] for n in arms}
        self.stride = dict.fromkeys(arms, 1)
        self.last: dict[str, tuple[int, Result] | None] = dict.fromkeys(arms)
        self.finished: set[str] = set()
        self.q_last: dict[str, NDArray[np.float64] | None] = dict.fromkeys(arms)  # last written sample's q
        self.d_min = math.inf

    def sinks(self) -> dict[str, Callable[[Result], None]]:
        """One sink per arm, for :func:`~baxter_redundancy.loop.run_arms`."""
        return {n: (lambda block, n=n: self._feed(n, block)) for n in self.names}

    def done(self, name: str) -> None:
        """``name``'s loop has ended: the other arm's later samples get the last distance."""
        self.finished.add(name)
        self._drain()

    def _feed(self, name: str, block: Result) -> None:
        self.pending[name].append(block)
        self._drain()

    def _head(self, name: str) -> int:
        """Samples left in ``name``'s first pending block (0: none pending)."""
        p = self.pending[name]
        return len(p[0].t) - self.off[name] if p else 0

    def _take(self, name: str, m: int) -> Result:
        blk, o = self.pending[name][0], self.off[name]
        part = blk if (o == 0 and m == len(blk.t)) else blk.take(np.arange(o, o + m))
        self.off[name] += m
        if self.off[name] == len(blk.t):
            self.pending[name].pop(0)
            self.off[name] = 0
        return part

    def _times(self, name: str) -> NDArray[np.float64]:
        """The times (s) of the samples left in ``name``'s first pending block."""
        return self.pending[name][0].t[self.off[name] :]

    def _drain(self) -> None:
        a, b = self.names
        while True:
            ha, hb = self._head(a), self._head(b)
            if ha and hb:
                ta, tb = self._times(a), self._times(b)
                if ta[0] == tb[0]:  # the same times: paired
                    m = min(ha, hb)
                    same = ta[:m] == tb[:m]
                    m = m if same.all() else int(np.argmin(same))
                    pa, pb = self._take(a, m), self._take(b, m)
                    d = arm_distance(self.arms[a], pa.q, self.arms[b], pb.q)
                    self.d_min = min(self.d_min, float(d.min()))
                    self._write(a, pa, d)
                    self._write(b, pb, d)
                    continue
                # the earlier one's samples before the other's next: against the other's latest sample
                n, o, tn, to = (a, b, ta, tb) if ta[0] < tb[0] else (b, a, tb, ta)
                self._alone(n, o, max(1, int(np.searchsorted(tn, to[0]))))
            elif ha and b in self.finished:
                self._alone(a, b, ha)
            elif hb and a in self.finished:
                self._alone(b, a, hb)
            else:
                return

    def _alone(self, name: str, other: str, m: int) -> None:
        """Write ``m`` of ``name``'s samples, measured against ``other`` at its latest sample."""
        part = self._take(name, m)
        q = self.q_last[other]
        if q is None and self.pending[other]:  # nothing of the other's written yet: its first sample
            q = self.pending[other][0].q[self.off[other]]
        d = None
        if q is not None:
            d = arm_distance(
                self.arms[name], part.q, self.arms[other], np.repeat(q[None], len(part.t), axis=0)
            )
            self.d_min = min(self.d_min, float(d.min()))
        self._write(name, part, d)

    def _write(self, name: str, part: Result, d: NDArray[np.float64] | None) -> None:
        if d is not None:
            od = part.obstacle_distance
            part.obstacle_distance = d if od is None else np.minimum(od, d)
        self.writers[name](part)
        self.q_last[name] = np.array(part.q[-1])
        m = len(part.t)
        idx = self.index[name] + np.arange(m)
        sel = np.flatnonzero(idx % self.stride[name] == 0)
        if sel.size:
            self.kept[name].append((idx[sel], part.take(sel)))
        self.last[name] = (int(idx[-1]), part.take(np.array([m - 1])))
        self.index[name] += m
        while sum(len(i) for i, _ in self.kept[name]) > self.keep - 1:  # room for the last
            s = self.stride[name] = 2 * self.stride[name]
            self.kept[name] = [
                (i[i % s == 0], r.take(np.flatnonzero(i % s == 0)))
                for i, r in self.kept[name]
                if (i % s == 0).any()
            ]

    def results(self, out: dict[str, Result], plans: Sequence[Any], backend: str) -> list[Result]:
        """Close the files; each arm's Result: its kept samples with the loop's events, stats and meta."""
        from baxter_redundancy.loop.dual import Relative, _relative_stats

        self.finished.update(self.names)
        self._drain()
        for w in self.writers.values():
            w.close()
        res = {}
        for n in self.names:
            parts = [r for _, r in self.kept[n]]
            last = self.last[n]
            if last is not None and not (self.kept[n] and self.kept[n][-1][0][-1] == last[0]):
                parts.append(last[1])
            loop = out[n]
            r = Result.concatenate(parts)
            r.events, r.stats, r.meta, r.timeseries = loop.events, loop.stats, loop.meta, self.writers[n].path
            if "samples_in_memory_every" in r.stats:  # the loop's, of the samples it kept for nothing
                r.stats["samples_in_memory_every"] = self.stride[n]
            res[n] = r
        for p in plans:  # the relative task's figures, over the samples kept (the loop's were dropped)
            if isinstance(p.trajectory, Relative):
                _relative_stats(p.trajectory, res[p.trajectory.leader], res[p.arm])
        for r in res.values():
            r.stats["min_arm_distance_m"] = self.d_min if math.isfinite(self.d_min) else None
            if backend != "kinematic":
                r.meta["backend"] = backend
        return [res[n] for n in self.names]


def arm_distance(
    arm: Arm, Q: NDArray[np.float64], other: Arm, Q_other: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The smallest signed distance (m) between two arms' link capsules at matching samples, (N,)."""
    from baxter_redundancy.geometry import KIND_OTHER_ARM, ProximityModel

    model = ProximityModel(arm, body=False, self_collision=False, other_arm=other, influence=10.0)
    n = min(len(Q), len(Q_other))
    out = np.full(n, np.inf)
    for i in range(n):
        px = model.compute(Q[i], q_other=Q_other[i])
        d = px.d[px.kind == KIND_OTHER_ARM]
        if d.size:
            out[i] = d.min()
    return out


def scene_or_none(cfg: dict[str, Any]) -> Any:
    """The ``[[obstacle]]`` scene of a validated config (the MuJoCo model's obstacles), or None."""
    ob = cfg.get("obstacle")
    if not isinstance(ob, list):
        return None
    from baxter_redundancy.geometry import Scene

    return Scene.from_mappings(ob)


def obstacle_spheres(cfg: dict[str, Any]) -> list[tuple[list[float], float]]:
    """The thesis's ``[obstacle]`` sphere of a validated config as ``[(center in {B} (m), radius (m))]``
    (the MuJoCo model's; ``[[obstacle]]`` scenes go in whole: :func:`scene_or_none`)."""
    ob = cfg.get("obstacle")
    if ob is None or isinstance(ob, list):
        return []
    c = np.asarray(ob["center"], dtype=np.float64)
    if ob["frame"] == "base":
        from baxter_redundancy.kinematics.transforms import to_body

        c = to_body(baxter.arm(cfg["run"]["arm"], tool=cfg["run"]["tool"]).T_body_base, c)
    return [(c.tolist(), float(ob["radius"]))]


def timing_stats(timing: Any) -> dict[str, Any]:
    """``Result.stats`` entries of a real-time robot's step timing (overruns, periods in s)."""
    p = timing.periods
    return {
        "step_overruns": int(timing.overruns),
        "step_worst_late_s": float(timing.worst_late),
        "step_period_median_s": float(np.median(p)) if len(p) else None,
        "step_period_p99_s": float(np.percentile(p, 99)) if len(p) else None,
        "state_worst_age_s": float(timing.worst_state_age),
    }


def first_contact(result: Result) -> int | None:
    """Index of the first sample with a negative obstacle distance, or None."""
    if result.obstacle_distance is None:
        return None
    hit = np.flatnonzero(result.obstacle_distance < 0)
    return int(hit[0]) if hit.size else None


def teach(arm: Arm, cfg: dict[str, Any], clearance: float | None = None) -> dict[str, Any]:
    """Teach theta_r (thesis ch. IV §2): run uncontrolled, stop at the first contact,
    move there in the null space only (tool fixed) until clear of the sphere.

    Returns ``{"theta_r", "q_hit", "t_hit", "teach"}`` (the last a TeachResult).

    Raises:
        ConfigError: the uncontrolled run never touches the obstacle, or teaching fails.
    """
    from baxter_redundancy.experiments.config import merged

    plain = merged(cfg, controller={"k1": 0.0, "teach": False, "objective": "none"})
    return teach_from(run_config(plain), arm, cfg, clearance)


def teach_from(
    result: Result, arm: Arm, cfg: dict[str, Any], clearance: float | None = None
) -> dict[str, Any]:
    """As :func:`teach`, from an uncontrolled run already made."""
    from baxter_redundancy.geometry import teach_posture

    k = first_contact(result)
    if k is None:
        raise ConfigError(
            "[controller].teach: the uncontrolled run never touches the obstacle; nothing to teach"
        )
    ob = cfg["obstacle"]
    clearance = cfg["controller"]["teach_clearance"] if clearance is None else clearance
    tr = teach_posture(arm, result.q[k], ob["center"], ob["radius"], clearance=clearance, frame=ob["frame"])
    if not tr.success:
        raise ConfigError(f"[controller].teach: no clear posture found at the contact pose ({tr.message})")
    return {"theta_r": tr.theta_r, "q_hit": result.q[k], "t_hit": float(result.t[k]), "teach": tr}


def summary_entry(result: Result, directory: str) -> dict[str, Any]:
    """The ``summary.json`` entry of a run."""
    s = result.summary()
    return {
        "name": s["name"],
        "k1": s["k1"],
        "min_w": s["min_w"],
        "max_path_error_m": s["max_path_error_m"],
        "max_orientation_error_rad": s["max_orientation_error_rad"],
        "min_obstacle_distance_m": s["min_obstacle_distance_m"],
        "min_sigma": s["min_sigma"],
        "events": s["events"],
        "ok": s["ok"],
        "reason": s["reason"],
        "dir": directory,
    }


def write_results(folder: Path, results: Iterable[Result], extra: dict[str, Any] | None = None) -> list[dict]:
    """Save each result in ``folder/<name>/`` and write ``folder/summary.json`` (atomically).

    Raises:
        ConfigError: a result's name is not one safe folder name, is one of the run
            folder's own entries (``summary.json``, ``experiment.json``, ``figures``)
            or repeats an earlier name; nothing is written then.
    """
    results = list(results)
    seen: set[str] = set()
    for res in results:
        check_component(res.name, "[run].name")
        if res.name in RESERVED_NAMES:
            raise ConfigError(f"[run].name {res.name!r} is reserved for the run folder's own files")
        if res.name in seen:
            raise ConfigError(f"[run].name {res.name!r} is given to two runs of one folder")
        seen.add(res.name)
    entries = []
    for res in results:
        res.save(folder / res.name)
        entries.append(summary_entry(res, res.name))
    atomic_write_text(folder / "summary.json", json_text(entries))  # valid JSON: non-finite values are null
    if extra:
        atomic_write_text(folder / "experiment.json", json_text(extra))
    return entries

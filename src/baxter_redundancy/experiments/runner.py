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

import json
import math
from collections.abc import Callable, Iterable, Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy._io import RunFolder, atomic_write_text, check_component  # noqa: F401 (RunFolder re-exported)
from baxter_redundancy.control import Controller, JointLimits, Manipulability, Objective, Posture, WeightedSum
from baxter_redundancy.errors import BaxterRedundancyError, ConfigError, JointLimitError
from baxter_redundancy.experiments.backends import open_robot
from baxter_redundancy.experiments.config import MAX_SAMPLES, record_every, validate
from baxter_redundancy.kinematics.transforms import to_base
from baxter_redundancy.loop import Circle, Line, PointToPoint, Result, Trajectory, Waypoints, run
from baxter_redundancy.loop.result import TIMESERIES, TimeseriesWriter, _json_default
from baxter_redundancy.robots import baxter
from baxter_redundancy.robots.arm import Arm

Progress = Callable[[int, int], None]


def _to_base(arm: Arm, x: Sequence[float], frame: str, point: bool) -> NDArray[np.float64]:
    """A point (or direction) given in {B} or {0}, expressed in {0}."""
    v = np.asarray(x, dtype=np.float64)
    return v if frame == "base" else to_base(arm.T_body_base, v, point=point)


def initial_configuration(arm: Arm, run_cfg: dict[str, Any]) -> NDArray[np.float64]:
    """q0 (rad) of a run table: ``q0_deg`` if given, else the named pose ``q0``."""
    key = "[run].q0_deg" if "q0_deg" in run_cfg else "[run].q0"
    try:
        if "q0_deg" in run_cfg:
            q0 = arm.snap_to_limits(np.radians(run_cfg["q0_deg"]))  # a limit written in degrees
        else:
            q0 = arm.pose(run_cfg["q0"])
        return arm.check(q0)
    except JointLimitError as exc:
        # in the file's units, without the library's advice (check_limits=False is no TOML key)
        side = "below the lower" if exc.value < exc.lower else "above the upper"
        raise ConfigError(
            f"{key}: joint {exc.joint} = {math.degrees(exc.value):.6g} deg ({exc.value:.6g} rad) is {side} "
            f"limit; the limits are [{math.degrees(exc.lower):.6g}, {math.degrees(exc.upper):.6g}] deg"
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


def obstacle_function(
    cfg: dict[str, Any],
) -> Callable[[Arm, NDArray[np.float64]], NDArray[np.float64]] | None:
    """``f(arm, Q) -> (N,)`` minimum signed link-sphere distance, or None without obstacle."""
    ob = cfg.get("obstacle")
    if ob is None:
        return None
    from baxter_redundancy.geometry import sphere_distance

    center, radius, frame = np.asarray(ob["center"], dtype=np.float64), ob["radius"], ob["frame"]

    def distance(arm: Arm, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        return sphere_distance(arm, Q, center, radius, frame=frame, check_limits=False).min(axis=-1)

    return distance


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
        backend, backend_options: the robot (:func:`baxter_redundancy.experiments.backends.open_robot`).
    """
    cfg = validate(data)
    r, c = cfg["run"], cfg["controller"]
    arm = baxter.arm(r["arm"], tool=r["tool"])
    q0 = initial_configuration(arm, r)
    traj = build_trajectory(arm, q0, cfg["trajectory"])
    if c["teach"] and theta_r is None:
        theta_r = teach(arm, cfg)["theta_r"]
    ctl = Controller(
        arm,
        build_objective(arm, c, theta_r),
        k1=c["k1"],
        kp=c["kp"],
        ko=c["ko"],
        task=c["task"],
        dt=r["dt"],
        method=c["method"],
        lam_max=c["lam_max"],
        eps=c["eps"],
        gain_bound=tuple(c["gain_bound"]) if "gain_bound" in c else None,
        max_acceleration=c.get("max_acceleration"),
    )
    path = None if stream_to is None else Path(stream_to) / TIMESERIES
    with (
        open_robot(backend, arm, q0, backend_options) as robot,
        TimeseriesWriter(path) if path is not None else nullcontext() as sink,
    ):
        res = run(
            robot,
            r["arm"],
            ctl,
            traj,
            r.get("duration"),
            record_every=record_every(cfg),
            obstacle_distance=obstacle_function(cfg),
            name=r["name"],
            meta={"config": cfg},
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
    res.timeseries = path
    return res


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


RESERVED_NAMES = frozenset({"summary.json", "experiment.json", "figures"})  # the run folder's own entries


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
    atomic_write_text(folder / "summary.json", json.dumps(entries, indent=2, default=_json_default) + "\n")
    if extra:
        atomic_write_text(
            folder / "experiment.json", json.dumps(extra, indent=2, default=_json_default) + "\n"
        )
    return entries

"""The report's data: JSON-able dicts built from Result objects, search and self-motion results.

Everything is expressed in Baxter's body frame {B} (the URDF ``base`` link), metres and
radians. Geometry comes from the layers below (:func:`baxter_redundancy.geometry.link_capsules`
for the arm capsules, :func:`baxter_redundancy.kinematics.transforms.to_body` for points given
in an arm base frame {0}); nothing here computes kinematics.

A *scene* is a list of shapes, each a dict with ``kind`` one of

* ``"sphere"``: ``center`` (3,), ``radius``; a moving one has ``centers`` (N, 3), one per frame;
* ``"capsule"``: ``a``, ``b`` (3,) segment ends, ``radius``; moving: ``as``, ``bs`` (N, 3);
* ``"box"``: ``center`` (3,), ``size`` (3,) full edge lengths, optional ``rotation`` (3, 3)
  row-major (box axes in {B}); moving: ``centers`` (N, 3);

and optional ``label`` and ``color`` (CSS). Today's runs give one sphere per obstacle run
(``[obstacle]`` of the run's config); the page draws any list of these.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import link_capsules
from baxter_redundancy.kinematics.transforms import to_body
from baxter_redundancy.loop.result import Result
from baxter_redundancy.robots import baxter
from baxter_redundancy.robots import capsules as _capsule_models
from baxter_redundancy.robots.arm import Arm

__all__ = [
    "MAX_FRAMES",
    "arm_frames",
    "body_shapes",
    "box",
    "capsule",
    "obstacle_shapes",
    "run_data",
    "scene_shapes",
    "search_data",
    "selfmotion_data",
    "sphere",
]

MAX_FRAMES = 600  # samples of a run kept for the page (evenly thinned; the last one always kept)
_DIGITS = 5  # decimals kept in the page (10 um, 1e-5 rad): far below what a screen shows
OTHER_POSE = "neutral"  # the arm a run did not command is drawn resting there
DRAW_RADIUS = 0.03  # m: the drawn thickness of an arm without a capsule model (a picture, not a shape)


def _r(x: ArrayLike, digits: int = _DIGITS) -> Any:
    """Nested lists of floats rounded to ``digits`` decimals (NaN and inf become None)."""
    a = np.round(np.asarray(x, dtype=np.float64), digits)
    return a.tolist() if np.isfinite(a).all() else _none(a)


def _none(a: NDArray[np.float64]) -> Any:
    if a.ndim == 0:
        return float(a) if math.isfinite(float(a)) else None
    return [_none(x) for x in a]


def _g(x: float, digits: int = 6) -> float | None:
    return float(f"{x:.{digits}g}") if x is not None and math.isfinite(x) else None


# --------------------------------------------------------------------------- shapes
def sphere(center: ArrayLike, radius: float, label: str = "", color: str = "#d9822b") -> dict[str, Any]:
    """A sphere shape (center (3,) or (N, 3) for a moving one, in {B}; radius in m)."""
    c = np.asarray(center, dtype=np.float64)
    if c.shape[-1:] != (3,) or c.ndim > 2 or not np.isfinite(c).all():
        raise InputError(f"sphere center must be finite with shape (3,) or (N, 3), got shape {c.shape}")
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"sphere radius must be > 0 m, got {radius!r}")
    d: dict[str, Any] = {"kind": "sphere", "radius": float(radius), "label": label, "color": color}
    d["center" if c.ndim == 1 else "centers"] = _r(c)
    return d


def capsule(
    a: ArrayLike, b: ArrayLike, radius: float, label: str = "", color: str = "#888888"
) -> dict[str, Any]:
    """A capsule shape: segment a -> b ((3,), or (N, 3) for a moving one, in {B}) swept by ``radius`` (m)."""
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if pa.shape != pb.shape or pa.shape[-1:] != (3,) or pa.ndim > 2:
        raise InputError(f"capsule ends must both have shape (3,) or (N, 3), got {pa.shape} and {pb.shape}")
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"capsule radius must be > 0 m, got {radius!r}")
    d: dict[str, Any] = {"kind": "capsule", "radius": float(radius), "label": label, "color": color}
    if pa.ndim == 1:
        d.update(a=_r(pa), b=_r(pb))
    else:
        d.update({"as": _r(pa), "bs": _r(pb)})
    return d


def box(
    center: ArrayLike,
    size: ArrayLike,
    rotation: ArrayLike | None = None,
    label: str = "",
    color: str = "#777777",
) -> dict[str, Any]:
    """A box shape: ``center`` ((3,) or (N, 3), in {B}), full edge lengths ``size`` (3,) (m), axes ``rotation``."""
    c, s = np.asarray(center, dtype=np.float64), np.asarray(size, dtype=np.float64)
    if c.shape[-1:] != (3,) or c.ndim > 2 or s.shape != (3,) or not (s > 0).all():
        raise InputError(
            f"box center must have shape (3,) or (N, 3) and size 3 positive lengths, got {c.shape}, {s}"
        )
    d: dict[str, Any] = {"kind": "box", "size": _r(s), "label": label, "color": color}
    d["center" if c.ndim == 1 else "centers"] = _r(c)
    if rotation is not None:
        R = np.asarray(rotation, dtype=np.float64)
        if R.shape != (3, 3):
            raise InputError(f"box rotation must be a 3x3 matrix, got shape {R.shape}")
        d["rotation"] = _r(R, 9)
    return d


def obstacle_shapes(result: Result, arm: Arm) -> list[dict[str, Any]]:
    """The thesis's one ``[obstacle]`` sphere of a run's config, in {B} (``[[obstacle]]`` scenes: :func:`scene_shapes`)."""
    ob = result.meta.get("config", {}).get("obstacle")
    if not ob:
        return []
    obs = [ob]
    out = []
    for o in obs:
        c = np.asarray(o["center"], dtype=np.float64)
        if o.get("frame", "base") == "base":
            c = to_body(arm.T_body_base, c)
        out.append(sphere(c, float(o["radius"]), label="obstacle"))
    return out


def scene_shapes(obstacles: Iterable[Any], t: ArrayLike, color: str = "#d9822b") -> list[dict[str, Any]]:
    """Shapes of named obstacles in {B} at the times ``t`` (N,) (s): moving ones per frame.

    Takes obstacles as the geometry layer's scenes hold them: each with ``name``, ``shape``
    (a sphere: ``center``, ``radius``; a capsule: ``a``, ``b``, ``radius``; a box: ``center``,
    ``half_extents``, ``rotation``), ``moving`` and ``at(t) -> (shape placed at t, velocity)``.
    """
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    out = []
    for ob in obstacles:
        moving = bool(getattr(ob, "moving", False)) and len(ts) > 1
        placed = [ob.at(float(tk))[0] for tk in ts] if moving else [ob.shape]
        sh, name = placed[0], str(getattr(ob, "name", ""))
        if hasattr(sh, "half_extents"):
            centers = np.array([p.center for p in placed])
            out.append(
                box(
                    centers if moving else centers[0],
                    2 * np.asarray(sh.half_extents),
                    sh.rotation,
                    name,
                    color,
                )
            )
        elif hasattr(sh, "a"):
            A, B = np.array([p.a for p in placed]), np.array([p.b for p in placed])
            out.append(capsule(A if moving else A[0], B if moving else B[0], float(sh.radius), name, color))
        else:
            centers = np.array([p.center for p in placed])
            out.append(sphere(centers if moving else centers[0], float(sh.radius), name, color))
    return out


def body_shapes(robot: str = "baxter") -> list[dict[str, Any]]:
    """A robot's body shapes from its description (:func:`~baxter_redundancy.geometry.body_obstacles`:
    Baxter's torso, head and pedestal; Sawyer's pedestal, controller box, feet and head), ``[]`` for a
    robot whose description has none.

    Args:
        robot: the robot (:attr:`Arm.robot <baxter_redundancy.robots.Arm.robot>`).
    """
    from baxter_redundancy.geometry import body_obstacles

    return scene_shapes(body_obstacles(robot), [0.0], color="#9a9a9a")


# --------------------------------------------------------------------------- arms
def arm_frames(arm: Arm, q: ArrayLike) -> dict[str, Any]:
    """One arm's capsules along joint samples ``q`` (N, n): ends ``a``, ``b`` (N, K, 3) in {B}, radii (K,).

    Any arm with a capsule model (:func:`~baxter_redundancy.robots.capsules.model_of`) is drawn from
    its K capsules; an arm without one through its joint origins o_0 .. o_n and the tool point (n + 1
    segments of radius :data:`DRAW_RADIUS`, for the picture only; never another arm's shapes).
    """
    Q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    if _capsule_models.model_of(arm) is None:
        F = arm.frames(Q, frame="body", check_limits=False)  # (N, n + 1, 4, 4)
        tool = (F[:, -1] @ arm.T_flange_tool)[:, None, :3, 3]
        pts = np.concatenate([F[:, :, :3, 3], tool], axis=1)  # (N, n + 2, 3)
        names = [f"o{i}-o{i + 1}" for i in range(arm.n)] + ["flange-tool"]
        return {
            "side": arm.name,
            "a": _r(pts[:, :-1], 4),
            "b": _r(pts[:, 1:], 4),
            "radius": [DRAW_RADIUS] * (arm.n + 1),
            "names": names,
            "drawn": "joint origins",
        }
    caps = link_capsules(arm, Q, frame="body", check_limits=False)
    return {
        "side": arm.name,
        "a": _r(caps.a, 4),
        "b": _r(caps.b, 4),
        "radius": _r(caps.radius, 4),
        "names": list(caps.names),
    }


def _arm_of(result: Result) -> Arm:
    """The arm of a run: from its recorded description (:meth:`Arm.describe`) when there is one,
    else (older runs) Baxter's arm named by the config or the joint-name prefix."""
    run = result.meta.get("config", {}).get("run", {})
    arm = result.meta.get("arm")
    if isinstance(arm, dict) and "robot" in arm:
        from baxter_redundancy.robots import from_description

        return from_description(arm)
    side = (  # the arm the loop drove (a two-arm run's config names only the first)
        (arm.get("name") if isinstance(arm, dict) else arm)
        or run.get("arm")
        or result.joint_names[0].split("_")[0]
    )
    return baxter.arm(side, tool=run.get("tool", "hand"))


def _thin(n: int, most: int) -> NDArray[np.intp]:
    if n <= most:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, most)).astype(np.intp))


def run_data(
    result: Result,
    arm: Arm | None = None,
    max_frames: int = MAX_FRAMES,
    other: Result | None = None,
    scene: Iterable[Any] | None = None,
) -> dict[str, Any]:
    """A closed-loop run for the page: both arms' capsules per frame, the scene, paths and series.

    The commanded arm moves as recorded; the other arm moves as ``other`` recorded it (a
    two-arm run gives one Result per arm), else rests at the ``neutral`` pose. Samples are
    thinned evenly to at most ``max_frames``.

    Args:
        result: the run.
        arm: the arm that ran (default: from the run's config, else its joint names).
        max_frames: most samples kept (>= 2).
        other: the other arm's Result of the same run (its samples taken at the nearest times).
        scene: obstacles (see :func:`scene_shapes`); default: the run config's ``[obstacle]``
            sphere (:func:`obstacle_shapes`). The robot's body (:func:`body_shapes`) is added.
    """
    if max_frames < 2:
        raise InputError(f"max_frames must be >= 2, got {max_frames}")
    arm = arm if arm is not None else _arm_of(result)
    k = _thin(len(result.t), max_frames)
    r = result.take(k)
    samples = int(getattr(result, "rows", 0)) or len(result.t)  # a run read thinned: its whole count
    to_b = lambda p: to_body(arm.T_body_base, p)  # noqa: E731
    if other is not None:
        o_arm = _arm_of(other)
        if o_arm.name == arm.name:
            raise InputError(f"other: the run of the other arm is also of the {arm.name} arm ({other.name})")
        idx = np.clip(np.searchsorted(other.t, r.t - 1e-9), 0, len(other.t) - 1)
        second = {**arm_frames(o_arm, other.q[idx]), "run": other.name}
    elif arm.robot == "baxter":
        o_arm = baxter.arm("right" if arm.name == "left" else "left")
        second = {**arm_frames(o_arm, o_arm.pose(OTHER_POSE)), "static": OTHER_POSE}
    else:  # a one-arm robot
        second = None
    if scene is None:
        ob = result.meta.get("config", {}).get("obstacle")
        if isinstance(ob, list):  # [[obstacle]] tables: a scene, moving obstacles frame by frame
            from baxter_redundancy.geometry import Scene

            scene = Scene.from_mappings(ob)
    shapes = scene_shapes(scene, r.t) if scene is not None else obstacle_shapes(result, arm)
    events = [
        {"t": _g(e.t), "kind": e.kind, "joint": int(e.joint), "detail": e.detail}
        for e in result.events
        if e.kind != "velocity_mode"  # entering velocity mode is routine (as the demo's table)
    ]
    ctl = result.meta.get("controller", {}) or result.meta.get("config", {}).get("controller", {})
    return {
        **_plan_data(result, arm, r.t),
        "name": result.name,
        "t": _r(r.t, 4),
        "arms": [arm_frames(arm, r.q)] + ([second] if second is not None else []),
        "scene": shapes + body_shapes(arm.robot),  # the run's robot's body, from its description
        "path_desired": _r(to_b(r.T_des[:, :3, 3]), 4),
        "path_actual": _r(to_b(r.T[:, :3, 3]), 4),
        "series": {
            "w": _r(r.w, 6),
            "clearance": None if r.obstacle_distance is None else _r(r.obstacle_distance, 5),
            "q": _r(r.q.T, 4),
            "qdot": _r(r.qdot.T, 4),
            "position_error": _r(r.position_error, 7),
        },
        "limits": {
            "joint_names": list(result.joint_names),
            "lower": _r(result.lower),
            "upper": _r(result.upper),
            "velocity": _r(result.velocity_limits),
        },
        "events": events,
        "summary": {
            "k1": ctl.get("k1"),
            "min_w": _g(result.min_w),
            "max_path_error_mm": _g(result.max_position_error * 1e3),
            "min_clearance_mm": None
            if result.min_obstacle_distance is None
            else _g(result.min_obstacle_distance * 1e3),
            "ok": result.ok,
            "reason": result.reason,
            "samples": samples,
            "shown": len(k),
        },
    }


def _plan_data(result: Result, arm: Arm, t: NDArray[np.float64]) -> dict[str, Any]:
    """A planned run's plan (``[controller] plan = true``: the postures its metadata records) for the
    page: ``{"plan": ...}`` with the planned arm at the shown frames' times (capsules as
    :func:`arm_frames`), the planned elbow path (the origin of frame 4, in {B}) and the stops (run
    time, pause, elbow); ``{}`` for a run without a recorded plan."""
    meta = result.meta.get("plan")
    if not isinstance(meta, dict) or "q" not in meta:
        return {}
    tp, Q = np.asarray(meta["t"], dtype=np.float64), np.asarray(meta["q"], dtype=np.float64)
    at = Q[np.clip(np.searchsorted(tp, t - 1e-9), 0, len(tp) - 1)]
    elbow = arm.frames(Q, frame="body", check_limits=False)[:, min(4, arm.n), :3, 3]
    stops = []
    for ts, dur in zip(meta.get("stop_times_s", []), meta.get("stop_durations_s", []), strict=True):
        j = int(np.clip(np.searchsorted(tp, ts - 1e-9), 0, len(tp) - 1))
        stops.append({"t": _g(ts), "duration": _g(dur), "elbow": _r(elbow[j], 4)})
    return {
        "plan": {
            "arm": arm_frames(arm, at),
            "t": _r(tp, 4),
            "elbow": _r(elbow, 4),
            "stops": stops,
            "min_clearance_mm": _g(meta["min_clearance_m"] * 1e3) if "min_clearance_m" in meta else None,
        }
    }


# --------------------------------------------------------------------------- search
def _rebin(nonzero: dict[str, int], nbins: int, w_bound: float, w_hi: float, bins: int) -> dict[str, Any]:
    """The histogram of search.json (sparse fine bins) summed into ``bins`` bins over [0, w_hi]."""
    edges = np.linspace(0.0, w_hi, bins + 1)
    counts = np.zeros(bins, dtype=np.int64)
    width = w_bound / nbins
    for i, c in nonzero.items():
        centre = (int(i) + 0.5) * width
        counts[min(bins - 1, int(centre / w_hi * bins))] += int(c)
    return {"edges": _r(edges, 6), "counts": counts.tolist()}


def search_data(search: dict[str, Any], arm: Arm | None = None, bins: int = 120) -> dict[str, Any]:
    """A search (the dict of ``SearchResult.to_json()`` / ``search.json``) for the page.

    Gives the histogram of w (``bins`` bins up to the grid maximum), the per-joint maps and
    the best and worst postures as capsules (refined ones when the search refined them).
    """
    if arm is None and isinstance(search.get("arm_description"), dict):  # a non-Baxter search
        from baxter_redundancy.robots import from_description

        arm = from_description(search["arm_description"])
    arm = arm if arm is not None else baxter.arm(search.get("arm", "left"), tool=search.get("tool", "hand"))
    best = search.get("refined_max") or search["max"]
    worst = search.get("refined_min") or search["min"]
    h = search["histogram"]
    w_hi = float(search["max"]["w"]) * 1.02
    postures = []
    for label, e in (("best", best), ("worst", worst)):
        postures.append(
            {
                "label": label,
                "w": _g(e["w"]),
                "volume": _g(e.get("volume", float("nan"))),
                "q_deg": _r(np.degrees(e["q"]), 2),
                "arm": arm_frames(arm, e["q"]),
            }
        )
    return {
        "arm": arm.name,
        "cases": int(search["cases"]),
        "evaluations": int(search["evaluations"]),
        "step_deg": search["step_deg"],
        "mode": search["mode"],
        "mean_w": _g(search["mean_w"]),
        "grid_max": _g(search["max"]["w"]),
        "grid_min": _g(search["min"]["w"]),
        "histogram": _rebin(h["nonzero_bins"], int(h["nbins"]), float(h["w_bound"]), w_hi, bins),
        "joint_maps": [
            {
                "joint": m["joint"],
                "deg": _r(np.degrees(m["values"]), 3),
                "best": _r(m["best_w"], 6),
                "worst": _r(m["worst_w"], 6),
            }
            for m in search["joint_maps"]
        ],
        "postures": postures,
        "singularity": (search.get("singularity") or {}).get("description"),
    }


# --------------------------------------------------------------------------- self-motion
def selfmotion_data(
    components: Sequence[Any], arm: Arm | None = None, max_postures: int = 400
) -> dict[str, Any]:
    """Self-motion manifolds (objects with ``q`` (K, 7), ``s`` (K,), ``w`` (K,), or dicts) for the page.

    Each component keeps at most ``max_postures`` postures (evenly thinned) as capsules in {B},
    with w and the joint-space arc length s (rad) along the way.
    """
    comps = []
    for i, c in enumerate(components):
        get = (lambda k, c=c: c[k]) if isinstance(c, dict) else (lambda k, c=c: getattr(c, k))
        a = arm if arm is not None else get("arm")
        q, s, w = (np.asarray(get(k), dtype=np.float64) for k in ("q", "s", "w"))
        if len(q) == 0:
            continue
        k = _thin(len(q), max_postures)
        comps.append(
            {
                "label": f"component {i + 1}",
                "s": _r(s[k], 4),
                "w": _r(w[k], 6),
                "q_deg": _r(np.degrees(q[k]), 2),
                "arm": arm_frames(a, q[k]),
                "postures": len(q),
            }
        )
    if not comps:
        raise InputError("self-motion: no component with postures to show")
    return {"components": comps}

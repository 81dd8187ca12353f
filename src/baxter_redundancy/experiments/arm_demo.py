"""The thesis experiments re-posed for any built-in arm (``demo --robot NAME``), decided by computation.

Baxter's demo (:mod:`~baxter_redundancy.experiments.thesis`) moves the left arm along a line of the
body frame chosen by hand (Y, 0.44 m) and puts a ball beside the arm by hand. For another arm both
are found here from its geometry, with the same controller settings, so that no number is tuned per
arm:

1. Singularity avoidance: from the arm's default start posture
   (:func:`~baxter_redundancy.sim.robot.start_pose`: ``neutral``, else its named pose of the largest
   w; the first named pose of iiwa14 and xArm7 is the stretched, singular ``zeros``/``home``), a
   straight line of the tool in the body frame at Baxter's 0.1 m/s, orientation held. The direction is
   the one, of 26 directions of a 3 x 3 x 3 grid and the radial direction away from the shoulder
   (the point of joint 1's axis nearest the origin of frame {2}), along which the uncontrolled run
   (k1 = 0) loses the most manipulability while it stays tracked: each candidate is run once,
   uncontrolled, out to the reach bound; the line ends where it stops being tracked with a margin
   (position error below :data:`TRACKED_M`, sigma_min above :data:`SIGMA_TRACKED`), the end pose's
   IK is checked within the limits, and the candidate is kept only when w falls by :data:`MIN_FALL`
   or more and every k1 > 0 of Baxter's set keeps the minimum of w :data:`MIN_GAIN` higher while it
   stays tracked. When no direction qualifies the next start is tried (:func:`_starts`: the middle of
   the joint range, then the largest-margin posture on its self-motion); xArm7 needs the third, its
   named poses sitting on a symmetric maximum of w (or near a singularity) where k1 finds no slope.
2. Obstacle avoidance: the first :data:`OBSTACLE_LENGTH_M` of the same line at Baxter's obstacle
   speed (0.05 m/s, kp = ko = 5), uncontrolled, is run once; a ball of Baxter's radius (0.05 m) is
   placed by the elbow capsule (the capsule moved by joints 1..4, the elbow joint being joint 4) at
   mid-run, in the way of the capsule's motion over the run (else 45 or 90 deg around it), at the
   offset where the run's least link-ball distance is ``-PENETRATION_M``, with the tool path
   :data:`TOOL_CLEARANCE_M` and the start :data:`START_CLEARANCE_M` clear of it; the controlled run
   has the posture objective taught at the first contact (``teach = true``) with Baxter's teach
   clearance (0.12 m) and k1 (1). A placement is kept only when the controlled run (made here) stays
   :data:`CLEAR_MARGIN_M` clear and tracked; else the next placement, then the next direction.

Everything is a pure function of the arm's description: the same arm gives the same configs.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.experiments import thesis
from baxter_redundancy.experiments.config import merged, validate
from baxter_redundancy.experiments.runner import RunFolder, run_config, teach_from, write_results
from baxter_redundancy.loop.result import Result, versions
from baxter_redundancy.robots.arm import Arm

__all__ = [
    "ROBOTS",
    "obstacle_configs",
    "planned_runs",
    "run_arm_demo",
    "singularity_configs",
]

ROBOTS = ("panda", "iiwa14", "xarm7", "sawyer")  # the built-in one-arm robots
SPEED = thesis.SINGULARITY_BASE["trajectory"]["speed"]  # m/s, Baxter's singularity line
DT = thesis.SINGULARITY_BASE["run"]["dt"]  # s
MIN_FALL = 0.25  # the uncontrolled run's w falls by at least this fraction of its start value
MIN_GAIN = 0.05  # every k1 > 0 of Baxter's set raises min w by at least this fraction
TRACKED_M = 5e-3  # m: a sample is tracked while the position error stays below this (half the tolerance)
MAX_LENGTH_M = 1.0  # m: the longest line tried (Baxter's is 0.44 m)
# sigma_min of J above which a sample counts as tracked: twice the loop's SIGMA_SINGULAR (a margin)
SIGMA_TRACKED = 0.04
OBSTACLE_LENGTH_M = 0.2  # m: the obstacle run's line (Baxter's 0.05 m/s for 4 s)
PENETRATION_M = 0.02  # m: how deep the uncontrolled run goes into the ball
TOOL_CLEARANCE_M = 0.05  # m: the tool path's least clearance of the ball
START_CLEARANCE_M = 0.02  # m: the start posture's least clearance of the ball
CLEAR_MARGIN_M = 0.01  # m: the controlled run's least clearance for a placement to be kept
ELBOW_JOINT = 4  # the elbow of a 7-joint S-R-S arm
OBSTACLE_GAIN = 5.0  # 1/s: kp and ko of Baxter's obstacle runs (experiments/thesis.py)

Progress = Callable[[str, int, int], None]  # (run name, step, steps)


def _arm(robot: str) -> Arm:
    from baxter_redundancy import robots

    if robot not in ROBOTS:
        raise ConfigError(f"robot {robot!r}: the arm demo runs {', '.join(ROBOTS)} (Baxter: `demo`)")
    return robots.load(robot)


def _starts(arm: Arm) -> Iterator[tuple[str | tuple[float, ...], NDArray[np.float64]]]:
    """The start postures tried, in order, each as (its config value, q (rad)): the run's default
    start (a named pose), the middle of the joint range (within +-pi; ``q0_deg``), and the posture of
    the largest joint-limit margin on the self-motion of that middle's tool pose (computed only when
    asked for: the first two sit on a symmetric maximum of w for some arms, where k1 finds no slope)."""
    from baxter_redundancy.sim.robot import start_pose

    q0 = start_pose(arm)
    yield next(p for p in arm.poses if np.array_equal(arm.pose(p), q0)), q0
    mid = 0.5 * (np.maximum(arm.lower, -math.pi) + np.minimum(arm.upper, math.pi))
    yield _degrees(mid), mid
    from baxter_redundancy.analysis.selfmotion import best_posture
    from baxter_redundancy.errors import InputError

    try:
        best, _ = best_posture(arm, arm.fk(mid), criterion="margin", rng=0)
    except InputError:
        return
    q = np.radians(_degrees(best.q))  # the start as the config gives it
    yield _degrees(best.q), q


def _degrees(q: NDArray[np.float64]) -> tuple[float, ...]:
    return tuple(float(x) for x in np.degrees(q))


def _q0(arm: Arm, start: str | Sequence[float]) -> NDArray[np.float64]:
    return arm.pose(start) if isinstance(start, str) else np.radians(np.asarray(start, dtype=np.float64))


def _shoulder(arm: Arm, q0: NDArray[np.float64]) -> NDArray[np.float64]:
    """The shoulder point in {B} (m), (3,): the point of joint 1's axis nearest the origin of frame {2}."""
    F = arm.frames(q0, frame="body")  # (8, 4, 4)
    o1, z1, o2 = F[1, :3, 3], F[1, :3, 2], F[2, :3, 3]
    return o1 + np.dot(o2 - o1, z1) * z1


def _directions(arm: Arm, q0: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """The candidate unit directions in {B}: radial from the shoulder first, then the 3 x 3 x 3 grid's."""
    p0 = arm.fk(q0, frame="body")[:3, 3]
    radial = p0 - _shoulder(arm, q0)
    out = [radial / np.linalg.norm(radial)]
    for g in np.ndindex(3, 3, 3):
        v = np.array(g, dtype=np.float64) - 1.0
        if v.any():
            out.append(v / np.linalg.norm(v))
    return out


def _line(
    robot: str, start: str | Sequence[float], goal: NDArray[np.float64], speed: float, name: str, k1: float
) -> dict[str, Any]:
    """A straight line of the tool (orientation held, constant speed) from ``start`` (a pose name or
    q0_deg) to ``goal`` in {B}."""
    arm = _arm(robot)
    length = float(np.linalg.norm(goal - arm.fk(_q0(arm, start), frame="body")[:3, 3]))
    q0 = {"q0": start} if isinstance(start, str) else {"q0_deg": list(start)}
    return {
        "robot": {"name": robot},
        "run": {"name": name, **q0, "dt": DT},
        "trajectory": {
            "kind": "point_to_point",
            "goal": [float(x) for x in goal],
            "frame": "body",
            "duration": length / speed,
            "orientation": "hold",
            "timing": "linear",
        },
        "controller": {
            "k1": k1,
            "kp": thesis.SINGULARITY_BASE["controller"]["kp"],
            "ko": thesis.SINGULARITY_BASE["controller"]["ko"],
            "objective": "manipulability",
        },
    }


def _tracked_until(res: Result) -> float:
    """The time (s) up to which a run stays tracked (position error, sigma_min), 0 if never."""
    bad = np.flatnonzero((res.position_error > TRACKED_M) | (res.sigma_min < SIGMA_TRACKED))
    return float(res.t[bad[0] - 1]) if bad.size else float(res.t[-1])


@functools.cache
def _singularity_line(robot: str) -> tuple[str | tuple[float, ...], tuple[float, ...], float]:
    """(start, goal in {B}, w fall of the uncontrolled run) of the line chosen for ``robot``."""
    arm = _arm(robot)
    tried = 0
    for start, q0 in _starts(arm):
        if not float(arm.manipulability(q0)) > 0:
            continue
        found = _line_from(robot, arm, start, q0)
        tried += found[1]
        if found[0] is not None:
            return found[0]
    raise ConfigError(
        f"{robot}: no line from its start postures loses {MIN_FALL:.0%} of w uncontrolled and keeps "
        f"{MIN_GAIN:.0%} more with every k1 > 0 (of {tried} candidates that fall)"
    )


def _line_from(
    robot: str, arm: Arm, start: str | tuple[float, ...], q0: NDArray[np.float64]
) -> tuple[tuple[Any, tuple[float, ...], float] | None, int]:
    """The line from ``start`` (or None) and how many candidate directions fell far enough."""
    from baxter_redundancy.loop.runner import reach

    p0 = arm.fk(q0, frame="body")[:3, 3]
    w0 = float(arm.manipulability(q0))
    centre, bound = reach(arm)
    c = arm.T_body_base[:3, :3] @ centre + arm.T_body_base[:3, 3]
    scored = []
    for u in _directions(arm, q0):
        # out to the reach bound: |p0 + L u - c| = bound
        b = float(np.dot(p0 - c, u))
        L = min(MAX_LENGTH_M, -b + math.sqrt(max(b * b - float(np.dot(p0 - c, p0 - c)) + bound**2, 0.0)))
        res = run_config(_line(robot, start, p0 + L * u, SPEED, "probe", 0.0))
        T = _tracked_until(res)
        keep = res.t <= T
        if T * SPEED < 0.02 or keep.sum() < 2:
            continue
        fall = 1.0 - float(res.w[keep].min()) / w0
        if fall < MIN_FALL:
            continue
        goal = p0 + T * SPEED * u
        k_end = int(np.flatnonzero(keep)[-1])
        T_goal = arm.fk(res.q[k_end], frame="body")
        T_goal[:3, 3] = goal
        if not arm.ik(T_goal, seed=res.q[k_end], frame="body", rng=0).success:  # within the limits
            continue
        scored.append((fall, goal))
    scored.sort(key=lambda s: -s[0])
    ks = [k for k in thesis.SINGULARITY_K1 if k > 0]
    for fall, goal in scored:
        plain = run_config(_line(robot, start, goal, SPEED, "probe", 0.0))
        if not plain.ok:
            continue
        for k in ks:
            r = run_config(_line(robot, start, goal, SPEED, "probe", k))
            if not (r.ok and r.min_w >= (1.0 + MIN_GAIN) * plain.min_w):
                break
        else:
            return (start, tuple(float(x) for x in goal), fall), len(scored)
    return None, len(scored)


def singularity_configs(robot: str, quick: bool = False) -> list[dict[str, Any]]:
    """Experiment 1 for ``robot``: one config per k1 (Baxter's set; ``quick``: 0, 20, 100), validated.

    The line is found by computation (module docstring): its uncontrolled run loses at least
    :data:`MIN_FALL` of w while tracked, and k1 > 0 keeps min w higher. Names ``singularity_k1_<k>``.

    Args:
        robot: a built-in one-arm robot (:data:`ROBOTS`).
        quick: three k1 values instead of five.

    Raises:
        ConfigError: an unknown robot, or no such line exists.
    """
    pose, goal, _ = _singularity_line(robot)
    ks = thesis.SINGULARITY_K1_QUICK if quick else thesis.SINGULARITY_K1
    return [
        validate(
            _line(robot, pose, np.array(goal), SPEED, f"singularity_k1_{k:g}", k), f"singularity k1={k:g}"
        )
        for k in ks
    ]


def _elbow_capsule(arm: Arm) -> int:
    """The elbow capsule: of those moved by joints 1..4 exactly (the link after the elbow joint), the longest."""
    m = arm.capsules
    if m is None:
        raise ConfigError(f"{arm.robot}: the arm has no collision capsules")
    moved = np.maximum(m.a_moved_by, m.b_moved_by)
    idx = np.flatnonzero(moved == ELBOW_JOINT)
    if not idx.size:
        raise ConfigError(f"{arm.robot}: no capsule is moved by joint {ELBOW_JOINT} (the elbow)")
    q = next(_starts(arm))[1]
    lengths = [float(np.linalg.norm(np.subtract(*_capsule_ends(arm, q[None], int(i))))) for i in idx]
    return int(idx[int(np.argmax(lengths))])


def _capsule_ends(
    arm: Arm, Q: NDArray[np.float64], k: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Capsule ``k``'s end points in {B} (m) at configurations Q (N, 7): two (N, 3) arrays."""
    m = arm.capsules
    assert m is not None
    F = arm.frames(Q, frame="body")  # (N, 8, 4, 4)
    T_tool = arm.fk(Q, frame="body")  # (N, 4, 4)
    F = np.concatenate([F, T_tool[:, None]], axis=1)  # frame n + 1: the tool

    def point(frame: int, p: NDArray[np.float64]) -> NDArray[np.float64]:
        return F[:, frame, :3, :3] @ p + F[:, frame, :3, 3]

    return point(int(m.a_frame[k]), m.a[k]), point(int(m.b_frame[k]), m.b[k])


def _min_distance(
    arm: Arm, Q: NDArray[np.float64], center: NDArray[np.float64], radius: float
) -> NDArray[np.float64]:
    from baxter_redundancy.geometry import sphere_distance

    return sphere_distance(arm, Q, center, radius, frame="body", check_limits=False).min(axis=-1)


@functools.cache
def _obstacle_pair(robot: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The (uncontrolled, controlled) configs of the ball beside the elbow (module docstring)."""
    arm = _arm(robot)
    try:
        line: tuple[Any, ...] | None = _singularity_line(robot)
    except ConfigError:
        line = None
    starts = [(line[0], _q0(arm, line[0]))] if line is not None else [next(_starts(arm))]
    for start, q0 in starts:
        p0 = arm.fk(q0, frame="body")[:3, 3]
        dirs = _directions(arm, q0)
        if line is not None:  # the singularity line's direction first
            u = np.array(line[1]) - p0
            dirs.insert(0, u / np.linalg.norm(u))
        for d in dirs:
            pair = _obstacle_along(robot, arm, start, p0, d)
            if pair is not None:
                return pair
    raise ConfigError(f"{robot}: no ball beside the elbow that the taught run clears")


def _obstacle_along(
    robot: str, arm: Arm, start: str | tuple[float, ...], p0: NDArray[np.float64], u: NDArray[np.float64]
) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """The obstacle configs along direction ``u`` (unit, {B}) from ``start``, or None."""
    sc = _baxter_scenario()
    base = _line(robot, start, p0 + OBSTACLE_LENGTH_M * u, sc.speed, f"obstacle_{robot}", 0.0)
    base["controller"].update({"kp": OBSTACLE_GAIN, "ko": OBSTACLE_GAIN, "objective": "none"})
    plain_run = run_config(base)
    if not plain_run.ok:
        return None
    Q = plain_run.q
    k_mid = len(Q) // 2
    e = _elbow_capsule(arm)
    A, B = _capsule_ends(arm, Q, e)
    r_cap = float(arm.capsules.radius[e])  # type: ignore[union-attr]
    C = 0.5 * (A + B)  # (N, 3) the capsule's middle
    mid = C[k_mid]
    axis = (B[k_mid] - A[k_mid]) / np.linalg.norm(B[k_mid] - A[k_mid])
    motion = C[-1] - C[0]
    motion -= np.dot(motion, axis) * axis
    if np.linalg.norm(motion) < 2 * START_CLEARANCE_M:  # the elbow hardly moves: nothing to avoid
        return None
    m_dir = motion / np.linalg.norm(motion)
    side = np.cross(axis, m_dir)
    R = sc.radius
    tool = plain_run.T_des[:, :3, 3] @ arm.T_body_base[:3, :3].T + arm.T_body_base[:3, 3]  # {0} -> {B}
    for ang in np.radians([0.0, 45.0, -45.0, 90.0, -90.0]):  # 0: in the elbow's way, 90: beside it
        n = math.cos(ang) * m_dir + math.sin(ang) * side
        center = _place(arm, Q, mid, n, r_cap, R)
        if center is None:
            continue
        tool_clear = float(np.min(np.linalg.norm(tool - center, axis=1))) - R
        if tool_clear < TOOL_CLEARANCE_M or _min_distance(arm, Q[:1], center, R)[0] < START_CLEARANCE_M:
            continue
        ob = {"center": [float(x) for x in center], "frame": "body", "radius": R}
        plain = merged(base, run={"name": f"obstacle_{robot}_k1_0"}, obstacle=ob)
        ctl = merged(
            plain,
            run={"name": f"obstacle_{robot}_k1_{sc.k1:g}"},
            controller={
                "k1": sc.k1,
                "objective": "posture",
                "teach": True,
                "teach_clearance": sc.teach_clearance,
            },
        )
        plain_v, ctl_v = validate(plain, plain["run"]["name"]), validate(ctl, ctl["run"]["name"])
        try:
            taught = teach_from(run_config(plain_v), arm, ctl_v)
            c_res = run_config(ctl_v, theta_r=taught["theta_r"])
        except ConfigError:
            continue
        if c_res.ok and (c_res.min_obstacle_distance or -1.0) > CLEAR_MARGIN_M:
            return plain_v, ctl_v
    return None


def _baxter_scenario() -> Any:
    """Baxter's obstacle scenario whose speed, radius, k1 and teach clearance the arm demo takes."""
    from baxter_redundancy.geometry import obstacle_scenarios

    return obstacle_scenarios()["body_y"]


def _place(
    arm: Arm, Q: NDArray[np.float64], mid: NDArray[np.float64], n: NDArray[np.float64], r_cap: float, R: float
) -> NDArray[np.float64] | None:
    """The centre on ``mid + s n`` at which the run's least distance to the ball is ``-PENETRATION_M``."""

    def f(s: float) -> float:
        return float(_min_distance(arm, Q, mid + s * n, R).min()) + PENETRATION_M

    lo, hi = r_cap + R - PENETRATION_M - 0.05, r_cap + R + 0.3
    if f(hi) < 0:
        return None
    lo = max(lo, 0.0)
    if f(lo) > 0:
        return None
    for _ in range(40):
        s = 0.5 * (lo + hi)
        if f(s) < 0:
            lo = s
        else:
            hi = s
    return mid + hi * n


def obstacle_configs(robot: str) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """Experiment 2 for ``robot``: ``[(uncontrolled, controlled)]`` (one ball beside the elbow), validated.

    The uncontrolled run (k1 = 0, no objective) penetrates the ball by :data:`PENETRATION_M`; the
    controlled one (``teach = true``, posture objective, Baxter's teach clearance and k1) stays clear.

    Raises:
        ConfigError: an unknown robot, or no placement works.
    """
    return [_obstacle_pair(robot)]


def planned_runs(robot: str, quick: bool = False) -> list[str]:
    """Names of the runs :func:`run_arm_demo` makes, in order (nothing is computed)."""
    sc = _baxter_scenario()
    ks = thesis.SINGULARITY_K1_QUICK if quick else thesis.SINGULARITY_K1
    return [f"singularity_k1_{k:g}" for k in ks] + [
        f"obstacle_{robot}_k1_0",
        f"obstacle_{robot}_k1_{sc.k1:g}",
    ]


def run_arm_demo(
    robot: str,
    out: str | Path,
    quick: bool = False,
    progress: Progress | None = None,
    figures: bool = True,
) -> list[dict[str, Any]]:
    """Both experiments for ``robot`` into the run folder ``out`` (as Baxter's demo: ``summary.json``,
    ``experiment.json``, one folder per run, ``figures/``); returns the ``summary.json`` entries.

    Figures (with ``figures``): ``singularity_w.png``, ``singularity_path.png``, the joints of k1 = 0 and
    the largest k1, and per obstacle pair ``obstacle_<robot>_{distance,path,3d}.png``. ``progress`` hears
    ``(run name, step, steps)``. The folder appears only when complete
    (:class:`~baxter_redundancy.experiments.runner.RunFolder`); the configs are computed first
    (:func:`singularity_configs`, :func:`obstacle_configs`), so a robot without a line or a ball fails
    before the folder is touched.

    Raises:
        ConfigError: an unknown robot, no line or no ball found, or ``out`` not this program's folder.
    """

    def cb(name: str) -> Callable[[int, int], None] | None:
        return None if progress is None else (lambda k, n: progress(name, k, n))

    arm = _arm(robot)
    sing_cfgs = singularity_configs(robot, quick)
    pairs = obstacle_configs(robot)
    results: list[Result] = []
    extra: dict[str, Any] = {"versions": versions(), "quick": quick, "robot": robot, "experiments": {}}
    with RunFolder(out, kind="demo") as folder:
        sing = [run_config(c, cb(c["run"]["name"])) for c in sing_cfgs]
        results += sing
        pose, goal, fall = _singularity_line(robot)
        extra["experiments"]["singularity_avoidance"] = {
            "runs": [r.name for r in sing],
            "start_pose": pose,
            "goal_body_m": list(goal),
            "claim": "min w grows with k1 while the path error stays small",
            "w_start": float(sing[0].w[0]),
            "w_fall_uncontrolled": fall,
            "min_w": {r.name: r.min_w for r in sing},
        }
        for plain_cfg, ctl_cfg in pairs:
            plain = run_config(plain_cfg, cb(plain_cfg["run"]["name"]))
            taught = teach_from(plain, arm, ctl_cfg)
            ctl = run_config(ctl_cfg, cb(ctl_cfg["run"]["name"]), theta_r=taught["theta_r"])
            results += [plain, ctl]
            extra["experiments"][ctl.name] = {
                "uncontrolled": plain.name,
                "controlled": ctl.name,
                "t_first_contact_s": taught["t_hit"],
                "q_hit": taught["q_hit"],
                "theta_r": taught["theta_r"],
                "teach_message": taught["teach"].message,
                "obstacle": ctl_cfg["obstacle"],
                "elbow_capsule": arm.capsules.names[_elbow_capsule(arm)],  # type: ignore[union-attr]
            }
        entries = write_results(folder.tmp, results, extra)
        if figures:
            _figures(folder.tmp / "figures", arm, sing, results[len(sing) :])
    return entries


def _figures(d: Path, arm: Arm, sing: Sequence[Result], obstacle: Sequence[Result]) -> None:
    """Baxter's demo figures (:func:`~baxter_redundancy.experiments.figures.experiment_figures`) with
    this arm's titles: the obstacle results come in (uncontrolled, controlled) pairs."""
    from baxter_redundancy.experiments.figures import ObstaclePair, experiment_figures

    pairs = [
        ObstaclePair(
            prefix=ctl.name.split("_k1_")[0],
            title=f"Obstacle beside the elbow ({arm.robot})",
            arm=arm,
            plain=plain,
            ctl=ctl,
            obstacle=ctl.meta["config"]["obstacle"],
        )
        for plain, ctl in zip(obstacle[0::2], obstacle[1::2], strict=True)
    ]
    experiment_figures(
        d,
        sing,
        f"Singularity avoidance ({arm.robot}): w along the line, (3.3)+(3.5)",
        f"Singularity avoidance ({arm.robot}): tool path",
        pairs,
    )

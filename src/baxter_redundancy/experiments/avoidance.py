"""Random obstacle-avoidance scenes and the methods compared on them (benchmarks/bench_avoidance.py).

The generator (:func:`generate_scenes`) is seeded and documented so that the benchmark, the demo
and the tests see the same scenes. Scene ``i`` of seed ``s`` is drawn from
``numpy.random.default_rng([s, i])`` alone, so the first N scenes of a seed are the same whatever
the number of scenes asked for. Every scene:

* starts the left arm at the thesis start posture (``POSES["thesis_start"]``) with the hand frame
  {7} as the tool;
* moves the tool along a straight line (a uniformly random direction of the body frame {B}) or an
  arc of a circle (radius 5-10 cm, a uniformly random normal and start direction) at 5 cm/s for
  4 s (20 cm), orientation held; a path is kept only when the uncontrolled arm (k1 = 0) follows
  it within 1 mm with no speed or joint limit event (else it is drawn again);
* holds 1 to 5 spheres (radius 3-8 cm) placed on the swept volume of the uncontrolled arm's links:
  each centre lies within ``r_link + R - MIN_DEPTH`` of the axis of the upper arm (outer half),
  the elbow or the forearm (inner half) at a random time of the second half of the uncontrolled
  run, offset ahead of that point's motion since the start (tilted at random), so that run goes at
  least ``MIN_DEPTH`` deep into every sphere (a path that admits no such sphere is drawn again);
* keeps every sphere clear of the tool path itself, i.e. ``PATH_CLEARANCE`` away from the wrist and
  hand capsules along the whole uncontrolled run (the tool pose fixes them: o6, w2 and the tool
  point are fixed by the pose, so no redundancy resolution can move them), and
  ``START_CLEARANCE`` away from every link at the start posture.

All distances are the signed link-sphere distances of :mod:`baxter_redundancy.geometry.capsules`
(the URDF's collision radii), in the body frame {B}.

The methods (each a :data:`MethodFactory`) run on a :class:`~baxter_redundancy.sim.SimulatedBaxter`
with the same start, the same control period ``DT``, the same speed caps (the arm's, thesis
Table 1.4) and the same tracking gains; :func:`run_scene` records the joint trajectory and the
time each step takes, :func:`score` measures it with our geometry.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control import Clearance, Controller, Objective, Posture
from baxter_redundancy.control.params import DAMPER_GAIN, INFLUENCE, STOP_DISTANCE
from baxter_redundancy.control.resolvers.buffer import N_DIAG
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.geometry import (
    Obstacle,
    ProximityModel,
    Scene,
    Sphere,
    link_capsules,
    segment_point_distance,
    teach_posture,
)
from baxter_redundancy.kinematics.so3 import so3_log
from baxter_redundancy.kinematics.transforms import to_base
from baxter_redundancy.loop.trajectory import Circle, Line, Trajectory
from baxter_redundancy.robots import baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.sim import SimulatedBaxter, SimulatedRobot

__all__ = [
    "DT",
    "METHODS",
    "AvoidanceScene",
    "SceneRun",
    "SceneScore",
    "StepFn",
    "clearance",
    "clearance_gradient",
    "generate_scenes",
    "maciejewski_klein",
    "proximity_model",
    "qp_resolver",
    "run_scene",
    "score",
    "taught_posture",
    "uncontrolled",
]

N_SCENES = 200
SEED = 0
DT = 0.01  # s: the thesis's 100 Hz loop
SPEED = 0.05  # m/s: the thesis's obstacle runs
DURATION = 4.0  # s: 20 cm of path, as the thesis's obstacle runs
KP = KO = 5.0  # 1/s: H1 of (4.3), the thesis's obstacle runs (experiments/thesis.py)
CIRCLE_RADIUS = (0.05, 0.10)  # m
SPHERE_RADIUS = (0.03, 0.08)  # m
N_SPHERES = (1, 5)
MIN_DEPTH = 0.02  # m: the uncontrolled run goes at least this deep into every sphere
START_CLEARANCE = 0.05  # m: every sphere this far from every link at the start posture
PATH_CLEARANCE = 0.05  # m: every sphere this far from the wrist and hand capsules along the path
PATH_TOLERANCE = 1e-3  # m: the uncontrolled run must follow a kept path this closely
SUCCESS_PATH_ERROR = 5e-3  # m: the benchmark's success criterion on the path error
PATH_LINKS = ("wrist", "hand")  # fixed by the tool pose
# (capsule, fraction of its axis) where spheres are placed: the links the self-motion moves most
TILT = 0.5  # random tilt of the offset direction away from the link's motion
PLACE_LINKS = {"upper_arm": (0.5, 1.0), "elbow": (0.0, 1.0), "forearm": (0.0, 0.5)}
# Per robot: (start pose, the capsules the tool pose fixes, the capsules spheres are placed on). Baxter's
# are the constants above; Panda's: its "ready" pose, link7 and hand (frame 7, fixed by the tool pose),
# spheres on link3 to link5 near the elbow (link5: its elbow half is b), which the self-motion moves most.
PROFILES: dict[str, tuple[str, tuple[str, ...], dict[str, tuple[float, float]]]] = {
    "baxter": ("thesis_start", PATH_LINKS, PLACE_LINKS),
    "panda": ("ready", ("link7", "hand"), {"link3": (0.5, 1.0), "link4": (0.0, 1.0), "link5": (0.5, 1.0)}),
}


def _profile(arm: Arm) -> tuple[str, tuple[str, ...], dict[str, tuple[float, float]]]:
    if arm.robot not in PROFILES:
        raise InputError(
            f"the avoidance benchmark's scenes are defined for {', '.join(PROFILES)}; got {arm.robot!r}"
        )
    return PROFILES[arm.robot]


LIMIT_EVENTS = frozenset({"rejected", "saturated", "limit_clip"})
_MAX_TRIES = 200  # paths drawn per scene
_PLACE_TRIES = 300  # placements drawn per sphere and path

StepFn = Callable[[NDArray[np.float64], int], NDArray[np.float64]]
"""``step(q (7,), k) -> qdot (7,)``: the command of step k (the reference is the method's)."""


@dataclass(frozen=True, eq=False)
class AvoidanceScene:
    """One benchmark scene (all vectors in the body frame {B}, metres).

    Attributes:
        index: the scene's index in its seed. seed: the generator's seed.
        kind: ``"line"`` or ``"circle"``.
        direction: the line's unit direction, or the circle's unit normal, (3,).
        toward: the circle's unit direction from the start towards its centre (3,) (line: zeros).
        circle_radius: m (line: 0).
        speed: m/s. duration: s.
        centers: sphere centres (S, 3). radii: sphere radii (S,).
        q0: the start posture (rad), (7,).
    """

    index: int
    seed: int
    kind: str
    direction: NDArray[np.float64]
    toward: NDArray[np.float64]
    circle_radius: float
    speed: float
    duration: float
    centers: NDArray[np.float64]
    radii: NDArray[np.float64]
    q0: NDArray[np.float64]

    def trajectory(self, arm: Arm) -> Trajectory:
        """The tool path in the arm's {0}."""
        T0 = arm.fk(self.q0)
        d = to_base(arm.T_body_base, self.direction, point=False)
        if self.kind == "line":
            return Line(T0, d, self.speed, self.duration)
        u = to_base(arm.T_body_base, self.toward, point=False)
        return Circle(T0, self.circle_radius, d, self.speed, self.duration, toward=u)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able description."""
        return {
            "index": self.index,
            "seed": self.seed,
            "kind": self.kind,
            "direction": self.direction.tolist(),
            "toward": self.toward.tolist(),
            "circle_radius": self.circle_radius,
            "speed": self.speed,
            "duration": self.duration,
            "centers": self.centers.tolist(),
            "radii": self.radii.tolist(),
            "q0": self.q0.tolist(),
        }


class SceneRun(NamedTuple):
    """A method's closed-loop run on a scene.

    Attributes:
        q: joint angles at every step and the end (N + 1, 7) (rad).
        qdot: the commands as the method gave them (N, 7) (rad/s), before the robot's checks.
        step_s: time of each step's computation (N,) (s).
        position_error: |p* - p| of the tool at every sample (N + 1,) (m).
        orientation_error: |log(R* R^T)| at every sample (N + 1,) (rad).
        events: the robot's events, as ``(t, kind, joint)``.
        error: an exception's message if the method raised (the run stopped there), else "".
    """

    q: NDArray[np.float64]
    qdot: NDArray[np.float64]
    step_s: NDArray[np.float64]
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    events: list[tuple[float, str, int]]
    error: str


class SceneScore(NamedTuple):
    """A run measured with our geometry (:func:`score`).

    Attributes:
        success: no penetration, path error below 5 mm, no joint or speed limit exceeded, no error.
        min_clearance: the smallest signed link-sphere distance over the run (m).
        max_path_error: the largest tool position error (m).
        limits_ok: every command within the speed caps, every angle within the joint limits and no
            rejected, saturated or clipped command.
        penetration: min_clearance < 0.
        min_clearance_all: the smallest signed distance (m) over the run of everything the arm can
            hit (:func:`clearance_all`: the spheres, Baxter's body, its own links, the other arm at
            rest in its start posture).
        hit_anything: min_clearance_all < 0.
        success_all: ``success`` with every such penetration counted (issue 20's honest score).
    """

    success: bool
    min_clearance: float
    max_path_error: float
    limits_ok: bool
    penetration: bool
    min_clearance_all: float = float("nan")
    hit_anything: bool = False
    success_all: bool = False


def _unit(rng: np.random.Generator) -> NDArray[np.float64]:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _sphere_capsule_distance(
    a: NDArray[np.float64], b: NDArray[np.float64], r: NDArray[np.float64], c: ArrayLike, R: float
) -> NDArray[np.float64]:
    """Signed distances (...) between capsules (a, b (..., 3), radius r broadcast) and a sphere (c, R)."""
    dist, _, _ = segment_point_distance(a, b, np.asarray(c, dtype=np.float64))
    return dist - r - R


def _path_ok(run: SceneRun) -> bool:
    return (
        not run.error
        and float(run.position_error.max()) < PATH_TOLERANCE
        and not any(kind in LIMIT_EVENTS for _, kind, _ in run.events)
    )


def generate_scene(index: int, seed: int = SEED, arm: Arm | None = None) -> AvoidanceScene:
    """Scene ``index`` of ``seed`` (see the module's description of the generator).

    Raises:
        ConfigError: no admissible path or sphere found in the attempts allowed (not seen for seed 0).
    """
    arm = arm if arm is not None else baxter.left_arm()
    rng = np.random.default_rng([seed, index])
    start, path_links, place_links = _profile(arm)
    q0 = np.array(arm.pose(start))
    names = list(link_capsules(arm, q0).names)
    path_idx = [names.index(k) for k in path_links]
    caps0 = link_capsules(arm, q0, frame="body")
    for _ in range(_MAX_TRIES):
        kind = "line" if rng.random() < 0.5 else "circle"
        direction = _unit(rng)
        toward = np.zeros(3)
        radius = 0.0
        if kind == "circle":
            radius = float(rng.uniform(*CIRCLE_RADIUS))
            t = _unit(rng)
            toward = t - (t @ direction) * direction
            toward /= np.linalg.norm(toward)
        n_spheres = int(rng.integers(N_SPHERES[0], N_SPHERES[1] + 1))
        scene = AvoidanceScene(
            index, seed, kind, direction, toward, radius, SPEED, DURATION, np.zeros((0, 3)), np.zeros(0), q0
        )
        run = run_scene(arm, scene, uncontrolled)
        if not _path_ok(run):
            continue
        caps = link_capsules(arm, run.q, frame="body")  # (N + 1, K, 3)
        centers = [_place(rng, caps, caps0, path_idx, names, place_links) for _ in range(n_spheres)]
        if all(c is not None for c in centers):
            return AvoidanceScene(
                index,
                seed,
                kind,
                direction,
                toward,
                radius,
                SPEED,
                DURATION,
                np.array([c[0] for c in centers]),
                np.array([c[1] for c in centers]),
                q0,
            )
    raise ConfigError(f"scene {index} of seed {seed}: no admissible path and spheres in {_MAX_TRIES} draws")


def _place(
    rng: np.random.Generator,
    caps: Any,
    caps0: Any,
    path_idx: list[int],
    names: list[str],
    place_links: dict[str, tuple[float, float]] = PLACE_LINKS,
) -> tuple[NDArray[np.float64], float] | None:
    """One sphere (centre, radius) on the swept volume, clear of the start and the path; None if
    ``_PLACE_TRIES`` draws find none (the path is then drawn again)."""
    r_link = caps0.radius
    steps = caps.a.shape[0]
    for _ in range(_PLACE_TRIES):
        R = float(rng.uniform(*SPHERE_RADIUS))
        k = int(rng.integers(steps // 2, steps))
        link = list(place_links)[int(rng.integers(len(place_links)))]
        li = names.index(link)
        lo, hi = place_links[link]
        s = rng.uniform(lo, hi)
        axis_point = caps.a[k, li] + s * (caps.b[k, li] - caps.a[k, li])
        # offset ahead of the link: along the motion of this point of the axis since the start
        # (its part across the axis), tilted at random
        axis = caps.b[k, li] - caps.a[k, li]
        axis = axis / max(float(np.linalg.norm(axis)), 1e-12)
        moved = axis_point - (caps.a[0, li] + s * (caps.b[0, li] - caps.a[0, li]))
        moved -= (moved @ axis) * axis
        u = moved / max(float(np.linalg.norm(moved)), 1e-12) + TILT * _unit(rng)
        u /= max(float(np.linalg.norm(u)), 1e-12)
        rho = rng.uniform(0.0, r_link[li] + R - MIN_DEPTH)
        c = axis_point + rho * u
        if _sphere_capsule_distance(caps0.a, caps0.b, r_link, c, R).min() < START_CLEARANCE:
            continue
        dp = _sphere_capsule_distance(caps.a[:, path_idx], caps.b[:, path_idx], r_link[path_idx], c, R)
        if dp.min() < PATH_CLEARANCE:
            continue
        return c, R
    return None


def generate_scenes(n: int = N_SCENES, seed: int = SEED, arm: Arm | None = None) -> list[AvoidanceScene]:
    """The first ``n`` scenes of ``seed`` (200 in the benchmark)."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InputError(f"n must be an integer >= 1, got {n!r}")
    arm = arm if arm is not None else baxter.left_arm()
    return [generate_scene(i, seed, arm) for i in range(int(n))]


def clearance(arm: Arm, q: ArrayLike, scene: AvoidanceScene) -> NDArray[np.float64]:
    """The smallest signed link-sphere distance (m) at each configuration of q (N, 7): (N,).

    ``+inf`` for a scene without spheres. Our capsules (:mod:`baxter_redundancy.geometry.capsules`).
    """
    Q = np.asarray(q, dtype=np.float64)
    caps = link_capsules(arm, Q, frame="body", check_limits=False)  # (N, K, 3)
    out = np.full(Q.shape[:-1], np.inf)
    for c, R in zip(scene.centers, scene.radii, strict=True):
        out = np.minimum(out, _sphere_capsule_distance(caps.a, caps.b, caps.radius, c, R).min(axis=-1))
    return out


def clearance_all(arm: Arm, q: ArrayLike, scene: AvoidanceScene) -> NDArray[np.float64]:
    """The smallest signed distance (m) of everything the arm can hit, at each q (N, 7): (N,).

    The default ``ProximityModel(arm, scene)`` (the spheres, the robot's body, the arm's own links),
    for a Baxter arm with the other arm as a shape at rest in its thesis start posture (as the
    benchmark's SimulatedBaxter holds it); ``+inf`` where nothing is within 10 m. Public outputs only
    (``ProximityModel.compute``).
    """
    obstacles = [
        Obstacle(f"sphere{j}", Sphere(c, float(R)))
        for j, (c, R) in enumerate(zip(scene.centers, scene.radii, strict=True))
    ]
    if arm.robot == "baxter":  # Baxter's other arm; a one-arm robot has none (never Baxter's)
        other = baxter.right_arm() if arm.name == "left" else baxter.left_arm()
        model = ProximityModel(arm, Scene(obstacles), other_arm=other, influence=10.0)
        q_other = SimulatedBaxter().joint_positions(other.name)
    else:
        model = ProximityModel(arm, Scene(obstacles), influence=10.0)
        q_other = None
    Q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    out = np.full(len(Q), np.inf)
    for i, qi in enumerate(Q):
        d = model.compute(qi, 0.0, q_other).d
        if len(d):
            out[i] = float(d.min())
    return out


def run_scene(
    arm: Arm,
    scene: AvoidanceScene,
    method: MethodFactory,
    dt: float = DT,
) -> SceneRun:
    """Run a method on a scene on a fresh SimulatedBaxter (left arm) and record it.

    ``method(arm, scene, trajectory, dt)`` builds the step function (its setup is not timed); each
    step reads q, times ``step(q, k)``, sends the command with a one-step look-ahead and steps the
    robot by ``dt``. The run covers the path's duration (no braking phase).
    """
    traj = scene.trajectory(arm)
    steps = round(traj.duration / dt)
    ref = traj.sample(np.arange(steps + 1) * dt)
    if arm.robot == "baxter":
        robot: Any = SimulatedBaxter({"left": scene.q0}, arms={"left": arm})
    else:  # another arm: its own limits and speed caps, the same velocity-mode rules' defaults
        robot = SimulatedRobot({"left": arm}, {"left": scene.q0})
    n = arm.n
    Q = np.empty((steps + 1, n))
    QD = np.zeros((steps, n))
    ts = np.zeros(steps)
    error = ""
    step = method(arm, scene, traj, dt)
    perf = time.perf_counter
    k_done = steps
    for k in range(steps):
        q = np.array(robot.joint_positions("left"))
        Q[k] = q
        t0 = perf()
        try:
            qd = step(q, k)
        except Exception as exc:  # a method's failure is a failed run, recorded
            error = f"{type(exc).__name__}: {exc}"
            k_done = k
            break
        ts[k] = perf() - t0
        QD[k] = qd
        robot.command_velocity("left", np.ascontiguousarray(qd, dtype=np.float64), horizon=dt)
        robot.step(dt)
    else:
        Q[steps] = robot.joint_positions("left")
    Q, QD, ts = Q[: k_done + 1], QD[:k_done], ts[:k_done]
    T = arm.fk(Q, check_limits=False)
    ep = np.linalg.norm(T[:, :3, 3] - ref.p[: k_done + 1], axis=-1)
    eo = np.linalg.norm(so3_log(ref.R[: k_done + 1] @ np.swapaxes(T[:, :3, :3], -1, -2)), axis=-1)
    events = [(e.t, e.kind, e.joint) for e in robot.events if e.kind != "velocity_mode"]
    return SceneRun(Q, QD, ts, ep, eo, events, error)


def score(arm: Arm, scene: AvoidanceScene, run: SceneRun) -> SceneScore:
    """Measure a run with our geometry and the benchmark's success criterion."""
    finite = bool(np.isfinite(run.q).all() and np.isfinite(run.qdot).all())
    d = clearance(arm, run.q, scene) if finite else np.array([-np.inf])
    dmin = float(d.min())
    ep = float(run.position_error.max()) if finite else np.inf
    vmax = arm.velocity_limits
    limits_ok = (
        finite
        and bool(np.all(np.abs(run.qdot) <= vmax * (1 + 1e-9)))
        and bool(np.all((run.q >= arm.lower - 1e-9) & (run.q <= arm.upper + 1e-9)))
        and not any(kind in LIMIT_EVENTS for _, kind, _ in run.events)
    )
    pen = dmin < 0.0
    ok = (not pen) and ep < SUCCESS_PATH_ERROR and limits_ok and not run.error
    d_all = float(clearance_all(arm, run.q, scene).min()) if finite else -np.inf
    hit = d_all < 0.0
    return SceneScore(bool(ok), dmin, ep, bool(limits_ok), bool(pen), d_all, bool(hit), bool(ok and not hit))


# ---- methods -----------------------------------------------------------------------------------

MethodFactory = Callable[[Arm, AvoidanceScene, Trajectory, float], StepFn]
"""``factory(arm, scene, trajectory, dt) -> step``: a method set up for one scene."""


def controller_step(ctl: Controller, traj: Trajectory, dt: float) -> StepFn:
    """The step function of a :class:`Controller` following ``traj`` (reference sampled once)."""
    steps = round(traj.duration / dt)
    ref = traj.sample(np.arange(steps + 1) * dt).packed()  # (N + 1, 18)
    out = np.empty(ctl.arm.n + N_DIAG)
    n = ctl.arm.n
    step_into = ctl.step_into
    ctl.reset()

    def step(q: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        step_into(q, ref[k], out)
        return out[:n]

    return step


def _controller(arm: Arm, dt: float, objective: Objective | None = None, k1: float = 0.0) -> Controller:
    return Controller(arm, objective, k1=k1, kp=KP, ko=KO, dt=dt)


def uncontrolled(arm: Arm, scene: AvoidanceScene, traj: Trajectory, dt: float) -> StepFn:
    """k1 = 0: qdot = J+ rdot_M, thesis (3.3) without the null-space term."""
    return controller_step(_controller(arm, dt), traj, dt)


# m: the thesis scenarios' teach_clearance (geometry/scenarios.py), then smaller ones where the
# self-motion cannot reach it
TEACH_CLEARANCES = (0.12, 0.08, 0.05, 0.02)
POSTURE_K1 = 1.0  # 1/s: the thesis scenarios' k1 with H2 = I


def teach_scene(arm: Arm, scene: AvoidanceScene, dt: float = DT) -> NDArray[np.float64] | None:
    """theta_r taught as the thesis does (experiments/runner.py ``teach``), automatically.

    Run uncontrolled; at the first sample where a link touches a sphere, move the arm in the null
    space (tool fixed) until it is clear of that sphere by the first of ``TEACH_CLEARANCES`` that
    :func:`~baxter_redundancy.geometry.teach_posture` reaches. None if the run touches nothing or
    teaching fails.
    """
    run = run_scene(arm, scene, uncontrolled, dt)
    per = np.stack(
        [
            _sphere_capsule_distance(*_ab(arm, run.q), link_capsules(arm, scene.q0).radius, c, R).min(axis=-1)
            for c, R in zip(scene.centers, scene.radii, strict=True)
        ]
    )  # (S, N + 1)
    hit = np.flatnonzero(per.min(axis=0) < 0)
    if hit.size == 0:
        return None
    k = int(hit[0])
    j = int(np.argmin(per[:, k]))
    for cl in TEACH_CLEARANCES:  # the thesis's clearance first, then smaller ones
        tr = teach_posture(arm, run.q[k], scene.centers[j], float(scene.radii[j]), clearance=cl, frame="body")
        if tr.success:
            return tr.theta_r
    return None


def _ab(arm: Arm, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    caps = link_capsules(arm, q, frame="body", check_limits=False)
    return caps.a, caps.b


def taught_posture(arm: Arm, scene: AvoidanceScene, traj: Trajectory, dt: float) -> StepFn:
    """The thesis's taught posture (4.1)-(4.2), taught automatically (:func:`teach_scene`), k1 = 1.

    Without a taught posture (teaching failed) it runs as k1 = 0.
    """
    theta_r = teach_scene(arm, scene, dt)
    if theta_r is None:
        return controller_step(_controller(arm, dt), traj, dt)
    return controller_step(_controller(arm, dt, Posture(theta_r), POSTURE_K1), traj, dt)


# ---- the methods on a proximity model (geometry.ProximityModel, control's dampers and resolvers) --
# INFLUENCE, STOP_DISTANCE, DAMPER_GAIN: the recommended damper parameters (control/params.py).
CLEARANCE_K1 = 20.0  # 1/s: the gain of the Clearance gradient (best of 5, 20, 50, 100 on seed 1, scenes 0-19)
CLEARANCE_BETA = 50.0  # 1/m: its sharpness (control.Clearance's default)


def proximity_model(arm: Arm, scene: AvoidanceScene) -> ProximityModel:
    """A ``geometry.ProximityModel`` of the scene's spheres (no body or own-link pairs: the benchmark
    scores the spheres only, as every method sees them)."""
    obstacles = [
        Obstacle(f"sphere{j}", Sphere(c, float(R)))
        for j, (c, R) in enumerate(zip(scene.centers, scene.radii, strict=True))
    ]
    return ProximityModel(arm, Scene(obstacles), body=False, self_collision=False, influence=INFLUENCE)


def default_model(arm: Arm, scene: AvoidanceScene) -> ProximityModel:
    """The default ``geometry.ProximityModel(arm, scene)`` of the scene's spheres: also the robot's body
    (where its description has one) and the arm's own links, as a user's controller sees them."""
    obstacles = [
        Obstacle(f"sphere{j}", Sphere(c, float(R)))
        for j, (c, R) in enumerate(zip(scene.centers, scene.radii, strict=True))
    ]
    return ProximityModel(arm, Scene(obstacles), influence=INFLUENCE)


ModelFactory = Callable[[Arm, AvoidanceScene], ProximityModel]
"""``model(arm, scene)``: what a method's dampers and clearance see (:func:`proximity_model`, the table's
spheres alone, or :func:`default_model`)."""


def observing_step(ctl: Controller, traj: Trajectory, dt: float) -> StepFn:
    """:func:`controller_step` with ``ctl.observe(t)`` before each step (part of the step's time)."""
    inner = controller_step(ctl, traj, dt)
    observe = ctl.observe

    def step(q: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        observe(k * dt)
        return inner(q, k)

    return step


def _resolver(
    arm: Arm,
    scene: AvoidanceScene,
    traj: Trajectory,
    dt: float,
    kind: str,
    d_s: float = STOP_DISTANCE,
    model: ModelFactory = proximity_model,
) -> StepFn:
    ctl = Controller(
        arm,
        kp=KP,
        ko=KO,
        dt=dt,
        resolver=kind,
        proximity=model(arm, scene),
        d_i=INFLUENCE,
        d_s=d_s,
        xi=DAMPER_GAIN,
    )
    return observing_step(ctl, traj, dt)


def qp_resolver(
    arm: Arm,
    scene: AvoidanceScene,
    traj: Trajectory,
    dt: float,
    d_s: float = STOP_DISTANCE,
    model: ModelFactory = proximity_model,
) -> StepFn:
    """Our QP (``Controller(resolver="qp", proximity=...)``): velocity dampers with NEO's d_i and xi,
    stopping distance d_s (m, default ``STOP_DISTANCE``), on ``model(arm, scene)``; the QP's own
    defaults (DAQP, slack weight 1e5, no manipulability term)."""
    return _resolver(arm, scene, traj, dt, "qp", d_s, model)


# 1/s: the clearance gradient's weight in the QP's cost, chosen on seed 1 (40/40 scenes for 10, 30, 60);
# kept with d_s = 5 mm: on seeds 1-3 (600 scenes) 30 solves 590, 60 and 100 591, 15 fewer (191 of seed 1's 200)
QP_CLEARANCE_K1 = 30.0


def qp_clearance(
    arm: Arm,
    scene: AvoidanceScene,
    traj: Trajectory,
    dt: float,
    d_s: float = STOP_DISTANCE,
    model: ModelFactory = proximity_model,
) -> StepFn:
    """Our QP with the clearance gradient in its cost (``objective=Clearance(...)``, ``k1 =
    QP_CLEARANCE_K1``): the dampers as in :func:`qp_resolver` (stopping distance d_s (m)), and a
    pull away from the spheres while there is room, so the dampers rarely have to stop a link; both
    on ``model(arm, scene)``."""
    proximity = model(arm, scene)
    ctl = Controller(
        arm,
        Clearance(proximity, beta=CLEARANCE_BETA),
        k1=QP_CLEARANCE_K1,
        kp=KP,
        ko=KO,
        dt=dt,
        resolver="qp",
        proximity=proximity,
        d_i=INFLUENCE,
        d_s=d_s,
        xi=DAMPER_GAIN,
    )
    return observing_step(ctl, traj, dt)


def maciejewski_klein(arm: Arm, scene: AvoidanceScene, traj: Trajectory, dt: float) -> StepFn:
    """Maciejewski & Klein (1985) (``Controller(resolver="mk", proximity=...)``), the QP's d_i, d_s, xi
    (on seed 1 it solves 37 of 200 with d_s = 5 mm, 33 with 2 cm)."""
    return _resolver(arm, scene, traj, dt, "mk")


def clearance_gradient(arm: Arm, scene: AvoidanceScene, traj: Trajectory, dt: float) -> StepFn:
    """Gradient projection (3.3) of ``control.Clearance`` (a smooth minimum of the pair distances),
    k1 = ``CLEARANCE_K1``."""
    obj = Clearance(proximity_model(arm, scene), beta=CLEARANCE_BETA)
    return observing_step(_controller(arm, dt, obj, CLEARANCE_K1), traj, dt)


# The methods of the library, by name (the benchmark adds NEO).
METHODS: dict[str, MethodFactory] = {
    "k1=0": uncontrolled,
    "taught posture": taught_posture,
    "gradient projection": clearance_gradient,
    "Maciejewski & Klein": maciejewski_klein,
    "QP": qp_resolver,
    "QP + clearance": qp_clearance,
}


def method_names() -> Sequence[str]:
    """The names of :data:`METHODS`."""
    return tuple(METHODS)

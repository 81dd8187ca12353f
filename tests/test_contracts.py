"""The harness's contracts over every objective, task and limit the package ships.

A new Objective, Task or Limit subclass in ``baxter_redundancy.control`` must be listed here
(the completeness test fails otherwise), so the contract cannot silently skip one.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests._proximity import SphereProximity

import baxter_redundancy as br
from baxter_redundancy import testing
from baxter_redundancy.control import Clearance, JointLimits, Manipulability, Posture, WeightedSum
from baxter_redundancy.control.limits import (
    AccelerationLimit,
    CollisionDamper,
    JointDamper,
    JointPositionLimit,
    Limit,
    ObstacleDamper,
    PredictiveObstacleDamper,
    SelfCollisionDamper,
    VelocityLimit,
)
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.tasks import PoseTask, PositionTask, Task

ARM = br.baxter.left_arm()
# spheres in {B} about the left arm's workspace (front, side, above) and one "body" sphere
# (kind 1) in front of the torso: random configurations bring links within d_i of them, some inside
PROX = SphereProximity(
    ARM,
    [[0.6, 0.3, 0.2], [0.3, 0.7, 0.4], [0.5, 0.5, 0.7], [0.15, 0.05, 0.3]],
    [0.1, 0.08, 0.06, 0.12],
    kinds=[0, 0, 0, 1],
    influence=0.3,
)


def _plan() -> object:
    """A short plan (0.5 s of the thesis's line, 16 samples, the scene-free model) for PlannedPosture."""
    from baxter_redundancy.geometry import ProximityModel, Scene
    from baxter_redundancy.loop import Line
    from baxter_redundancy.planning import plan_path

    q0 = ARM.pose("thesis_start")
    line = Line.along(ARM, q0, axis="y", frame="body", speed=0.1, duration=0.5)
    plan = plan_path(ARM, line, q0, ProximityModel(ARM, Scene([])), samples=16)
    assert plan.feasible, plan
    return plan


def _scan() -> Objective:
    """A SelfMotionScan with a waypoint (a family scene where the clearance gradient alone is stuck)."""
    import sys
    from pathlib import Path

    from baxter_redundancy.geometry import ProximityModel
    from baxter_redundancy.planning import SelfMotionScan

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_families

    s = bench_families.generate(ARM, "shapes", 4, bench_families.TUNING_SEED)
    scan = SelfMotionScan(ARM, ProximityModel(ARM, s.scene, influence=0.3))
    scan.observe(0.0)
    scan.update(np.ascontiguousarray(s.q0))
    assert scan.waypoint is not None
    return scan


def _objectives() -> list[Objective]:
    from baxter_redundancy.planning import PlannedPosture

    theta = ARM.pose("thesis_start")
    # without the feed-forward (the plan's velocity added to xi, not a gradient of the value)
    planned = PlannedPosture(_plan(), h2=1.0)
    planned.observe(0.25)
    return [
        planned,
        Manipulability(),
        Posture(theta),
        Posture(theta, h2=np.linspace(0.5, 2.0, 7)),
        JointLimits(),
        WeightedSum([(1.0, Manipulability()), (0.3, JointLimits()), (0.1, Posture(theta))]),
        Clearance(PROX, beta=40.0),
        _scan(),
    ]


def _tasks() -> list[Task]:
    return [PoseTask(kp=5.0, ko=4.0), PositionTask(kp=5.0)]


def _limits() -> list[Limit]:
    return [
        VelocityLimit(ARM.velocity_limits),
        AccelerationLimit(np.asarray(ARM.velocity_limits) / 0.25),
        JointPositionLimit(ARM.lower, ARM.upper, 1e-6, np.asarray(ARM.velocity_limits) / 0.25),
        JointDamper(ARM.lower, ARM.upper, rho_i=0.9, rho_s=0.05, gain=1.0),
        CollisionDamper(PROX, 0.3, 0.05, 1.0),
        ObstacleDamper(PROX, 0.3, 0.05, 1.0),
        SelfCollisionDamper(PROX, 0.25, 0.02, 0.5),
        PredictiveObstacleDamper(_moving_model(), 0.25, 0.3, 0.05, 1.0),
    ]


def _moving_model() -> object:
    """PROX's three obstacle spheres, moving (a real model: the predictive rows read its scene)."""
    from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere

    balls = [([0.6, 0.3, 0.2], 0.1), ([0.3, 0.7, 0.4], 0.08), ([0.5, 0.5, 0.7], 0.06)]
    scene = Scene(
        [Obstacle(f"ball{i}", Sphere(c, r), velocity=[0.0, -0.2, 0.1]) for i, (c, r) in enumerate(balls)]
    )
    return ProximityModel(ARM, scene, body=False, self_collision=False)


def _concrete(base: type) -> set[type]:
    out, todo = set(), [base]
    while todo:
        c = todo.pop()
        for s in c.__subclasses__():
            todo.append(s)
            if not getattr(s, "__abstractmethods__", None) and s.__module__.startswith("baxter_redundancy."):
                out.add(s)
    return out


def test_every_shipped_objective_task_and_limit_is_covered() -> None:
    assert {type(o) for o in _objectives()} == _concrete(Objective)
    assert {type(t) for t in _tasks()} == _concrete(Task)
    assert {type(x) for x in _limits()} == _concrete(Limit)


@pytest.mark.parametrize("objective", _objectives(), ids=lambda o: type(o).__name__)
def test_objective_contract(objective: Objective) -> None:
    rep = testing.check_objective(objective, ARM, rng=3)
    assert rep.configurations >= 20 and rep.max_gradient_error <= 1e-7 + 1e-6 * rep.max_gradient


@pytest.mark.parametrize("task", _tasks(), ids=lambda t: type(t).__name__)
def test_task_contract(task: Task) -> None:
    """de/dq = -J where the target is the current pose (the error is zero there)."""
    Q = testing.sample_configurations(ARM, n=12, rng=4)
    worst = 0.0
    for q in Q:
        T = ARM.fk(q)
        task.set_target(T[:3, 3], T[:3, :3])
        rep = testing.check_task(task, ARM, q=q[None], sign=-1.0, rtol=1e-6, atol=1e-7)
        worst = max(worst, rep.max_jacobian_error)
    assert worst < 1e-6


@pytest.mark.parametrize("limit", _limits(), ids=lambda x: type(x).__name__)
def test_limit_contract(limit: Limit) -> None:
    rep = testing.check_limit(limit, ARM, rng=5, exact=limit.is_box)
    assert rep.configurations >= 20 and rep.max_box_violation <= 1e-9
    if not limit.is_box:  # the dampers: their rows were really exercised at the sampled states
        assert rep.inequalities >= 10

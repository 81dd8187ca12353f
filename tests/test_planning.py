"""The path planner (planning/): a plan where the reactive QP gives up the path, tracked clear; an
infeasible scene reported at the right instant; every planned step within the speed caps and on the
path's pose."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from baxter_redundancy.control import Controller
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere
from baxter_redundancy.kinematics.ik import ik_many
from baxter_redundancy.loop import Line
from baxter_redundancy.planning import Infeasible, Plan, PlannedPosture, plan_path, tracking_objective
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()


def _spheres(scene: A.AvoidanceScene) -> Scene:
    return Scene([Obstacle(f"s{j}", Sphere(c, float(R))) for j, (c, R) in enumerate(zip(scene.centers, scene.radii, strict=True))])  # fmt: skip


def _tracked(plan: Plan, model: ProximityModel, k1: float = 5.0) -> A.MethodFactory:
    """The QP with its dampers (the benchmark's d_i, d_s, xi) tracking the plan in its null space."""

    def factory(arm, scene, traj, dt):  # type: ignore[no-untyped-def]
        ctl = Controller(arm, tracking_objective(plan, k1), k1=k1, kp=A.KP, ko=A.KO, dt=dt, resolver="qp",
                         proximity=model, d_i=A.INFLUENCE, d_s=A.STOP_DISTANCE, xi=A.DAMPER_GAIN)  # fmt: skip
        return A.observing_step(ctl, traj, dt)

    return factory


def test_plan_and_track_succeeds_where_the_reactive_qp_gives_up_the_path() -> None:
    """Seed 1, scene 172: QP + clearance (the benchmark's) slips off the path by ~58 mm; the plan
    passes (scene, body and own links in its model) and the QP tracking it keeps the path and stays
    clear of everything, scored by the geometry's distances."""
    s = A.generate_scene(172, seed=1, arm=ARM)
    reactive = A.score(ARM, s, A.run_scene(ARM, s, A.qp_clearance))
    assert not reactive.success and reactive.max_path_error > 0.02
    model = ProximityModel(ARM, _spheres(s), influence=A.INFLUENCE)
    plan = plan_path(ARM, s.trajectory(ARM), s.q0, model)
    assert isinstance(plan, Plan) and plan.feasible
    assert plan.clearance.min() >= plan.options.d_min
    assert np.all(np.abs(np.diff(plan.q_samples, axis=0)) <= ARM.velocity_limits / plan.options.rate)
    assert plan.position_error.max() <= 10 * plan.options.tol
    run = A.run_scene(ARM, s, _tracked(plan, model))
    sc = A.score(ARM, s, run)
    assert sc.success, sc
    assert sc.max_path_error < A.SUCCESS_PATH_ERROR
    # scored by the geometry: every pair of the full model (spheres, body, own links) over the run
    d = np.array(
        [ProximityModel.compute(model, q, t=k * A.DT).d.min(initial=np.inf) for k, q in enumerate(run.q)]
    )
    assert d.min() > A.STOP_DISTANCE
    # it followed the plan (not only the dampers): within 0.3 rad of it at every step
    assert np.abs(run.q - plan.q_samples[: len(run.q)]).max() < 0.3


def test_a_ball_coming_at_the_hand_is_reported_at_the_instant_it_gets_within_d_min() -> None:
    """A moving obstacle (known velocity) comes at the hand, which the tool pose fixes: no posture of
    the self-motion can get out of its way. The verdict names the first instant the hand is within
    d_min of it, found independently from IK postures along the path and the hand's pairs alone."""
    q0 = ARM.pose("thesis_start")
    path = Line.along(ARM, q0, axis="z", frame="body", speed=0.02, duration=2.0)
    c0 = ARM.fk(q0, frame="body")[:3, 3] + [0.35, 0.0, 0.0]
    model = ProximityModel(ARM, Scene([Obstacle("ball", Sphere(c0, 0.03), velocity=[-0.2, 0.0, 0.0])]))
    v = plan_path(ARM, path, q0, model)
    d_min = 0.01  # PlanOptions' default
    ts = np.arange(201) * 0.01
    poses = path.sample(ts).poses()
    q, d_hand = q0.copy(), []
    for k in range(len(ts)):
        q = ARM.ik(poses[k], seed=q, rng=0, tol=1e-10, tol_rot=1e-10).q
        p = model.compute(q, t=ts[k])
        sel = np.isin(p.link, [5, 6])  # wrist, hand
        d_hand.append(p.d[sel].min(initial=1.0))
    d_hand = np.array(d_hand)
    k = int(np.flatnonzero(d_hand < d_min)[0])
    assert d_hand[k - 1] - d_min > 1e-4 and d_min - d_hand[k] > 1e-4  # not a rounding decision
    assert isinstance(v, Infeasible)
    assert (v.reason, v.index) == ("no clear posture", k)
    assert v.t == pytest.approx(ts[k])
    assert v.best_clearance == pytest.approx(d_hand[k], abs=1e-6)


def test_an_infeasible_benchmark_scene_is_reported_no_later_than_its_pose_is_blocked() -> None:
    """Seed 0, scene 167 (spheres only, touching allowed): at 3.1 s no IK solution of the pose (200
    random starts) is clear; the planner says infeasible at or before that instant."""
    s = A.generate_scene(167, seed=0, arm=ARM)
    model = ProximityModel(ARM, _spheres(s), body=False, self_collision=False, influence=A.INFLUENCE)
    v = plan_path(ARM, s.trajectory(ARM), s.q0, model, d_min=0.0)
    assert isinstance(v, Infeasible) and not v.feasible
    assert v.reason in ("no clear posture", "unreachable")
    assert 0.5 < v.t <= 3.10
    ref = s.trajectory(ARM).sample(np.array([3.10]))
    seeds = np.random.default_rng(0).uniform(ARM.lower, ARM.upper, size=(200, ARM.n))
    res = ik_many(
        ARM, np.broadcast_to(ref.poses()[0], (200, 4, 4)), seed=seeds, rng=0, tol=1e-10, tol_rot=1e-10
    )
    assert res.success.sum() > 100
    assert A.clearance(ARM, res.q[res.success], s).max() < 0.0


def test_the_start_posture_must_be_clear() -> None:
    q0 = ARM.pose("thesis_start")
    T = ARM.fk(q0, frame="body")
    ball = Scene([Obstacle("ball", Sphere(T[:3, 3] + [0.0, 0.0, 0.02], 0.03))])  # on the hand
    v = plan_path(
        ARM, Line.along(ARM, q0, duration=0.5), q0, ProximityModel(ARM, ball), rate=20.0, samples=16
    )
    assert (
        isinstance(v, Infeasible) and v.reason == "start not clear" and v.index == 0 and v.best_clearance < 0
    )


def test_bad_inputs_are_refused() -> None:
    q0 = ARM.pose("thesis_start")
    path = Line.along(ARM, q0, duration=0.5)
    model = ProximityModel(ARM)
    with pytest.raises(InputError, match="unknown plan option"):
        plan_path(ARM, path, q0, model, sample=3)
    with pytest.raises(InputError, match="samples"):
        plan_path(ARM, path, q0, model, samples=2)
    with pytest.raises(InputError, match="first pose"):
        plan_path(ARM, path, ARM.pose("neutral"), model)
    with pytest.raises(InputError, match="ProximityModel"):
        plan_path(ARM, path, q0, None)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="feasible Plan"):
        PlannedPosture(None)  # type: ignore[arg-type]
    # rate=1e-9 gave a 2-instant plan whose last instant was 1e9 s away: the 0.5 s path needs >= 2 Hz
    for rate in (1e-9, 1.9):
        with pytest.raises(InputError, match="need rate >= 1 / duration = 2 Hz"):
            plan_path(ARM, path, q0, model, rate=rate, samples=8)
    assert plan_path(ARM, path, q0, model, rate=2.0, samples=8).times.tolist() == [0.0, 0.5]


@pytest.mark.parametrize("kw", [{"max_iter": 1}, {"tol": 1e-300}])
def test_samples_that_do_not_converge_are_reported_as_such(kw: dict) -> None:
    """A corrector that cannot reach its tolerance (one iteration, or tol 1e-300) left no valid sample
    at the second instant, reported as 'no clear posture ... the best sample clears by -inf mm'."""
    q0 = ARM.pose("thesis_start")
    v = plan_path(
        ARM, Line.along(ARM, q0, duration=0.5), q0, ProximityModel(ARM), rate=20.0, samples=16, **kw
    )
    assert isinstance(v, Infeasible) and v.reason == "no clear posture" and v.index == 1
    assert v.best_clearance == -np.inf and "-inf" not in v.message
    assert "no valid posture" in v.message and "did not converge onto the pose" in v.message
    assert f"max_iter = {kw.get('max_iter', 20)} " in v.message


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    axis=st.sampled_from(["x", "-x", "y", "-y", "z", "-z"]),
    speed=st.floats(0.02, 0.1),
    ball=st.tuples(st.floats(-0.15, 0.15), st.floats(-0.15, 0.15), st.floats(-0.1, 0.1)),
    rate=st.sampled_from([50.0, 100.0]),
)
def test_every_planned_step_fits_the_speed_caps_and_reaches_the_pose(axis, speed, ball, rate) -> None:  # type: ignore[no-untyped-def]
    """Property: whatever the path and the obstacle, a plan's steps are within every joint's speed cap
    over one instant, and every planned posture reaches the path's pose to the IK tolerance."""
    q0 = ARM.pose("thesis_start")
    path = Line.along(ARM, q0, axis=axis, frame="body", speed=speed, duration=1.5)
    elbow = ARM.frames(q0)[4, :3, 3]
    centre = (ARM.T_body_base @ np.r_[elbow, 1.0])[:3] + np.asarray(ball) + [0.0, 0.0, 0.2]
    model = ProximityModel(ARM, Scene([Obstacle("ball", Sphere(centre, 0.05))]))
    plan = plan_path(ARM, path, q0, model, rate=rate, samples=32, d_min=0.0)
    assume(plan.feasible)
    dt = 1.0 / rate
    steps = np.abs(np.diff(plan.q_samples, axis=0))
    assert np.all(steps <= ARM.velocity_limits * dt * (1.0 + 1e-9))
    assert plan.speed_ratio <= 1.0
    assert plan.position_error.max() <= 10 * plan.options.tol
    assert plan.orientation_error.max() <= 10 * plan.options.tol
    assert np.array_equal(plan.q_samples[0], q0)
    assert np.all((plan.q_samples >= ARM.lower) & (plan.q_samples <= ARM.upper))
    assert plan.clearance.min() >= 0.0


def _thesis_obstacle_run(**controller: object) -> dict:
    from pathlib import Path

    from baxter_redundancy.experiments import load_toml

    src = Path(__file__).resolve().parents[1] / "src/baxter_redundancy/experiments/obstacle_body_y.toml"
    cfg = load_toml(src)
    c = {k: v for k, v in cfg["controller"].items() if k not in ("teach", "teach_clearance", "objective")}
    cfg["controller"] = {**c, "objective": "none", **controller}
    return cfg


def test_plan_true_in_the_config_plans_and_tracks_the_thesis_obstacle_run() -> None:
    """``[controller] plan = true`` on the thesis's obstacle run (Figure 3.2's sphere): the QP tracks the
    plan, the run keeps the path and clears the sphere by at least the plan's d_min less 5 mm; the
    plan's summary is in the run's metadata."""
    from baxter_redundancy.experiments.runner import run_config

    res = run_config(_thesis_obstacle_run(plan=True, resolver="qp", k1=5.0, d_s=0.005))
    meta = res.meta["plan"]
    assert meta["samples"] == 64 and meta["min_clearance_m"] >= 0.01 and meta["speed_ratio"] <= 1.0
    assert res.meta["controller"]["objective"]["kind"] == "planned_posture"
    assert float(np.max(res.position_error)) < 5e-3
    c = np.asarray(res.meta["config"]["obstacle"]["center"])
    caps = __import__("baxter_redundancy.geometry", fromlist=["link_capsules"]).link_capsules(
        ARM, res.q, frame="body"
    )
    from baxter_redundancy.geometry import segment_point_distance

    d = segment_point_distance(caps.a, caps.b, c)[0] - caps.radius - 0.05
    assert d.min() > 0.005


def test_plan_true_refuses_what_it_cannot_combine_with() -> None:
    from baxter_redundancy.experiments import validate

    with pytest.raises(ConfigError, match="plan"):
        validate(_thesis_obstacle_run(plan=True, objective="posture", teach=True))
    with pytest.raises(ConfigError, match="resolver 'qp' or 'closed_form'"):
        validate(_thesis_obstacle_run(plan=True, resolver="mk"))
    with pytest.raises(ConfigError, match="k1 > 0"):
        validate(_thesis_obstacle_run(plan=True, k1=0.0))
    with pytest.raises(ConfigError, match="plan_samples"):
        validate(_thesis_obstacle_run(plan=True, plan_samples=2))


def test_fewest_stops_for_reconfiguration_when_the_caps_are_too_slow() -> None:
    """The thesis's obstacle run with the arm allowed 5 % of its speed caps: the self-motion cannot be
    followed in time to the clear side (unreachable at 2.06 s, where the start's sample is blocked),
    but one stop (the task waits while the arm moves along its self-motion through clear samples)
    passes the whole path; with 20 % of the caps the plan is continuous."""
    q0 = ARM.pose("thesis_start")
    path = Line.along(ARM, q0, axis="y", frame="body", speed=0.05, duration=4.0)
    model = ProximityModel(ARM, Scene([Obstacle("o", Sphere([0.5, 0.45, 0.52], 0.05))]))
    v = plan_path(ARM, path, q0, model, speed_fraction=0.05)
    assert isinstance(v, Infeasible) and v.reason == "unreachable"
    assert v.stops == 1 and len(v.stop_times) == 1 and 0.0 <= v.stop_times[0] < v.t
    assert "1 stop(s)" in v.message
    none = plan_path(ARM, path, q0, model, speed_fraction=0.05, max_stops=0)
    assert isinstance(none, Infeasible) and none.stops is None and none.t == v.t
    assert plan_path(ARM, path, q0, model, speed_fraction=0.2).feasible


def test_planned_posture_pulls_towards_the_plan_at_the_observed_time_with_its_velocity() -> None:
    q0 = ARM.pose("thesis_start")
    path = Line.along(ARM, q0, axis="y", frame="body", speed=0.05, duration=1.0)
    plan = plan_path(ARM, path, q0, ProximityModel(ARM), rate=50.0, samples=16)
    assert isinstance(plan, Plan)
    obj = PlannedPosture(plan, h2=2.0, feedforward=4.0)
    obj.observe(0.51)  # mid-step: between instants 25 and 26
    qp, vp = plan.q(0.51), plan.qdot(0.51)
    assert np.array_equal(obj.reference, qp)
    assert np.allclose(vp, (plan.q_samples[26] - plan.q_samples[25]) * 50.0)
    assert np.allclose(obj.gradient(ARM, qp), vp / 4.0)  # on the plan: the feed-forward alone
    dq = np.full(7, 0.01)
    assert np.allclose(obj.gradient(ARM, qp + dq), -2.0 * dq + vp / 4.0)
    assert obj.value(ARM, qp) == 0.0 and obj.value(ARM, qp + dq) < 0.0
    assert np.array_equal(plan.q(-1.0), plan.q_samples[0]) and np.array_equal(plan.q(9.0), plan.q_samples[-1])
    assert not plan.qdot(9.0).any()
    both = tracking_objective(plan, 4.0, clearance=PlannedPosture(plan))  # any observer is forwarded
    both.observe(0.8)  # type: ignore[attr-defined]
    assert np.array_equal(both.parts[1][1].reference, plan.q(0.8))  # type: ignore[attr-defined]

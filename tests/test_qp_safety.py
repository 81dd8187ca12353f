"""The QP's reactive safety (issue 20): prioritised relaxation, braking that keeps the collision rows,
predictive rows for moving obstacles, and the per-step status a run records.

Every scene is built from the arm's own capsules at the thesis start (``link_capsules``) and scored
with the geometry's signed distances (``ProximityModel.compute``), not with the controller's view.
"""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.control import Controller
from baxter_redundancy.control.resolvers import qp as QP
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.geometry.capsules import link_capsules
from baxter_redundancy.geometry.scene import Obstacle, Scene
from baxter_redundancy.geometry.shapes import Sphere
from baxter_redundancy.loop import Result, run
from baxter_redundancy.loop.result import STATUS_NAMES, STATUS_RELAXED
from baxter_redundancy.loop.trajectory import Line
from baxter_redundancy.sim import SimulatedBaxter

ARM = br.baxter.left_arm()
Q0 = ARM.pose("thesis_start")
CAP = link_capsules(ARM, Q0, "body")


def _pusher_scene() -> Scene:
    """A fixed ball 3 cm beside the elbow (+y of {B}) and a ball pushing the elbow towards it at 0.4 m/s.

    Measured (d_s = 5 mm, holding the tool): with every row relaxed by one shared margin (the code
    before this order) the elbow entered the fixed ball by 34.1 mm with a 10 mm task error; relaxing
    the moving ball's rows first keeps the fixed ball at d_s (5.0 mm) and the task error grows to 87 mm.
    """
    e, rc = CAP.b[2], CAP.radius[2]
    n = np.array([0.0, 1.0, 0.0])
    rf, rm = 0.06, 0.08
    fixed = Obstacle("fixed", Sphere(e + n * (rc + rf + 0.03), rf))
    start, end = e - n * (rc + rm + 0.12), e - n * (rc + rm - 0.06)
    T = float(np.linalg.norm(end - start)) / 0.4
    pusher = Obstacle("pusher", Sphere(start, rm), waypoints=[[0.0, *start], [T, *end], [10.0, *end]])
    return Scene([fixed, pusher])


@pytest.fixture(scope="module")
def pushed() -> tuple[ProximityModel, Result]:
    prox = ProximityModel(ARM, _pusher_scene())
    ctl = Controller(ARM, resolver="qp", proximity=prox, d_s=0.005)
    res = run(SimulatedBaxter(q0={"left": Q0}), ctl, Line.along(ARM, Q0, "y", speed=1e-6, duration=2.0))
    return prox, res


def _obstacle_distance(prox: ProximityModel, res: Result, which: int) -> np.ndarray:
    out = []
    for t, q in zip(res.t, res.q, strict=True):
        p = prox.compute(q, t)
        d = p.d[(p.kind == 0) & (p.other == which)]
        out.append(d.min() if len(d) else np.inf)
    return np.array(out)


def test_a_moving_obstacle_never_pushes_the_arm_into_a_fixed_one(pushed) -> None:
    prox, res = pushed
    d_fixed = _obstacle_distance(prox, res, 0)
    assert d_fixed.min() > 0.0035  # kept at d_s = 5 mm (was -34.1 mm with one shared margin)
    assert res.max_position_error > 0.04  # the task gave way instead (87 mm measured; was 10 mm)
    kinds = res.event_counts()
    assert kinds.get("collision_relaxed", 0) >= 1
    assert res.status is not None and np.any(res.status == STATUS_RELAXED)
    assert res.stats["status_steps"]["relaxed"] == int(np.count_nonzero(res.status == STATUS_RELAXED))
    # the body and the arm's own links were not entered either
    for t, q in zip(res.t, res.q, strict=True):
        p = prox.compute(q, t)
        assert np.all(p.d[p.kind > 0] > 0.0)


def test_a_run_records_status_clearance_and_its_pair_and_reads_back(pushed, tmp_path) -> None:
    prox, res = pushed
    assert res.clearance is not None and res.nearest_pair is not None and res.step_time is not None
    i = int(np.argmin(res.clearance))
    p = prox.compute(res.q[i], res.t[i])
    assert res.clearance[i] == p.d.min()
    assert res.pair_names[res.nearest_pair[i]] == prox.pair_name(p, int(np.argmin(p.d)))
    assert res.stats["min_clearance_m"] == res.clearance.min()
    assert res.stats["min_clearance_pair"] == res.pair_names[res.nearest_pair[i]]
    assert np.all(res.step_time > 0.0)  # recorded, never a bound
    back = Result.load(res.save(tmp_path / "run"))
    np.testing.assert_array_equal(back.status, res.status)
    np.testing.assert_array_equal(back.nearest_pair, res.nearest_pair)
    np.testing.assert_allclose(back.clearance, res.clearance, rtol=1e-9)
    assert back.pair_names == res.pair_names
    # a run folder written before these columns existed reads back without them
    old = Result.load(res.save(tmp_path / "run"))
    old.status = old.clearance = old.nearest_pair = old.step_time = None
    older = Result.load(old.save(tmp_path / "old"))
    assert older.status is None and older.clearance is None and older.nearest_pair is None
    assert set(res.stats["status_steps"]) == set(STATUS_NAMES)


def test_braking_keeps_the_collision_rows_and_holds_while_an_obstacle_closes_in() -> None:
    """A ball arrives at the elbow during the end-of-run braking and parks 2 cm into the arm's place.

    Measured: braking that ignored obstacles stopped at 1.09 s and the parked ball sat 27.4 mm inside
    the stopped arm; braking with the QP's rows evades and holds until the ball parks (1.30 s), 34 mm clear.
    """
    e, rc, rm = 0.5 * (CAP.a[3] + CAP.b[3]), CAP.radius[3], 0.06
    n = np.array([0.0, 1.0, 0.0])
    end = e + n * (rc + rm - 0.02)
    start = end + n * 0.4 * 1.3
    ball = Obstacle("ball", Sphere(start, rm), waypoints=[[0.0, *start], [1.3, *end], [20.0, *end]])
    prox = ProximityModel(ARM, Scene([ball]))
    ctl = Controller(ARM, resolver="qp", proximity=prox, d_s=0.005)
    res = run(SimulatedBaxter(q0={"left": Q0}), ctl, Line.along(ARM, Q0, "y", speed=0.05, duration=1.0))
    assert res.stats["stop_extra_steps"] > 0 and res.t[-1] > 1.2
    assert np.all(res.qdot_cmd[-1] == 0.0)
    parked = prox.compute(res.q[-1], 20.0)
    assert parked.d.min() > 0.01  # the stopped arm is clear of where the ball parks (was -27.4 mm)
    d = [prox.compute(q, t).d.min() for t, q in zip(res.t, res.q, strict=True)]
    assert min(d) > 0.0
    # the braking stayed within the acceleration bound and the speed caps
    dv = np.abs(np.diff(res.qdot_cmd, axis=0))
    assert np.all(dv[:-1] <= ctl.max_acceleration * ctl.dt * (1 + 1e-9))
    assert np.all(np.abs(res.qdot_cmd) <= ctl.speed_limits * (1 + 1e-12))


def test_fixed_rows_that_cannot_be_kept_give_a_stop_within_the_limits() -> None:
    """Closing in on a fixed ball inside d_s at 90 % of the caps: no command keeps the row; a stop."""
    c = CAP.b[2] + np.array([0.0, 0.0, CAP.radius[2] + 0.05 + 0.02])
    prox = ProximityModel(ARM, Scene([Obstacle("ball", Sphere(c, 0.05))]))
    p = prox.compute(Q0)
    g = p.grad[np.argmin(p.d)]
    ctl = Controller(ARM, resolver="qp", proximity=prox)
    prev = -np.sign(g) * ctl.speed_limits * 0.9
    ctl.reset(prev)
    out = np.empty(ARM.n + 13)
    ref = np.concatenate([ARM.fk(Q0)[:3, 3], ARM.fk(Q0)[:3, :3].ravel(), np.zeros(6)])
    ctl.step_into(Q0, ref, out)
    assert ctl.resolver.last_outcome == QP.STOPPED
    x = out[: ARM.n]
    assert np.all(np.abs(x - prev) <= ctl.max_acceleration * ctl.dt * (1 + 1e-9))
    assert np.linalg.norm(x) < np.linalg.norm(prev)  # slowing down (it may bend away from the ball)
    assert g @ x > g @ prev  # and closing in slower than before


def test_predictive_rows_are_the_distance_one_horizon_ahead_and_count_as_moving() -> None:
    from baxter_redundancy.control.limits import PredictiveObstacleDamper

    e = 0.5 * (CAP.a[4] + CAP.b[4])
    ball = Obstacle("ball", Sphere(e - np.array([0.0, 0.0, 0.3]), 0.05), velocity=[0.0, 0.0, 0.3])
    still = Obstacle("still", Sphere(e + np.array([0.0, 0.0, 0.2]), 0.05))
    prox = ProximityModel(ARM, Scene([ball, still]))
    lim = PredictiveObstacleDamper(prox, horizon=0.25, d_s=0.005)
    lim.observe(0.3)
    G, h = lim.inequalities(ARM, Q0, np.zeros(7), 0.01)
    p = prox.compute(Q0, 0.3 + 0.25)
    sel = (p.kind == 0) & (p.other == 0)  # the moving ball only: the still one is the damper's
    np.testing.assert_array_equal(G, -p.grad[sel])
    np.testing.assert_allclose(h, (p.d[sel] - 0.005) / 0.25, rtol=1e-12)
    assert h.min() < 0.0  # the ball will be inside d_s: a retreat is asked for now
    _, _, moving = lim.classified_rows(ARM, Q0)
    assert moving.all() and len(moving) == len(h)
    assert lim.clearance == np.inf  # the present clearance stays the damper's to report
    ctl = Controller(ARM, resolver="qp", proximity=prox)
    assert any(isinstance(x, PredictiveObstacleDamper) for x in ctl.resolver.rows)
    fixed_only = ProximityModel(ARM, Scene([still]))
    assert not any(
        isinstance(x, PredictiveObstacleDamper)
        for x in Controller(ARM, resolver="qp", proximity=fixed_only).resolver.rows
    )
    assert not any(
        isinstance(x, PredictiveObstacleDamper)
        for x in Controller(ARM, resolver="qp", proximity=prox, predict=None).resolver.rows
    )


def test_a_ball_crossing_the_forearm_at_0p3_m_s_is_not_entered_by_the_qp_with_clearance() -> None:
    """A 5 cm ball rising through the forearm's place at 0.3 m/s while the tool moves 2 cm/s along y.

    Measured: 11 mm the closest (with and without the predictive rows in this scene: the damper's rate
    term already sees it coming; the rows mattered at 0.5 m/s across the upper arm, -33 -> -11 mm).
    """
    from baxter_redundancy.control import Clearance
    from baxter_redundancy.experiments.avoidance import CLEARANCE_BETA

    e = 0.5 * (CAP.a[4] + CAP.b[4])
    v = np.array([0.0, 0.0, 0.3])
    ball = Obstacle("ball", Sphere(e - v / 0.3 * 0.45, 0.05), velocity=v)
    prox = ProximityModel(ARM, Scene([ball]))
    ctl = Controller(
        ARM, Clearance(prox, beta=CLEARANCE_BETA), k1=30.0, resolver="qp", proximity=prox, d_s=0.005
    )
    res = run(SimulatedBaxter(q0={"left": Q0}), ctl, Line.along(ARM, Q0, "y", speed=0.02, duration=3.0))
    d = [prox.compute(q, t).d.min() for t, q in zip(res.t, res.q, strict=True) if len(prox.compute(q, t).d)]
    assert min(d) > 0.0
    assert res.stats["min_clearance_m"] == min(d)


def test_the_benchmark_scores_everything_the_arm_can_hit() -> None:
    """The avoidance score counts Baxter's body, the arm's own links and the other arm, not only the spheres."""
    import dataclasses

    from baxter_redundancy.experiments import avoidance as A

    scene = A.generate_scene(0)
    Q = np.stack([scene.q0, ARM.pose("neutral")])
    d_all, d_spheres = A.clearance_all(ARM, Q, scene), A.clearance(ARM, Q, scene)
    assert np.all(d_all <= d_spheres)
    empty = dataclasses.replace(scene, centers=np.zeros((0, 3)), radii=np.zeros(0))
    model = ProximityModel(ARM, other_arm=br.baxter.right_arm(), influence=10.0)
    q_right = SimulatedBaxter().joint_positions("right")
    for q, d in zip(Q, A.clearance_all(ARM, Q, empty), strict=True):
        assert d == model.compute(q, 0.0, q_right).d.min()  # the body and own links, with no sphere

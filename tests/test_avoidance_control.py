"""Avoidance in control/: the dampers, the QP and Maciejewski-Klein resolvers, their safety.

The proximity is real (tests/_proximity.py: the compiled capsule-sphere distances and
gradients of geometry.capsules, in the shape of the geometry.proximity contract).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tests._proximity import SphereProximity

import baxter_redundancy as br
from baxter_redundancy import testing
from baxter_redundancy.control import Clearance, Controller, Manipulability, pack_reference
from baxter_redundancy.control.limits import (
    AccelerationLimit,
    JointDamper,
    JointPositionLimit,
    ObstacleDamper,
    SelfCollisionDamper,
    VelocityLimit,
)
from baxter_redundancy.control.resolvers import (
    N_DIAG,
    ClosedFormResolver,
    MaciejewskiKleinResolver,
    QPResolver,
)
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.tasks import PoseTask
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.geometry import link_capsules, sphere_distance

ARM = br.baxter.left_arm()
NEO_D_S = (
    0.05  # m: NEO's stopping distance (the default is 5 mm): these tests check the dampers at d_s = 5 cm
)
N = ARM.n
VMAX = np.asarray(ARM.velocity_limits)
AMAX = VMAX / 0.25
Q0 = ARM.pose("thesis_start")


def _elbow_ball(q=Q0, offset=(0.0, 0.12, 0.12), radius=0.05):
    return link_capsules(ARM, q, frame="body").b[3] + np.asarray(offset), radius


def _hold_ref(q, v=(0.0, 0.0, 0.0)):
    T = ARM.fk(q)
    return pack_reference(T[:3, 3], T[:3, :3], v, [0.0, 0.0, 0.0])


def _box_limits():
    return [
        VelocityLimit(VMAX),
        AccelerationLimit(AMAX),
        JointPositionLimit(ARM.lower, ARM.upper, 1e-6, AMAX),
    ]


# ---- dampers -----------------------------------------------------------------------------------
def test_obstacle_damper_rows_are_neos_and_the_gradient_is_the_distances_derivative() -> None:
    c, r = _elbow_ball()
    prox = SphereProximity(ARM, [c], [r])
    dmp = ObstacleDamper(prox, d_i=0.3, d_s=0.05, xi=1.0)
    G, h = dmp.inequalities(ARM, Q0, np.zeros(N), 0.01)
    d_all = sphere_distance(ARM, Q0, c, r, frame="body", check_limits=False)
    active = np.sort(d_all[d_all < 0.3])
    assert G.shape == (len(active), N) and len(active) >= 2
    d = np.sort(dmp.pairs(ARM, Q0)[0])
    np.testing.assert_allclose(d, active, rtol=0, atol=1e-12)
    pr = prox.compute(Q0)
    expect = 1.0 * np.maximum(pr.d - 0.05, 0.0) / 0.25
    np.testing.assert_allclose(np.sort(h), np.sort(expect[pr.d < 0.3]), atol=1e-12)
    # -G is dd/dq: compare with finite differences of the distances of the same links
    for k, link in enumerate(pr.link[pr.d < 0.3]):
        fd = testing.numjac(lambda x, j=link: sphere_distance(ARM, x, c, r, frame="body", check_limits=False)[..., j],
                            Q0[None])[0]  # fmt: skip
        np.testing.assert_allclose(-G[k], fd, atol=1e-7)
    assert dmp.clearance == pytest.approx(active.min(), abs=1e-12)


def test_moving_sphere_adds_its_approach_rate_and_observe_reaches_the_damper() -> None:
    c, r = _elbow_ball()
    pr0 = SphereProximity(ARM, [c], [r]).compute(Q0)
    towards = pr0.normal[np.argmin(pr0.d)] * 0.1  # the sphere moves at 0.1 m/s towards the closest link
    prox = SphereProximity(ARM, [c], [r], velocities=[towards])
    ctl = Controller(ARM, resolver="qp", proximity=prox, d_s=NEO_D_S)
    ctl.observe(0.5)
    dmp = next(lim for lim in ctl.resolver.limits if isinstance(lim, ObstacleDamper))
    assert dmp.t == 0.5
    _, h = dmp.inequalities(ARM, Q0, np.zeros(N), 0.01)
    pr = prox.compute(Q0, 0.5)
    act = pr.d < 0.3
    np.testing.assert_allclose(h, np.maximum(pr.d[act] - 0.05, 0.0) / 0.25 + pr.ddt[act], atol=1e-12)
    assert pr.ddt[np.argmin(pr.d)] == pytest.approx(-0.1, abs=1e-9)


def test_joint_damper_is_neos_box() -> None:
    jd = JointDamper(ARM.lower, ARM.upper, rho_i=0.5, rho_s=0.1, gain=2.0)
    q = 0.5 * (ARM.lower + ARM.upper)
    q[1] = ARM.upper[1] - 0.3  # within rho_i of the upper limit
    q[2] = ARM.lower[2] + 0.05  # within rho_s of the lower limit
    lo, hi = jd.box(ARM, q, np.zeros(N), 0.01)
    assert hi[1] == pytest.approx(2.0 * (0.3 - 0.1) / 0.4) and lo[1] == -np.inf
    assert lo[2] == 0.0 and hi[2] == np.inf
    assert np.isinf(hi[[0, 3, 4, 5, 6]]).all()


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"d_i": 0.1, "d_s": 0.1}, "d_s"),
        ({"d_i": -0.2}, "d_i"),
        ({"xi": 0.0}, "xi"),
        ({"d_i": float("nan")}, "d_i"),
        ({"d_i": 0.5}, "influence"),
    ],
)
def test_bad_damper_parameters_name_the_key(kwargs, key) -> None:
    prox = SphereProximity(ARM, [[0.5, 0.5, 0.5]], [0.1], influence=0.3)
    with pytest.raises(ConfigError, match=key):
        Controller(ARM, resolver="qp", proximity=prox, **kwargs)


def test_the_closed_form_refuses_dampers_and_bad_resolver_names() -> None:
    prox = SphereProximity(ARM, [[0.5, 0.5, 0.5]], [0.1])
    with pytest.raises(ConfigError, match="QP resolver"):
        ClosedFormResolver(ARM, PoseTask(), None, [*_box_limits(), ObstacleDamper(prox)])
    with pytest.raises(ConfigError, match="resolver='qp'"):
        Controller(ARM, proximity=prox)
    with pytest.raises(ConfigError, match="resolver = 'neo'"):
        Controller(ARM, resolver="neo")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"joint_damper\.d_s"):
        Controller(ARM, joint_damper=(0.1, 0.2, 1.0))
    with pytest.raises(ConfigError, match="solver"):
        Controller(ARM, resolver="qp", qp_solver="cvx")  # type: ignore[arg-type]


def test_default_controller_is_unchanged_and_describe_names_the_choice() -> None:
    a, b = (
        Controller(ARM, objective=Manipulability(), k1=5.0),
        ClosedFormResolver(ARM, PoseTask(), Manipulability(), _box_limits(), k1=5.0),
    )
    out1, out2 = np.empty(N + N_DIAG), np.empty(N + N_DIAG)
    ref = _hold_ref(Q0, (0.0, 0.1, 0.0))
    for _ in range(5):
        a.step_into(Q0, ref, out1)
        b.step_into(Q0, ref, out2)
        assert np.array_equal(out1, out2)
    assert out1[N + B.SOLVER] == 0.0 and out1[N + B.CLEARANCE] == np.inf
    assert a.describe()["resolver"] == "closed_form" and a.describe()["dampers"] is None
    prox = SphereProximity(ARM, [[0.5, 0.5, 0.5]], [0.1])
    d = Controller(
        ARM, resolver="qp", proximity=prox, d_i=0.25, d_s=0.03, xi=0.5, joint_damper=(0.6, 0.05, 1.0)
    )
    desc = d.describe()
    assert desc["resolver"] == "qp" and desc["dampers"] == {"d_i": 0.25, "d_s": 0.03, "xi": 0.5}
    assert (
        desc["joint_damper"] == {"rho_i": 0.6, "rho_s": 0.05, "gain": 1.0} and desc["qp"]["solver"] == "daqp"
    )


# ---- the QP --------------------------------------------------------------------------------------
def test_qp_without_active_bounds_is_the_closed_form() -> None:
    """W = I, no bound active: the QP's command is (3.3) up to the slack's damping (1/rho)."""
    ref = _hold_ref(Q0, (0.0, 0.02, 0.01))
    kw = dict(objective=Manipulability(), k1=0.5, max_acceleration=np.inf)
    cf, qp = Controller(ARM, **kw), Controller(ARM, resolver="qp", slack_weight=1e8, **kw)
    a, b = cf.step(Q0, ref), qp.step(Q0, ref)
    assert not a.clamped and np.all(np.abs(a.qdot) < 0.5 * VMAX)
    np.testing.assert_allclose(b.qdot, a.qdot, atol=1e-6)
    assert b.scale == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("solver", ["quadprog"])  # proxsuite: see benchmarks/bench_qp_solvers.py
def test_the_solvers_agree(solver: str) -> None:
    c, r = _elbow_ball(offset=(0.0, 0.08, 0.08))
    prox = SphereProximity(ARM, [c], [r])
    gen = np.random.default_rng(7)
    out1, out2 = np.empty(N + N_DIAG), np.empty(N + N_DIAG)
    solved = disagree = 0
    for _ in range(30):
        q = np.clip(Q0 + gen.normal(0, 0.1, N), ARM.lower, ARM.upper)
        prev = gen.uniform(-0.3, 0.3, N) * VMAX
        ref = _hold_ref(q, gen.normal(0, 0.1, 3))
        rs = [
            QPResolver(
                ARM, PoseTask(), Manipulability(), [*_box_limits(), ObstacleDamper(prox)], k1=2.0, solver=s
            )
            for s in ("daqp", solver)
        ]
        for R, out in zip(rs, (out1, out2), strict=True):
            R.reset(prev)
            R.step_into(q, ref, out)
        disagree += (out1[N + B.SOLVER] == 0) != (out2[N + B.SOLVER] == 0)
        if out1[N + B.SOLVER] == 0 and out2[N + B.SOLVER] == 0:
            solved += 1
            np.testing.assert_allclose(out1[:N], out2[:N], atol=1e-5)
    # feasible for both or neither
    assert solved >= 10 and disagree == 0


def _run(ctl: Controller, prox: SphereProximity, q0, steps=150, dt=0.01, v=(0.0, 0.0, 0.0)):
    """Euler-integrate the commands (a kinematic arm); return the clearance and the flags per step."""
    q = q0.copy()
    ref = _hold_ref(q0, v)
    T0 = ARM.fk(q0)
    out = np.empty(N + N_DIAG)
    clear, solver = [], []
    for k in range(steps):
        t = k * dt
        ref[:3] = T0[:3, 3] + np.asarray(v) * t
        ctl.observe(t)
        ctl.step_into(q, ref, out)
        q = q + out[:N] * dt
        d = prox.compute(q, t + dt).d
        clear.append(d.min() if d.size else np.inf)
        solver.append(out[N + B.SOLVER])
    return np.array(clear), np.array(solver), q


def _crossing_sphere(speed: float) -> SphereProximity:
    """A ball coming at the elbow from the side (+y in {B}) at ``speed`` (m/s): the elbow can
    dodge it by self-motion (at the thesis start it moves along y at 0.16 m per rad of it)."""
    c = link_capsules(ARM, Q0, frame="body").b[2] + [0.0, 0.35, 0.0]
    return SphereProximity(ARM, [c], [0.05], velocities=[[0.0, -speed, 0.0]])


def test_a_crossing_sphere_hits_the_uncontrolled_arm_and_not_the_qp_or_mk_arm() -> None:
    prox = _crossing_sphere(0.1)
    steps = 500  # 5 s: the ball passes through the elbow's place
    free, _, _ = _run(Controller(ARM), prox, Q0, steps=steps)
    qp, status, qend = _run(
        Controller(ARM, resolver="qp", proximity=prox, d_s=NEO_D_S, objective=Manipulability(), k1=1.0),
        prox,
        Q0,
        steps=steps,
    )
    # M-K's dodge is chaotic: starts 1e-9 rad apart (a different rounding) keep 0.8 to 24 cm (about 1
    # in 20 below d_s = 5 cm, none of 92 in contact); its median over 7 starts is what every rounding keeps
    gen = np.random.default_rng(20261222)
    mk_runs = [
        _run(Controller(ARM, resolver="mk", proximity=prox, d_s=NEO_D_S), prox, q, steps=steps)
        for q in [Q0] + [Q0 + gen.normal(0.0, 1e-9, N) for _ in range(6)]
    ]
    assert free.min() < -0.1  # the ball passes through the still arm
    assert qp.min() > 0.05 - 2e-3  # the QP holds the stopping distance d_s = 5 cm (to one step's motion)
    assert np.median([c.min() for c, _, _ in mk_runs]) > 0.02
    assert np.all(status == 0)
    for qe in [qend] + [q for _, _, q in mk_runs]:  # the hand kept its place
        assert np.linalg.norm(ARM.fk(qe)[:3, 3] - ARM.fk(Q0)[:3, 3]) < 5e-3


def test_a_ball_faster_than_the_arm_can_dodge_defeats_mk_not_the_qp_damper() -> None:
    """At 0.4 m/s the baseline's activation comes too late; NEO's damper starts braking at d_i.

    Whether M-K's elbow slips past the ball or is hit is chaotic: starts 1e-9 rad apart (what a
    different rounding does after a few steps) end anywhere between -11 cm and +11 cm of clearance
    (27 of 30 such starts penetrate). So the test asserts what holds for every rounding: the QP
    keeps the stopping distance from every one of 8 such starts (a hard constraint), while M-K's
    worst clearance over them is below the QP's worst by more than 5 cm (it penetrates from at
    least one: the chance that none of 8 does is about 1e-8 at 27 in 30).
    """
    prox = _crossing_sphere(0.4)
    gen = np.random.default_rng(20261222)
    starts = [Q0] + [Q0 + gen.normal(0.0, 1e-9, N) for _ in range(7)]
    qp = [
        _run(Controller(ARM, resolver="qp", proximity=prox, d_s=NEO_D_S), prox, q, steps=250)[0].min()
        for q in starts
    ]
    mk = [
        _run(Controller(ARM, resolver="mk", proximity=prox, d_s=NEO_D_S), prox, q, steps=250)[0].min()
        for q in starts
    ]
    assert min(qp) > 0.045, qp
    assert min(mk) < min(qp) - 0.05 and min(mk) < 0.0, mk


# ---- reliability ---------------------------------------------------------------------------------
def _controllers(prox):
    return {
        "closed_form": Controller(ARM, objective=Manipulability(), k1=3.0),
        "qp": Controller(
            ARM,
            resolver="qp",
            proximity=prox,
            objective=Manipulability(),
            k1=3.0,
            joint_damper=(0.3, 0.02, 1.0),
        ),
        "mk": Controller(ARM, resolver="mk", proximity=prox, objective=Manipulability(), k1=3.0),
    }


def _assert_safe(q, out, prev, dt=0.01):
    x = out[:N]
    assert np.isfinite(out[: N + B.CLEARANCE]).all()
    assert np.all(np.abs(x) <= VMAX * (1 + 1e-12))
    nxt = q + x * dt
    assert np.all(nxt <= ARM.upper + 1e-12) and np.all(nxt >= ARM.lower - 1e-12)
    assert out[N + B.SOLVER] in (0.0, 1.0, 2.0)
    assert out[N + B.FALLBACK] in (0.0, 1.0)


@settings(max_examples=60)
@given(
    seed=st.integers(0, 2**31 - 1),
    link=st.integers(1, 6),
    radius=st.floats(0.02, 0.15),
    offset=st.floats(-0.1, 0.25),
    kind=st.sampled_from(["closed_form", "qp", "mk"]),
)
def test_no_command_past_a_speed_or_joint_limit_and_no_nan(seed, link, radius, offset, kind) -> None:
    gen = np.random.default_rng(seed)
    q = gen.uniform(ARM.lower, ARM.upper)
    if gen.random() < 0.3:  # some joints at or next to a limit
        j = gen.integers(0, N)
        q[j] = ARM.upper[j] if gen.random() < 0.5 else ARM.lower[j]
    caps = link_capsules(ARM, q, frame="body", check_limits=False)
    c = caps.b[link] + gen.normal(size=3) / np.sqrt(3) * (offset + radius + caps.radius[link])
    prox = SphereProximity(ARM, [c], [radius], velocities=[gen.normal(0, 0.1, 3)])
    ctl = _controllers(prox)[kind]
    prev = gen.uniform(-1, 1, N) * VMAX
    ctl.reset(prev)
    ref = _hold_ref(q, gen.normal(0, 0.3, 3))
    ctl.observe(float(gen.uniform(0, 2)))
    out = np.empty(N + N_DIAG)
    ctl.step_into(q, ref, out)
    _assert_safe(q, out, prev)


@pytest.mark.parametrize("kind", ["closed_form", "qp", "mk"])
def test_singular_and_at_limit_postures_give_a_safe_command(kind) -> None:
    prox = SphereProximity(ARM, [[0.5, 0.6, 0.4]], [0.1])
    out = np.empty(N + N_DIAG)
    for q in testing.singular_configurations(ARM, rng=2):
        ctl = _controllers(prox)[kind]
        ctl.step_into(q, _hold_ref(q, (0.1, 0.1, 0.0)), out)
        _assert_safe(q, out, np.zeros(N))


def test_starting_in_penetration_the_qp_moves_no_deeper() -> None:
    c, r = _elbow_ball(offset=(0.0, 0.03, 0.03), radius=0.06)
    prox = SphereProximity(ARM, [c], [r])
    ctl = Controller(ARM, resolver="qp", proximity=prox, objective=Manipulability(), k1=3.0)
    out = np.empty(N + N_DIAG)
    ref = _hold_ref(Q0, (0.0, 0.1, 0.0))
    ctl.step_into(Q0, ref, out)
    _assert_safe(Q0, out, np.zeros(N))
    pr = prox.compute(Q0)
    assert out[N + B.CLEARANCE] == pytest.approx(pr.d.min()) and pr.d.min() < 0
    assert out[N + B.SOLVER] == 0.0
    assert np.all(pr.grad[pr.d < 0.3] @ out[:N] >= -1e-7)  # no pair closes in


def test_infeasible_qp_brakes_within_the_acceleration_bound_and_says_so() -> None:
    """At full speed towards a sphere inside d_s, stopping in one step is impossible: fallback."""
    c, r = _elbow_ball(offset=(0.0, 0.07, 0.07))
    prox = SphereProximity(ARM, [c], [r])
    pr = prox.compute(Q0)
    g = pr.grad[np.argmin(pr.d)]
    assert pr.d.min() < 0.05
    ctl = Controller(ARM, resolver="qp", proximity=prox)
    prev = -np.sign(g) * VMAX * 0.9  # closing in on the sphere at 90 % of the speed caps
    ctl.reset(prev)
    out = np.empty(N + N_DIAG)
    ctl.step_into(Q0, _hold_ref(Q0), out)
    assert out[N + B.SOLVER] == 1.0 and out[N + B.FALLBACK] == 1.0
    _assert_safe(Q0, out, prev)
    np.testing.assert_array_less(np.abs(out[:N] - prev), AMAX * 0.01 * (1 + 1e-9))
    assert g @ out[:N] > g @ prev  # braking: closing in slower than before


def test_a_failed_solve_falls_back_to_a_safe_command() -> None:
    prox = SphereProximity(ARM, [[0.5, 0.6, 0.4]], [0.1])
    ctl = Controller(ARM, resolver="qp", proximity=prox)
    ctl.resolver._solve = lambda *a: (np.full(N, np.nan), 0)  # a solver returning garbage
    out = np.empty(N + N_DIAG)
    ref = _hold_ref(Q0, (0.0, 0.1, 0.0))
    ctl.step_into(Q0, ref, out)
    assert out[N + B.SOLVER] == 2.0 and out[N + B.FALLBACK] == 1.0
    _assert_safe(Q0, out, np.zeros(N))
    ref_cf = Controller(ARM).step(Q0, ref).qdot  # no pair is near: the fallback is the closed form
    np.testing.assert_array_equal(out[:N], ref_cf)


def test_clearance_objective_by_gradient_projection_raises_the_clearance() -> None:
    c = link_capsules(ARM, Q0, frame="body").b[2] + [0.0, 0.12, 0.0]
    prox = SphereProximity(ARM, [c], [0.05])
    free, _, _ = _run(Controller(ARM), prox, Q0, steps=100)
    # a looser acceleration bound than the default: with it, the closed form's saturation drops
    # the null motion on most steps of a held pose (the SNS flaw, see the report of issue 10)
    ctl = Controller(ARM, objective=Clearance(prox), k1=10.0, max_acceleration=100.0)
    gp, _, qend = _run(ctl, prox, Q0, steps=100)
    assert free[-1] == pytest.approx(free[0]) and gp[-1] > free[-1] + 0.15
    assert np.linalg.norm(ARM.fk(qend)[:3, 3] - ARM.fk(Q0)[:3, 3]) < 1e-3
    assert Controller(ARM, objective=Clearance(prox), k1=2.0).resolver.python_path


def test_self_collision_damper_takes_only_body_pairs() -> None:
    c, r = _elbow_ball()
    prox = SphereProximity(ARM, [c, c + [0.0, 0.0, 0.01]], [r, r], kinds=[0, 1])
    body, obst = SelfCollisionDamper(prox), ObstacleDamper(prox)
    pr = prox.compute(Q0)
    assert len(body.pairs(ARM, Q0)[0]) == int(np.sum((pr.kind == 1) & (pr.d < 0.3)))
    assert len(obst.pairs(ARM, Q0)[0]) == int(np.sum((pr.kind == 0) & (pr.d < 0.3)))
    assert MaciejewskiKleinResolver(ARM, PoseTask(), None, [*_box_limits(), body]).dampers == (body,)


def test_command_carries_the_solver_flag_and_the_clearance() -> None:
    c, r = _elbow_ball(offset=(0.0, 0.03, 0.03), radius=0.06)
    prox = SphereProximity(ARM, [c], [r])
    cmd = Controller(ARM, resolver="qp", proximity=prox).step(Q0, _hold_ref(Q0))
    assert cmd.solver == 0 and cmd.clearance == pytest.approx(prox.compute(Q0).d.min())
    plain = Controller(ARM).step(Q0, _hold_ref(Q0))
    assert plain.solver == 0 and plain.clearance == np.inf


# ---- with the real geometry.proximity.ProximityModel (scene, Baxter's body, own links) ------------
def _real_model(speed: float = 0.1):
    from baxter_redundancy.geometry import ProximityModel, Scene

    # from the torso's side (-y), so that the elbow can dodge away from the body (+y)
    c = link_capsules(ARM, Q0, frame="body").b[2] - [0.0, 0.35, 0.0]
    scene = Scene.from_mappings(
        [
            {
                "name": "ball",
                "shape": "sphere",
                "center": c.tolist(),
                "radius": 0.05,
                "velocity": [0.0, speed, 0.0],
            }
        ]
    )
    return ProximityModel(ARM, scene)


@pytest.mark.slow  # over a minute for the obstacle damper on a loaded machine
@pytest.mark.parametrize("cls", [ObstacleDamper, SelfCollisionDamper])
def test_dampers_on_the_real_model_pass_the_limit_contract(cls) -> None:
    rep = testing.check_limit(cls(_real_model(0.0)), ARM, rng=5, exact=False)
    assert rep.configurations >= 20 and rep.max_box_violation <= 1e-9 and rep.inequalities >= 10


def test_the_qp_on_the_real_model_dodges_the_ball_and_keeps_clear_of_the_body_and_itself() -> None:
    model = _real_model(0.1)
    ctl = Controller(ARM, resolver="qp", proximity=model, d_s=NEO_D_S, objective=Manipulability(), k1=1.0)
    q, out = Q0.copy(), np.empty(N + N_DIAG)
    T0 = ARM.fk(Q0)
    ref = _hold_ref(Q0)
    worst = {0: np.inf, 1: np.inf, 2: np.inf}
    free = np.inf
    for k in range(500):
        t = 0.01 * k
        ctl.observe(t)
        ctl.step_into(q, ref, out)
        _assert_safe(q, out, None)
        q = q + out[:N] * 0.01
        pr = model.compute(q, t + 0.01)
        for kind in worst:
            sel = pr.kind == kind
            if sel.any():
                worst[kind] = min(worst[kind], float(pr.d[sel].min()))
        still = model.compute(Q0, t + 0.01)
        if (still.kind == 0).any():
            free = min(free, float(still.d[still.kind == 0].min()))
    assert free < -0.1  # the ball goes through the arm left at the start posture
    assert worst[0] > 0.05 - 2e-3 and worst[1] > 0.0 and worst[2] > 0.0
    assert np.linalg.norm(ARM.fk(q)[:3, 3] - T0[:3, 3]) < 5e-3


def test_a_weighted_sum_forwards_the_time_to_a_clearance_of_a_moving_obstacle() -> None:
    # was: WeightedSum had no observe(), so a Clearance inside a sum never saw the time and kept
    # pushing away from where the moving ball was at t = 0
    from baxter_redundancy.control import WeightedSum

    c = link_capsules(ARM, Q0, frame="body").b[2] + [0.0, 0.12, 0.0]
    prox = SphereProximity(ARM, [c], [0.05], velocities=[[0.0, -0.2, 0.0]])
    alone = Clearance(prox)
    summed = WeightedSum([(1.0, Manipulability()), (2.0, Clearance(prox))])
    assert Controller(ARM, objective=summed, k1=1.0).needs_time
    assert not hasattr(WeightedSum([(1.0, Manipulability())]), "observe")
    for t in (0.0, 0.3):
        alone.observe(t)
        summed.observe(t)
        g_manip = Manipulability().gradient(ARM, Q0)
        np.testing.assert_allclose(
            summed.gradient(ARM, Q0), g_manip + 2.0 * alone.gradient(ARM, Q0), atol=1e-12
        )
    alone.observe(0.0)
    assert np.abs(alone.gradient(ARM, Q0) - summed.parts[1][1].gradient(ARM, Q0)).max() > 1e-6

"""The control stack: tasks, limits, resolvers; the compiled step against the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from tests._reference_step import reference_step

import baxter_redundancy as br
from baxter_redundancy.control import (
    Controller,
    JointLimits,
    Manipulability,
    Objective,
    Posture,
    pack_reference,
)
from baxter_redundancy.control.limits import AccelerationLimit, JointPositionLimit, Limit, VelocityLimit
from baxter_redundancy.control.resolvers import N_DIAG, ClosedFormResolver, CommandBuffer
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.tasks import PoseTask, PositionTask

ARM = br.baxter.left_arm()
LO, UP, VMAX = ARM.lower, ARM.upper, ARM.velocity_limits


def _states(rng: np.random.Generator, count: int):
    for i in range(count):
        q = LO + (UP - LO) * rng.uniform(0.0, 1.0, 7)
        if i % 4 == 1:
            j = rng.integers(7)
            q[j] = UP[j] - rng.uniform(0.0, 1e-3)
        T = ARM.fk(q)
        ref = pack_reference(
            T[:3, 3] + rng.normal(0.0, 0.003, 3),
            T[:3, :3],
            rng.normal(0.0, [0.02, 0.3, 1.0][i % 3], 3),
            rng.normal(0.0, 0.2, 3),
        )
        prev = rng.normal(0.0, 1.0, 7) * VMAX * rng.choice([0.0, 0.01, 0.3])
        yield q, ref, prev


def _hard_states(rng: np.random.Generator, count: int):
    """Random states with a fifth each near a joint limit, near the wrist and the elbow singularity."""
    for i in range(count):
        q = LO + (UP - LO) * rng.uniform(0.0, 1.0, 7)
        if i % 5 == 1:
            j = rng.integers(7)
            q[j] = UP[j] - rng.uniform(0.0, 1e-3) if rng.random() < 0.5 else LO[j] + rng.uniform(0.0, 1e-3)
        elif i % 5 == 2:
            q[5] = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-4.0, -1.0)  # wrist: s_min ~ |q[5]|
        elif i % 5 == 3:
            q[3] = 10 ** rng.uniform(-3.0, -0.5)  # elbow stretched
        T = ARM.fk(q)
        k = rng.normal(size=3)
        K = np.cross(np.eye(3), k / np.linalg.norm(k))  # [k]x
        th = rng.uniform(0.0, 0.05)
        R_err = np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * K @ K  # Rodrigues: orientation error th
        ref = pack_reference(
            T[:3, 3] + rng.normal(0.0, 0.003, 3),
            R_err @ T[:3, :3],
            rng.normal(0.0, [0.02, 0.3, 1.0][i % 3], 3),
            rng.normal(0.0, 0.2, 3),
        )
        prev = rng.normal(0.0, 1.0, 7) * VMAX * rng.choice([0.0, 0.01, 0.3, 1.0])
        yield q, ref, prev


def _setups():
    amax = VMAX / 0.25
    for task, method, obj, k1, bound in [
        ("pose", "pinv", Manipulability(), 20.0, None),
        ("pose", "dls", JointLimits(), 1e4, None),
        ("position", "pinv", Posture(ARM.pose("thesis_start")), 5.0, None),
        ("pose", "pinv", Manipulability() + 0.5 * JointLimits(), 1e6, None),
        ("position", "dls", Manipulability(), 1e6, (0.5, 0.3)),
        ("pose", "pinv", Manipulability(), 50.0, (0.9, 1.0)),
    ]:
        yield Controller(ARM, obj, k1=k1, dt=0.01, task=task, method=method, gain_bound=bound).resolver
    limits = [VelocityLimit(VMAX), AccelerationLimit(amax), JointPositionLimit(LO, UP, 1e-3, amax)]
    yield ClosedFormResolver(ARM, PoseTask(), Manipulability(), limits, k1=100.0, sns_always=True)
    yield ClosedFormResolver(  # a Python objective and limit: xi_extra and the box from Python
        ARM, PoseTask(), PyManipulability(), [*limits[:2], PyJointPosition()], k1=30.0, method="dls"
    )


def _matches(a: np.ndarray, ref, P, n: int = 7) -> bool:
    """The compiled output a equals the numpy reference to rounding (1e-12 relative).

    The command's rounding grows with the condition of the task matrices solved (J and the reduced
    ones of the saturation); the task scale ``(hi - b) / a`` and the null factor beta
    ``(hi - t) / nul`` carry errors d in a, b and t as d (1 + s) / |a| and d / |nul| (with the
    null motion's rounding, that of k1 xi); the errors' norms are
    known to 1e-15 absolute (a difference of poses).
    """
    eps = np.finfo(float).eps
    out, tol, d_nul = ref.out, max(1e-12, 4.0 * eps * ref.cond) * ref.size, 4.0 * eps * ref.k1_xi
    d = a[n : n + B.SOLVER] - out[n : n + B.SOLVER]  # the closed form writes SOLVER 0, CLEARANCE inf
    return bool(
        a[n + B.SOLVER] == out[n + B.SOLVER] == 0.0
        and a[n + B.CLEARANCE] == out[n + B.CLEARANCE] == np.inf
        and np.all(np.abs(a[:n] - out[:n]) <= tol)
        and all(abs(d[k]) <= 1e-12 * abs(out[n + k]) for k in (B.W, B.P, B.LAM))
        and all(abs(d[k]) <= 1e-12 * abs(out[n + k]) + 1e-15 for k in (B.EP, B.EO))  # |p* - p|, |log(R* R^T)|
        and abs(d[B.K1]) <= 1e-12 * ref.k1_capped + (tol + d_nul) * ref.k1_capped / ref.nul_crit
        and abs(d[B.SCALE]) <= 1e-12 + (tol + d_nul) * (1.0 + out[n + B.SCALE]) / ref.a_crit
        and all(d[k] == 0.0 for k in (B.SING, B.CLAMPED, B.FALLBACK, B.ACCEL))
    )


@pytest.mark.parametrize("setup", range(8))
def test_the_compiled_step_equals_the_numpy_reference(setup: int) -> None:
    """The compiled step against tests/_reference_step.py: the command and every diagnostic.

    Where a decision is within rounding of its threshold, the compiled step may take either
    branch: the command on a bound of its box (the null motion scaled into the room the task
    leaves puts it there), a task scale at 1; the reference gives both (``slack = +-1e-9``) and
    the compiled step must equal one. States with other near-ties (two joints equally critical,
    equal scales, the exact/damped switch) are left out: they must be rare.
    """
    resolver = list(_setups())[setup]
    a = np.empty(7 + N_DIAG)
    compared, branches = 0, {True: 0, False: 0}
    states = list(_hard_states(np.random.default_rng(40 + setup), 100))
    for q, ref, prev in states:
        resolver.reset(prev)
        resolver.step_into(q, ref, a)
        refs = [reference_step(resolver.params, ARM, q, ref, prev, slack) for slack in (0.0, 1e-9, -1e-9)]
        if refs[0].ties:
            continue
        compared += 1
        ok = [_matches(a, r, resolver.params) for r in refs]
        assert any(ok), (q, prev, a, refs[0].out)
        branches[ok[0]] += 1
    assert compared >= 95, compared
    assert branches[True] >= 80, branches  # most states are far from any tie
    np.testing.assert_array_equal(resolver.params.prev, a[:7])  # the command is the next previous


def test_sns_always_gives_the_fast_paths_command() -> None:
    limits = [
        VelocityLimit(VMAX),
        AccelerationLimit(VMAX / 0.25),
        JointPositionLimit(LO, UP, 1e-6, VMAX / 0.25),
    ]
    fast = ClosedFormResolver(ARM, PoseTask(), Manipulability(), limits, k1=20.0, dt=0.01)
    general = ClosedFormResolver(ARM, PoseTask(), Manipulability(), limits, k1=20.0, dt=0.01, sns_always=True)
    free = ClosedFormResolver(ARM, PoseTask(), Manipulability(), limits[::2], k1=20.0, dt=0.01)
    a, b = CommandBuffer(7), CommandBuffer(7)
    took_fast = 0
    for i, (q, ref, prev) in enumerate(_states(np.random.default_rng(8), 120)):
        if i % 2:  # from the resolved command (the common case: no bound active)
            free.step_into(q, ref, a.array)
            prev = a.qdot.copy()
        for r, buf in ((fast, a), (general, b)):
            r.reset(prev)
            r.step_into(q, ref, buf.array)
        np.testing.assert_array_equal(a.array, b.array)
        took_fast += a.clamped == 0 and a.scale == 1.0
    assert 20 <= took_fast <= 110, took_fast


@pytest.mark.parametrize("task", [PoseTask(kp=3.0, ko=2.0), PositionTask(kp=4.0)])
def test_task_jacobian_is_minus_the_derivative_of_its_error(task) -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = LO + (UP - LO) * rng.uniform(0.1, 0.9, 7)
        T = ARM.fk(q)
        task.set_target(T[:3, 3] + rng.normal(0.0, 0.05, 3), T[:3, :3])  # R* = R: log is linear at 0
        h = 1e-6
        num = np.stack(
            [(task.error(ARM, q + h * e) - task.error(ARM, q - h * e)) / (2 * h) for e in np.eye(7)], axis=1
        )
        np.testing.assert_allclose(-num, task.jacobian(ARM, q), atol=1e-7)
        assert task.jacobian(ARM, q).shape == (task.m, 7)
        np.testing.assert_allclose(task.velocity(ARM, q), task.gains * task.error(ARM, q), atol=0)


def _limits() -> list[Limit]:
    return [
        VelocityLimit(VMAX),
        AccelerationLimit(VMAX / 0.25),
        JointPositionLimit(LO, UP, 1e-3, VMAX / 0.25),
    ]


@pytest.mark.parametrize("limit", _limits(), ids=lambda lim: lim.name)
def test_each_limits_box_and_inequalities_agree(limit: Limit) -> None:
    rng = np.random.default_rng(6)
    inside = 0
    for _ in range(50):
        q = LO + (UP - LO) * rng.uniform(0.0, 1.0, 7)
        prev = rng.normal(0.0, 0.5, 7)
        lo, hi = limit.box(ARM, q, prev, 0.01)
        G, h = limit.inequalities(ARM, q, prev, 0.01)
        for _ in range(20):
            a, b = np.maximum(lo, -5.0), np.minimum(hi, 5.0)
            v = a + (b - a) * rng.uniform(-0.05, 1.05, 7)  # about half inside the box
            in_box = bool(np.all((lo <= v) & (v <= hi)))
            assert in_box == bool(np.all(G @ v <= h))
            inside += in_box
        s = limit.scale(ARM, q, prev, 0.01, v)
        if np.all(lo <= 0) and np.all(hi >= 0):
            assert 0.0 <= s <= 1.0 and np.all(s * v <= hi + 1e-15) and np.all(s * v >= lo - 1e-15)
    assert 0 < inside < 1000


class PyManipulability(Objective):
    """Manipulability written as a user would: numpy only (no kernel terms)."""

    def value(self, arm, q):
        J = arm.jacobian(q, check_limits=False)
        return np.sqrt(np.linalg.det(J @ J.T))

    def gradient(self, arm, q):
        return arm.manipulability_gradient(q, check_limits=False)


class PyJointPosition(Limit):
    """JointPositionLimit's box written in Python (the user-limit path)."""

    def __init__(self) -> None:
        self.inner = JointPositionLimit(LO, UP, 1e-6, VMAX / 0.25)

    def box(self, arm, q, qdot_prev, dt):
        return self.inner.box(arm, q, qdot_prev, dt)


def test_user_objective_and_limit_give_the_compiled_command() -> None:
    amax = VMAX / 0.25
    builtin = [VelocityLimit(VMAX), AccelerationLimit(amax), JointPositionLimit(LO, UP, 1e-6, amax)]
    compiled = ClosedFormResolver(ARM, PoseTask(), Manipulability(), builtin, k1=20.0, dt=0.01)
    user = ClosedFormResolver(
        ARM,
        PoseTask(),
        PyManipulability(),
        [VelocityLimit(VMAX), AccelerationLimit(amax), PyJointPosition()],
        k1=20.0,
        dt=0.01,
    )
    assert user.python_path and not compiled.python_path
    a, b = CommandBuffer(7), CommandBuffer(7)
    for q, ref, _ in _states(np.random.default_rng(9), 60):
        for r, buf in ((compiled, a), (user, b)):
            r.reset()  # from rest: the acceleration and joint boxes never conflict
            r.step_into(q, ref, buf.array)
        np.testing.assert_allclose(b.array, a.array, rtol=0, atol=1e-12)


def test_setting_params_packs_them_again_for_the_compiled_step() -> None:
    """The step reads a structref packed from ``params``: a new StepParams takes effect."""
    from baxter_redundancy.errors import ConfigError

    r = ClosedFormResolver(ARM, PoseTask(), Manipulability(), [VelocityLimit(VMAX)], k1=20.0, dt=0.01)
    q = ARM.pose("thesis_start") + np.array([0.1, -0.05, 0.2, -0.1, 0.15, 0.1, -0.2])  # xi not in J's rows
    T = ARM.fk(q)
    ref = pack_reference(T[:3, 3], T[:3, :3], [0.0, 0.05, 0.0], [0.0, 0.0, 0.0])
    a, b = CommandBuffer(7), CommandBuffer(7)
    r.step_into(q, ref, a.array)
    assert a.k1 == 20.0
    r.params = r.params._replace(k1=0.0)  # no null-space motion: the command is J+ rdot alone
    r.reset()
    r.step_into(q, ref, b.array)
    assert b.k1 == 0.0
    assert np.max(np.abs(a.qdot - b.qdot)) > 1e-6
    np.testing.assert_allclose(ARM.jacobian(q) @ b.qdot, [0.0, 0.05, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    with pytest.raises(ConfigError, match="params must be a StepParams, got tuple"):
        r.params = tuple(r.params)  # type: ignore[assignment]


def test_sns_exact_first_gives_the_svd_command_to_rounding() -> None:
    """SNS with ``exact_first`` (the Maciejewski-Klein step's choice) solves a well-conditioned
    reduced problem as ``Qr^T L^-1`` instead of by the SVD: the same command, scale and clamps to
    rounding on random saturating states, and fewer SVD solves; ill-conditioned ones still go to
    the SVD (and its damping)."""
    from baxter_redundancy.control.resolvers._linalg import sns

    rng = np.random.default_rng(11)
    n_exact = n_svd_only = 0
    compared = 0
    for _ in range(400):
        q = rng.uniform(LO, UP)
        J = ARM.jacobian(q, check_limits=False)
        rdot = rng.normal(size=6) * rng.choice([0.05, 0.3, 1.0])
        a0 = np.linalg.pinv(J) @ rdot
        # a null-space motion, large enough that the box binds
        N = np.eye(7) - np.linalg.pinv(J) @ J
        qN = N @ rng.normal(size=7) * rng.uniform(0.1, 3.0)
        width = rng.uniform(0.05, 1.0) * VMAX
        lo, hi = -width, width
        cmd_svd, cmd_exact = np.empty(7), np.empty(7)
        lam0 = 0.0
        r_svd = sns(J, rdot, a0, qN.copy(), lo, hi, lam0, 0.05, 0.05, 1e-10, cmd_svd, False)
        r_exact = sns(J, rdot, a0, qN.copy(), lo, hi, lam0, 0.05, 0.05, 1e-10, cmd_exact, True)
        s_svd, clamp_svd, lam_svd, sing_svd, partial_svd = r_svd
        s_ex, clamp_ex, lam_ex, sing_ex, partial_ex = r_exact
        if sing_svd == 0.0:  # no reduced problem: the same arithmetic
            assert r_svd == r_exact and np.array_equal(cmd_svd, cmd_exact)
            continue
        compared += 1
        if abs(s_svd - s_ex) > 1e-9 or clamp_svd != clamp_ex:  # a near-tie of two critical joints
            continue
        assert np.abs(cmd_exact - cmd_svd).max() <= 1e-11 * max(1.0, np.abs(cmd_svd).max())
        assert partial_ex == partial_svd and abs(lam_ex - lam_svd) <= 1e-12
        assert sing_ex <= sing_svd
        n_exact += sing_ex == 0.0 and sing_svd == 1.0
        n_svd_only += sing_ex == 1.0
    assert compared >= 200, compared
    # both kinds occur: every reduced problem exact, and some (s_min < eps once columns go) by the SVD
    assert n_exact >= 60 and n_svd_only >= 30, (n_exact, n_svd_only)

"""The control stack: tasks, limits, resolvers; the compiled step against the reference kernel."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.control import (
    Controller,
    JointLimits,
    Manipulability,
    Objective,
    Posture,
    pack_reference,
)
from baxter_redundancy.control import _kernels as K
from baxter_redundancy.control.limits import AccelerationLimit, JointPositionLimit, Limit, VelocityLimit
from baxter_redundancy.control.resolvers import N_DIAG, ClosedFormResolver, CommandBuffer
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


@pytest.mark.parametrize(
    ("task", "method", "obj", "k1"),
    [
        ("pose", "pinv", Manipulability(), 20.0),
        ("pose", "dls", JointLimits(), 1e4),
        ("position", "pinv", Posture(ARM.pose("thesis_start")), 5.0),
        ("pose", "pinv", Manipulability() + 0.5 * JointLimits(), 50.0),
    ],
)
def test_new_step_equals_the_reference_kernel_bit_for_bit(task, method, obj, k1) -> None:
    ctl = Controller(ARM, obj, k1=k1, dt=0.01, task=task, method=method)
    tool = np.ascontiguousarray(ARM.chain.T_flange_tool)
    a, b = np.empty(7 + N_DIAG), np.empty(7 + K.N_DIAG)
    for q, ref, prev in _states(np.random.default_rng(3), 150):
        ctl.reset(prev)
        ctl.step_into(q, ref, a)
        p2 = prev.copy()
        K.control_step(q, ARM.chain.dh, tool, ref, ctl.cfg, np.zeros(7), p2, b)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(ctl.previous_command, p2)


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

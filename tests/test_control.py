"""Controller: null-space projection, robust J+, DLS, gain bound, scaling, objectives, log map."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import baxter_redundancy as br
from baxter_redundancy.control import (
    Controller,
    JointLimits,
    Manipulability,
    Objective,
    Posture,
    WeightedSum,
    adaptive_damping,
    gain_bound,
    null_projector,
    pack_reference,
    pseudo_inverse,
    resolve,
    so3_exp,
    so3_log,
    uniform_scale,
)
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.testing import check_objective

ARM = br.baxter.left_arm()
# Baxter's offsets (L3, L5) keep theta_4 = 0 or theta_6 = 0 alone just off rank loss;
# with theta_2 = -pi/2 as well the arm is stretched straight and J loses rank exactly.
Q_SING = np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
LO, UP, VMAX = np.asarray(ARM.lower), np.asarray(ARM.upper), np.asarray(ARM.velocity_limits)


def _random_q(rng: np.random.Generator, n: int, margin: float = 0.05) -> np.ndarray:
    return rng.uniform(LO + margin, UP - margin, size=(n, 7))


def _singular(q: np.ndarray, which: str) -> np.ndarray:
    q = q.copy()
    if which in ("elbow", "both"):
        q[3] = 0.0  # straight elbow, theta_4 = 0
    if which in ("wrist", "both"):
        q[5] = 0.0  # straight wrist, theta_6 = 0
    if which == "stretched":
        q[[1, 3, 5]] = Q_SING[[1, 3, 5]]  # exactly singular
    return q


def _hold_ref(q: np.ndarray, v=(0.0, 0.0, 0.0), om=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = ARM.fk(q, check_limits=False)
    return pack_reference(T[:3, 3], T[:3, :3], v, om)


# ---- null space ----------------------------------------------------------------------
def test_stretched_arm_is_exactly_singular() -> None:
    assert np.linalg.svd(ARM.jacobian(Q_SING), compute_uv=False)[-1] < 1e-15


@pytest.mark.parametrize("which", ["none", "elbow", "wrist", "both", "stretched"])
def test_null_space_term_leaves_tool_velocity_unchanged(which: str, rng: np.random.Generator) -> None:
    for q in _random_q(rng, 50):
        q = _singular(q, which)
        st_ = ARM.state(q, gradient=True)
        xi = rng.normal(size=7)
        N = null_projector(st_.J)
        assert np.linalg.norm(st_.J @ N @ xi) < 1e-12 * max(1.0, np.linalg.norm(xi))
        assert np.allclose(N @ N, N, atol=1e-12) and np.allclose(N, N.T, atol=1e-14)
        # the compiled step: zero task velocity, held pose, big k1 -> J qdot ~ 0
        ctl = Controller(ARM, Manipulability(), k1=50.0, dt=0.01, kp=0.0, ko=0.0)
        cmd = ctl.step(q, _hold_ref(q))
        assert np.all(np.isfinite(cmd.qdot))
        assert np.linalg.norm(st_.J @ cmd.qdot) < 1e-12


def test_thesis_start_is_a_self_motion_maximum_of_w() -> None:
    # Why the thesis experiment along Y of {0} shows no k1 effect: xi is orthogonal to the null space here.
    q = ARM.pose("thesis_start")
    st_ = ARM.state(q, gradient=True)
    assert np.linalg.norm(st_.xi) > 0.05
    assert np.linalg.norm(null_projector(st_.J) @ st_.xi) < 1e-12


# ---- pseudo-inverse and damping -----------------------------------------------------
def test_pseudo_inverse_methods_agree_and_satisfy_penrose(rng: np.random.Generator) -> None:
    J = ARM.jacobian(_random_q(rng, 20))
    P1 = pseudo_inverse(J, "svd")
    P2 = pseudo_inverse(J, "cholesky")
    assert np.allclose(P1, np.linalg.pinv(J), atol=1e-9)
    assert np.allclose(P1, P2, atol=1e-8)
    assert np.allclose(J @ P1 @ J, J, atol=1e-10)
    assert np.allclose(P1 @ J @ P1, P1, atol=1e-8)
    Jpos = J[:, :3]
    assert np.allclose(pseudo_inverse(Jpos), np.linalg.pinv(Jpos), atol=1e-9)


def test_cholesky_refuses_a_singular_jacobian_without_damping() -> None:
    q = _singular(ARM.pose("thesis_start"), "both")
    J = ARM.jacobian(Q_SING)
    with pytest.raises(InputError, match="not positive definite"):
        pseudo_inverse(J, "cholesky")
    P = pseudo_inverse(J, "cholesky", damping=0.05)
    assert np.all(np.isfinite(P))
    assert np.all(np.isfinite(pseudo_inverse(ARM.jacobian(q), "svd")))


def test_adaptive_damping() -> None:
    assert adaptive_damping(0.2, 0.05, 0.1) == 0.0
    assert adaptive_damping(0.0, 0.05, 0.1) == pytest.approx(0.1)
    assert 0 < adaptive_damping(0.03, 0.05, 0.1) < 0.1


def test_dls_bounds_the_command_at_a_singularity() -> None:
    q = Q_SING
    J = ARM.jacobian(q)
    U = np.linalg.svd(J)[0]
    rdot = 0.3 * U[:, -1]  # along the lost direction
    r = resolve(J, rdot, method="dls", lam_max=0.1, eps=0.05)
    assert r.damping == pytest.approx(0.1, rel=1e-6)
    assert np.all(np.isfinite(r.qdot)) and np.linalg.norm(r.qdot) < 10.0
    ctl = Controller(ARM, None, method="dls", lam_max=0.1, eps=0.05, dt=0.01)
    T = ARM.fk(q)
    cmd = ctl.step(q, pack_reference(T[:3, 3], T[:3, :3], rdot[:3], rdot[3:]))
    assert cmd.damping == pytest.approx(0.1, rel=1e-6)
    assert np.all(np.isfinite(cmd.qdot)) and cmd.svd_branch


def test_kernel_matches_numpy_resolver(rng: np.random.Generator) -> None:
    for q in _random_q(rng, 30):
        st_ = ARM.state(q, gradient=True)
        v, om = rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.1
        for method in ("pinv", "dls"):
            ctl = Controller(
                ARM,
                Manipulability(),
                k1=3.0,
                dt=0.01,
                method=method,
                eps=0.2,
                lam_max=0.05,
                max_acceleration=np.inf,
            )
            cmd = ctl.step(q, _hold_ref(q, v, om))
            ref = resolve(st_.J, np.r_[v, om], st_.xi, 3.0, method=method, eps=0.2, lam_max=0.05)
            want = ref.qdot * uniform_scale(ref.qdot, VMAX, q, LO, UP, 0.01, 1e-6)
            assert np.allclose(cmd.qdot, want, atol=1e-10), method
            assert cmd.w == pytest.approx(float(st_.w), rel=1e-12)


def test_position_task_tracks_position_and_frees_orientation(rng: np.random.Generator) -> None:
    for q in _random_q(rng, 10):
        ctl = Controller(
            ARM, Manipulability(), k1=5.0, task="position", kp=0.0, dt=0.01, max_acceleration=np.inf
        )
        v = np.array([0.02, -0.03, 0.01])
        T = ARM.fk(q)
        wrong_R = so3_exp([0.5, 0.0, 0.0]) @ T[:3, :3]  # ignored by a position task
        cmd = ctl.step(q, pack_reference(T[:3, 3], wrong_R, v, [0.3, 0, 0]))
        J = ARM.jacobian(q)
        assert np.allclose(J[:3] @ cmd.qdot, v * cmd.scale, atol=1e-12)
        assert cmd.orientation_error == 0.0


# ---- gain bound and scaling -----------------------------------------------------------
def test_gain_bound_caps_the_null_space_speed(rng: np.random.Generator) -> None:
    for q in _random_q(rng, 20):
        st_ = ARM.state(q, gradient=True)
        N = null_projector(st_.J)
        kmax = gain_bound(st_.xi, N, 0.5, 2.0)
        r = resolve(st_.J, np.zeros(6), st_.xi, 1e4, k3=0.5, qdot_h=2.0)
        assert r.k1 == pytest.approx(min(1e4, kmax))
        assert np.linalg.norm(r.qdot_null) <= 0.5 * 2.0 * (1 + 1e-12)
        ctl = Controller(
            ARM, Manipulability(), k1=1e4, gain_bound=(0.5, 2.0), kp=0, ko=0, dt=0.01, max_acceleration=np.inf
        )
        cmd = ctl.step(q, _hold_ref(q))
        assert cmd.k1 == pytest.approx(r.k1, rel=1e-9)
        assert np.linalg.norm(cmd.qdot) <= 1.0 * (1 + 1e-9)


def test_uniform_scaling_keeps_the_direction() -> None:
    q = ARM.pose("neutral")
    ctl = Controller(ARM, None, dt=0.01, max_acceleration=np.inf)
    T = ARM.fk(q)
    cmd = ctl.step(q, pack_reference(T[:3, 3], T[:3, :3], [5.0, 0.0, 0.0], [0, 0, 0]))  # far too fast
    assert cmd.scale < 1.0
    assert np.max(np.abs(cmd.qdot) / VMAX) == pytest.approx(1.0)
    J = ARM.jacobian(q)
    v = J @ cmd.qdot
    assert np.allclose(v / np.linalg.norm(v), [1, 0, 0, 0, 0, 0], atol=1e-9)  # same direction, slower


angles = st.floats(0.0, 1.0)
joint_cfg = st.lists(angles, min_size=7, max_size=7)


@settings(max_examples=300, deadline=None)
@given(
    u=joint_cfg,
    singular=st.sampled_from(["none", "elbow", "wrist", "both", "stretched", "at_limits"]),
    dp=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    dphi=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
    v=st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
    k1=st.floats(0.0, 1e3),
    objective=st.sampled_from(["manipulability", "limits", "posture", "none"]),
    method=st.sampled_from(["pinv", "dls"]),
    dt=st.sampled_from([0.001, 0.01, 0.05]),
    task=st.sampled_from(["pose", "position"]),
    bound=st.booleans(),
)
def test_commands_respect_speed_and_joint_limits(
    u, singular, dp, dphi, v, k1, objective, method, dt, task, bound
) -> None:
    q = LO + np.asarray(u) * (UP - LO)
    if singular == "at_limits":
        q = np.where(np.asarray(u) < 0.5, LO, UP)
    else:
        q = _singular(np.clip(q, LO, UP), singular)
    obj = {
        "manipulability": Manipulability(),
        "limits": JointLimits(),
        "posture": Posture(np.zeros(7)),
        "none": None,
    }[objective]
    ctl = Controller(
        ARM,
        obj,
        k1=k1,
        dt=dt,
        kp=min(10.0, 0.9 / dt),
        ko=min(10.0, 0.9 / dt),
        method=method,
        task=task,
        gain_bound=(0.5, 2.0) if bound else None,
    )
    T = ARM.fk(q)
    ref = pack_reference(T[:3, 3] + dp, so3_exp(dphi) @ T[:3, :3], v[:3], v[3:])
    cmd = ctl.step(q, ref)
    assert np.all(np.isfinite(cmd.qdot))
    assert np.isfinite(cmd.w) and np.isfinite(cmd.objective)
    assert np.all(np.abs(cmd.qdot) <= VMAX * (1 + 1e-12))
    q_next = q + cmd.qdot * dt
    assert np.all(q_next <= UP + 1e-12) and np.all(q_next >= LO - 1e-12)
    # ... and the simulated robot accepts it
    from baxter_redundancy.sim import SimulatedBaxter

    robot = SimulatedBaxter({"left": q})
    assert robot.command_velocity("left", cmd.qdot, horizon=dt)


def test_no_nan_along_a_path_through_singularities() -> None:
    # theta_4 and theta_6 sweep through 0; every quantity stays finite
    ctl = Controller(ARM, Manipulability(), k1=10.0, dt=0.01)
    base = ARM.pose("thesis_start")
    for s in np.linspace(-0.05, 0.05, 41):
        q = base.copy()
        q[3] = max(LO[3], s)
        q[5] = s
        if abs(s) < 1e-12:
            q = Q_SING.copy()
        cmd = ctl.step(q, _hold_ref(q, (0.05, 0.05, 0.0), (0.0, 0.2, 0.0)))
        assert np.all(np.isfinite(cmd.qdot)) and np.isfinite(cmd.w) and np.isfinite(cmd.objective)
        r = resolve(ARM.jacobian(q), np.ones(6) * 0.1, ARM.manipulability_gradient(q), 10.0, method="dls")
        assert np.all(np.isfinite(r.qdot))


# ---- error feedback and log map ----------------------------------------------------
def test_orientation_error_is_the_log_map(rng: np.random.Generator) -> None:
    q = ARM.pose("neutral")
    T = ARM.fk(q)
    phi = np.array([0.02, -0.01, 0.03])
    ctl = Controller(ARM, None, dt=0.01, kp=0.0, ko=5.0, max_acceleration=np.inf)
    cmd = ctl.step(q, pack_reference(T[:3, 3], so3_exp(phi) @ T[:3, :3], [0, 0, 0], [0, 0, 0]))
    J = ARM.jacobian(q)
    assert np.allclose(J @ cmd.qdot, np.r_[0, 0, 0, 5.0 * phi], atol=1e-12)
    assert cmd.orientation_error == pytest.approx(np.linalg.norm(phi))


def test_so3_log_exp(rng: np.random.Generator) -> None:
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ang = np.concatenate(
        [rng.uniform(0, np.pi - 1e-3, 190), [0, 1e-10, 1e-6, np.pi - 1e-7, np.pi - 1e-9, 0.1, 1, 2, 3, 3.1]]
    )
    phi = axes * ang[:, None]
    R = so3_exp(phi)
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    back = so3_log(R)
    assert np.allclose(so3_exp(back), R, atol=1e-9)
    small = ang < np.pi - 1e-3
    assert np.allclose(back[small], phi[small], atol=1e-9)
    assert np.linalg.norm(so3_log(np.diag([1.0, -1.0, -1.0]))) == pytest.approx(np.pi)


# ---- objectives --------------------------------------------------------------------
class Custom(Objective):
    name = "custom"

    def value(self, arm, q):
        return -np.sum(np.sin(np.asarray(q)), axis=-1)

    def gradient(self, arm, q):
        return -np.cos(np.asarray(q))


@pytest.mark.parametrize(
    "obj",
    [
        Manipulability(),
        Posture(np.linspace(-0.5, 0.5, 7), np.linspace(0.5, 2.0, 7)),
        JointLimits(),
        Manipulability() + 0.3 * JointLimits() + 2.0 * Posture(np.zeros(7)),
        Custom(),
        0.5 * Custom() + Manipulability(),
    ],
)
def test_objective_gradients_and_kernel_terms(obj: Objective, rng: np.random.Generator) -> None:
    Q = _random_q(rng, 5)
    # the contract (gradient = central differences of the value, to 1e-7 + 1e-6 |fd|; batch =
    # one at a time; finite at singular and at-limit configurations)
    report = check_objective(obj, ARM, Q, rtol=1e-6, atol=1e-7)
    assert report.configurations == 5 and report.max_gradient > 1e-3
    for q in Q:
        g = obj.gradient(ARM, q)
        # the compiled step climbs the same xi: its null-space part equals k1 N xi
        ctl = Controller(ARM, obj, k1=1.0, kp=0, ko=0, dt=1e-3, speed_limits=VMAX, max_acceleration=np.inf)
        cmd = ctl.step(q, _hold_ref(q))
        want = null_projector(ARM.jacobian(q)) @ g
        # (k1 is capped where k1 N xi alone would exceed a speed limit: cmd.k1 is the one used)
        assert cmd.k1 <= 1.0 and np.allclose(cmd.qdot / cmd.k1, want, atol=1e-9)


def test_posture_sign_pulls_towards_theta_r() -> None:
    p = Posture(np.zeros(7))
    q = np.full(7, 0.3)
    assert np.all(p.gradient(ARM, q) < 0) and p.value(ARM, q) < 0 == p.value(ARM, np.zeros(7))


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"k1": -1.0}, "k1"),
        ({"kp": float("nan")}, "kp"),
        ({"dt": 0.0}, "dt"),
        ({"task": "orientation"}, "task"),
        ({"method": "inverse"}, "method"),
        ({"gain_bound": (1.5, 2.0)}, "k3"),
        ({"kp": 200.0, "dt": 0.01}, "kp"),
        ({"speed_limits": np.zeros(7)}, "speed_limits"),
    ],
)
def test_controller_rejects_bad_parameters(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError, match=key):
        Controller(ARM, **kwargs)


def test_objective_validation() -> None:
    with pytest.raises(InputError):
        Posture([0.0, np.nan])
    with pytest.raises(InputError):
        Posture(np.zeros(7), h2=-1.0)
    with pytest.raises(ConfigError, match="theta_r"):
        Controller(ARM, Posture(np.zeros(3)))
    with pytest.raises(InputError):
        WeightedSum([(1.0, "manipulability")])  # type: ignore[list-item]


@pytest.mark.parametrize(
    "module",
    [
        "baxter_redundancy.control.controller",
        "baxter_redundancy.control.resolver",
        "baxter_redundancy.control.objectives",
        "baxter_redundancy.kinematics.so3",
        "baxter_redundancy.sim.baxter",
        "baxter_redundancy.loop.trajectory",
        "baxter_redundancy.loop.runner",
    ],
)
def test_docstring_examples(module: str) -> None:
    import doctest
    import importlib

    res = doctest.testmod(importlib.import_module(module))
    assert res.attempted > 0 and res.failed == 0

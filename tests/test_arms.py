"""Every built-in URDF arm (Panda, iiwa14, xArm7, Sawyer) against what no one here wrote.

The reference poses and Jacobians come from pinocchio (``pin``, C++) and yourdfpy (its scene graph),
each parsing the same URDF file we ship (``robots/data/``); ours come from our ElementTree reader,
the placement chain and the compiled kernels. Plus: the placement path against the DH path on
Baxter, the derivatives against finite differences, the batched w kernel against the general one,
the contract harness, IK and the search on a URDF arm, and the refusals (prismatic, mimic, no
capsules).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics import SerialChain, _manipulability_kernels
from baxter_redundancy.robots import urdf
from baxter_redundancy.robots.builtin import urdf_path, urdf_text

ARMS = ("panda", "iiwa14", "xarm7", "sawyer")
N_PIN = 10_000  # random configurations per arm compared with pinocchio
N_YOURDFPY = 300  # yourdfpy's scene graph is slow (~1 ms per configuration)
TOL = 1e-12


def _random_q(arm: br.Arm, n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(arm.lower, arm.upper, size=(n, arm.n))


# ---------------------------------------------------------------------------- pinocchio
@pytest.mark.parametrize("name", ARMS)
def test_fk_and_jacobian_equal_pinocchio(name: str) -> None:
    pin = pytest.importorskip("pinocchio")
    arm = br.robots.load(name)
    model = pin.buildModelFromUrdf(str(urdf_path(name)))
    data = model.createData()
    body = pin.FrameType.BODY
    fb = model.getFrameId(arm.source["base_link"], body)
    ft = model.getFrameId(arm.source["tip_link"], body)
    jid = [model.getJointId(j) for j in arm.joint_names]
    iq = [model.joints[j].idx_q for j in jid]
    iv = [model.joints[j].idx_v for j in jid]
    Q = _random_q(arm, N_PIN, 19)
    T_ref = np.empty((N_PIN, 4, 4))
    J_ref = np.empty((N_PIN, 6, 7))
    qp = pin.neutral(model)
    for k, q in enumerate(Q):
        qp[iq] = q
        pin.framesForwardKinematics(model, data, qp)
        oMb = data.oMf[fb]
        T_ref[k] = (oMb.inverse() * data.oMf[ft]).homogeneous
        Jw = pin.computeFrameJacobian(model, data, qp, ft, pin.LOCAL_WORLD_ALIGNED)[:, iv]  # world axes
        R = oMb.rotation.T
        J_ref[k, :3], J_ref[k, 3:] = R @ Jw[:3], R @ Jw[3:]
    T = arm.fk(Q)  # batched
    J = arm.jacobian(Q)
    assert np.abs(T - T_ref).max() < TOL
    assert np.abs(J - J_ref).max() < TOL
    # the one-configuration fast path and the fused state give the same numbers
    for k in range(0, N_PIN, 997):
        s = arm.state(Q[k])
        assert np.array_equal(s.T, T[k]) and np.array_equal(s.J, J[k])
        assert np.array_equal(arm.jacobian(Q[k]), J[k])


# ---------------------------------------------------------------------------- yourdfpy
def _yourdfpy_jacobian(robot, arm: br.Arm) -> tuple[np.ndarray, np.ndarray]:
    """Tool pose and geometric Jacobian in base_link from yourdfpy's link poses and the joint axes."""
    base, tip = arm.source["base_link"], arm.source["tip_link"]
    T_tip = robot.get_transform(tip, base)
    J = np.empty((6, arm.n))
    for i, jn in enumerate(arm.joint_names):
        joint = robot.robot.joints[[j.name for j in robot.robot.joints].index(jn)]
        T_child = robot.get_transform(joint.child, base)
        z = T_child[:3, :3] @ (np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis))
        J[:3, i] = np.cross(z, T_tip[:3, 3] - T_child[:3, 3])
        J[3:, i] = z
    return T_tip, J


@pytest.mark.parametrize("name", ARMS)
def test_fk_and_jacobian_equal_yourdfpy(name: str) -> None:
    yourdfpy = pytest.importorskip("yourdfpy")
    arm = br.robots.load(name)
    robot = yourdfpy.URDF.load(
        str(urdf_path(name)),
        load_meshes=False,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )
    Q = _random_q(arm, N_YOURDFPY, 23)
    T = arm.fk(Q)
    J = arm.jacobian(Q)
    err_T = err_J = 0.0
    for k, q in enumerate(Q):
        robot.update_cfg(dict(zip(arm.joint_names, q, strict=True)))
        T_ref, J_ref = _yourdfpy_jacobian(robot, arm)
        err_T = max(err_T, float(np.abs(T[k] - T_ref).max()))
        err_J = max(err_J, float(np.abs(J[k] - J_ref).max()))
    assert err_T < TOL
    assert err_J < TOL


# ---------------------------------------------------------------------------- the two chain forms
def test_baxter_as_placements_equals_the_dh_chain() -> None:
    """The placement kernels (general) against the DH kernels (Baxter's), on Baxter's own chain."""
    arm = br.baxter.left_arm(tool="electric_gripper")
    c = arm.chain
    general = SerialChain(c.joint_names, c.placements, c.lower, c.upper, c.T_body_base, c.T_flange_tool)
    assert general.table.shape == (7, 12) and c.table.shape == (7, 5)
    Q = _random_q(arm, 2000, 5)
    from baxter_redundancy.kinematics import chain as K

    for f in (K.forward_kinematics, K.jacobian, K.frames):
        assert np.abs(f(general, Q) - f(c, Q)).max() < 1e-14
    assert np.abs(K.hessian(general, Q[:200]) - K.hessian(c, Q[:200])).max() < 1e-14
    sg, sd = K.state(general, Q, gradient=True), K.state(c, Q, gradient=True)
    assert np.abs(sg.w - sd.w).max() < 1e-14
    assert np.abs(sg.xi - sd.xi).max() < 1e-11  # xi amplifies rounding near singularities
    w_fast = K.manipulability_of_configurations(general, Q)
    assert np.abs(w_fast - sd.w).max() < 1e-14


@pytest.mark.parametrize("name", ARMS)
def test_batched_w_kernel_equals_the_general_kernel(name: str) -> None:
    """The vectorised w7 kernel (polynomial sincos, joints 2-6 only) against the fused state kernel."""
    arm = br.robots.load(name)
    Q = _random_q(arm, 5000, 3)
    s = arm.state(Q)
    w = arm.manipulability(Q)
    cond = np.linalg.cond(s.J)
    assert np.all(np.abs(w - s.w) <= np.maximum(1e-12 * s.w, 10 * np.finfo(float).eps * cond))
    out = np.empty(len(Q))
    _manipulability_kernels.w7_many(
        Q, arm.chain.table, arm.T_flange_tool[:3, 3].copy(), False, out
    )  # all 7 joints
    assert np.all(np.abs(out - s.w) <= np.maximum(1e-12 * s.w, 10 * np.finfo(float).eps * cond))


# ---------------------------------------------------------------------------- derivatives
@pytest.mark.parametrize("name", ARMS)
def test_derivatives_against_finite_differences(name: str) -> None:
    from baxter_redundancy.testing import numjac, numjac_pose, sample_configurations

    arm = br.robots.load(name)
    Q = sample_configurations(arm, 12, rng=7)
    J_fd = numjac_pose(lambda x: arm.fk(x, check_limits=False), Q)
    assert np.abs(arm.jacobian(Q) - J_fd).max() < 1e-7
    H_fd = np.moveaxis(numjac(lambda x: arm.jacobian(x, check_limits=False), Q), -1, 1)
    assert np.abs(arm.hessian(Q) - H_fd).max() < 1e-7
    xi = arm.manipulability_gradient(Q)
    xi_fd = numjac(lambda x: arm.manipulability(x, check_limits=False), Q, method="richardson")
    assert np.abs(xi - xi_fd).max() < 1e-9 * max(1.0, float(np.abs(xi).max()))
    assert float(np.abs(xi).max()) > 1e-3  # a comparison of zeros proves nothing


@pytest.mark.parametrize("name", ARMS)
def test_contract_harness_on_every_arm(name: str) -> None:
    from baxter_redundancy.control import JointLimits, Manipulability, Posture
    from baxter_redundancy.testing import check_objective

    arm = br.robots.load(name)
    mid = (arm.lower + arm.upper) / 2
    for obj in (Manipulability(), Posture(mid), JointLimits()):
        report = check_objective(obj, arm, rng=11)
        assert report.max_gradient_error < 1e-6 * max(1.0, report.max_gradient)


# ---------------------------------------------------------------------------- the arms' facts
def test_limits_come_from_the_urdf() -> None:
    panda = br.panda.arm()
    assert panda.lower[3] == -3.0718 and panda.upper[5] == 3.7525
    assert panda.velocity_limits.tolist() == [2.175] * 4 + [2.61] * 3
    assert panda.torque_limits.tolist() == [87.0] * 4 + [12.0] * 3
    iiwa = br.iiwa14.arm()
    assert iiwa.velocity_limits[0] == 1.4834 and iiwa.torque_limits[0] == 320.0  # data sheet, not effort="0"
    sawyer = br.sawyer.arm()
    assert sawyer.joint_names == tuple(f"right_j{i}" for i in range(7))  # head_pan is a branch
    assert sawyer.upper[6] == 4.7124
    for name in ARMS:
        arm = br.robots.load(name)
        assert arm.capsules is not None and arm.robot == name and "licence" in arm.source  # fitted capsules
        for q in arm.poses.values():
            arm.check(q)  # every named pose within the limits


def test_tools_are_the_urdf_links() -> None:
    tcp, flange = br.panda.arm("tcp"), br.panda.arm("flange")
    q = br.panda.arm().pose("ready")
    T = np.linalg.inv(flange.fk(q)) @ tcp.fk(q)  # panda_link8 -> panda_hand_tcp: -45 deg about z, 0.1034 m
    assert np.abs(T[:3, 3] - [0.0, 0.0, 0.1034]).max() < 1e-15
    assert math.isclose(math.atan2(T[1, 0], T[0, 0]), -math.pi / 4, abs_tol=1e-15)
    off = br.panda.arm(offset=(0.0, 0.0, 0.05))
    assert np.abs(off.fk(q)[:3, 3] - (tcp.fk(q) @ [0, 0, 0.05, 1])[:3]).max() < 1e-15
    with pytest.raises(InputError, match="unknown tool 'gripper' for panda"):
        br.panda.arm("gripper")
    with pytest.raises(InputError, match="unknown robot 'ur5'"):
        br.robots.load("ur5")


def test_from_urdf_folds_fixed_joints_and_reads_xarm_from_world() -> None:
    path = urdf_path("xarm7")
    a = br.Arm.from_urdf(path, base_link="link_base", tip_link="link7")
    b = br.Arm.from_urdf(path, base_link="world", tip_link="link7", tool=np.eye(4), name="x")
    q = _random_q(a, 50, 1)
    assert np.abs(a.fk(q) - b.fk(q)).max() < 1e-15  # world_joint is an identity fixed joint
    assert b.name == "x" and b.tool == "link7+tool"


# ---------------------------------------------------------------------------- refusals
def test_prismatic_and_mimic_joints_are_refused_by_name() -> None:
    path = urdf_path("panda")
    with pytest.raises(InputError, match="'panda_finger_joint1' is prismatic"):
        br.Arm.from_urdf(path, "panda_link0", "panda_leftfinger")
    with pytest.raises(InputError, match="'panda_finger_joint2' mimics 'panda_finger_joint1'"):
        br.Arm.from_urdf(path, "panda_link0", "panda_rightfinger")
    with pytest.raises(InputError, match="not below base_link"):
        br.Arm.from_urdf(path, "panda_hand", "panda_link3")
    with pytest.raises(InputError, match="'nowhere' is not a link"):
        br.Arm.from_urdf(path, "panda_link0", "nowhere")


_TEXT = """<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
<joint name="j1" type="{t1}"><parent link="a"/><child link="b"/><axis xyz="0 0 2"/>
  <limit lower="-1" upper="1" velocity="1" effort="1"/>{mimic}</joint>
<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.1 0 0" rpy="0.3 0.2 0.1"/>
  <axis xyz="0 -1 0"/></joint></robot>"""


def test_joint_types_and_continuous_limits(tmp_path: Path) -> None:
    f = tmp_path / "t.urdf"
    f.write_text(_TEXT.format(t1="revolute", mimic=""))
    arm = br.Arm.from_urdf(f, "a", "c")
    assert arm.lower.tolist() == [-1.0, -urdf.CONTINUOUS_LIMIT] and arm.upper[1] == 2 * math.pi
    assert arm.velocity_limits[1] == math.inf  # the URDF gives none
    f.write_text(_TEXT.format(t1="revolute", mimic='<mimic joint="j2"/>'))
    with pytest.raises(InputError, match="'j1' mimics 'j2'"):
        br.Arm.from_urdf(f, "a", "c")
    for t in ("floating", "planar", "prismatic"):
        f.write_text(_TEXT.format(t1=t, mimic=""))
        with pytest.raises(InputError, match=f"'j1' is {t}"):
            br.Arm.from_urdf(f, "a", "c")
    cyclic = _TEXT.format(t1="revolute", mimic="").replace(
        '<parent link="a"/><child link="b"/>', '<parent link="c"/><child link="b"/>'
    )
    f.write_text(cyclic)
    with pytest.raises(InputError, match="not below base_link"):
        br.Arm.from_urdf(f, "a", "c")
    f.write_text(_TEXT.format(t1="revolute", mimic="").replace('<child link="c"/>', '<child link="b"/>'))
    with pytest.raises(InputError, match="link 'b' is the child of two joints"):
        br.Arm.from_urdf(f, "a", "c")
    f.write_text("<robot><joint")
    with pytest.raises(InputError, match="not valid XML"):
        br.Arm.from_urdf(f, "a", "c")
    with pytest.raises(InputError, match="cannot read URDF"):
        br.Arm.from_urdf(tmp_path / "missing.urdf", "a", "c")


def test_avoidance_refuses_an_arm_without_capsules() -> None:
    from baxter_redundancy.geometry.proximity import ProximityModel

    bare = br.panda.arm().with_capsules(None)  # an arm without a capsule model (as a URDF arm)
    with pytest.raises(InputError, match=r"'panda' \(panda\) has no collision capsules"):
        ProximityModel(bare)
    ProximityModel(br.baxter.left_arm())  # Baxter keeps its capsules
    ProximityModel(br.panda.arm())  # and Panda has its own
    from baxter_redundancy.geometry.capsules import link_capsules, sphere_distance

    panda = bare
    q = panda.pose("ready")
    for call in (lambda: link_capsules(panda, q), lambda: sphere_distance(panda, q, [0.5, 0, 0.5], 0.05)):
        with pytest.raises(InputError, match=r"has no collision capsules"):
            call()  # never Baxter's link shapes on another arm


# ---------------------------------------------------------------------------- features on a URDF arm
@pytest.mark.parametrize("name", ARMS)
def test_ik_on_every_arm(name: str) -> None:
    arm = br.robots.load(name)
    Q = _random_q(arm, 20, 31)
    from baxter_redundancy.kinematics.ik import ik_many

    res = ik_many(arm, arm.fk(Q), rng=0, tol=1e-10, tol_rot=1e-10)
    assert res.success.all()
    assert np.abs(arm.fk(res.q) - arm.fk(Q)).max() < 1e-8


def test_search_on_a_urdf_arm_finds_what_direct_evaluation_finds() -> None:
    from baxter_redundancy.analysis.search import evaluate_chunk, make_grid

    arm = br.panda.arm()
    spec = make_grid(arm, step_deg=60, offsets_deg=[0.0], top_k=3)
    chunks = [evaluate_chunk(spec, c) for c in spec.chunks()]
    best = max(chunks, key=lambda r: r.top_max_w[0])
    q = spec.decode(best.offset, int(best.top_max_i[0]))
    assert abs(arm.manipulability(q) - best.top_max_w[0]) <= 1e-12 * best.top_max_w[0]
    vals = [spec.values(0)[j] for j in range(7)]
    grid = np.stack(
        np.meshgrid(*[vals[j] if 1 <= j <= 5 else vals[j][:1] for j in range(7)], indexing="ij"), -1
    )
    w_all = arm.manipulability(grid.reshape(-1, 7))
    assert abs(w_all.max() - best.top_max_w[0]) <= 1e-12 * w_all.max()


# ---------------------------------------------------------------------------- the CLI
def _cli(*args: str):
    from typer.testing import CliRunner

    from baxter_redundancy.cli import app

    return CliRunner().invoke(app, list(args))


def test_cli_model_and_ik_take_robot_and_urdf() -> None:
    out = _cli("model", "--robot", "iiwa14")
    assert out.exit_code == 0, out.output
    assert "joint_a1" in out.output and "pose 'zeros'" in out.output
    arm = br.iiwa14.arm()
    p = arm.fk(arm.pose("ready"))[:3, 3]
    res = _cli("ik", "--robot", "iiwa14", "--pose", *map(str, p), "0", "1", "0", "0")
    assert res.exit_code == 0, res.output
    assert "iiwa14 arm, tool 'tool0', target in {0}: solved" in res.output
    path = str(urdf_path("xarm7"))
    res = _cli("model", "--urdf", path, "--base", "world", "--tip", "link7", "--pose", "hold-up")
    assert res.exit_code == 2 and "unknown pose 'hold-up'" in res.output  # a plain URDF has no poses
    res = _cli("model", "--urdf", path, "--base", "world", "--tip", "link7")
    assert res.exit_code == 0 and "joint7" in res.output
    for args, msg in (
        (("--robot", "panda", "--arm", "right"), "panda has one arm"),
        (("--robot", "ur5"), "unknown robot 'ur5'"),
        (("--urdf", path), "--urdf needs --base LINK and --tip LINK"),
        (("--robot", "panda", "--tool", "gripper"), "unknown tool 'gripper' for panda"),
        (("--urdf", path, "--base", "world", "--tip", "nowhere"), "'nowhere' is not a link"),
    ):
        res = _cli("model", *args)
        assert res.exit_code == 2 and msg in res.output, (args, res.output)


# ---------------------------------------------------------------------------- control on a URDF arm
@pytest.mark.parametrize("name", ARMS)
def test_the_compiled_step_on_a_urdf_arm_equals_the_numpy_reference(name: str) -> None:
    """The closed-form step (its compiled kernel reads the placement table) against tests/_reference_step."""
    from tests._reference_step import reference_step
    from tests.test_control_stack import _matches

    from baxter_redundancy.control import Controller, Manipulability, pack_reference
    from baxter_redundancy.control.resolvers import N_DIAG

    arm = br.robots.load(name)
    resolver = Controller(arm, Manipulability(), k1=20.0, dt=0.01).resolver
    rng = np.random.default_rng(77)
    a = np.empty(7 + N_DIAG)
    compared = 0
    for _ in range(40):
        q = rng.uniform(arm.lower, arm.upper)
        T = arm.fk(q)
        ref = pack_reference(
            T[:3, 3] + rng.normal(0.0, 0.003, 3), T[:3, :3], rng.normal(0.0, 0.05, 3), np.zeros(3)
        )
        prev = rng.normal(0.0, 0.01, 7) * np.minimum(arm.velocity_limits, 10.0)
        resolver.reset(prev)
        resolver.step_into(q, ref, a)
        refs = [reference_step(resolver.params, arm, q, ref, prev, s) for s in (0.0, 1e-9, -1e-9)]
        if refs[0].ties:
            continue
        compared += 1
        assert any(_matches(a, r, resolver.params) for r in refs), (q, a[:7], refs[0].out[:7])
    assert compared >= 35


# ---------------------------------------------------------------------------- 6 and 8 joints
def _eight_joint_arm() -> br.Arm:
    """Baxter's chain as placements with an eighth joint after the wrist (a made-up arm)."""
    b = br.baxter.left_arm()
    P = np.concatenate([b.chain.placements, b.chain.placements[-1:]])
    P[-1, :3, 3] = (0.0, 0.05, 0.1)
    chain = SerialChain(tuple(f"j{i}" for i in range(8)), P, np.full(8, -2.5), np.full(8, 2.5))
    return br.Arm("eight", chain, np.full(8, 2.0), np.full(8, 50.0), robot="test")


@pytest.mark.parametrize("n", [6, 8])
def test_six_and_eight_joints_work_or_are_refused_clearly(n: int) -> None:
    from baxter_redundancy.analysis.search import make_grid
    from baxter_redundancy.analysis.selfmotion import trace_self_motion
    from baxter_redundancy.control import Controller, Manipulability, pack_reference
    from baxter_redundancy.control.resolvers import N_DIAG
    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.testing import check_objective, numjac, numjac_pose

    if n == 6:  # Panda up to its sixth joint: no redundancy
        arm = br.Arm.from_urdf(urdf_path("panda"), "panda_link0", "panda_link6")
    else:
        arm = _eight_joint_arm()
    assert arm.n == n
    Q = _random_q(arm, 6, 2) * 0.8 + 0.1 * (arm.lower + arm.upper)
    assert np.abs(arm.jacobian(Q) - numjac_pose(lambda x: arm.fk(x, check_limits=False), Q)).max() < 1e-7
    xi_fd = numjac(lambda x: arm.manipulability(x, check_limits=False), Q, method="richardson")
    assert np.abs(arm.manipulability_gradient(Q) - xi_fd).max() < 1e-8
    assert np.allclose(
        arm.manipulability(Q), np.sqrt(np.linalg.det(arm.jacobian(Q) @ np.swapaxes(arm.jacobian(Q), 1, 2)))
    )
    check_objective(Manipulability(), arm, q=Q)
    res = arm.ik(arm.fk(Q[0]), rng=0)
    assert res.success
    step = Controller(arm, Manipulability(), k1=1.0, dt=0.01).resolver
    T = arm.fk(Q[1])
    out = np.empty(n + N_DIAG)
    step.step_into(Q[1], pack_reference(T[:3, 3] + 0.001, T[:3, :3], np.zeros(3), np.zeros(3)), out)
    assert np.isfinite(out[:n]).all() and np.abs(out[:n]).max() > 0
    with pytest.raises(ConfigError, match=f"the search needs a 7-joint arm, got {n} joints"):
        make_grid(arm, 60)
    with pytest.raises(InputError, match=f"the self-motion is traced for 7-joint arms; {n} joints have"):
        trace_self_motion(arm, Q[0])


# ---------------------------------------------------------------------------- xacro
_XACRO = """<?xml version="1.0"?>
<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="len" value="0.3"/>
  <xacro:macro name="seg" params="i parent">
    <link name="l${i}"/>
    <joint name="j${i}" type="revolute"><parent link="${parent}"/><child link="l${i}"/>
      <origin xyz="0 0 ${len}" rpy="${pi/2} 0 0"/><axis xyz="0 0 1"/>
      <limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
  </xacro:macro>
  <link name="base"/>
  <xacro:seg i="1" parent="base"/>
  <xacro:seg i="2" parent="l1"/>
</robot>"""


def test_from_urdf_expands_a_xacro(tmp_path: Path) -> None:
    pytest.importorskip("xacro")
    (tmp_path / "two.urdf.xacro").write_text(_XACRO)
    arm = br.Arm.from_urdf(tmp_path / "two.urdf.xacro", "base", "l2")
    assert arm.joint_names == ("j1", "j2")
    # by hand: each joint 0.3 m up its parent's z, then +90 deg about x
    T = np.eye(4)
    for q in (0.4, -0.7):
        c, s = math.cos(q), math.sin(q)
        T = T @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0.3], [0, 0, 0, 1.0]])
        T = T @ np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    assert np.abs(arm.fk(np.array([0.4, -0.7])) - T).max() < 1e-15
    (tmp_path / "bad.xacro").write_text(
        "<robot xmlns:xacro='http://www.ros.org/wiki/xacro'><xacro:nope/></robot>"
    )
    with pytest.raises(InputError, match=r"xacro could not expand bad\.xacro"):
        br.Arm.from_urdf(tmp_path / "bad.xacro", "a", "b")


def test_shipped_sawyer_is_rethinks_xacro_expanded() -> None:
    """Optional cross-check against Rethink's xacro in ../shared/reference (skips without it)."""
    pytest.importorskip("xacro")
    ref = (
        Path(__file__).parents[2]
        / "shared/reference/sawyer_robot/sawyer_description/urdf/sawyer_base.urdf.xacro"
    )
    if not ref.exists():
        pytest.skip("Rethink's sawyer_robot reference is not beside the checkout")
    expanded = br.Arm.from_urdf(ref, "base", "right_hand")
    shipped = br.sawyer.arm()
    Q = _random_q(shipped, 200, 4)
    assert np.array_equal(expanded.fk(Q), shipped.fk(Q))
    assert np.array_equal(expanded.lower, shipped.lower) and np.array_equal(expanded.upper, shipped.upper)


def test_an_arm_is_rebuilt_from_its_description(tmp_path: Path) -> None:
    import json

    f = tmp_path / "x.urdf"
    f.write_text(urdf_text("xarm7"))
    arms = [
        br.baxter.left_arm(),
        br.baxter.arm("right", "electric_gripper", offset=(0.0, 0.01, 0.02)),
        br.panda.arm("hand"),
        br.panda.arm().with_tool(np.eye(4)),  # tool "custom"
        br.iiwa14.arm(offset=(0.0, 0.0, 0.1)),
        br.Arm.from_urdf(f, "link_base", "link7", name="mine", tool=np.diag([1.0, -1.0, -1.0, 1.0])),
    ]
    for arm in arms:
        again = br.robots.from_description(json.loads(json.dumps(arm.describe())))
        assert again.tool == arm.tool and again.name == arm.name and again.robot == arm.robot
        assert np.array_equal(again.chain.table, arm.chain.table)
        assert np.array_equal(again.T_flange_tool, arm.T_flange_tool)
        assert np.array_equal(again.T_body_base, arm.T_body_base) and again.capsules == arm.capsules
    with pytest.raises(InputError, match="not an arm description"):
        br.robots.from_description({"robot": "panda"})


@pytest.mark.parametrize("name", ARMS)
def test_w_does_not_depend_on_the_first_and_last_joint(name: str) -> None:
    """What the reduced search (joints 2-6 only) rests on, for any serial chain: joint 1 turns the
    whole arm rigidly, joint 7 spins the tool about its own axis, and w is the same at any reference
    point (J_p = [[I, -[p - o]x], [0, I]] J_o, a determinant of 1): checked on each arm's geometry."""
    arm = br.robots.load(name)
    Q = _random_q(arm, 2000, 13)
    Q2 = Q.copy()
    Q2[:, [0, 6]] = _random_q(arm, 2000, 14)[:, [0, 6]]
    s1, s2 = arm.state(Q), arm.state(Q2)
    cond = np.linalg.cond(s1.J)
    assert np.all(np.abs(s1.w - s2.w) <= np.maximum(1e-12 * s1.w, 20 * np.finfo(float).eps * cond))
    assert np.linalg.norm(s1.T[:, :3, 3] - s2.T[:, :3, 3], axis=-1).min() > 1e-6  # the arms did move

"""MuJoCo models of every built-in arm, built from its description (issue 19), checked against
what no one here wrote: our chain's frames, pinocchio's mass matrix and gravity torques on the
same URDF, and the servo's own measured behaviour."""

from __future__ import annotations

import dataclasses
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

import mujoco

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.experiments.runner import run_config
from baxter_redundancy.mujoco import MujocoRobot, StartContactError, build_model
from baxter_redundancy.mujoco.model import DEFAULT_LINK_MASS, arm_dynamics
from baxter_redundancy.robots import builtin, capsules, urdf
from baxter_redundancy.robots.capsules import CapsuleModel

ARMS = ["panda", "iiwa14", "xarm7", "sawyer"]


def _pose(d: mujoco.MjData, xpos: np.ndarray, xmat: np.ndarray, i: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = xmat[i].reshape(3, 3)
    T[:3, 3] = xpos[i]
    return T


@pytest.mark.parametrize("name", ARMS)
def test_body_poses_and_tool_site_equal_the_chain(name: str) -> None:
    arm = br.robots.load(name)
    bm = build_model({name: arm})
    m, d = bm.model, mujoco.MjData(bm.model)
    rng = np.random.default_rng(7)
    worst = 0.0
    for q in rng.uniform(arm.lower, arm.upper, (50, arm.n)):
        d.qpos[bm.qpos[name]] = q
        mujoco.mj_kinematics(m, d)
        F = arm.frames(q, frame="body")  # (n + 1, 4, 4)
        for i, b in enumerate(bm.bodies[name]):
            worst = max(worst, float(np.abs(_pose(d, d.xpos, d.xmat, b) - F[i + 1]).max()))
        T_site = _pose(d, d.site_xpos, d.site_xmat, bm.site[name])
        worst = max(worst, float(np.abs(T_site - arm.fk(q, frame="body")).max()))
    assert worst < 1e-9
    assert m.nu == 2 * arm.n and m.njnt == arm.n  # the servos and their feed-forwards, hinges only
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    assert np.array_equal(lo, arm.lower) and np.array_equal(hi, arm.upper)
    assert np.array_equal(m.jnt_actfrcrange[:, 1], arm.torque_limits)
    assert (m.body_gravcomp[bm.bodies[name]] == 1.0).all()
    # the (visual) floor and the arm's capsules, each one geom or more (split across joints)
    assert m.ngeom >= 1 + capsules.model_of(arm).K


@pytest.mark.parametrize("name", ["panda", "xarm7", "sawyer"])
def test_mass_matrix_and_gravity_equal_pinocchios_on_the_same_urdf(name: str) -> None:
    """The URDF inertials folded into the chain frames (fixed links, Panda's fingers and Sawyer's
    head locked at 0) give pinocchio's joint-space inertia and gravity torques."""
    pin = pytest.importorskip("pinocchio")
    arm = br.robots.load(name)
    full = pin.buildModelFromXML(builtin.urdf_text(name))
    lock = [full.getJointId(j) for j in full.names[1:] if j not in arm.joint_names]
    red = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    pdata = red.createData()
    idx = [red.idx_qs[red.getJointId(j)] for j in arm.joint_names]
    bm = build_model({name: arm})
    m, d = bm.model, mujoco.MjData(bm.model)
    dof = bm.dof[name]
    rng = np.random.default_rng(3)
    for q in rng.uniform(arm.lower, arm.upper, (20, arm.n)):
        qp = pin.neutral(red)
        qp[idx] = q
        Mp = pin.crba(red, pdata, qp)
        Mp = (np.triu(Mp) + np.triu(Mp, 1).T)[np.ix_(idx, idx)]
        gp = pin.computeGeneralizedGravity(red, pdata, qp)[idx]
        d.qpos[bm.qpos[name]] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        assert np.abs(M[np.ix_(dof, dof)] - Mp).max() < 1e-12 * np.abs(Mp).max()
        # gravcomp = 1 applies exactly the gravity torque back
        assert np.abs(d.qfrc_gravcomp[dof] - gp).max() < 1e-12 * max(1.0, np.abs(gp).max())
    assert bm.defaulted[name] == ()
    assert np.array_equal(bm.damping_of[name], arm_dynamics(arm).damping)


def test_iiwa14_without_urdf_inertials_gets_the_documented_default() -> None:
    arm = br.robots.load("iiwa14")
    assert all(i.mass == 0.0 for i in arm_dynamics(arm).inertials)  # rtb-data's URDF has none
    bm = build_model({"iiwa14": arm})
    assert bm.defaulted["iiwa14"] == tuple(range(1, 8))
    assert np.allclose(bm.model.body_mass[bm.bodies["iiwa14"]], DEFAULT_LINK_MASS, rtol=0, atol=0)


def test_an_arm_with_no_urdf_is_refused_by_name_unless_given_its_dynamics() -> None:
    P = np.tile(np.eye(4), (2, 1, 1))
    P[1, 2, 3] = 0.4
    chain = br.kinematics.SerialChain(("a", "b"), P, [-2.0, -2.0], [2.0, 2.0], T_flange_tool=P[1])
    arm = br.Arm("two", chain, [1.0, 1.0], [10.0, 10.0], robot="mine")
    with pytest.raises(InputError, match="names no URDF"):
        build_model({"two": arm})
    ine = urdf.Inertial(1.0, np.array([0.0, 0.0, 0.2]), 0.01 * np.eye(3))
    dyn = urdf.ChainDynamics((ine, ine, ine), (("l0",), ("l1",), ("l2",)), np.array([0.1, 0.2]), ())
    bm = build_model({"two": arm}, dynamics={"two": dyn})
    assert np.array_equal(bm.damping_of["two"], [0.1, 0.2])
    assert np.array_equal(bm.model.dof_damping, [0.1, 0.2])
    with pytest.raises(InputError, match="body shapes"):
        build_model({"two": arm}, dynamics={"two": dyn}, body=True)
    with pytest.raises(InputError, match="plain identifier"):
        build_model({"body": arm}, dynamics={"body": dyn})


@pytest.mark.parametrize("name", ARMS)
def test_gravity_compensation_holds_the_arm_at_zero_command(name: str) -> None:
    """Held at zero command for 1 s, each joint drifts less than 1 % of the sag its servo alone
    would allow under the arm's weight (gravity torque / kp, the servo's static stiffness); the
    same arm without gravity compensation sags by about that much (so the bound is not vacuous),
    checked on the joint of largest sag among those whose servo settles within 0.1 s
    ((kv + damping) / kp: xArm7's URDF damping of 2 N m s/rad on its light wrist takes seconds)."""
    arm = br.robots.load(name)

    def hold(gravcomp: bool) -> tuple[np.ndarray, np.ndarray]:
        robot = MujocoRobot(arm)
        m, d = robot.mj_model, robot.mj_data
        if not gravcomp:
            m.body_gravcomp[:] = 0.0
        q0 = robot.joint_state(name).position.copy()
        mujoco.mj_forward(m, d)
        tau_g = np.abs(d.qfrc_bias[robot._bm.dof[name]])  # at rest: the gravity torque (N m)
        drift = np.zeros(arm.n)
        for _ in range(100):
            assert robot.command_velocity(name, np.zeros(arm.n))
            robot.step(0.01)
            drift = np.maximum(drift, np.abs(robot.joint_state(name).position - q0))
        return drift, tau_g

    bm = build_model({name: arm})
    kp = bm.model.actuator_gainprm[bm.servo[name], 0]  # N m / rad
    kv = bm.model.actuator_gainprm[bm.feed[name], 0]  # N m s / rad
    settle = (kv + bm.model.dof_damping[bm.dof[name]]) / kp  # s
    drift, tau_g = hold(True)
    sag = tau_g / kp  # rad: the static deflection of each servo under the arm's weight
    assert (drift <= 0.01 * sag + 1e-9).all(), (drift, sag)
    sagged, _ = hold(False)
    j = int(np.argmax(np.where(settle < 0.1, sag, -1.0)))
    assert settle[j] < 0.1 and sag[j] > 1e-4
    assert 0.5 * sag[j] < sagged[j] < 2.0 * sag[j]


def test_a_line_on_panda_meets_the_kinematic_bound_plus_the_servos_measured_lag() -> None:
    """MuJoCo's tool error <= the kinematic simulator's + v * L, L the servo's measured tool lag.

    L: the same joint-velocity command (the kinematic run's at full speed) as a step from rest, the
    largest tool-position deficit against the ideal ``q0 + v t``, divided by the tool speed. For a
    servo linear about the command, a command that rises in steps of one sign (the controller's
    ramp) has a deficit at most ``v_max L`` (a sum of shifted step deficits), so the closed loop's
    extra error is bounded by it.
    """
    cfg = {
        "robot": {"name": "panda"},
        "run": {"name": "line", "dt": 0.01},
        "trajectory": {"kind": "line", "axis": "y", "speed": 0.1, "duration": 1.0},
        "controller": {"k1": 1.0, "objective": "manipulability"},
    }
    kin = run_config(cfg)
    arm = br.panda.arm()
    q_run, v_run = np.asarray(kin.q), np.asarray(kin.qdot_cmd)
    k = len(kin.t) // 3  # at full speed
    v = v_run[k]
    v_tool = float(np.linalg.norm((arm.jacobian(q_run[k]) @ v)[:3]))
    robot = MujocoRobot(arm, q_run[0])
    q0 = robot.joint_state("panda").position.copy()
    lag = 0.0
    for _ in range(300):
        robot.command_velocity("panda", v)
        robot.step(0.001)
        p_ideal = arm.fk(q0 + v * robot.time)[:3, 3]
        p = arm.fk(robot.joint_state("panda").position)[:3, 3]
        lag = max(lag, float(np.linalg.norm(p_ideal - p)) / v_tool)
    assert 0.002 < lag < 0.05  # a few servo time constants (1 / omega = 17 ms)
    mj = run_config(cfg, backend="mujoco")
    assert mj.stats["ok"] and kin.stats["ok"]
    speed = 0.1
    assert mj.max_position_error <= kin.max_position_error + speed * lag
    assert mj.max_position_error > kin.max_position_error  # physics is not ideal tracking
    assert mj.stats["max_speed_ratio"] < 1.0  # the servo margin keeps every joint below its cap


def test_command_checks_on_panda() -> None:
    arm = br.panda.arm()
    robot = MujocoRobot(arm)
    n = arm.n
    q0 = robot.joint_state("panda").position.copy()
    assert robot.command_velocity("panda", np.full(n, 0.1))
    robot.step(0.01)
    for bad in (np.full(n, np.nan), np.array([np.inf] + [0.0] * (n - 1)), np.zeros(n + 1)):
        assert not robot.command_velocity("panda", bad)
        assert robot.events[-1].kind == "rejected"
        assert np.array_equal(robot.commanded_velocity("panda"), np.zeros(n))  # holds
        s = robot._arms["panda"]
        assert np.array_equal(robot.mj_data.act[s.act], robot.mj_data.qpos[s.qpos])
        assert not robot.mj_data.ctrl.any()
    with pytest.raises(InputError):
        robot.command_velocity("panda", ["a"] * n)
    # past a limit within the look-ahead: rejected whole
    j = 3
    toward = np.zeros(n)
    toward[j] = 1.0
    near = q0.copy()
    near[j] = arm.upper[j] - 0.005
    robot = MujocoRobot(arm, near)
    assert not robot.command_velocity("panda", toward)
    assert robot.events[-1].kind == "rejected" and robot.events[-1].joint == j
    # over the cap: saturated, and executed within (1 - SERVO_MARGIN) of the cap
    robot = MujocoRobot(arm)
    fast = np.zeros(n)
    fast[0] = 3.0 * arm.velocity_limits[0]
    assert robot.command_velocity("panda", fast)
    assert any(e.kind == "saturated" for e in robot.events)
    peak = 0.0
    for _ in range(200):
        robot.command_velocity("panda", fast)
        robot.step(0.001)
        peak = max(peak, abs(float(robot.joint_state("panda").velocity[0])))
    assert 0.9 * arm.velocity_limits[0] < peak < arm.velocity_limits[0]
    # the timeout: the arm leaves velocity mode and holds
    for _ in range(30):
        robot.step(0.01)
    assert robot.events[-1].kind == "timeout" and not robot.in_velocity_mode("panda")


def _hand_made(arm: br.Arm) -> CapsuleModel:
    """Three capsules on Panda: one in frame 3 (o3 -> o4), one from o4 given in frame 3 (on joint 4's
    axis: it climbs into frame 4) to a point off joint 6's axis in frame 6 (it spans joints 5 and
    6: split), one from frame 7 to the tool point (frame n + 1 = 8, rigid in frame 7)."""
    P = arm.chain.placements
    o4_in_3 = P[3][:3, 3]  # joint 4's origin in frame 3 (on its axis)
    return CapsuleModel(
        names=("upper", "fore", "hand"),
        a_frame=[3, 3, 7],
        a=[(0.0, 0.0, 0.0), tuple(o4_in_3), (0.0, 0.0, 0.0)],
        b_frame=[3, 6, 8],
        b=[tuple(o4_in_3), (0.03, 0.0, 0.0), (0.0, 0.0, 0.0)],
        radius=[0.06, 0.05, 0.04],
        n=7,
        exclude=((0, 1), (1, 2)),
        source="test: hand-made",
    )


def _ends(m: mujoco.MjModel, d: mujoco.MjData, gid: int) -> tuple[np.ndarray, np.ndarray]:
    c, z, h = d.geom_xpos[gid], d.geom_xmat[gid].reshape(3, 3)[:, 2], m.geom_size[gid, 1]
    return c - h * z, c + h * z


def test_capsule_geoms_follow_the_capsule_model() -> None:
    arm0 = br.panda.arm()
    caps = _hand_made(arm0)
    arm = dataclasses.replace(arm0, capsules=caps)
    bm = build_model({"panda": arm})
    m, d = bm.model, mujoco.MjData(bm.model)
    names = [m.geom(g).name for g in range(m.ngeom)]
    pieces = sorted(n for n in names if n.startswith("panda_fore/"))
    assert "panda_upper" in names and "panda_hand" in names and len(pieces) >= 2
    body = {n: int(m.geom_bodyid[names.index(n)]) for n in names if n.startswith("panda_")}
    assert body["panda_hand"] == bm.bodies["panda"][6]  # the tool point is rigid in frame 7
    assert body["panda_upper"] == bm.bodies["panda"][2]  # both ends in frame 3: its body
    rng = np.random.default_rng(11)
    for q in rng.uniform(arm.lower, arm.upper, (30, arm.n)):
        d.qpos[bm.qpos["panda"]] = q
        mujoco.mj_kinematics(m, d)
        F = arm.frames(q, frame="body")
        T8 = F[7] @ arm.T_flange_tool
        a_hand, b_hand = _ends(m, d, names.index("panda_hand"))
        got = {tuple(np.round(a_hand, 9)), tuple(np.round(b_hand, 9))}
        assert np.allclose(
            sorted(got), sorted({tuple(np.round(F[7][:3, 3], 9)), tuple(np.round(T8[:3, 3], 9))})
        )
        # the split capsule: a polyline from o4 to the point in frame 6, consecutive pieces meeting
        ends = [_ends(m, d, names.index(p)) for p in pieces]
        start = F[3][:3, :3] @ caps.a[1] + F[3][:3, 3]
        stop = F[6][:3, :3] @ caps.b[1] + F[6][:3, 3]
        for e, f in itertools.pairwise(ends):
            assert min(np.linalg.norm(x - y) for x in e for y in f) < 1e-9
        flat = np.vstack([np.vstack(e) for e in ends])
        assert np.min(np.linalg.norm(flat - start, axis=1)) < 1e-9
        assert np.min(np.linalg.norm(flat - stop, axis=1)) < 1e-9
    b = bm.bodies["panda"]
    # bodies 4, 5, 6; Panda's axes 5 and 6 meet where they pass the segment: no piece in body 5
    assert {body[p] for p in pieces} <= {b[3], b[4], b[5]} and {b[3], b[5]} <= {body[p] for p in pieces}
    # the excluded capsule pairs' bodies (beyond parent and child, which MuJoCo filters) are excluded
    ex = set(bm.excluded)
    assert {("panda_3", "panda_6"), ("panda_4", "panda_6"), ("panda_4", "panda_7")} <= ex
    assert ("panda_3", "panda_7") not in ex  # upper and hand collide


def test_contact_events_and_start_in_contact_refusal_on_panda() -> None:
    arm = dataclasses.replace(br.panda.arm(), capsules=_hand_made(br.panda.arm()))
    q0 = br.sim.robot.start_pose(arm)
    tip = arm.fk(q0, frame="body")[:3, 3]
    with pytest.raises(StartContactError, match="hand"):
        MujocoRobot(arm, spheres=[(tuple(tip), 0.05)])
    # a ball just beside the tool point, the arm driven into it along the tool's path
    J = arm.jacobian(q0)[:3]
    direction = np.array([0.0, 0.0, -1.0])
    qd = np.linalg.pinv(J) @ (0.1 * direction)
    robot = MujocoRobot(arm, spheres=[(tuple(tip + np.array([0.0, 0.0, -0.12])), 0.05)])
    for _ in range(100):
        robot.command_velocity("panda", qd)
        robot.step(0.01)
    kinds = [e.kind for e in robot.events]
    assert "contact" in kinds
    hit = next(e for e in robot.events if e.kind == "contact")
    assert "hand touches sphere 0" in hit.detail and hit.joint == 6
    assert robot.max_contact_depth > 0.0


def test_an_arm_without_capsules_has_no_collision_geoms() -> None:
    """An arm without a capsule model (a URDF arm) touches nothing in MuJoCo: a ball through the
    tool point starts no contact (documented in build_model)."""
    arm = dataclasses.replace(br.panda.arm(), capsules=None)
    tip = arm.fk(br.sim.robot.start_pose(arm), frame="body")[:3, 3]
    robot = MujocoRobot(arm, spheres=[(tuple(tip), 0.05)])
    robot.step(0.01)
    assert robot.contacts == []


@pytest.mark.parametrize("name", ARMS)
def test_cli_track_runs_every_built_in_arm_on_mujoco(name: str, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from baxter_redundancy.cli import app

    out = tmp_path / "t"
    args = ["track", "--robot", name, "--backend", "mujoco", "--duration", "0.5", "--no-figures"]
    r = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert r.exit_code == 0, r.output
    meta = json.loads((out / "run" / "meta.json").read_text())
    assert meta["backend"] == "mujoco" and meta["arm"]["robot"] == name
    bad = CliRunner().invoke(
        app, ["track", "--robot", name, "--backend", "ros", "--dry-run", "--out", str(out)]
    )
    assert bad.exit_code == 2 and "runs Baxter only" in bad.output

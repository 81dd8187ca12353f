"""The MuJoCo backend: the same robot as our kinematics, Baxter's velocity mode under physics,
contacts as events, rendering. Real MuJoCo throughout (no mocks)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.mujoco import SERVO_MARGIN, MujocoBaxter, Servo, build_model
from baxter_redundancy.mujoco.model import excluded_pairs, link_inertials
from baxter_redundancy.robots.baxter import data
from baxter_redundancy.sim.velocity_mode import check_command

LEFT = br.baxter.left_arm()
Q0 = LEFT.pose("thesis_start")
STEP_T90 = 0.030  # s: documented bound of the time to 90 % of a 0.5 rad/s step (README, "MuJoCo backend")


@pytest.fixture(scope="module")
def bm():
    return build_model()


# ---- the same robot ------------------------------------------------------------------
@pytest.mark.parametrize("side", ["left", "right"])
def test_tool_site_pose_and_jacobian_equal_our_kinematics(bm, side: str) -> None:
    arm = bm.arms[side]
    m, d = bm.model, mujoco.MjData(bm.model)
    rng = np.random.default_rng(11)
    Q = rng.uniform(arm.lower, arm.upper, (3000, 7))
    T = arm.fk(Q, frame="body")
    J = arm.jacobian(Q, frame="body")
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    ep = er = ej = 0.0
    for k, q in enumerate(Q):
        d.qpos[bm.qpos[side]] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        sid = bm.site[side]
        ep = max(ep, float(np.abs(d.site_xpos[sid] - T[k, :3, 3]).max()))
        er = max(er, float(np.abs(d.site_xmat[sid].reshape(3, 3) - T[k, :3, :3]).max()))
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        ej = max(ej, float(np.abs(np.vstack([jp, jr])[:, bm.dof[side]] - J[k]).max()))
    assert ep < 1e-9 and er < 1e-9 and ej < 1e-9, (ep, er, ej)


def test_urdf_link_frames_in_dh_frames_match_the_urdf(urdf_path: Path) -> None:
    """URDF_LINK_IN_DH (the data that moves the URDF inertials) against yourdfpy's scene graph."""
    import yourdfpy

    u = yourdfpy.URDF.load(str(urdf_path), load_meshes=False, build_collision_scene_graph=False)
    rng = np.random.default_rng(3)
    for side in ("left", "right"):
        arm = br.baxter.arm(side)
        for q in rng.uniform(arm.lower, arm.upper, (20, 7)):
            u.update_cfg({f"{side}_{j}": q[i] for i, j in enumerate(data.JOINTS)})
            F = arm.frames(q, frame="body")
            for link, (i, gamma, z) in data.URDF_LINK_IN_DH.items():
                T = np.linalg.inv(F[i]) @ u.get_transform(f"{side}_{link}", "base")
                want = br.kinematics.transforms.rot_z(gamma) @ br.kinematics.transforms.translation((0, 0, z))
                assert np.abs(T[:3, :3] - want[:3, :3]).max() < 1e-6
                assert np.abs(T[:3, 3] - want[:3, 3]).max() < 1e-4  # the thesis's L2 is 0.07 mm shorter


def test_model_mass_and_damping_are_the_urdfs(bm, urdf_path: Path) -> None:
    import xml.etree.ElementTree as ET

    root = ET.parse(urdf_path).getroot()
    inertial = {
        ln.get("name"): ln.find("inertial") for ln in root.iter("link") if ln.find("inertial") is not None
    }
    for side in ("left", "right"):
        for link, (m, com, I6) in data.LINK_INERTIALS.items():  # the numbers are the URDF's
            el = inertial[f"{side}_{link}"]
            assert float(el.find("mass").get("value")) == m
            assert tuple(float(x) for x in el.find("origin").get("xyz").split()) == com
            assert el.find("origin").get("rpy").split() == ["0", "0", "0"]
            it = el.find("inertia")
            assert tuple(float(it.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")) == I6
        want = sum(m for m, _, _ in data.LINK_INERTIALS.values())
        got = float(bm.model.body_mass[bm.bodies[side]].sum())
        assert got == pytest.approx(want, rel=1e-12)
        damp = {
            j.get("name"): float(j.find("dynamics").get("damping"))
            for j in root.iter("joint")
            if j.find("dynamics") is not None
        }
        for jn, dof in zip(bm.arms[side].joint_names, bm.dof[side], strict=True):
            assert bm.model.dof_damping[dof] == damp[jn]
    total = sum(m for m, _, _ in link_inertials().values())
    assert total == pytest.approx(sum(v[0] for v in data.LINK_INERTIALS.values()))


def test_only_adjacent_overlapping_links_are_excluded(bm) -> None:
    pairs = excluded_pairs(LEFT)
    # every excluded pair is at most two capsules apart along the chain
    assert all(j - i <= 3 for i, j in pairs)
    assert (1, 3) not in pairs and (3, 5) not in pairs  # adjacent but never overlapping
    assert (4, 7) in pairs  # forearm and hand overlap when w1 bends (neutral pose)
    # the arm pairs, and each shoulder link with the torso it is mounted on: nothing else
    assert sorted(bm.excluded) == sorted(
        [(f"{s}_{i}", f"{s}_{j}") for s in ("left", "right") for i, j in pairs]
        + [("body_torso", "left_1"), ("body_torso", "right_1")]
    )
    assert bm.model.nexclude == len(bm.excluded)
    # at the neutral pose nothing touches (no self-contact from the capsule radii)
    robot = MujocoBaxter()
    robot.step(0.01)
    assert robot.contacts == []


def test_parent_filter_excludes_nothing_more_than_the_explicit_pairs() -> None:
    # MuJoCo's parent-child filter is on (it is cheaper); with it off, the same geom pairs touch
    # over random postures of both arms, with obstacles on the shoulders (whose parent is welded
    # to the world) and the body
    from baxter_redundancy.geometry import Obstacle, Scene, Sphere

    probe = MujocoBaxter()
    pm, pd = probe.mj_model, probe.mj_data
    at = [
        pd.geom_xpos[pm.geom(n).id].copy()
        for n in ("left_shoulder", "left_shoulder_offset", "right_upper_arm")
    ]
    robot = MujocoBaxter(
        scene=Scene([Obstacle(f"s{i}", Sphere(c, 0.05)) for i, c in enumerate(at)]), allow_start_contact=True
    )
    m, d = robot.mj_model, robot.mj_data
    assert not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
    on, off = m.opt.disableflags, m.opt.disableflags | int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)

    def touching(flags: int) -> list[tuple[int, int]]:
        m.opt.disableflags = flags
        mujoco.mj_forward(m, d)
        return sorted((min(c.geom1, c.geom2), max(c.geom1, c.geom2)) for c in d.contact[: d.ncon])

    rng = np.random.default_rng(7)
    seen = 0
    for _ in range(1000):
        for side, arm in (("left", LEFT), ("right", br.baxter.right_arm())):
            d.qpos[robot._bm.qpos[side]] = rng.uniform(arm.lower, arm.upper)
        pairs = touching(on)
        assert pairs == touching(off)
        seen += len(pairs)
    m.opt.disableflags = on
    assert seen > 1000  # the postures do touch: shoulders and obstacles, links of both arms, the body


def test_scene_obstacles_and_body_are_in_the_model() -> None:
    from baxter_redundancy.geometry import BODY_NAMES, Box, Capsule, Obstacle, Scene, Sphere

    box = Box([0.7, 0.3, -0.2], [0.1, 0.08, 0.05], rpy=(0.0, 0.0, 0.5))
    scene = Scene(
        [
            Obstacle("box", box),
            Obstacle("bar", Capsule([0.6, -0.4, 0.3], [0.6, -0.4, 0.6], 0.04), velocity=[0.0, 0.05, 0.0]),
            Obstacle(
                "ball", Sphere([0.5, 0.9, 0.5], 0.05), waypoints=[[0, 0.5, 0.9, 0.5], [2, 0.5, 1.1, 0.5]]
            ),
        ]
    )
    robot = MujocoBaxter(scene=scene)
    m, d = robot.mj_model, robot.mj_data
    names = [m.geom(i).name for i in range(m.ngeom)]
    assert {f"body_{n}" for n in BODY_NAMES} <= set(names)
    g = m.geom("obstacle_0")
    assert g.type == mujoco.mjtGeom.mjGEOM_BOX and np.allclose(g.size, box.half_extents)
    assert np.allclose(d.geom_xmat[g.id].reshape(3, 3), box.rotation, atol=1e-12)
    assert np.allclose(d.geom_xpos[g.id], box.center)
    for _ in range(100):
        robot.step(0.01)
    mujoco.mj_forward(m, d)
    assert np.allclose(d.geom_xpos[m.geom("obstacle_1").id], [0.6, -0.4 + 0.05 * 1.0, 0.45], atol=1e-9)
    assert np.allclose(d.geom_xpos[m.geom("obstacle_2").id], [0.5, 1.0, 0.5], atol=1e-9)  # half-way
    assert [o.name for o in robot.obstacles] == ["box", "bar", "ball"]
    with pytest.raises(InputError, match="given twice"):
        MujocoBaxter(
            spheres=[((0.5, 0.9, 0.5), 0.05)], scene=Scene([Obstacle("sphere 0", Sphere([0, 2, 0], 0.1))])
        )


def test_arm_lowered_onto_the_torso_reports_a_body_contact() -> None:
    robot = MujocoBaxter()
    for _ in range(300):  # s1 down from the neutral pose: the hand comes onto the torso
        robot.command_velocity("left", np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]))
        robot.step(0.01)
    ev = [e for e in robot.events if e.kind == "contact"]
    assert ev and ev[0].arm == "left" and "torso" in ev[0].detail
    assert any(c.b == ("body", "torso") or c.a == ("body", "torso") for c in robot.contacts)


# ---- velocity mode under physics ------------------------------------------------------
def _tool(robot: MujocoBaxter, side: str = "left") -> np.ndarray:
    return robot.tool_pose(side)[:3, 3].copy()


def test_zero_command_holds_within_a_millimetre_for_two_seconds() -> None:
    robot = MujocoBaxter({"left": Q0})
    p0, r0 = _tool(robot), _tool(robot, "right")
    worst = 0.0
    for k in range(200):
        if k % 10 == 0:
            assert robot.command_velocity("left", np.zeros(7))
        robot.step(0.01)
        worst = max(worst, float(np.linalg.norm(_tool(robot) - p0)))
    assert worst < 1e-3
    assert np.linalg.norm(_tool(robot, "right") - r0) < 1e-3  # never commanded: holds too


def test_timeout_holds_position() -> None:
    robot = MujocoBaxter({"left": Q0})
    assert robot.command_velocity("left", np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3]))
    for _ in range(25):  # 0.25 s: times out at 0.2 s
        robot.step(0.01)
    assert [e.kind for e in robot.events] == ["velocity_mode", "timeout"]
    assert robot.events[1].t == pytest.approx(0.2)
    assert not robot.in_velocity_mode("left")
    robot.step(0.05)  # let the stop settle
    p1 = _tool(robot)
    for _ in range(200):
        robot.step(0.01)
    assert np.linalg.norm(_tool(robot) - p1) < 1e-3
    assert np.abs(robot.joint_state("left").velocity).max() < 1e-3


def test_command_past_a_limit_is_rejected_and_nothing_moves() -> None:
    q = Q0.copy()
    q[3] = LEFT.upper[3] - 0.001
    robot = MujocoBaxter({"left": q})
    p0 = _tool(robot)
    v = np.array([0.1, 0.1, 0.0, 0.2, 0.0, 0.0, 0.0])
    assert not robot.command_velocity("left", v, horizon=0.01)
    ev = robot.events[-1]
    assert ev.kind == "rejected" and ev.joint == 3 and "left_e1" in ev.detail
    for _ in range(100):
        robot.step(0.01)
    assert np.linalg.norm(_tool(robot) - p0) < 1e-3
    assert np.abs(robot.joint_state("left").position - q).max() < 1e-3
    # the plain check the ROS adapter shares says the same
    c = check_command(q, v, 0.01, LEFT.lower, LEFT.upper, LEFT.velocity_limits, LEFT.joint_names)
    assert not c.accepted and c.joint == 3 and c.reason == ev.detail


@pytest.mark.parametrize("joint", range(7))
def test_step_command_reaches_ninety_percent_in_documented_time(joint: int) -> None:
    robot = MujocoBaxter({"left": Q0})
    v = np.zeros(7)
    v[joint] = 0.5
    t90 = None
    for _ in range(300):  # 0.3 s: settled by then
        assert robot.command_velocity("left", v, horizon=0.001)
        robot.step(0.001)
        if t90 is None and robot.joint_state("left").velocity[joint] >= 0.9 * v[joint]:
            t90 = robot.time
    assert t90 is not None and t90 <= STEP_T90
    assert robot.joint_state("left").velocity[joint] == pytest.approx(0.5, rel=0.02)


def test_speed_caps_and_bad_input() -> None:
    robot = MujocoBaxter({"left": Q0})
    assert robot.command_velocity("left", np.full(7, 10.0), horizon=0.001)
    assert robot.events[0].kind == "saturated"
    # capped at the caps, then scaled into the servo's share of them (room for its overshoot)
    assert np.allclose(robot.commanded_velocity("left"), (1.0 - SERVO_MARGIN) * LEFT.velocity_limits)
    with pytest.raises(InputError, match="whole number"):
        robot.step(0.0015)
    with pytest.raises(InputError, match="radius"):
        MujocoBaxter(spheres=[((0.5, 0.4, 0.5), -0.1)])
    with pytest.raises(InputError, match="omega"):
        Servo(omega=float("nan"))


# ---- contacts -------------------------------------------------------------------------
def test_arm_driven_into_a_sphere_reports_contact_with_depth() -> None:
    from baxter_redundancy.geometry import link_capsules

    caps = link_capsules(LEFT, Q0, frame="body")
    ball = caps.b[3] + np.array([0.0, 0.0, 0.2])  # 20 cm above the elbow
    robot = MujocoBaxter({"left": Q0}, spheres=[(tuple(ball), 0.05)])
    v = np.zeros(7)
    v[1] = -0.4  # s1 lifts the upper arm into the ball
    for _ in range(150):
        robot.command_velocity("left", v)
        robot.step(0.01)
    kinds = [e.kind for e in robot.events]
    assert "contact" in kinds
    ev = next(e for e in robot.events if e.kind == "contact")
    assert ev.arm == "left" and "sphere 0" in ev.detail and "depth" in ev.detail
    assert robot.max_contact_depth > 0.0
    assert robot.contacts[0].b == ("obstacle", "sphere 0") or robot.contacts[0].a == ("obstacle", "sphere 0")


def test_controlled_obstacle_run_has_no_contact_and_uncontrolled_has() -> None:
    from baxter_redundancy.experiments import thesis
    from baxter_redundancy.experiments.runner import run_config, teach_from

    plain_cfg, ctl_cfg = thesis.obstacle_avoidance()[0]
    plain = run_config(plain_cfg, backend="mujoco")
    assert any(e.kind == "contact" for e in plain.events)
    taught = teach_from(plain, LEFT, ctl_cfg)
    ctl = run_config(ctl_cfg, theta_r=taught["theta_r"], backend="mujoco")
    assert not any(e.kind.startswith("contact") for e in ctl.events)
    assert ctl.ok and ctl.max_position_error < 5e-3
    assert ctl.min_obstacle_distance > 0.01


# ---- rendering ------------------------------------------------------------------------
def test_still_is_not_blank_and_shows_the_arm(tmp_path: Path) -> None:
    robot = MujocoBaxter({"left": Q0})
    img = robot.render(tmp_path / "still.png")
    assert img.shape == (480, 640, 3) and (tmp_path / "still.png").stat().st_size > 1000
    assert img.std() > 10
    red = (img[..., 0] > 90) & (img[..., 1] < 60) & (img[..., 2] < 60)  # the left arm's colour
    assert red.sum() > 500
    import imageio.v3 as iio

    assert np.array_equal(iio.imread(tmp_path / "still.png"), img)


def test_video_has_the_expected_frames_and_decodes(tmp_path: Path) -> None:
    path = tmp_path / "run.mp4"
    robot = MujocoBaxter({"left": Q0}, video=path, video_fps=20)
    for _ in range(50):  # 0.5 s at 20 frames/s: 10 frames plus the first
        robot.command_velocity("left", np.array([0.3, 0, 0, 0, 0, 0, 0.0]))
        robot.step(0.01)
    assert robot.close() == path
    frames = _decode(path)
    assert frames.shape[0] == 11 and frames.shape[1:] == (480, 640, 3)
    assert frames[-1].std() > 10
    assert not np.array_equal(frames[0], frames[-1])  # the arm moved


def _decode(path: Path) -> np.ndarray:
    """All frames of an MP4, decoded by the ffmpeg of imageio-ffmpeg, (N, H, W, 3) uint8."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return np.stack([np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in gen])


# ---- the shared rules and the command line --------------------------------------------
def test_both_backends_apply_the_same_velocity_mode_rules() -> None:
    """The same command sequence gives the same events (kinds, times, joints, details) on both."""
    from baxter_redundancy.sim import SimulatedBaxter

    q = Q0.copy()
    q[3] = LEFT.upper[3] - 0.01
    script = [
        np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        np.full(7, 9.0),  # capped, then past e1's limit within the horizon: rejected
        np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.nan]),
        np.ones(3),
        np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ]
    logs = []
    for robot in (SimulatedBaxter({"left": q}), MujocoBaxter({"left": q})):
        for v in script:
            robot.command_velocity("left", v, horizon=0.01)
            robot.step(0.01)
        for _ in range(30):  # then the timeout
            robot.step(0.01)
        # the angle a rejected command would reach is the measured one: equal to 5 digits
        logs.append(
            [(e.kind, round(e.t, 9), e.joint, e.detail[:40]) for e in robot.events if e.arm == "left"]
        )
    assert logs[0] == logs[1]
    assert [k for k, *_ in logs[0]] == [
        "velocity_mode",
        "saturated",
        "rejected",
        "rejected",
        "rejected",
        "timeout",
    ]


def test_cli_track_and_demo_on_mujoco(tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from baxter_redundancy.cli import app

    out = tmp_path / "t"
    res = CliRunner().invoke(
        app,
        ["track", "--out", str(out), "--duration", "0.5", "--no-figures", "--backend", "mujoco", "--video"],
    )
    assert res.exit_code == 0, res.output
    (entry,) = json.loads((out / "summary.json").read_text())
    assert entry["max_path_error_m"] < 2e-3
    assert (out / entry["dir"] / "video.mp4").stat().st_size > 1000
    assert len(_decode(out / entry["dir"] / "video.mp4")) == 16  # 0.5 s at 30 frames/s, and the first
    res = CliRunner().invoke(app, ["track", "--out", str(tmp_path / "x"), "--backend", "gazebo"])
    assert res.exit_code == 2 and "--backend 'gazebo'" in res.output
    res = CliRunner().invoke(app, ["demo", "--out", str(tmp_path / "y"), "--video"])
    assert res.exit_code == 2 and "--backend mujoco" in res.output
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()

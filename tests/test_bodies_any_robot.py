"""Issue 19: the robot's description, not Baxter's constants, gives every robot its velocity-mode timeout,
its MuJoCo body and its drawing in the report."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.robots import description
from baxter_redundancy.sim import SimulatedBaxter, SimulatedRobot
from baxter_redundancy.sim.robot import DEFAULT_TIMEOUT, rules_of


# ---- the command timeout from the description ---------------------------------------------------
def _timed_out_at(robot: SimulatedRobot, name: str, dt: float = 0.01) -> float:
    robot.command_velocity(name, np.zeros(7))
    for _ in range(100):
        robot.step(dt)
    (ev,) = [e for e in robot.events if e.kind == "timeout"]
    return ev.t


def test_baxter_timeout_is_its_description_s():
    d = description.robot("baxter")
    rules = SimulatedRobot(br.baxter.left_arm()).rules
    assert (rules.timeout, rules.source) == (d.command_timeout, d.timeout_source) == (0.2, d.timeout_source)
    assert "thesis" in rules.source
    assert SimulatedBaxter().rules.timeout == 0.2
    # the arm times out 0.2 s after its last command
    assert _timed_out_at(SimulatedRobot(br.baxter.left_arm()), "left") == pytest.approx(0.2, abs=1e-12)


@pytest.mark.parametrize("name", ["sawyer", "panda", "iiwa14", "xarm7"])
def test_an_arm_without_a_description_value_gets_the_documented_default(name):
    arm = getattr(br, name).arm()
    assert description.robot(name).command_timeout is None
    rules = SimulatedRobot(arm).rules
    assert rules.timeout == DEFAULT_TIMEOUT == description.DEFAULT_COMMAND_TIMEOUT == 0.2
    assert rules.source == description.DEFAULT_TIMEOUT_SOURCE
    assert rules.robot == name
    assert _timed_out_at(SimulatedRobot(arm), arm.name) == pytest.approx(0.2, abs=1e-12)


def test_given_rules_win_and_mixed_robots_take_the_shortest():
    robot = SimulatedRobot(br.panda.arm(), rules={"timeout": 0.5})
    assert robot.rules.timeout == 0.5
    assert _timed_out_at(robot, "panda") == pytest.approx(0.5, abs=1e-12)
    mixed = rules_of({"left": br.baxter.left_arm(), "panda": br.panda.arm()})
    assert mixed.timeout == 0.2 and mixed.robot == "baxter and panda"


# ---- MuJoCo: every robot's body from its description ---------------------------------------------
mujoco = pytest.importorskip("mujoco")

from baxter_redundancy.errors import InputError  # noqa: E402
from baxter_redundancy.geometry import ProximityModel, Scene  # noqa: E402
from baxter_redundancy.geometry.proximity import KIND_BODY  # noqa: E402
from baxter_redundancy.mujoco.model import build_model  # noqa: E402


def _sha256(model) -> str:
    import hashlib

    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.sha256(buf.tobytes()).hexdigest()


@pytest.mark.skipif(mujoco.__version__ != "4.2.0", reason="the digests are of MuJoCo 4.2.0's compiled model")
def test_baxter_compiled_model_is_byte_identical():
    # measured on main before the body of any robot (commit 34a4d3c), MuJoCo 4.2.0
    assert _sha256(build_model().model) == "32e5f8c971c15853bc79f75bc98c13ee8abf63438ff18c23a5850df78e61b82f"
    assert (
        _sha256(build_model(body=False).model)
        == "9feacfb857f7fa4903c1483735de45806eab372e5b211dcc5514925ea1031bc2"
    )
    assert (
        _sha256(build_model({"panda": br.panda.arm()}).model)
        == "d5103f227b9dc02e9c2312291b81d20b7e0af97bb2e38eb0f4b0de0b21b92da4"
    )
    assert (
        _sha256(build_model({"sawyer": br.sawyer.arm()}, body=False).model)
        == "b3dd5173d5050993c0e56767602a62a47ca72b2bb3012b47c7953603a35d2f7d"
    )


@pytest.fixture(scope="module")
def sawyer_model():
    arm = br.sawyer.arm()
    return arm, build_model({"sawyer": arm})


def test_sawyer_body_geoms_are_its_description_s(sawyer_model):
    arm, bm = sawyer_model
    m = bm.model
    data = mujoco.MjData(m)
    data.qpos[bm.qpos["sawyer"]] = arm.pose("neutral")
    mujoco.mj_forward(m, data)
    shapes = description.robot("sawyer").body
    assert [bm.geom_owner[g] for g in range(m.ngeom) if bm.geom_owner.get(g, ("",))[0] == "body"] == [
        ("body", s.name) for s in shapes
    ]
    for s in shapes:
        g = m.geom(f"body_{s.name}").id
        assert np.abs(data.geom_xpos[g] - s.center).max() <= 1e-9
        assert np.abs(data.geom_xmat[g] - np.eye(3).ravel()).max() <= 1e-9
        if s.kind == "box":
            assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            assert np.abs(m.geom_size[g] - s.size).max() <= 1e-9
        else:
            assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
            assert abs(m.geom_size[g, 0] - s.size[0]) <= 1e-9
    # the floor (visual only) under the feet: 0.758 + 0.155 m below {B}
    assert m.geom("floor").pos[2] == pytest.approx(-0.913, abs=1e-9)


def _contacts(bm, data) -> set[tuple[str, str]]:
    out = set()
    for c in data.contact[: data.ncon]:
        o1, o2 = bm.geom_owner.get(int(c.geom1)), bm.geom_owner.get(int(c.geom2))
        if o1 and o2 and "body" in (o1[0], o2[0]):
            b, link = (o1, o2) if o1[0] == "body" else (o2, o1)
            out.add((link[1], b[1]))
    return out


def test_sawyer_mujoco_body_contacts_are_the_proximity_model_s(sawyer_model):
    """MuJoCo's contacts with the body are the ProximityModel's penetrations (same shapes, exclusions)."""
    arm, bm = sawyer_model
    m = bm.model
    data = mujoco.MjData(m)
    pm = ProximityModel(arm, Scene(), body=True, self_collision=False, influence=10.0)
    names = pm.capsules.names

    def at(q):
        data.qpos[bm.qpos["sawyer"]] = q
        mujoco.mj_forward(m, data)
        p = pm.compute(q)
        sel = p.kind == KIND_BODY
        rows = [
            (names[k], pm.body_names[o], d)
            for k, o, d in zip(p.link[sel], p.other[sel], p.d[sel], strict=True)
        ]
        near = {(a, b) for a, b, d in rows if abs(d) <= 1e-6}  # too close to call: left out
        pen = {(a, b) for a, b, d in rows if d < -1e-6}
        return _contacts(bm, data) - near, pen

    mj, pen = at(arm.pose("neutral"))
    assert mj == pen == set()
    rng = np.random.default_rng(1)
    seen: set[tuple[str, str]] = set()
    for q in rng.uniform(arm.lower, arm.upper, (400, arm.n)):
        mj, pen = at(q)
        assert mj == pen
        seen |= mj
    shapes = {b for _, b in seen}
    assert {"head", "pedestal", "controller_box"} <= shapes
    # the head's exclusions (description: l1, l1_2, l2 overlap it at every posture) hold in MuJoCo too
    assert not {("l1", "head"), ("l1_2", "head"), ("l2", "head"), ("l0", "head")} & seen
    excluded = {s.name: s.exclude for s in description.robot("sawyer").body}["head"]
    assert excluded == ("l1", "l1_2", "l2")


def test_sawyer_posture_into_the_head_and_the_pedestal_is_a_contact(sawyer_model):
    arm, bm = sawyer_model
    data = mujoco.MjData(bm.model)
    found = {}
    rng = np.random.default_rng(2)
    for q in rng.uniform(arm.lower, arm.upper, (400, arm.n)):
        data.qpos[bm.qpos["sawyer"]] = q
        mujoco.mj_forward(bm.model, data)
        for _link, shape in _contacts(bm, data):
            found.setdefault(shape, q.copy())
    for shape in ("head", "pedestal"):
        data.qpos[bm.qpos["sawyer"]] = found[shape]
        mujoco.mj_forward(bm.model, data)
        depth = [
            -c.dist
            for c in data.contact[: data.ncon]
            if ("body", shape) in (bm.geom_owner.get(int(c.geom1)), bm.geom_owner.get(int(c.geom2)))
        ]
        assert depth and max(depth) > 0.0
    data.qpos[bm.qpos["sawyer"]] = arm.pose("neutral")
    mujoco.mj_forward(bm.model, data)
    assert data.ncon == 0


def test_body_of_several_robots_or_none_is_refused():
    with pytest.raises(InputError, match="several robots"):
        build_model({"left": br.baxter.left_arm(), "panda": br.panda.arm()}, body=True)
    with pytest.raises(InputError, match="no body shapes"):
        build_model({"panda": br.panda.arm()}, body=True)
    assert (
        build_model({"panda": br.panda.arm()}).model.ngeom
        == build_model({"panda": br.panda.arm()}, body=False).model.ngeom
    )


def test_sawyer_mujoco_robot_starts_clear_of_its_body():
    from baxter_redundancy.mujoco import MujocoRobot

    robot = MujocoRobot(br.sawyer.arm())  # refuses a start in contact
    assert robot.mj_data.ncon == 0
    assert robot.rules.timeout == 0.2

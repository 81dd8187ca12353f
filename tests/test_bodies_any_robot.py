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


# ---- the report draws the run's robot's body -----------------------------------------------------
@pytest.fixture(scope="module")
def sawyer_run_folder(tmp_path_factory):
    """A short Sawyer run written by the CLI (``track --robot sawyer``), as a user makes one."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("sawyer") / "track"
    cmd = [sys.executable, "-m", "baxter_redundancy.cli", "track", "--robot", "sawyer"]
    r = subprocess.run(
        [*cmd, "--duration", "0.3", "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr
    return out


def test_report_data_of_a_sawyer_run_has_sawyer_s_body(sawyer_run_folder):
    from baxter_redundancy import report as rp

    res = rp.read_run_folder(sawyer_run_folder / "run")
    assert res.meta["arm"]["robot"] == "sawyer"
    d = rp.run_data(res)
    shapes = description.robot("sawyer").body
    assert [s["label"] for s in d["scene"]] == [s.name for s in shapes]
    for drawn, s in zip(d["scene"], shapes, strict=True):
        assert drawn["kind"] == s.kind
        np.testing.assert_allclose(drawn["center"], s.center, rtol=0, atol=1e-9)
        if s.kind == "box":
            np.testing.assert_allclose(drawn["size"], 2 * np.asarray(s.size), rtol=0, atol=1e-9)
        else:
            assert drawn["radius"] == pytest.approx(s.size[0], abs=1e-9)
    assert len(d["arms"]) == 1  # one arm: no Baxter's other arm, no Baxter's body
    assert not {"torso", "upper_torso", "head_1", "head_2"} & {s["label"] for s in d["scene"]}
    assert [s["label"] for s in rp.body_shapes()] == list(description.robot("baxter").body_names)
    assert rp.body_shapes("panda") == []


def _report_helpers():
    """tests/test_report.py's headless-Chromium harness (pytest imports test files by path, not by name)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("_report_harness", Path(__file__).parent / "test_report.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_harness = _report_helpers()
HAVE_CHROMIUM, Browser, _offline = _harness.HAVE_CHROMIUM, _harness.Browser, _harness._offline


@pytest.mark.skipif(not HAVE_CHROMIUM, reason="no Chromium (see tests/test_report.py)")
@pytest.mark.integration
def test_report_page_of_a_sawyer_run_draws_sawyer_s_body(sawyer_run_folder, tmp_path):
    from playwright.sync_api import sync_playwright

    from baxter_redundancy import report as rp

    d = rp.run_data(rp.read_run_folder(sawyer_run_folder / "run"))
    page = rp.write_report_file(tmp_path / "p" / rp.INDEX, rp.build_report([d]))
    shapes = description.robot("sawyer").body
    with sync_playwright() as pw:
        b = Browser(pw, tmp_path / "chromium-profile")
        try:
            b.open(page)
            np.testing.assert_allclose(b.state("shapes"), [s.center for s in shapes], rtol=0, atol=1e-9)
            img = b.shot("#runs canvas")
            r, g, bl = img[..., 0], img[..., 1], img[..., 2]
            grey = (np.abs(r - g) < 12) & (np.abs(g - bl) < 14) & (r > 60) & (r < 200)  # #9a9a9a, shaded
            assert grey.sum() > 2000, grey.sum()
            assert "sawyer arm drawn from its capsules" in b.page.locator("#run-info").inner_text()
            _offline(b)
        finally:
            b.ctx.close()


@pytest.mark.skipif(not HAVE_CHROMIUM, reason="no Chromium (see tests/test_report.py)")
@pytest.mark.integration
def test_report_page_draws_a_planned_runs_elbow_path_and_stops(sawyer_run_folder, tmp_path):
    """The page draws ``run_data``'s ``plan`` entry: the planned elbow path and a marker at each stop.

    The plan is the run's own recorded postures with one stop at its middle sample, written into the
    run's metadata as a planned run records it (``[controller] plan = true``: ``t``, ``q``,
    ``stop_times_s``, ``stop_durations_s``); the planner's own runs are tested in test_planning_stops.py.
    """
    from playwright.sync_api import sync_playwright

    from baxter_redundancy import report as rp

    res = rp.read_run_folder(sawyer_run_folder / "run")
    mid = len(res.t) // 2
    res.meta["plan"] = {
        "t": res.t.tolist(),
        "q": res.q.tolist(),
        "stop_times_s": [float(res.t[mid])],
        "stop_durations_s": [0.25],
    }
    d = rp.run_data(res)
    plan = d["plan"]
    elbow = np.asarray(plan["elbow"])
    assert elbow.shape == (len(res.t), 3) and len(plan["stops"]) == 1
    np.testing.assert_allclose(plan["stops"][0]["elbow"], elbow[mid], rtol=0, atol=1e-12)
    page = rp.write_report_file(tmp_path / "p" / rp.INDEX, rp.build_report([d]))
    with sync_playwright() as pw:
        b = Browser(pw, tmp_path / "chromium-profile")
        try:
            b.open(page)
            drawn = b.state("plan")
            np.testing.assert_allclose(drawn["elbow"], elbow, rtol=0, atol=1e-6)  # float32 vertices
            np.testing.assert_allclose(drawn["stops"], [elbow[mid]], rtol=0, atol=1e-9)
            info = b.page.locator("#run-info").inner_text()
            assert "purple: planned elbow path, orange: its 1 stop(s)" in info
            assert f"t={plan['stops'][0]['t']}s for 0.25s" in info
            img = b.shot("#runs canvas")
            r, g, bl = img[..., 0], img[..., 1], img[..., 2]
            orange = (r > 180) & (g > 90) & (g < 190) & (bl < 110)  # the stop ball's #e08a00, shaded
            assert orange.sum() > 200, orange.sum()
            _offline(b)
        finally:
            b.ctx.close()
    # a run without a plan draws none
    assert "plan" not in rp.run_data(rp.read_run_folder(sawyer_run_folder / "run"))

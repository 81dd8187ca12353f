"""Issue 19, the features on any arm: search, the generic simulator, track, [robot] TOML, the report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.analysis import search as S
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.experiments.config import arm_key, config_arm, load_toml, validate
from baxter_redundancy.experiments.runner import run_config
from baxter_redundancy.geometry import link_capsules
from baxter_redundancy.sim import BAXTER_RULES, SimulatedBaxter, SimulatedRobot, VelocityRules

STEP = 60.0  # deg: a coarse grid (Panda: 6 * 4 * 6 * 3 * 6 * 4 * 6 = 62,208 configurations)


def _cli(*args: str):
    from typer.testing import CliRunner

    from baxter_redundancy.cli import app

    return CliRunner().invoke(app, list(args))


def _full_grid(spec: S.GridSpec) -> np.ndarray:
    """Every 7-joint configuration of offset 0 of ``spec`` (N, 7), joints 1 and 7 included."""
    vals = spec.values(0)
    return np.stack(np.meshgrid(*vals, indexing="ij"), -1).reshape(-1, 7)


# ---------------------------------------------------------------------------- search
def test_tool_on_last_axis_from_the_geometry() -> None:
    for name in ("panda", "iiwa14", "xarm7", "sawyer"):
        assert S.tool_on_last_axis(br.robots.load(name)), name
    assert S.tool_on_last_axis(br.baxter.left_arm())
    off = br.robots.load("panda", offset=(0.08, 0.03, 0.0))
    assert not S.tool_on_last_axis(off)
    assert "off its axis" in S.reduction_reason(off)
    assert "on its axis" in S.reduction_reason(br.panda.arm())


def test_search_on_panda_equals_brute_force_over_the_same_grid() -> None:
    """The reduced search (joints 2-6) against arm.manipulability on every configuration of the
    grid (joints 1 and 7 too), for the TCP on joint 7's axis and for a tool point off it."""
    arm = br.panda.arm()
    spec = S.make_grid(arm, STEP, [0.0], top_k=3)
    assert spec.enumerated == (1, 2, 3, 4, 5)
    res = S.run_search(arm, spec, refine=False)
    Q = _full_grid(spec)
    assert res.cases == len(Q) == 62_208
    for a in (arm, br.robots.load("panda", offset=(0.08, 0.03, 0.0))):  # the tool does not change w
        w = a.manipulability(Q)
        assert abs(res.max.w - w.max()) <= 1e-10 * w.max()
        assert abs(res.min.w - w.min()) <= 1e-12
        assert abs(res.mean_w - w.mean()) <= 1e-10 * w.mean()
        # the grid's best configuration is one of the brute-force maxima (joints 1, 7 free)
        assert abs(a.manipulability(res.max.q) - w.max()) <= 1e-10 * w.max()


def test_certify_on_panda_in_a_small_box_holds_the_refined_max() -> None:
    """The certification (search --certify's) on a URDF arm: one small case, a box of +-0.1 rad
    about the refined grid maximum (the whole box at 1e-2 takes ~25 s here: not a test)."""
    from baxter_redundancy.analysis.certify import certify_max

    arm = br.panda.arm()
    res = S.run_search(arm, S.make_grid(arm, STEP, [0.0], top_k=3), refine=True)
    q = res.refined_max.best.q
    box = np.clip(np.stack([q - 0.1, q + 0.1]), arm.lower, arm.upper)
    cert = certify_max(arm, rel_tol=1e-5, box=box)
    assert cert.upper - cert.lower <= 1e-5 * cert.upper
    w = res.refined_max.best.w
    assert cert.lower - 1e-12 <= w <= cert.upper  # measured: 0.1317007905 in [0.1317007905, 0.1317009200]
    assert abs(arm.manipulability(cert.q) - cert.lower) <= 1e-9 * cert.lower


def test_cli_search_robot_panda(tmp_path: Path) -> None:
    out = tmp_path / "s"
    r = _cli(
        "search", "--robot", "panda", "--step", str(STEP), "--offsets", "0", "--no-refine",
        "--no-figures", "--out", str(out),
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "panda arm (tcp)" in r.output and "on its axis" in r.output
    data = json.loads((out / "search.json").read_text())
    assert data["arm"] == "panda" and data["tool"] == "tcp" and data["cases"] == 62_208
    assert data["arm_description"]["robot"] == "panda"
    from baxter_redundancy.report.data import search_data

    page = search_data(data)  # the report's search section, rebuilt from the description
    assert (
        page["arm"] == "panda" and len(page["postures"][0]["arm"]["a"][0]) == br.panda.arm().capsules.K
    )  # drawn from its capsules
    bad = _cli("search", "--robot", "panda", "--arm", "right", "--dry-run")
    assert bad.exit_code == 2 and "one arm" in bad.output
    bad = _cli("search", "--urdf", "x.urdf", "--dry-run")
    assert bad.exit_code == 2 and "--base" in bad.output


# ---------------------------------------------------------------------------- simulator
def test_simulated_robot_has_the_arms_caps_and_rules_as_data() -> None:
    arm = br.panda.arm()
    robot = SimulatedRobot(arm, rules={"timeout": 0.05, "robot": "Panda"})
    assert robot.arms == ("panda",) and robot.timeout == 0.05
    q0 = robot.joint_positions("panda").copy()
    assert np.array_equal(q0, arm.pose("ready"))
    v = np.zeros(7)
    v[4] = 3.0  # above joint 5's 2.61 rad/s: capped, recorded
    assert robot.command_velocity("panda", v)
    assert np.isclose(robot.commanded_velocity("panda")[4], arm.velocity_limits[4], rtol=0, atol=1e-15)
    for _ in range(10):
        robot.step(0.01)
    kinds = [e.kind for e in robot.events]
    assert kinds == ["saturated", "velocity_mode", "timeout"]
    assert next(e for e in robot.events if e.kind == "timeout").t == pytest.approx(0.05, abs=1e-12)
    with pytest.raises(InputError, match="unknown velocity-mode rule"):
        SimulatedRobot(arm, rules={"timeot": 0.2})
    with pytest.raises(InputError, match="timeout"):
        VelocityRules(timeout=0.0)
    with pytest.raises(InputError, match="Panda stops an arm"):
        robot.step(0.06)
    assert SimulatedBaxter().rules == BAXTER_RULES and BAXTER_RULES.timeout == 0.2
    assert SimulatedBaxter(timeout=0.3).rules.robot == "Baxter"


# ---------------------------------------------------------------------------- track and [robot]
def _line(name: str, **robot: str) -> dict:
    return {
        "robot": {"name": name, **robot},
        "run": {"name": f"{name}_line", "dt": 0.01},
        "trajectory": {"kind": "line", "axis": "y", "speed": 0.05, "duration": 1.0},
        "controller": {"k1": 1.0, "objective": "manipulability"},
    }


@pytest.mark.parametrize("name", ["panda", "iiwa14"])
def test_track_a_line_on_a_urdf_arm(name: str) -> None:
    cfg = validate(_line(name))
    arm = config_arm(cfg)
    assert arm.robot == name and arm_key(cfg) == name
    res = run_config(cfg)
    assert res.ok, res.reason
    assert res.max_position_error < 1e-3  # m
    assert np.all(res.q >= arm.lower) and np.all(res.q <= arm.upper)
    assert np.all(np.abs(res.qdot) <= arm.velocity_limits * (1 + 1e-12))
    assert res.meta["arm"]["robot"] == name
    assert br.robots.from_description(res.meta["arm"]).joint_names == arm.joint_names


def test_robot_toml_table(tmp_path: Path) -> None:
    p = tmp_path / "panda.toml"
    p.write_text('[robot]\nname = "panda"\ntool = "flange"\n[trajectory]\nduration = 1.0\n')
    cfg = load_toml(p)
    arm = config_arm(cfg)
    assert arm.robot == "panda" and arm.tool == "flange"
    assert cfg["run"]["q0"] == "ready"  # Baxter's default pose replaced by the arm's own
    urdf = br.robots.builtin.urdf_path("iiwa14")
    q = tmp_path / "urdf.toml"
    q.write_text(f'[robot]\nurdf = "{urdf.as_posix()}"\nbase = "base_link"\ntip = "tool0"\n')
    arm = config_arm(load_toml(q))
    assert arm.n == 7 and arm.capsules is None and arm.joint_names == br.robots.load("iiwa14").joint_names
    assert validate({})["run"]["arm"] == "left" and "robot" not in validate({})  # Baxter as before


@pytest.mark.parametrize(
    "extra",
    [{"obstacle": {"center": [0.5, 0.2, 0.3]}}, {"controller": {"resolver": "qp", "objective": "none"}}],
)
def test_avoidance_needs_capsules(extra: dict) -> None:
    """A URDF arm has no capsule model: avoidance is refused; a built-in arm has its own and runs."""
    urdf = br.robots.builtin.urdf_path("iiwa14")
    data = {"robot": {"urdf": str(urdf), "base": "base_link", "tip": "tool0"}, **extra}
    with pytest.raises(ConfigError, match="collision capsules"):
        validate(data)
    validate({"robot": {"name": "iiwa14"}, **extra})


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"second_arm": {"task": "hold"}}, "two-arm robot"),
        ({"run": {"arm": "right"}}, "one arm"),
        ({"run": {"tool": "gripper"}}, "[robot].tool"),
        ({"robot": {"name": "panda", "tool": "nope"}}, "[robot]"),
        ({"robot": {"name": "panda", "base": "panda_link0"}}, "go with [robot].urdf"),
        ({"robot": {"urdf": "x.urdf", "base": "a"}}, "needs [robot].base and [robot].tip"),
        ({"robot": {"name": "iiwa14", "urdf": "x.urdf", "base": "a", "tip": "b"}}, "exclude each other"),
        ({"robot": {"urdf": "missing.urdf", "base": "a", "tip": "b"}}, "[robot]: "),
    ],
)
def test_robot_refusals(extra: dict, message: str) -> None:
    data = {"robot": {"name": "panda"}, **{t: dict(k) for t, k in extra.items() if t != "robot"}}
    if "robot" in extra:
        data["robot"] = extra["robot"] if "urdf" in extra["robot"] else {**data["robot"], **extra["robot"]}
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        validate(data)


def test_non_baxter_backends_refused_before_any_work() -> None:
    with pytest.raises(ConfigError, match="runs Baxter only"):
        run_config(_line("panda"), backend="ros")


def test_cli_track_robot_and_refusals(tmp_path: Path) -> None:
    out = tmp_path / "t"
    r = _cli(
        "track", "--robot", "panda", "--duration", "0.5", "--speed", "0.05", "--no-figures", "--out", str(out)
    )
    assert r.exit_code == 0, r.output
    meta = json.loads((out / "run" / "meta.json").read_text())
    assert meta["arm"]["robot"] == "panda" and meta["joint_names"][0] == "panda_joint1"
    for args in (["--backend", "ros", "--dry-run"],):  # (--backend mujoco runs any arm: test_mujoco_arms)
        bad = _cli("track", "--robot", "panda", *args, "--out", str(tmp_path / "no"))
        assert bad.exit_code == 2, bad.output
        assert "runs Baxter only" in bad.output and len(bad.output.strip().splitlines()) == 1
    toml = tmp_path / "ob.toml"
    urdf = br.robots.builtin.urdf_path("iiwa14").as_posix()  # a URDF arm: no capsule model
    toml.write_text(
        f'[robot]\nurdf = "{urdf}"\nbase = "base_link"\ntip = "tool0"\n[obstacle]\ncenter = [0.5, 0.2, 0.3]\n'
    )
    bad = _cli("track", "-c", str(toml), "--out", str(tmp_path / "no"))
    assert bad.exit_code == 2 and "collision capsules" in bad.output
    assert not (tmp_path / "no").exists()  # refused before any work

    # the report of that run, data only: the arm rebuilt from its description, drawn from its capsules
    from baxter_redundancy.report.data import run_data
    from baxter_redundancy.report.folders import read_run_folder

    frames = read_run_folder(out / "run")
    d = run_data(frames)
    arm = br.panda.arm()
    assert len(d["arms"]) == 1 and d["arms"][0]["side"] == "panda" and d["scene"] == []
    a, b = np.array(d["arms"][0]["a"]), np.array(d["arms"][0]["b"])
    caps = link_capsules(arm, frames.q[-1], frame="body")
    assert a.shape[1:] == (arm.capsules.K, 3) and d["arms"][0]["names"] == list(arm.capsules.names)
    assert np.abs(b[-1] - caps.b).max() <= 1e-4 and np.abs(a[-1] - caps.a).max() <= 1e-4  # 4 decimals

"""The thesis experiments re-posed for every built-in one-arm robot (experiments/arm_demo.py).

Each arm's line and ball are found by computation; these tests run the configs found and check what
the demo claims: uncontrolled, w falls by at least a quarter along a tracked line and every k1 > 0
keeps the minimum of w at least 5 % higher; the uncontrolled obstacle run enters the ball beside the
elbow while the taught run stays clear with a path error of the uncontrolled run's size.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.experiments import arm_demo, thesis
from baxter_redundancy.experiments.runner import run_config, teach_from

ARMS = arm_demo.ROBOTS


@pytest.mark.parametrize("robot", ARMS)
def test_singularity_line_every_k1_keeps_w_higher(robot: str) -> None:
    cfgs = arm_demo.singularity_configs(robot)
    assert [c["controller"]["k1"] for c in cfgs] == list(thesis.SINGULARITY_K1)
    assert all(c["robot"]["name"] == robot and c["controller"]["objective"] == "manipulability" for c in cfgs)
    runs = [run_config(c) for c in cfgs]
    plain = runs[0]
    assert all(r.ok for r in runs), [(r.name, r.reason) for r in runs]
    assert plain.min_w <= (1.0 - arm_demo.MIN_FALL) * plain.w[0]  # the uncontrolled arm nears a singularity
    for r in runs[1:]:
        assert r.min_w >= 1.05 * plain.min_w, (r.name, r.min_w / plain.min_w)
    # the end pose is reachable within the limits (the uncontrolled run's last posture is there)
    arm = arm_demo._arm(robot)
    T = arm.fk(plain.q[-1])
    assert np.linalg.norm(T[:3, 3] - plain.T_des[-1, :3, 3]) < cfgs[0]["run"]["position_tolerance_m"]
    assert np.all(plain.q >= arm.lower) and np.all(plain.q <= arm.upper)


def test_quick_singularity_configs_are_three_of_the_five() -> None:
    quick = arm_demo.singularity_configs("panda", quick=True)
    full = arm_demo.singularity_configs("panda")
    assert [c["controller"]["k1"] for c in quick] == list(thesis.SINGULARITY_K1_QUICK)
    by_k = {c["controller"]["k1"]: c for c in full}
    for c in quick:
        assert c == by_k[c["controller"]["k1"]]


@pytest.mark.parametrize("robot", ARMS)
def test_obstacle_beside_the_elbow_plain_touches_taught_clears(robot: str) -> None:
    ((plain_cfg, ctl_cfg),) = arm_demo.obstacle_configs(robot)
    arm = arm_demo._arm(robot)
    assert ctl_cfg["controller"]["teach"] and ctl_cfg["controller"]["objective"] == "posture"
    assert ctl_cfg["controller"]["teach_clearance"] == 0.12  # Baxter's scenarios'
    plain = run_config(plain_cfg)
    taught = teach_from(plain, arm, ctl_cfg)
    ctl = run_config(ctl_cfg, theta_r=taught["theta_r"])
    assert plain.min_obstacle_distance < -0.01  # about -2 cm
    assert ctl.min_obstacle_distance > 0.005
    assert ctl.ok and plain.ok
    assert ctl.max_position_error <= 2.0 * plain.max_position_error + 1e-4
    # the ball is beside the arm, not on the tool's path
    ob = plain_cfg["obstacle"]
    path = plain.T_des[:, :3, 3] @ arm.T_body_base[:3, :3].T + arm.T_body_base[:3, 3]
    assert np.min(np.linalg.norm(path - np.array(ob["center"]), axis=1)) - ob["radius"] >= 0.05


def test_run_arm_demo_writes_a_run_folder(tmp_path) -> None:
    out = tmp_path / "panda_demo"
    seen: set[str] = set()
    entries = arm_demo.run_arm_demo("panda", out, quick=True, progress=lambda n, k, m: seen.add(n))
    names = arm_demo.planned_runs("panda", quick=True)
    assert [e["name"] for e in entries] == names
    assert seen == set(names)
    summary = json.loads((out / "summary.json").read_text())
    assert [e["name"] for e in summary] == names
    for n in names:
        assert (out / n / "timeseries.csv").is_file() and (out / n / "meta.json").is_file()
    exp = json.loads((out / "experiment.json").read_text())
    assert exp["robot"] == "panda"
    sing = exp["experiments"]["singularity_avoidance"]
    assert sing["w_fall_uncontrolled"] >= arm_demo.MIN_FALL
    for fig in ("singularity_w", "singularity_path", "obstacle_panda_distance", "obstacle_panda_3d"):
        assert (out / "figures" / f"{fig}.png").is_file(), fig
    d = {e["name"]: e["min_obstacle_distance_m"] for e in entries if e["min_obstacle_distance_m"] is not None}
    assert d["obstacle_panda_k1_0"] < 0 < d["obstacle_panda_k1_1"]


def test_unknown_robot_is_refused() -> None:
    with pytest.raises(ConfigError, match="baxter"):
        arm_demo.singularity_configs("baxter")


def test_cli_demo_robot_runs_the_arm_demo_and_refuses_baxter_only_options(tmp_path) -> None:
    import json

    from tests._cli import cli, one_error_line

    r = cli("demo", "--robot", "sawyer", "--quick", "--no-figures", "--no-show", "--out", str(tmp_path / "d"))
    assert r.exit_code == 0, r.output
    names = [e["name"] for e in json.loads((tmp_path / "d" / "summary.json").read_text())]
    assert names == arm_demo.planned_runs("sawyer", quick=True)
    for bad in (["--all"], ["--backend", "mujoco"], ["--report"]):
        line = one_error_line(cli("demo", "--robot", "panda", *bad, "--out", str(tmp_path / "x")))
        assert "demo --robot runs on the kinematic backend" in line
    assert "--robot 'ur5' is unknown" in one_error_line(
        cli("demo", "--robot", "ur5", "--out", str(tmp_path / "y"))
    )
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()

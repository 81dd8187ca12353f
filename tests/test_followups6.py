"""Follow-ups of the fifth adversarial pass: messages that named Baxter for every arm, a short list of
joint names in the public command check, and ``python -m baxter_redundancy``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from baxter_redundancy.errors import BaxterRedundancyError
from baxter_redundancy.robots.velocity_mode import check_command


def test_dt_rule_names_the_velocity_mode_not_baxter_for_another_arm() -> None:
    from baxter_redundancy.control import Controller
    from baxter_redundancy.robots import load

    arm = load("panda")
    with pytest.raises(BaxterRedundancyError) as e:
        Controller(arm, dt=0.25)
    msg = str(e.value)
    assert "0.2 s command timeout" in msg and "Baxter" not in msg


def test_check_command_with_fewer_names_than_joints_names_the_rest_by_index() -> None:
    q = np.zeros(7)
    args = (0.01, -np.ones(7), np.ones(7), np.ones(7))
    first = check_command(q, [np.nan] + [0.0] * 6, *args, joint_names=["s0"])
    last = check_command(q, [0.0] * 6 + [np.nan], *args, joint_names=["s0"])
    assert not first.accepted and first.joint == 0 and first.reason.startswith("s0 ")
    assert not last.accepted and last.joint == 6 and last.reason.startswith("joint 6 ")
    assert np.array_equal(last.command, np.zeros(7))


def test_python_dash_m_runs_the_command() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "baxter_redundancy", "--help"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    assert "demo" in r.stdout and "track" in r.stdout


def test_a_urdf_arm_is_not_rebuilt_from_a_file_that_changed(tmp_path) -> None:
    """The description records the chain's digest: a run's arm is rebuilt as it was, or refused."""
    import json
    import re

    import baxter_redundancy as br
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.robots.builtin import urdf_text

    text = urdf_text("xarm7")
    f = tmp_path / "x.urdf"
    f.write_text(text, encoding="utf-8")
    arm = br.Arm.from_urdf(f, "link_base", "link7", name="mine")
    d = json.loads(json.dumps(arm.describe()))
    f.write_text(text + "\n<!-- a comment -->\n", encoding="utf-8")  # the chain is the same: rebuilt
    again = br.robots.from_description(d)
    assert np.array_equal(again.chain.table, arm.chain.table)
    # joint3's origin moved by 1 mm: refused, naming the file
    m = re.search(r'<joint name="joint3" type="revolute">.*?<origin xyz="([^"]+)"', text, re.S)
    assert m is not None
    x, y, z = (float(v) for v in m.group(1).split())
    f.write_text(
        text.replace(m.group(0), m.group(0).replace(m.group(1), f"{x + 0.001} {y} {z}")), encoding="utf-8"
    )
    with pytest.raises(InputError, match="changed since arm 'mine' was described"):
        br.robots.from_description(d)


def test_the_avoidance_benchmarks_default_model_sees_the_own_links() -> None:
    """``qp-default`` / ``qp-clearance-default`` of bench_avoidance: the same spheres plus the arm's own
    links (Panda: no body), where the table's model has the spheres alone."""
    from baxter_redundancy.experiments import avoidance as A
    from baxter_redundancy.robots import load

    arm = load("panda")
    scene = A.generate_scenes(1, seed=0, arm=arm)[0]
    spheres, full = A.proximity_model(arm, scene), A.default_model(arm, scene)
    q = arm.poses["ready"]
    d_s, d_f = spheres.compute(q), full.compute(q)
    assert len(d_f.d) > len(d_s.d) > 0
    assert set(np.unique(d_s.kind)) < set(np.unique(d_f.kind))  # the own-link pairs' kind is new


def test_a_robot_table_whose_urdf_cannot_be_read_names_the_experiment_file(tmp_path) -> None:
    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.experiments.config import load_toml

    f = tmp_path / "mine.toml"
    f.write_text('[robot]\nurdf = "missing.urdf"\nbase = "a"\ntip = "b"\n', encoding="utf-8")
    with pytest.raises(ConfigError) as e:
        load_toml(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}: [robot]: cannot read URDF") and "\n" not in msg

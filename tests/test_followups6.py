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

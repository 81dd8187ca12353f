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

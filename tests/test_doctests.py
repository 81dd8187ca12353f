"""Run the worked examples in the docstrings of the installed package."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "baxter_redundancy",
    "baxter_redundancy.robots.baxter",
    "baxter_redundancy.robots.builtin",
    "baxter_redundancy.robots.urdf",
    "baxter_redundancy.robots.panda",
    "baxter_redundancy.robots.iiwa14",
    "baxter_redundancy.robots.xarm7",
    "baxter_redundancy.robots.sawyer",
    "baxter_redundancy.kinematics.chain",
    "baxter_redundancy.kinematics.manipulability",
    "baxter_redundancy.testing",
    "baxter_redundancy.geometry",
    "baxter_redundancy.geometry.shapes",
    "baxter_redundancy.geometry.scene",
    "baxter_redundancy.geometry.body",
    "baxter_redundancy.geometry.distance",
    "baxter_redundancy.geometry.proximity",
    "baxter_redundancy.robots.velocity_mode",
    "baxter_redundancy.sim.velocity_mode",
    "baxter_redundancy.mujoco.baxter",
    "baxter_redundancy.mujoco.robot",
    "baxter_redundancy.mujoco.torque",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0

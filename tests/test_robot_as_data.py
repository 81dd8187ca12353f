"""The robot as data (issue 19): Baxter is one description (``robots/baxter/``) and nothing outside
``robots/`` names Baxter's numbers; every consumer reads them from the arm or robot description."""

from __future__ import annotations

import ast
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from baxter_redundancy.robots import baxter, description
from baxter_redundancy.robots.baxter import data

SRC = Path(__file__).resolve().parents[1] / "src" / "baxter_redundancy"
OUTSIDE = sorted(p for p in SRC.rglob("*.py") if "robots" not in p.relative_to(SRC).parts[:1])

# Names spelled BAXTER_* that may appear outside robots/, each for a reason that is not a number of the
# robot's description:
ALLOWED_BAXTER_NAMES = {
    # sim's velocity-mode rules object, built from robots.baxter.ROBOT (command_timeout, timeout_source);
    # exported by sim and used by mujoco/baxter.py, Baxter's MuJoCo subclass.
    "BAXTER_RULES": {"sim/__init__.py", "sim/baxter.py", "mujoco/baxter.py"},
    # the names of baxter_core_msgs' messages and services the ROS backend carries (Baxter's protocol).
    "BAXTER_MSGS": {"ros/msgs.py"},
    "BAXTER_SRVS": {"ros/msgs.py"},
    # environment variables (their names, not numbers)
    "BAXTER_ROS_DIST_PACKAGES": {"ros/_debian.py"},
    "BAXTER_REDUNDANCY_PREWARM": {"experiments/demo.py"},
}
DATA_MODULES = {"baxter_redundancy.robots.baxter_data", "baxter_redundancy.robots.baxter.data"}
# Baxter's numbers: the constants of its data module. robots.baxter's own names (SIDES, TOOLS, the pose
# names POSES, SOURCE, ROBOT) are its description's API.
DATA_NAMES = {n for n in vars(data) if n[:1].isupper()} - {"SIDES", "TOOLS", "POSES", "SOURCE", "ROBOT"}


def _rel(p: Path) -> str:
    return p.relative_to(SRC).as_posix()


def test_the_scan_sees_the_consumers() -> None:
    """The scan covers the modules that used to import Baxter's numbers (a wrong root would pass vacuously)."""
    names = {_rel(p) for p in OUTSIDE}
    assert {
        "control/params.py",
        "geometry/body.py",
        "sim/baxter.py",
        "mujoco/model.py",
        "ros/node.py",
    } <= names
    assert not any(n.startswith("robots/") for n in names)


def test_nothing_outside_robots_imports_baxters_data() -> None:
    bad = []
    for p in OUTSIDE:
        tree = ast.parse(p.read_text("utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                bad += [f"{_rel(p)}: import {a.name}" for a in node.names if a.name in DATA_MODULES]
            elif isinstance(node, ast.ImportFrom) and node.module:
                mod = node.module
                for a in node.names:
                    if mod in DATA_MODULES or f"{mod}.{a.name}" in DATA_MODULES:
                        bad.append(f"{_rel(p)}: from {mod} import {a.name}")
                    elif mod.startswith("baxter_redundancy.robots") and a.name in DATA_NAMES:
                        bad.append(f"{_rel(p)}: from {mod} import {a.name} (a number of Baxter's data)")
                    elif mod.startswith("baxter_redundancy.robots") and a.name.startswith("BAXTER_"):
                        bad.append(f"{_rel(p)}: from {mod} import {a.name}")
        text = p.read_text("utf-8")
        bad += [f"{_rel(p)}: names baxter_data" for _ in re.finditer(r"\bbaxter_data\b", text)]
        # code that reads the data module through robots.baxter (a docstring naming the module is fine)
        reads = re.finditer(r"(?<!robots\.)\b_?baxter\.data\b", text)
        bad += [f"{_rel(p)}: reads baxter.data ({m.group(0)})" for m in reads]
    assert bad == []


def test_baxter_names_outside_robots_are_the_allowed_ones() -> None:
    seen: dict[str, set[str]] = {}
    for p in OUTSIDE:
        for m in re.finditer(r"\bBAXTER_[A-Z][A-Z0-9_]*", p.read_text("utf-8")):
            seen.setdefault(m.group(0), set()).add(_rel(p))
    extra = {n: sorted(f) for n, f in seen.items() if not f <= ALLOWED_BAXTER_NAMES.get(n, set())}
    assert extra == {}
    assert "BAXTER_RULES" in seen  # the scan found what it allows


def test_the_old_import_path_warns_and_re_exports() -> None:
    import importlib
    import sys

    sys.modules.pop("baxter_redundancy.robots.baxter_data", None)
    with pytest.warns(DeprecationWarning, match=r"robots\.baxter\.data"):
        old = importlib.import_module("baxter_redundancy.robots.baxter_data")
    assert old.L0 is data.L0 and old.LINK_INERTIALS is data.LINK_INERTIALS
    assert old.inertia_box is data.inertia_box and "COMMAND_TIMEOUT" in dir(old)
    with pytest.raises(AttributeError, match="nope"):
        _ = old.nope


def test_baxters_description_carries_its_numbers() -> None:
    r = description.robot("baxter")
    assert r is baxter.ROBOT and r.arms == ("left", "right")
    assert r.command_timeout == data.COMMAND_TIMEOUT == 0.2
    assert r.body_names == data.BODY_NAMES
    for s in r.body:
        if s.kind == "box":
            assert (s.center, s.size) == tuple(tuple(map(float, v)) for v in data.BODY_BOXES[s.name])
        else:
            assert (s.center, s.size) == (data.BODY_SPHERES[s.name][0], (data.BODY_SPHERES[s.name][1],))
        assert s.source
    assert r.poses["thesis_start"] == data.POSES["thesis_start"]
    np.testing.assert_array_equal(r.mount_in_base, -np.asarray(data.S0_ORIGIN_XYZ))


def test_consumers_read_the_description() -> None:
    from baxter_redundancy.control import params
    from baxter_redundancy.geometry import BODY_NAMES, body_obstacles, scenarios
    from baxter_redundancy.sim import BAXTER_RULES, COMMAND_TIMEOUT

    assert COMMAND_TIMEOUT == params.COMMAND_TIMEOUT == baxter.ROBOT.command_timeout
    assert BAXTER_RULES.timeout == baxter.ROBOT.command_timeout
    assert BAXTER_RULES.source == baxter.ROBOT.timeout_source
    assert BODY_NAMES == baxter.ROBOT.body_names == tuple(o.name for o in body_obstacles())
    assert scenarios.THESIS_START == data.POSES["thesis_start"]
    assert body_obstacles("panda") == () and body_obstacles("my_urdf_arm") == ()


def test_a_body_shape_is_checked() -> None:
    from baxter_redundancy.errors import InputError

    with pytest.raises(InputError, match="kind"):
        description.BodyShape("x", "cone", (0, 0, 0), (1,))
    with pytest.raises(InputError, match="size"):
        description.BodyShape("x", "box", (0, 0, 0), (1, 1))
    with pytest.raises(InputError, match="> 0"):
        description.BodyShape("x", "sphere", (0, 0, 0), (-1,))
    with pytest.raises(InputError, match="string"):
        description.robot(3)  # type: ignore[arg-type]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert description.BodyShape("x", "sphere", (0, 0, 0), (0.5,)).size == (0.5,)

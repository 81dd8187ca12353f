"""``--viewer`` on a real X display: Xvfb (Debian's ``xvfb``, installed by ``.ci/run``), started by the
test on a free display number and ended by it, drives MuJoCo's passive viewer (GLFW) during a run."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from tests._cli import xvfb as xvfb_display

import baxter_redundancy as br

XVFB = shutil.which("Xvfb")
pytestmark = [
    pytest.mark.skipif(XVFB is None, reason="Xvfb not found (Debian package xvfb)"),
    pytest.mark.integration,
]
SRC = str(Path(br.__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def display() -> Iterator[str]:
    """A fresh Xvfb on a display number it picks itself (``-displayfd``), without TCP."""
    assert XVFB is not None
    with xvfb_display(XVFB) as number:
        yield number


def _env(display: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    if display is not None:
        env["DISPLAY"] = display
    return env


def test_viewer_opens_follows_the_run_and_closes(display: str) -> None:
    code = """
import numpy as np
from baxter_redundancy.mujoco import MujocoBaxter
robot = MujocoBaxter(viewer=True)
v = robot._viewer
assert v is not None and v.is_running()
q0 = robot.positions("left").copy()
for _ in range(50):
    robot.command_velocity("left", np.full(7, 0.2), 0.01)
    robot.step(0.01)
assert v.is_running()  # synced after every step, still open
robot.close()
assert not v.is_running()
print(float(np.abs(robot.positions("left") - q0).max()))
"""
    res = subprocess.run(
        [sys.executable, "-c", code], env=_env(display), capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert float(res.stdout) > 0.05  # 0.2 rad/s for 0.5 s, less the servo's start


def test_cli_track_with_viewer_gives_the_same_run(display: str, tmp_path: Path) -> None:
    def track(out: Path, *extra: str, disp: str | None) -> dict:
        args = ["track", "--out", str(out), "--duration", "0.5", "--no-figures", "--backend", "mujoco"]
        res = subprocess.run(
            [sys.executable, "-m", "baxter_redundancy.cli", *args, *extra],
            env=_env(disp),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert res.returncode == 0, res.stdout + res.stderr
        (entry,) = json.loads((out / "summary.json").read_text())
        return entry

    with_viewer = track(tmp_path / "v", "--viewer", disp=display)
    without = track(tmp_path / "n", disp=None)
    assert with_viewer["max_path_error_m"] < 2e-3
    # the viewer only shows the run: the physics and the numbers are the same
    for key in ("max_path_error_m", "max_orientation_error_rad", "min_w", "events", "ok"):
        assert with_viewer[key] == without[key], key


def test_viewer_without_display_is_a_one_line_error(tmp_path: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "baxter_redundancy.cli", "track", "--out", str(tmp_path / "x"), "--backend"]
        + ["mujoco", "--viewer", "--duration", "0.5", "--no-figures"],
        env=_env(None),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 2
    assert "--viewer needs a display" in res.stdout + res.stderr
    assert not (tmp_path / "x").exists()

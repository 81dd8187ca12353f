"""Adversarial pass 6b (safety and robustness: the command check, the disk, bad input): each test failed
before its fix."""

from __future__ import annotations

import numpy as np
import pytest

from baxter_redundancy.errors import InputError


def test_a_torque_command_ends_at_its_timeout_within_a_long_step() -> None:
    """``TorqueDrive.step(0.15)`` twice after one 2 N m command on s0 (timeout 0.2 s): the timeout was
    applied only at the start of each step, so the torque ran on until t = 0.3 s (the second step ran
    whole at 2 N m) and the ``timeout`` event said 0.3 s. It ends at 0.2 s."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    tau = np.zeros(7)
    tau[0] = 2.0
    assert drive.command("left", tau)
    drive.step(0.15)
    assert drive.active("left")
    drive.step(0.15)
    assert not drive.active("left")
    assert float(drive.torque("left")[0]) == 0.0
    (t_out,) = [e.t for e in robot.events if e.kind == "timeout" and e.t < 0.3]
    assert t_out == pytest.approx(0.2, abs=1.5e-3)


@pytest.mark.parametrize("dt", [float("nan"), float("inf"), "0.01", None])
def test_torque_drive_step_refuses_a_dt_that_is_not_seconds(dt: object) -> None:
    """``TorqueDrive.step(nan)`` raised ValueError ('cannot convert float NaN to integer'), inf an
    OverflowError, a string a TypeError: each is the package's InputError naming dt."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    drive = TorqueDrive(MujocoBaxter())
    drive.command("left", np.zeros(7))
    with pytest.raises(InputError, match="dt"):
        drive.step(dt)  # type: ignore[arg-type]

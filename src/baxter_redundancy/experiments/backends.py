"""Where a run's robot is created: one factory for every backend (``--backend`` of ``demo`` and ``track``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.robots.robot import Robot

__all__ = ["BACKENDS", "make_robot"]

BACKENDS = ("kinematic", "mujoco")  # the kinematic SimulatedBaxter stays the default


def make_robot(
    backend: str,
    q0: Mapping[str, NDArray[np.float64]],
    *,
    spheres: Sequence[tuple[Sequence[float], float]] = (),
    scene: Any = None,
    video: str | Path | None = None,
    viewer: bool = False,
) -> Robot:
    """The robot of a run.

    Args:
        backend: ``"kinematic"`` (:class:`~baxter_redundancy.sim.SimulatedBaxter`, ideal velocity
            tracking) or ``"mujoco"`` (:class:`~baxter_redundancy.mujoco.MujocoBaxter`, physics).
        q0: start angles per arm (rad).
        spheres: obstacles ``(center in {B} (m), radius (m))`` (the MuJoCo backend puts them in
            its model; the kinematic one has no contacts).
        scene: a :class:`~baxter_redundancy.geometry.Scene` of obstacles (mujoco: in its model).
        video: an MP4 to record (mujoco only). viewer: open the live viewer (mujoco only).

    Raises:
        ConfigError: an unknown backend, or video/viewer asked of the kinematic backend.
    """
    if backend == "kinematic":
        if video is not None or viewer:
            raise ConfigError(
                "--video and --viewer need --backend mujoco (the kinematic backend renders nothing)"
            )
        from baxter_redundancy.sim import SimulatedBaxter

        return SimulatedBaxter(q0)
    if backend == "mujoco":
        from baxter_redundancy.mujoco import MujocoBaxter

        return MujocoBaxter(
            q0, spheres=[(tuple(c), float(r)) for c, r in spheres], video=video, viewer=viewer
        )
    raise ConfigError(f"--backend {backend!r} is unknown; expected one of {', '.join(BACKENDS)}")


def close_robot(robot: Any) -> None:
    """Finish what the robot writes (a video) and close its viewer, if it has them."""
    close = getattr(robot, "close", None)
    if close is not None:
        close()

"""Baxter in the MuJoCo physics engine, in joint-velocity mode: :class:`MujocoBaxter`.

:class:`~baxter_redundancy.mujoco.robot.MujocoRobot` with Baxter's two arms (named ``"left"`` and
``"right"``), its body shapes and its velocity-mode rules (the 0.2 s command timeout of
:data:`~baxter_redundancy.sim.baxter.BAXTER_RULES`); the model is Baxter's of :mod:`.model`.

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.mujoco import MujocoBaxter
    >>> robot = MujocoBaxter()
    >>> robot.command_velocity("left", np.full(7, 0.1))
    True
    >>> for _ in range(30):
    ...     robot.step(0.01)
    >>> [e.kind for e in robot.events]
    ['velocity_mode', 'timeout']
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from numpy.typing import ArrayLike

from baxter_redundancy.errors import InputError
from baxter_redundancy.mujoco.model import TIMESTEP, Servo, Sphere
from baxter_redundancy.mujoco.robot import SERVO_MARGIN, Contact, MujocoRobot, StartContactError
from baxter_redundancy.robots import baxter as _baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.sim import baxter as _sim_baxter

__all__ = ["SERVO_MARGIN", "Contact", "MujocoBaxter", "StartContactError"]


class MujocoBaxter(MujocoRobot):
    """Both arms of a Baxter in the MuJoCo physics engine, in joint-velocity mode.

    Args:
        q0: initial joint angles per arm (default: the ``neutral`` pose); within the limits.
        arms: the Arm models (default: both of Baxter's, hand tool); names ``"left"``/``"right"``.
        body: Baxter's body shapes (torso, upper torso, head, pedestal) in the model.
        timeout: the command timeout (s), 0.2 on the real robot.
        spheres: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        scene: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        servo: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        timestep: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        horizon: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        video: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        video_fps: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        viewer: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        servo_margin: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.
        allow_start_contact: as for :class:`~baxter_redundancy.mujoco.robot.MujocoRobot`.

    Raises:
        InputError: an unknown arm, bad obstacles, a bad timeout, horizon, timestep or servo
            margin, or a q0 that is not 7 real numbers.
        JointLimitError: a start posture outside the limits.
        StartContactError: an arm starts in contact (unless ``allow_start_contact``); the
            message names the two parts and the depth.
    """

    def __init__(
        self,
        q0: Mapping[str, ArrayLike] | None = None,
        arms: Mapping[str, Arm] | None = None,
        spheres: Sequence[Sphere | tuple] = (),
        *,
        scene: Any = None,
        body: bool = True,
        servo: Servo | None = None,
        timestep: float = TIMESTEP,
        horizon: float | None = None,
        timeout: float = _sim_baxter.COMMAND_TIMEOUT,
        video: str | Path | None = None,
        video_fps: float = 30.0,
        viewer: bool = False,
        servo_margin: float = SERVO_MARGIN,
        allow_start_contact: bool = False,
    ) -> None:
        models = dict(arms) if arms is not None else {s: _baxter.arm(s) for s in _baxter.SIDES}
        for name in models:
            if name not in _baxter.SIDES:
                raise InputError(f"unknown arm {name!r}; expected 'left' and/or 'right'")
        q0 = dict(q0 or {})
        unknown = set(q0) - set(models)
        if unknown:
            raise InputError(f"unknown arm(s) {sorted(unknown)}; expected {sorted(models)}")
        q0 = {n: q0[n] if n in q0 else a.pose("neutral") for n, a in models.items()}
        super().__init__(
            models,
            q0,
            spheres,
            scene=scene,
            body=body,
            servo=servo,
            timestep=timestep,
            horizon=horizon,
            rules=_sim_baxter.BAXTER_RULES,
            timeout=timeout,
            video=video,
            video_fps=video_fps,
            viewer=viewer,
            servo_margin=servo_margin,
            allow_start_contact=allow_start_contact,
        )

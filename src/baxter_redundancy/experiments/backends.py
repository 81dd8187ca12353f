"""The robot a run drives: one factory for every backend (``--backend`` of ``track`` and ``demo``).

* ``kinematic`` (default): :class:`~baxter_redundancy.sim.SimulatedBaxter`, in process, ideal
  velocity tracking.
* ``mujoco``: :class:`~baxter_redundancy.mujoco.MujocoBaxter` (another robot's arm:
  :class:`~baxter_redundancy.mujoco.MujocoRobot`, its model built from its description), physics;
  options ``video`` (an MP4 path) and ``viewer`` (the live viewer); the scene's spheres go into its model.
* ``ros``: :class:`~baxter_redundancy.ros.BaxterROS` on Baxter's topics (a real Baxter, or
  ``baxter-redundancy sim-node``), over rospy on the master ``master_uri``; with ``dry_run`` nothing is
  sent: the messages go to ``on_message`` and an in-process simulated Baxter answers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import AbstractContextManager, contextmanager, nullcontext
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Robot
from baxter_redundancy.sim import SimulatedBaxter, SimulatedRobot

__all__ = ["BACKENDS", "START_TOLERANCE", "open_robot"]

BACKENDS = ("kinematic", "mujoco", "ros")  # the kinematic SimulatedBaxter stays the default
START_TOLERANCE = 0.01  # rad: a ROS run starts only with every joint this close to the run's q0
_OPTIONS = {
    "kinematic": (),
    "mujoco": ("video", "viewer"),
    "ros": ("master_uri", "dry_run", "on_message", "enable", "move_to_start", "stale_after"),
}


def open_robot(
    backend: str,
    arms: Mapping[str, Arm],
    q0: Mapping[str, NDArray[np.float64]],
    options: Mapping[str, Any] | None = None,
    *,
    spheres: Sequence[tuple[Sequence[float], float]] = (),
    scene: Any = None,
) -> AbstractContextManager[Robot]:
    """A context manager giving the robot of ``backend`` with ``arms`` (name -> model) at ``q0`` (rad).

    Options (a mapping; None values are left out): mujoco ``video`` (path of an MP4), ``viewer``
    (bool); ros ``master_uri`` (str or None: $ROS_MASTER_URI), ``dry_run`` (bool), ``on_message``
    (``f(topic, type, fields)``, dry run), ``enable`` (bool), ``move_to_start`` (bool: drive the arms
    to q0 first, else refuse to start away from it), ``stale_after`` (s: joint state older than this
    stops the run; default :data:`baxter_redundancy.ros.baxter.STALE_AFTER`). ``spheres``: obstacles ``(center in {B} (m),
    radius (m))`` and ``scene`` (a :class:`~baxter_redundancy.geometry.Scene`, moving obstacles as mocap
    bodies) for the MuJoCo model (the other backends have no contacts).

    Raises:
        ConfigError: an unknown backend, or an option the backend does not take (e.g. a video of
            the kinematic backend).
    """
    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend!r} is unknown; expected one of {', '.join(BACKENDS)}")
    opts = {k: v for k, v in dict(options or {}).items() if v is not None and v is not False}
    for key in opts:
        if key not in _OPTIONS[backend]:
            owner = next((b for b, keys in _OPTIONS.items() if key in keys), None)
            raise ConfigError(
                f"--{key.replace('_', '-')} needs --backend {owner}"
                if owner
                else f"unknown backend option {key!r}"
            )
    if any(a.robot != "baxter" for a in arms.values()):
        if backend == "ros":
            names = ", ".join(sorted({a.robot for a in arms.values()}))
            raise ConfigError(
                f"--backend ros runs Baxter only; {names} runs on --backend kinematic or mujoco"
            )
        if backend == "mujoco":
            return _mujoco(q0, spheres, scene, arms=arms, **opts)
        return nullcontext(SimulatedRobot(dict(arms), dict(q0)))
    if backend == "kinematic":
        return nullcontext(SimulatedBaxter(dict(q0)))
    if backend == "mujoco":
        return _mujoco(q0, spheres, scene, **opts)
    return _ros(arms, q0, **opts)


@contextmanager
def _mujoco(
    q0: Mapping[str, NDArray[np.float64]],
    spheres: Sequence[tuple[Sequence[float], float]],
    scene: Any = None,
    video: str | Path | None = None,
    viewer: bool = False,
    arms: Mapping[str, Arm] | None = None,
) -> Iterator[Robot]:
    """MuJoCo: Baxter's model (``arms`` None), or the model of another robot's ``arms``."""
    from baxter_redundancy.mujoco import MujocoBaxter, MujocoRobot

    balls = [(tuple(c), float(r)) for c, r in spheres]
    robot: MujocoRobot
    if arms is None:
        robot = MujocoBaxter(dict(q0), spheres=balls, scene=scene, video=video, viewer=viewer)
    else:
        robot = MujocoRobot(dict(arms), dict(q0), balls, scene=scene, video=video, viewer=viewer)
    try:
        yield robot
    finally:
        robot.close()  # finishes a video, closes the viewer


@contextmanager
def _ros(
    arms: Mapping[str, Arm],
    q0: Mapping[str, NDArray[np.float64]],
    master_uri: str | None = None,
    dry_run: bool = False,
    on_message: Callable[[str, str, dict[str, Any]], None] | None = None,
    enable: bool = False,
    move_to_start: bool = False,
    stale_after: float | None = None,
) -> Iterator[Robot]:
    from baxter_redundancy.ros import BaxterROS, DryRunTransport, RospyTransport, SimNodeCore

    if dry_run:
        transport: Any = DryRunTransport(SimNodeCore(SimulatedBaxter(dict(q0))), on_message)
    else:
        transport = RospyTransport(master_uri)
    kw = {} if stale_after is None else {"stale_after": stale_after}
    with BaxterROS(transport, dict(arms), enable=enable, own_transport=True, **kw) as robot:
        for name, qs in q0.items():
            q = robot.joint_state(name).position
            far = float(np.max(np.abs(q - qs)))
            if far > START_TOLERANCE:
                if not move_to_start:
                    raise ConfigError(
                        f"the {name} arm is {far:.3g} rad from the run's start posture (tolerance "
                        f"{START_TOLERANCE:g} rad): pass --move-to-start to drive it there first"
                    )
                robot.move_to(name, qs)
        yield robot

"""The robot a run drives: one factory for every backend (``--backend`` of ``track`` and ``demo``).

* ``kinematic`` (default): :class:`~baxter_redundancy.sim.SimulatedBaxter`, in process.
* ``ros``: :class:`~baxter_redundancy.ros.BaxterROS` on Baxter's topics (a real Baxter, or
  ``baxter-redundancy sim-node``), over rospy on the master ``master_uri``; with ``dry_run`` nothing is
  sent: the messages go to ``on_message`` and an in-process simulated Baxter answers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import AbstractContextManager, contextmanager, nullcontext
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Robot
from baxter_redundancy.sim import SimulatedBaxter

BACKENDS = ("kinematic", "ros")
START_TOLERANCE = 0.01  # rad: a ROS run starts only with every joint this close to the run's q0


def open_robot(
    backend: str, arm: Arm, q0: NDArray[np.float64], options: Mapping[str, Any] | None = None
) -> AbstractContextManager[Robot]:
    """A context manager giving the robot of ``backend`` with ``arm`` at ``q0`` (rad).

    Options of ``ros``: ``master_uri`` (str or None: $ROS_MASTER_URI), ``dry_run`` (bool),
    ``on_message`` (``f(topic, type, fields)``, dry run), ``enable`` (bool), ``move_to_start`` (bool:
    drive the arm to q0 first, else refuse to start away from it), ``stale_after`` (s, joint state older
    than this stops the run; default :data:`baxter_redundancy.ros.baxter.STALE_AFTER`).

    Raises:
        ConfigError: an unknown backend.
    """
    if backend == "kinematic":
        return nullcontext(SimulatedBaxter({arm.name: q0}))
    if backend == "ros":
        return _ros(arm, q0, **dict(options or {}))
    raise ConfigError(f"backend {backend!r} is unknown; expected one of {', '.join(BACKENDS)}")


@contextmanager
def _ros(
    arm: Arm,
    q0: NDArray[np.float64],
    master_uri: str | None = None,
    dry_run: bool = False,
    on_message: Callable[[str, str, dict[str, Any]], None] | None = None,
    enable: bool = False,
    move_to_start: bool = False,
    stale_after: float | None = None,
) -> Iterator[Robot]:
    from baxter_redundancy.ros import BaxterROS, DryRunTransport, RospyTransport, SimNodeCore

    if dry_run:
        transport: Any = DryRunTransport(SimNodeCore(SimulatedBaxter({arm.name: q0})), on_message)
    else:
        transport = RospyTransport(master_uri)
    kw = {} if stale_after is None else {"stale_after": stale_after}
    with BaxterROS(transport, {arm.name: arm}, enable=enable, own_transport=True, **kw) as robot:
        q = robot.joint_state(arm.name).position
        far = float(np.max(np.abs(q - q0)))
        if far > START_TOLERANCE:
            if not move_to_start:
                raise ConfigError(
                    f"the {arm.name} arm is {far:.3g} rad from the run's start posture (tolerance "
                    f"{START_TOLERANCE:g} rad): pass --move-to-start to drive it there first"
                )
            robot.move_to(arm.name, q0)
        yield robot

"""A simulated Baxter in joint-velocity mode, thesis §1.3.

Rules kept from the real robot's motor controller:

* **Timeout**: a command not renewed within 0.2 s (5 Hz) times the arm out: it
  leaves velocity mode and holds its current joint angles until a new command.
* **Invalid commands**: if the command would carry any joint past its limit within
  the next step, the whole command is rejected and no joint is commanded (the arm
  holds still); the rejection is recorded.
* **Speed caps**: each joint speed is capped at its maximum (Table 1.4); a capped
  command is recorded as saturated (per joint, so the direction can change: the
  controller scales uniformly before sending so that this does not happen).
* Both arms are independent: each has its own mode, timer and command.
* A step longer than the command's look-ahead horizon can carry a joint to its limit:
  the joint stops at the limit (its velocity set to 0) and a ``limit_clip`` event names
  the joint, the angle it would have reached and the limit. Nothing is clipped silently.

The joints follow the accepted command exactly over a step (ideal velocity tracking).
``joint_state(arm).velocity`` is the velocity executed over the last step (the mean of
the step: the accepted command, less where the arm timed out or a joint stopped at a
limit), not the command.

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.sim import SimulatedBaxter
    >>> robot = SimulatedBaxter()
    >>> robot.command_velocity("left", np.full(7, 0.1))
    True
    >>> for _ in range(30):
    ...     robot.step(0.01)
    >>> [e.kind for e in robot.events]
    ['velocity_mode', 'timeout']
"""

from __future__ import annotations

from collections.abc import Mapping

from numpy.typing import ArrayLike

from baxter_redundancy.errors import InputError
from baxter_redundancy.robots import baxter as _baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.sim.robot import SimulatedRobot, VelocityRules

COMMAND_TIMEOUT: float = _baxter.ROBOT.command_timeout  # type: ignore[assignment]  # s, thesis §1.3
#: Baxter's velocity-mode rules, from its description (:data:`baxter_redundancy.robots.baxter.ROBOT`).
BAXTER_RULES = VelocityRules(COMMAND_TIMEOUT, "Baxter", _baxter.ROBOT.timeout_source)


class SimulatedBaxter(SimulatedRobot):
    """Both arms of a Baxter in simulated joint-velocity mode.

    Args:
        q0: initial joint angles per arm, ``{"left": q, "right": q}`` (default: the
            ``neutral`` pose); must lie within the limits.
        arms: the Arm models (default: ``br.baxter.left_arm()`` and ``right_arm()``).
        horizon: the look-ahead (s) of the joint-limit check of a command, finite and > 0;
            None uses the duration of the last :meth:`step` (0.01 s before the first).
        timeout: the command timeout (s), 0.2 on the real robot.

    Raises:
        InputError: an unknown arm, a timeout or horizon that is not a finite real number of
            seconds > 0 (strings, booleans, complex refused), or a q0 that is not 7 real numbers.
        JointLimitError: a start posture outside the limits.
    """

    def __init__(
        self,
        q0: Mapping[str, ArrayLike] | None = None,
        arms: Mapping[str, Arm] | None = None,
        horizon: float | None = None,
        timeout: float = COMMAND_TIMEOUT,
    ) -> None:
        models = dict(arms) if arms is not None else {s: _baxter.arm(s) for s in _baxter.SIDES}
        q0 = dict(q0 or {})
        unknown = set(q0) - set(models)
        if unknown:
            raise InputError(f"unknown arm(s) {sorted(unknown)}; expected {sorted(models)}")
        q0 = {name: q0[name] if name in q0 else models[name].pose("neutral") for name in models}
        rules = (
            BAXTER_RULES
            if timeout == COMMAND_TIMEOUT
            else VelocityRules(timeout, "Baxter", BAXTER_RULES.source)
        )
        super().__init__(models, q0, rules, horizon)

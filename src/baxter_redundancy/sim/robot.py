"""A generic simulated arm (or arms) in joint-velocity mode: :class:`SimulatedRobot`.

Each arm runs the velocity-mode rules of :mod:`baxter_redundancy.robots.velocity_mode` with its own
limits and speed caps (``arm.lower``, ``arm.upper``, ``arm.velocity_limits``); what differs between
robots is given as data, a :class:`VelocityRules`:

* **Timeout**: a command not renewed within ``rules.timeout`` s times the arm out: it leaves
  velocity mode and holds its current joint angles until a new command. Without ``rules`` it is the
  robot's own, from its description (:func:`rules_of`: :attr:`RobotDescription.command_timeout
  <baxter_redundancy.robots.description.RobotDescription.command_timeout>`, Baxter's 0.2 s), or
  :data:`~baxter_redundancy.robots.description.DEFAULT_COMMAND_TIMEOUT` (0.2 s) for an arm whose
  description gives none (every URDF arm).
* **Invalid commands**: a command that would carry any joint past its limit within the next step is
  rejected whole and no joint is commanded (the arm holds still); the rejection is recorded.
* **Speed caps**: each joint speed is capped at the arm's maximum; a capped command is recorded as
  saturated.
* Each arm is independent: its own mode, timer and command.
* A step longer than the command's look-ahead can carry a joint to its limit: the joint stops
  there and a ``limit_clip`` event names it. Nothing is clipped silently.

The joints follow the accepted command exactly over a step (ideal velocity tracking).
:class:`~baxter_redundancy.sim.SimulatedBaxter` is this simulator with Baxter's two arms and rules.

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.sim import SimulatedRobot
    >>> robot = SimulatedRobot(br.panda.arm())
    >>> robot.arms
    ('panda',)
    >>> robot.command_velocity("panda", np.full(7, 0.1))
    True
    >>> for _ in range(30):
    ...     robot.step(0.01)
    >>> [e.kind for e in robot.events]
    ['velocity_mode', 'timeout']
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.robots import _command_kernels as _k
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.description import DEFAULT_COMMAND_TIMEOUT
from baxter_redundancy.robots.robot import Event, JointState, positive_real
from baxter_redundancy.robots.velocity_mode import (
    ArmMode,
    VelocityMode,
    VelocityModeRobot,
    VelocityRules,
    arm_arguments,
    rules_of,
    start_pose,
)

__all__ = ["DEFAULT_TIMEOUT", "SimulatedRobot", "VelocityRules", "rules_of", "start_pose"]

#: s: the command timeout of an arm whose robot's description gives none (see :func:`rules_of`).
DEFAULT_TIMEOUT = DEFAULT_COMMAND_TIMEOUT


class _ArmState(ArmMode):
    __slots__ = ("executed", "q", "q_view")

    def __init__(self, arm: Arm, q: NDArray[np.float64]) -> None:
        super().__init__(arm)
        self.q = q.copy()  # updated in place, never rebound
        self.q_view = self.q.view()
        self.q_view.flags.writeable = False
        self.executed = np.zeros(arm.n)  # mean velocity over the last step (rad/s)


class SimulatedRobot(VelocityModeRobot):
    """One or more arms in simulated joint-velocity mode, each with its own limits and speed caps.

    Args:
        arms: the arm, or ``{name: Arm}`` (a single arm is named by ``arm.name``).
        q0: initial joint angles: one (n,) array for a single arm, or ``{name: q}`` (default:
            :func:`start_pose`); must lie within the limits.
        rules: the velocity-mode rules (a :class:`VelocityRules` or a mapping of its fields;
            default: the robot's, from its description: :func:`rules_of`).
        horizon: the look-ahead (s) of the joint-limit check of a command, finite and > 0;
            None uses the duration of the last :meth:`step` (0.01 s before the first).

    Raises:
        InputError: an unknown arm, bad rules, a horizon that is not a finite real number of
            seconds > 0, or a q0 that is not n real numbers.
        JointLimitError: a start posture outside the limits.
    """

    executes_exactly = True  # an accepted command without an event is executed exactly (the loop's fast path)

    def __init__(
        self,
        arms: Arm | Mapping[str, Arm],
        q0: ArrayLike | Mapping[str, ArrayLike] | None = None,
        rules: VelocityRules | Mapping[str, Any] | None = None,
        horizon: float | None = None,
    ) -> None:
        given = rules
        models, start, rules = arm_arguments(arms, q0, rules)  # InputError, JointLimitError
        if given is None:  # the robot's own rules, from its description
            rules = rules_of(models)
        self.rules = rules
        self._arms: dict[str, _ArmState] = {
            name: _ArmState(model, start[name]) for name, model in models.items()
        }
        self._t = 0.0
        self._events: list[Event] = []
        self._mode = VelocityMode(rules.timeout, self._events, horizon)  # the shared rules and check

    @property
    def timeout(self) -> float:
        """The command timeout (s): the rules' (0.2 on the real Baxter)."""
        return self._mode.timeout

    @timeout.setter
    def timeout(self, value: float) -> None:
        self._mode.timeout = positive_real(value, "timeout", "s")
        self.rules = dataclasses.replace(self.rules, timeout=self._mode.timeout)

    # ---- protocol ---------------------------------------------------------------
    def joint_state(self, arm: str) -> JointState:
        """Joint angles now and the velocity executed over the last step (not the command)."""
        s = self._get(arm)
        return JointState(s.q.copy(), s.executed.copy(), self._t)

    def joint_positions(self, arm: str) -> NDArray[np.float64]:
        """Current joint angles (n,) (rad): a live read-only view (no copy: the fast path)."""
        return self._get(arm).q_view

    def positions(self, arm: str) -> NDArray[np.float64]:
        """Current joint angles (n,) (rad): a live read-only view (as :meth:`joint_positions`)."""
        return self._get(arm).q_view

    def command_velocity(self, arm: str, qdot: ArrayLike, horizon: float | None = None) -> bool:
        """Send a joint-velocity command; False (and a ``rejected`` event) if invalid.

        A command is invalid when not finite, of the wrong shape, or when it would carry
        a joint past its limit within ``horizon`` s (default: the robot's horizon, else
        the last step's dt). An invalid command commands no joint: the arm holds still.

        Raises:
            InputError: ``qdot`` not real numbers (a string, a boolean, a complex value: numpy
                would drop an imaginary part with only a warning), or an invalid ``horizon``.
        """
        s = self._get(arm)
        return self._mode.command(s, arm, s.q, qdot, horizon, self._t)

    def step(self, dt: float) -> None:
        """Advance by ``dt`` s: integrate each arm's accepted command, apply the timeout.

        Raises:
            InputError: ``dt`` not a finite real number of seconds > 0 (strings, booleans and
                complex numbers are refused), or not below the command
                timeout (a step that long would time the arm out every time).
        """
        dt = self._mode.step_length(dt, self.rules.robot)
        t_next = self._t + dt
        for name, s in self._arms.items():
            if not s.velocity_mode:
                s.executed[:] = 0.0
                continue
            t_out = self._mode.expiry(s, t_next)
            if t_out is not None:
                # the command runs until the timeout, then the arm holds its angles
                run = max(0.0, t_out - self._t)
                self._integrate(name, s, run, dt)
                self._mode.time_out(s, name, t_out)
            else:
                self._integrate(name, s, dt, dt)  # in place; a joint reaches a limit only if dt > horizon
        self._t = t_next

    def _integrate(self, name: str, s: _ArmState, run: float, dt: float) -> None:
        j, value = _k.integrate(s.q, s.qdot, run, dt, s.lower, s.upper, s.executed)
        if j >= 0:
            lim = s.upper[j] if value > s.upper[j] else s.lower[j]
            self._events.append(
                Event(
                    self._t + run,
                    name,
                    "limit_clip",
                    j,
                    f"{s.arm.joint_names[j]} would reach {value:.6g} rad past its limit {lim:.6g} rad "
                    f"within the {run:.3g} s step (longer than the command's look-ahead): stopped at the limit",
                )
            )

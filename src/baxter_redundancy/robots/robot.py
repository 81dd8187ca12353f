"""The robot the controller talks to: a small abstract protocol.

A controller reads the joint state, sends a joint-velocity command and lets time
advance. :class:`~baxter_redundancy.sim.baxter.SimulatedBaxter` implements it with
Baxter's velocity-mode rules; a hardware adapter (e.g. over ``baxter_interface``)
can implement the same three methods.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import BaxterRedundancyError, InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.validate import Real


def positive_real(
    value: object,
    name: str,
    unit: str = "s",
    error: type[BaxterRedundancyError] = InputError,
    allow_inf: bool = False,
) -> float:
    """``value`` as one finite real number > 0 (in ``unit``), for the numeric arguments in sim/.

    Strings, booleans and complex numbers are refused (``float('1')``, ``float(True)`` would
    accept them; numpy would drop an imaginary part with only a warning).

    Raises:
        InputError (or ``error``, a subclass of the package's errors): naming ``name`` and the value.
    """
    if type(value) is float and 0.0 < value < math.inf:  # the common, per-step case: nothing to refuse
        return value
    try:
        a = as_real(value, name)  # type: ignore[arg-type]
    except InputError as exc:
        raise error(str(exc)) from None
    what = "number > 0 (inf allowed)" if allow_inf else "finite number > 0"
    rule = Real(0.0, open_lo=True, allow_inf=allow_inf, what=f"one {what} ({unit})")
    return rule.check(a.item() if a.shape == () else value, name, error)  # type: ignore[no-any-return]


class JointState(NamedTuple):
    """Joint positions (rad) and velocities (rad/s), (n,), and the robot time (s).

    ``velocity`` is what the joints executed (measured), which can differ from the command.
    """

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    time: float


class Event(NamedTuple):
    """Something the robot did on its own: a timeout, a rejected or saturated command.

    Attributes:
        t: robot time (s). arm: ``"left"`` or ``"right"``.
        kind: ``"timeout"``, ``"rejected"``, ``"saturated"``, ``"velocity_mode"`` or
            ``"limit_clip"`` (a joint stopped at its limit within a step longer than the
            command's look-ahead; the detail names the joint, the angle and the limit).
        joint: index of the joint concerned, or -1.
        detail: a human-readable sentence.
    """

    t: float
    arm: str
    kind: str
    joint: int
    detail: str


class Robot(ABC):
    """Read joint state, send a joint-velocity command, advance time.

    Six members are abstract: :attr:`arms`, :attr:`time`, :meth:`joint_state`,
    :meth:`command_velocity`, :meth:`step`, :attr:`events`. The closed loop
    (:func:`~baxter_redundancy.loop.run`) also uses three members declared here with defaults
    built from those six, so a robot that implements only the six (a hardware adapter) runs
    unchanged; a backend overrides them for speed:

    * :attr:`executes_exactly` (default False): True for a robot whose joints follow an
      accepted command exactly over a step unless it records an event (the kinematic simulator).
      The loop then takes the executed velocity to be the command when no event was recorded,
      checks the written run's samples only (not every step), and sends each command with
      ``command_velocity(arm, qdot, horizon=dt)`` (such a robot must accept ``horizon``: the
      look-ahead (s) of its limit check).
    * :meth:`positions` (default ``joint_state(arm).position``): the measured angles.
    * :meth:`velocities` (default ``joint_state(arm).velocity``): the executed velocities.
    """

    executes_exactly: ClassVar[bool] = False

    def positions(self, arm: str) -> NDArray[np.float64]:
        """Measured joint angles (n,) (rad) of ``arm`` now.

        A backend may return a live read-only view (no copy; it changes as the robot steps):
        copy it to keep it. Default: ``joint_state(arm).position``.
        """
        return self.joint_state(arm).position

    def velocities(self, arm: str) -> NDArray[np.float64]:
        """Executed joint velocities (n,) (rad/s) of ``arm`` over the last step.

        A backend may return a live read-only view. Default: ``joint_state(arm).velocity``.
        """
        return self.joint_state(arm).velocity

    @property
    @abstractmethod
    def arms(self) -> tuple[str, ...]:
        """Names of the arms that can be commanded."""

    @property
    @abstractmethod
    def time(self) -> float:
        """Robot time (s)."""

    @abstractmethod
    def joint_state(self, arm: str) -> JointState:
        """The current joint state of ``arm``."""

    @abstractmethod
    def command_velocity(self, arm: str, qdot: ArrayLike) -> bool:
        """Send a joint-velocity command (n,) (rad/s); return whether it was accepted."""

    @abstractmethod
    def step(self, dt: float) -> None:
        """Advance time by ``dt`` (s) (a simulator integrates; hardware waits)."""

    @property
    @abstractmethod
    def events(self) -> list[Event]:
        """Events recorded so far, oldest first."""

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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.robots import baxter as _baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.baxter_data import COMMAND_TIMEOUT  # s, thesis §1.3
from baxter_redundancy.robots.robot import Event, JointState, Robot, positive_real
from baxter_redundancy.sim import _kernels as _k
from baxter_redundancy.sim.velocity_mode import as_command, check_velocity_command


def _seconds(value: float, name: str) -> float:
    return positive_real(value, name, "s")  # refuses str, bool, complex, non-finite, <= 0


def _check_horizon(value: float) -> float:
    return _seconds(value, "horizon")


class _ArmState:
    __slots__ = (
        "arm",
        "executed",
        "last_command",
        "lower",
        "q",
        "q_view",
        "qdot",
        "upper",
        "velocity_mode",
        "vmax",
    )

    def __init__(self, arm: Arm, q: NDArray[np.float64]) -> None:
        self.arm = arm
        self.q = q.copy()  # updated in place, never rebound
        self.q_view = self.q.view()
        self.q_view.flags.writeable = False
        self.qdot = np.zeros(arm.n)
        self.executed = np.zeros(arm.n)  # mean velocity over the last step (rad/s)
        self.lower = np.asarray(arm.lower)
        self.upper = np.asarray(arm.upper)
        self.vmax = np.asarray(arm.velocity_limits)
        self.velocity_mode = False
        self.last_command = -np.inf


class SimulatedBaxter(Robot):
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
        self._arms: dict[str, _ArmState] = {}
        for name, model in models.items():
            q = model.check(q0[name] if name in q0 else model.pose("neutral"))  # InputError, JointLimitError
            self._arms[name] = _ArmState(model, np.asarray(q, dtype=np.float64))
        self.timeout = _seconds(timeout, "timeout")
        self.horizon = horizon  # validated by the setter
        self._t = 0.0
        self._events: list[Event] = []
        self._next_dt = 0.01

    @property
    def horizon(self) -> float | None:
        """The look-ahead (s) of the joint-limit check of a command (None: the last step's dt)."""
        return self._horizon

    @horizon.setter
    def horizon(self, value: float | None) -> None:
        self._horizon = None if value is None else _check_horizon(value)

    # ---- protocol ---------------------------------------------------------------
    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(self._arms)

    @property
    def time(self) -> float:
        return self._t

    @property
    def events(self) -> list[Event]:
        return self._events

    def _get(self, arm: str) -> _ArmState:
        try:
            return self._arms[arm]
        except KeyError:
            raise InputError(f"unknown arm {arm!r}; expected one of {', '.join(self._arms)}") from None

    def model(self, arm: str) -> Arm:
        """The kinematic model of ``arm``."""
        return self._get(arm).arm

    def joint_state(self, arm: str) -> JointState:
        """Joint angles now and the velocity executed over the last step (not the command)."""
        s = self._get(arm)
        return JointState(s.q.copy(), s.executed.copy(), self._t)

    def commanded_velocity(self, arm: str) -> NDArray[np.float64]:
        """The accepted command now running on ``arm`` (n,) (rad/s), after speed caps (0: none)."""
        return self._get(arm).qdot.copy()

    def joint_positions(self, arm: str) -> NDArray[np.float64]:
        """Current joint angles (n,) (rad): a live read-only view (no copy: the fast path)."""
        return self._get(arm).q_view

    def in_velocity_mode(self, arm: str) -> bool:
        """Whether ``arm`` is in velocity mode (False before the first command and after a timeout)."""
        return self._get(arm).velocity_mode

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
        v = as_command(qdot)  # InputError for str, bool, complex
        if horizon is not None:
            h = _check_horizon(horizon)
        else:
            h = self._horizon if self._horizon is not None else self._next_dt
        cmd = check_velocity_command(
            v, s.q, s.lower, s.upper, s.vmax, h, s.arm.joint_names, self._t, arm, self._events
        )
        if cmd is None:  # rejected whole: no joint is commanded, the arm holds still
            s.qdot = np.zeros_like(s.q)
            return False
        if not s.velocity_mode:
            s.velocity_mode = True
            self._events.append(Event(self._t, arm, "velocity_mode", -1, "entered joint-velocity mode"))
        s.qdot = cmd
        s.last_command = self._t
        return True

    def step(self, dt: float) -> None:
        """Advance by ``dt`` s: integrate each arm's accepted command, apply the timeout.

        Raises:
            InputError: ``dt`` not a finite real number of seconds > 0 (strings, booleans and
                complex numbers are refused), or not below the command
                timeout (a step that long would time the arm out every time).
        """
        dt = _seconds(dt, "dt")
        if dt >= self.timeout:
            raise InputError(
                f"dt = {dt} s is not below the {self.timeout} s command timeout: Baxter stops an arm "
                "whose command is not renewed within the timeout, so every step would time out"
            )
        self._next_dt = dt
        t_next = self._t + dt
        for name, s in self._arms.items():
            if not s.velocity_mode:
                s.executed[:] = 0.0
                continue
            t_out = s.last_command + self.timeout
            if t_out < t_next - 1e-12:
                # the command runs until the timeout, then the arm holds its angles
                run = max(0.0, t_out - self._t)
                self._integrate(name, s, run, dt)
                s.qdot = np.zeros_like(s.q)
                s.velocity_mode = False
                self._events.append(
                    Event(t_out, name, "timeout", -1, f"no command for {self.timeout} s: holding position")
                )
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

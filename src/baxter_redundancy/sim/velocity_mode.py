"""Baxter's joint-velocity mode rules, written once for every backend (thesis §1.3).

* :func:`check_command`: the plain check of one command against an arm's limits: finite,
  of the right shape, each joint speed capped at its maximum (Table 1.4), and rejected whole
  if any joint would pass its limit within the look-ahead ``horizon``. The ROS adapter calls
  it before it publishes; :class:`VelocityMode` calls it for the simulated backends.
* :class:`VelocityMode`: the rules with their state and events, per arm: entering velocity
  mode, the accepted (capped) command, the 0.2 s command timeout after which the arm holds
  its angles, and the ``saturated``, ``rejected``, ``velocity_mode`` and ``timeout`` events.
  :class:`~baxter_redundancy.sim.SimulatedBaxter` (ideal integration) and
  :class:`~baxter_redundancy.mujoco.MujocoBaxter` (physics) both keep one.

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.sim.velocity_mode import check_command
    >>> arm = br.baxter.left_arm()
    >>> c = check_command(arm.pose("neutral"), np.full(7, 3.0), 0.01, arm.lower, arm.upper,
    ...                   arm.velocity_limits, arm.joint_names)
    >>> c.accepted, float(c.command[0]), c.saturated
    (True, 2.0, 0)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Event
from baxter_redundancy.sim import _kernels as _k

__all__ = ["ArmMode", "CommandCheck", "VelocityMode", "check_command", "command_events"]


class CommandCheck(NamedTuple):
    """The outcome of :func:`check_command`.

    Attributes:
        accepted: whether the command may be sent.
        command: the speed-capped command (n,) (rad/s); zeros when rejected.
        saturated: index of the first joint whose speed was capped, or -1.
        joint: index of the joint that got the command rejected, or -1 (also for a wrong shape).
        reason: '' when accepted, else one sentence naming the joint, the value and the rule.
    """

    accepted: bool
    command: NDArray[np.float64]
    saturated: int
    joint: int
    reason: str


def check_command(
    q: ArrayLike,
    qdot: ArrayLike,
    horizon: float,
    lower: ArrayLike,
    upper: ArrayLike,
    velocity_limits: ArrayLike,
    joint_names: Sequence[str] | None = None,
) -> CommandCheck:
    """Check a joint-velocity command ``qdot`` (n,) (rad/s) at ``q`` (n,) (rad) over ``horizon`` (s).

    Args:
        q: the joint angles now (rad), (n,).
        qdot: the command (rad/s), (n,).
        horizon: the look-ahead (s) of the limit check, > 0.
        lower, upper: the joint limits (rad), (n,).
        velocity_limits: the maximum joint speeds (rad/s), (n,).
        joint_names: names for the messages (default ``joint 0`` ...).

    Returns:
        A :class:`CommandCheck`: rejected when ``qdot`` has the wrong shape or a non-finite
        value, or when the capped command would carry a joint outside ``[lower, upper]``
        within ``horizon``; each speed is capped at its maximum.

    Raises:
        InputError: ``qdot`` not real numbers (a string, a boolean, a complex value).
    """
    qa = np.ascontiguousarray(q, dtype=np.float64)
    v = as_real(qdot, "qdot")
    names = joint_names if joint_names is not None else [f"joint {j}" for j in range(qa.shape[0])]
    lo, hi = np.ascontiguousarray(lower, dtype=np.float64), np.ascontiguousarray(upper, dtype=np.float64)
    vmax = np.ascontiguousarray(velocity_limits, dtype=np.float64)
    zero = np.zeros_like(qa)
    if v.shape != qa.shape:
        return CommandCheck(False, zero, -1, -1, f"command must have shape {qa.shape}, got {v.shape}")
    cmd = np.empty_like(qa)
    h = float(horizon)
    status, j, sat = _k.check_command(qa, np.ascontiguousarray(v, dtype=np.float64), lo, hi, vmax, h, cmd)
    if status == _k.NOT_FINITE:
        return CommandCheck(False, zero, -1, j, f"{names[j]} velocity is {v[j]}: commands must be finite")
    if status == _k.PAST_LIMIT:
        qn = qa[j] + cmd[j] * h
        return CommandCheck(
            False,
            zero,
            sat,
            j,
            f"{names[j]} would reach {qn:.6g} rad outside [{lo[j]:.6g}, {hi[j]:.6g}] within {h:.3g} s",
        )
    return CommandCheck(True, cmd, sat, -1, "")


def command_events(
    check: CommandCheck, t: float, arm: str, velocity_limits: ArrayLike, joint_names: Sequence[str]
) -> list[Event]:
    """The events of a checked command, as :class:`VelocityMode` records them: ``saturated`` (a speed
    was capped; not for a non-finite command) then ``rejected`` (naming the joint and the rule)."""
    out = []
    if check.saturated >= 0:
        j = check.saturated
        vmax = np.asarray(velocity_limits, dtype=np.float64)
        out.append(Event(t, arm, "saturated", j, f"{joint_names[j]} speed capped at {vmax[j]} rad/s"))
    if not check.accepted:
        out.append(Event(t, arm, "rejected", check.joint, check.reason))
    return out


class ArmMode:
    """The velocity-mode state of one arm (a backend may add its own slots in a subclass).

    Attributes:
        arm: the kinematic model (limits, speeds, joint names).
        lower, upper, vmax: its limits (rad) and maximum speeds (rad/s), (n,).
        qdot: the accepted command now running (n,) (rad/s), 0 when holding.
        velocity_mode: whether the arm is in velocity mode.
        last_command: robot time (s) of the last accepted command (-inf before the first).
    """

    __slots__ = ("arm", "last_command", "lower", "qdot", "upper", "velocity_mode", "vmax")

    def __init__(self, arm: Arm) -> None:
        self.arm = arm
        self.lower = np.asarray(arm.lower)
        self.upper = np.asarray(arm.upper)
        self.vmax = np.asarray(arm.velocity_limits)
        self.qdot = np.zeros(arm.n)
        self.velocity_mode = False
        self.last_command = -np.inf


class VelocityMode:
    """The rules of Baxter's joint-velocity mode, applied to :class:`ArmMode` states.

    Args:
        timeout: the command timeout (s) (0.2 on the real robot), validated by the caller.
        events: the list the events are appended to (the backend's ``events``).
    """

    __slots__ = ("events", "timeout")

    def __init__(self, timeout: float, events: list[Event]) -> None:
        self.timeout = timeout
        self.events = events

    def command(
        self, s: ArmMode, name: str, q: NDArray[np.float64], v: NDArray[np.float64], h: float, t: float
    ) -> bool:
        """Apply a real-valued command ``v`` (any shape) at ``q`` over the horizon ``h`` (s), at time ``t``.

        Accepted: the capped command becomes ``s.qdot`` (a ``saturated`` event if a speed was
        capped; ``velocity_mode`` on entering it). Rejected (wrong shape, not finite, past a
        limit): ``s.qdot`` is zero, the arm holds still, and a ``rejected`` event names the joint.
        """
        if v.shape != q.shape:
            self.reject(s, name, -1, f"command must have shape {q.shape}, got {v.shape}", t)
            return False
        cmd = np.empty_like(q)
        status, j, sat = _k.check_command(q, v, s.lower, s.upper, s.vmax, float(h), cmd)
        if status == _k.NOT_FINITE:
            self.reject(s, name, j, f"{s.arm.joint_names[j]} velocity is {v[j]}: commands must be finite", t)
            return False
        if sat >= 0:
            self.events.append(
                Event(
                    t, name, "saturated", sat, f"{s.arm.joint_names[sat]} speed capped at {s.vmax[sat]} rad/s"
                )
            )
        if status == _k.PAST_LIMIT:
            qn = q[j] + cmd[j] * h
            self.reject(
                s,
                name,
                j,
                f"{s.arm.joint_names[j]} would reach {qn:.6g} rad outside "
                f"[{s.lower[j]:.6g}, {s.upper[j]:.6g}] within {h:.3g} s",
                t,
            )
            return False
        if not s.velocity_mode:
            s.velocity_mode = True
            self.events.append(Event(t, name, "velocity_mode", -1, "entered joint-velocity mode"))
        s.qdot = cmd
        s.last_command = t
        return True

    def reject(self, s: ArmMode, name: str, joint: int, detail: str, t: float) -> None:
        """Record a rejected command: no joint is commanded (``s.qdot`` = 0)."""
        s.qdot = np.zeros_like(s.qdot)
        self.events.append(Event(t, name, "rejected", joint, detail))

    def expiry(self, s: ArmMode, t_next: float) -> float | None:
        """The time (s) at which the arm's command times out before ``t_next``, or None.

        None when the arm is not in velocity mode or its command is renewed in time.
        """
        t_out = s.last_command + self.timeout
        return t_out if t_out < t_next - 1e-12 else None

    def time_out(self, s: ArmMode, name: str, t_out: float) -> None:
        """The arm leaves velocity mode at ``t_out`` (s) and holds its angles: a ``timeout`` event."""
        s.qdot = np.zeros_like(s.qdot)
        s.velocity_mode = False
        self.events.append(
            Event(t_out, name, "timeout", -1, f"no command for {self.timeout} s: holding position")
        )

"""Baxter's rules for one joint-velocity command, written once for every backend.

:class:`~baxter_redundancy.sim.SimulatedBaxter` applies them to the commands it integrates,
and the ROS adapter (:class:`~baxter_redundancy.ros.BaxterROS`) applies them before it
publishes a command to a real robot (thesis §1.3; DESIGN.md, "Baxter's velocity-mode rules").

A command is **rejected whole** when it has the wrong shape, a non-finite value, or would carry
a joint past its limit within the look-ahead ``horizon``; joint speeds beyond the caps are
**capped** (a ``saturated`` event names the first capped joint).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.robots.robot import Event
from baxter_redundancy.sim import _kernels as _k


def as_command(qdot: ArrayLike) -> NDArray[np.float64]:
    """``qdot`` as a float64 array; the loop's float64 array passes without a copy.

    Raises:
        InputError: ``qdot`` not real numbers (a string, a boolean, a complex value: numpy
            would drop an imaginary part with only a warning): a programming error, not a
            robot rejection.
    """
    if type(qdot) is np.ndarray and qdot.dtype == np.float64:
        return qdot
    return as_real(qdot, "qdot")


def check_velocity_command(
    v: NDArray[np.float64],
    q: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    vmax: NDArray[np.float64],
    horizon: float,
    joint_names: Sequence[str],
    t: float,
    arm: str,
    events: list[Event],
) -> NDArray[np.float64] | None:
    """The command to run, speed-capped, or None when the rules reject it.

    Args:
        v: the command (from :func:`as_command`) (rad/s).
        q: the joint angles now (n,) (rad).
        lower, upper, vmax: the joint limits (rad) and speed caps (rad/s), (n,).
        horizon: the look-ahead (s) of the joint-limit check, > 0.
        joint_names: names of the n joints (for the events).
        t: robot time (s) of the events; arm: the arm's name.
        events: the robot's event list: ``saturated`` and ``rejected`` events are appended.

    Returns:
        The speed-capped command (n,) (a new array), or None (rejected: command no joint).
    """
    if v.shape != q.shape:
        events.append(Event(t, arm, "rejected", -1, f"command must have shape {q.shape}, got {v.shape}"))
        return None
    cmd = np.empty_like(q)
    status, j, sat = _k.check_command(q, v, lower, upper, vmax, float(horizon), cmd)
    if status == _k.NOT_FINITE:
        events.append(
            Event(t, arm, "rejected", j, f"{joint_names[j]} velocity is {v[j]}: commands must be finite")
        )
        return None
    if sat >= 0:
        events.append(
            Event(t, arm, "saturated", sat, f"{joint_names[sat]} speed capped at {vmax[sat]} rad/s")
        )
    if status == _k.PAST_LIMIT:
        qn = q[j] + cmd[j] * horizon
        events.append(
            Event(
                t,
                arm,
                "rejected",
                j,
                f"{joint_names[j]} would reach {qn:.6g} rad outside "
                f"[{lower[j]:.6g}, {upper[j]:.6g}] within {horizon:.3g} s",
            )
        )
        return None
    return cmd

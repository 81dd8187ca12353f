"""The compiled command path of :class:`~baxter_redundancy.mujoco.MujocoBaxter`: the velocity-mode check
(:func:`baxter_redundancy.sim._kernels.check_command`, the one implementation) and the actuator writes
in one call, so that a 1 kHz loop of two arms pays one dispatch per command."""

from __future__ import annotations

from numba import njit

from baxter_redundancy.sim._kernels import OK, check_command


@njit(cache=True)
def command(q, v, limits, h, cmd, ctrl_servo, ctrl_feed, act, feed):  # pragma: no cover - compiled
    """Check the command ``v`` (n,) at ``q`` (n,) over ``h`` (s) and write the actuators.

    ``limits`` (4, n): lower, upper, maximum speed, feed-forward gain per joint. Accepted: ``cmd``
    is the capped command, the servos' ``ctrl_servo`` = cmd and (``feed``) ``ctrl_feed`` = gain * cmd.
    Rejected: both zero and the servo reference ``act`` set to ``q`` (hold where it is). Returns
    :func:`check_command`'s ``(status, joint, saturated_joint)``.
    """
    status, j, sat = check_command(q, v, limits[0], limits[1], limits[2], h, cmd)
    n = q.shape[0]
    if status == OK:
        for i in range(n):
            ctrl_servo[i] = cmd[i]
            if feed:
                ctrl_feed[i] = cmd[i] * limits[3, i]
    else:
        for i in range(n):
            act[i] = q[i]
            ctrl_servo[i] = 0.0
            if feed:
                ctrl_feed[i] = 0.0
    return status, j, sat

"""The compiled command path of :class:`~baxter_redundancy.mujoco.MujocoBaxter`: the velocity-mode check
(:func:`baxter_redundancy.robots._command_kernels.check_command`, the one implementation) and the actuator writes
in one call, so that a 1 kHz loop of two arms pays one dispatch per command."""

from __future__ import annotations

from numba import njit

from baxter_redundancy import _numba_cache
from baxter_redundancy.robots import _command_kernels
from baxter_redundancy.robots._command_kernels import OK, check_command

# command() compiles the shared check in: its cached machine code is stale once that check changes
_numba_cache.drop_stale(__file__, _command_kernels)


@njit(cache=True)
def command(q, v, limits, h, cmd, ctrl, act):  # pragma: no cover - compiled
    """Check the command ``v`` (n,) at ``q`` (n,) over ``h`` (s) and write the actuators.

    ``limits`` (6, n): lower, upper, maximum speed, feed-forward gain, servo speed, kv / kp per joint.
    ``ctrl``: the arm's servo inputs (n,), followed by its feed-forward inputs when it has them (2n,).
    Accepted: ``cmd`` is the capped command scaled (the whole vector, so its direction is kept)
    until every joint is within its servo speed; the servos get cmd and the feed-forwards
    gain * cmd, and the servo references are kept within :func:`wind_up`'s window. Rejected: every input zero and the servo references ``act`` set to ``q`` (hold
    where it is). Returns :func:`check_command`'s ``(status, joint, saturated_joint)``.
    """
    status, j, sat = check_command(q, v, limits[0], limits[1], limits[2], h, cmd)
    n = q.shape[0]
    feed = ctrl.shape[0] > n
    if status == OK:
        scale = 1.0
        for i in range(n):
            c = abs(cmd[i])
            if c * scale > limits[4, i]:
                scale = limits[4, i] / c
        if scale < 1.0:
            for i in range(n):
                cmd[i] *= scale
        wind_up(q, cmd, limits, act)
        for i in range(n):
            ctrl[i] = cmd[i]
            if feed:
                ctrl[n + i] = cmd[i] * limits[3, i]
    else:
        for i in range(n):
            act[i] = q[i]
            ctrl[i] = 0.0
            if feed:
                ctrl[n + i] = 0.0
    return status, j, sat


@njit(cache=True)
def wind_up(q, cmd, limits, act):  # pragma: no cover - compiled
    """Keep each servo reference ``act`` (n,) close enough to the angle ``q`` (n,) (rad) that the
    servo's catch-up does not drive the joint past its servo speed.

    With the velocity feed-forward the servo drives qdot towards ``cmd + (kp / kv) (act - q)``: a
    joint that lagged (its neighbours' reaction, its torque limit, a contact) would catch up faster
    than the command. The reference is moved so that ``|cmd + (kp / kv) (act - q)|`` stays within the
    servo speed ``limits[4]`` (a joint commanded at it catches up no more; the closed loop's
    feedback corrects the lag), with ``kv / kp`` in ``limits[5]`` (0: no feed-forward, nothing done).
    """
    for i in range(q.shape[0]):
        g = limits[5, i]
        if g > 0.0:
            lo = min(0.0, (-limits[4, i] - cmd[i]) * g)
            hi = max(0.0, (limits[4, i] - cmd[i]) * g)
            e = act[i] - q[i]
            if e > hi:
                act[i] = q[i] + hi
            elif e < lo:
                act[i] = q[i] + lo

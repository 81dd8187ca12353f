"""Compiled kernels of joint-velocity mode: the command check of every backend and the kinematic
simulator's integration (:mod:`baxter_redundancy.robots.velocity_mode`)."""

from __future__ import annotations

import numpy as np
from numba import njit

OK = 0
NOT_FINITE = 1
PAST_LIMIT = 2


@njit(cache=True)
def check_command(q, v, lower, upper, vmax, h, out):  # pragma: no cover - compiled
    """Validate a velocity command v (n,) at q (n,) over the horizon h (s).

    Writes the speed-capped command into ``out`` and returns ``(status, joint,
    saturated_joint)``: status OK, NOT_FINITE or PAST_LIMIT (with the first offending
    joint; also a joint whose angle or limit is NaN), and the first capped joint (or -1).
    """
    n = q.shape[0]
    sat = -1
    for j in range(n):
        x = v[j]
        if not np.isfinite(x):
            return NOT_FINITE, j, sat
        if x > vmax[j]:
            x = vmax[j]
            if sat < 0:
                sat = j
        elif x < -vmax[j]:
            x = -vmax[j]
            if sat < 0:
                sat = j
        out[j] = x
    for j in range(n):
        qn = q[j] + out[j] * h
        if not (lower[j] <= qn <= upper[j]):  # also a NaN angle or limit: nothing can be checked
            return PAST_LIMIT, j, sat
    return OK, -1, sat


@njit(cache=True)
def integrate(q, qdot, dt, step, lower, upper, executed):  # pragma: no cover - compiled
    """q += qdot dt in place, kept within [lower, upper].

    ``executed`` (n,) gets the mean velocity over a step of ``step`` s (>= dt; the arm
    holds still for the rest): ``qdot dt / step``, or the clipped motion over ``step``.

    Returns ``(joint, value)``: the first joint whose integration would have passed a limit
    (it is clipped at the limit and its ``qdot`` set to 0) and the angle it would have
    reached, or ``(-1, 0.0)``.
    """
    clip = -1
    value = 0.0
    for j in range(q.shape[0]):
        x = q[j] + qdot[j] * dt
        if x > upper[j] or x < lower[j]:
            if clip < 0:
                clip = j
                value = x
            x = upper[j] if x > upper[j] else lower[j]
            qdot[j] = 0.0
            executed[j] = (x - q[j]) / step
        elif dt == step:
            executed[j] = qdot[j]
        else:
            executed[j] = qdot[j] * dt / step
        q[j] = x
    return clip, value

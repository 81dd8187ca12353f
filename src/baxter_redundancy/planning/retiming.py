"""A tool path with pauses: the task's reference waits while the arm reconfigures (a planned stop).

A plan with stops (:func:`~baxter_redundancy.planning.plan_path` with ``allow_stops=True``) holds the
tool's pose at each stop while the arm moves along its self-motion to the posture of the next
segment. :class:`TimeMap` maps the run's time t to the path's own time tau: at nominal pace
(tau' = 1) away from the stops; over ``ramp`` s before a stop the pace falls smoothly to 0
(``tau' = 1 - S(u)``, S the smoothstep ``3u^2 - 2u^3``, so the path covers ``ramp / 2`` s of its own
time in ``ramp`` s), it stays 0 for the stop's ``duration`` and rises back over ``ramp`` s. Each
stop lengthens the run by ``duration + ramp`` s. :class:`Paused` wraps any loop trajectory with it:
its reference at t is the path's at tau(t), its velocities scaled by tau'(t), so the tool decelerates
to rest, waits, and accelerates again (C1: no velocity step); nothing of ``loop/`` changes.

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.loop import Line
    >>> from baxter_redundancy.planning.retiming import Paused, TimeMap
    >>> arm = br.baxter.left_arm()
    >>> line = Line.along(arm, arm.pose("thesis_start"), axis="y", speed=0.05, duration=2.0)
    >>> paused = Paused(line, TimeMap([(1.0, 0.5, 0.2)]))  # at tau = 1 s: 0.5 s wait, 0.2 s ramps
    >>> paused.duration
    2.7
    >>> bool(np.allclose(paused.sample(np.array([1.1, 1.5])).p, line.sample(np.array([1.0, 1.0])).p))
    True
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.loop.trajectory import Reference, Trajectory

__all__ = ["Paused", "TimeMap"]


class TimeMap:
    """Run time t -> path time tau with pauses (see the module docstring).

    Args:
        pauses: ``(tau_i, duration_i, ramp_i)`` per stop (s), tau increasing; the ramps of
            neighbouring stops must not overlap (``tau_i - ramp_i / 2 >= tau_{i-1} + ramp_{i-1} / 2``)
            and the first must not start before 0 (``tau_0 >= ramp_0 / 2``).

    Raises:
        InputError: pauses that are not (tau, duration, ramp) triples of numbers, negative durations or
            ramps, unordered or overlapping stops.
    """

    def __init__(self, pauses: Sequence[tuple[float, float, float]]) -> None:
        bad = f"pauses must be (tau, duration, ramp) triples of numbers (s), got {pauses!r}"[:200]
        if isinstance(pauses, str | bytes):
            raise InputError(bad)
        try:
            P = as_real(list(pauses), "pauses")  # strings, booleans, complex values refused
        except (TypeError, InputError):
            raise InputError(bad) from None
        if P.size and (P.ndim != 2 or P.shape[1] != 3):
            raise InputError(bad)
        P = P.reshape(-1, 3)
        if not np.isfinite(P).all() or (P[:, 1:] < 0).any():
            raise InputError("pauses need finite tau, duration >= 0 and ramp >= 0 (s)")
        tau, D, r = P[:, 0], P[:, 1], P[:, 2]
        lo = np.r_[0.0, tau[:-1] + r[:-1] / 2]
        if (tau - r / 2 < lo - 1e-12).any():
            raise InputError("pauses must be in order of tau, their ramps neither overlapping nor before 0")
        self.tau, self.pause, self.ramp = tau, D, r
        lost = np.r_[0.0, np.cumsum(D + r)[:-1]]
        self.ramp_start = tau - r / 2 + lost  # run time the slow-down begins
        self.start = self.ramp_start + r  # the pause begins (the stop's run time)
        self.end = self.start + D  # the pause ends
        self.extra = float(np.sum(D + r))

    def __len__(self) -> int:
        return int(self.tau.size)

    def path_time(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """tau(t) and its rate tau'(t) (dimensionless) at run times t (N,) (s)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        tau, rate = t.copy(), np.ones_like(t)
        for i in range(len(self)):
            a, p, e, r = self.ramp_start[i], self.start[i], self.end[i], self.ramp[i]
            lost_before = a - (self.tau[i] - r / 2)
            after = t >= e + r
            tau[after] = t[after] - (lost_before + self.pause[i] + r)
            if r > 0:
                down = (t >= a) & (t < p)
                u = (t[down] - a) / r
                tau[down] = self.tau[i] - r / 2 + r * (u - (u**3 - u**4 / 2))
                rate[down] = 1.0 - u * u * (3 - 2 * u)
                up = (t >= e) & (t < e + r)
                u = (t[up] - e) / r
                tau[up] = self.tau[i] + r * (u**3 - u**4 / 2)
                rate[up] = u * u * (3 - 2 * u)
            held = (t >= p) & (t < e)
            tau[held], rate[held] = self.tau[i], 0.0
        return tau, rate

    def pause_at(self, t: float) -> tuple[int, float]:
        """The stop whose pause holds run time t (s) and the time since it began (s), or (-1, 0)."""
        for i in range(len(self)):
            if self.start[i] <= t < self.end[i]:
                return i, float(t - self.start[i])
        return -1, 0.0


class Paused(Trajectory):
    """A loop trajectory with pauses (:class:`TimeMap`): the reference waits at each stop.

    Args:
        base: the tool path (any :class:`~baxter_redundancy.loop.trajectory.Trajectory`).
        time_map: the pauses, in the path's own time.

    Raises:
        InputError: ``base`` not a Trajectory or ``time_map`` not a :class:`TimeMap`.
    """

    def __init__(self, base: Trajectory, time_map: TimeMap) -> None:
        if not isinstance(base, Trajectory):
            raise InputError(f"base must be a loop Trajectory, got {type(base).__name__}")
        if not isinstance(time_map, TimeMap):
            raise InputError(f"time_map must be a TimeMap, got {type(time_map).__name__}")
        self.base, self.time_map = base, time_map
        self.duration = float(base.duration + time_map.extra)

    def sample(self, t: ArrayLike) -> Reference:
        tau, rate = self.time_map.path_time(t)
        ref = self.base.sample(tau)
        k = rate[:, None]
        return Reference(ref.p, ref.R, ref.v * k, ref.omega * k)

    def describe(self) -> dict:
        m = self.time_map
        return {
            "kind": "Paused",
            "duration": self.duration,
            "base": self.base.describe(),
            "pauses": [
                {
                    "path_time": float(m.tau[i]),
                    "t": float(m.start[i]),
                    "duration": float(m.pause[i]),
                    "ramp": float(m.ramp[i]),
                }
                for i in range(len(m))
            ],
        }

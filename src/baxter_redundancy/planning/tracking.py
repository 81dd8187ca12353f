"""Tracking a plan: its postures as the time-varying null-space reference of the controllers.

The thesis's taught posture (4.1)-(4.2) pulls the arm towards one posture theta_r, taught by hand.
:class:`PlannedPosture` is the same objective with theta_r = plan.q(t), the planned posture at the
controller's time t (given by ``Controller.observe(t)``, which the closed loop calls before every
step), plus the plan's own velocity as a feed-forward:

    p = -1/2 (q - q_p(t))^T H2 (q - q_p(t)),   xi = H2 (q_p(t) - q) + qdot_p(t) / k1

so the preferred joint velocity ``k1 xi`` of the closed form's null-space term (3.3) and of the QP's
cost is ``k1 H2 (q_p - q) + qdot_p``: it moves with the plan and corrects the drift from it. With
the QP and a ``ProximityModel`` the dampers stay active against what the plan did not foresee, at the
gain the plan needs (:func:`tracking_gain`; ``Controller(..., xi=tracking_gain(plan, xi, d_i, dt),
predict=None)``, as ``[controller] plan = true`` builds it).
:func:`tracking_objective` adds the clearance gradient as well, forwarding ``observe`` to both.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.objectives import WeightedSum
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.planning.planner import Plan
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Real

__all__ = ["ObservedSum", "PlannedPosture", "tracking_gain", "tracking_objective"]


class PlannedPosture(Objective):
    """The planned posture at the controller's time as the taught posture (4.1)-(4.2).

    Args:
        plan: a feasible :class:`~baxter_redundancy.planning.planner.Plan`.
        h2: diag(H2), a number > 0 (1/s per unit k1: the pull towards the plan).
        feedforward: the controller's k1 (1/s) to add the plan's velocity ``qdot_p / k1`` to xi
            (so ``k1 xi`` carries ``qdot_p``); None: no feed-forward.
        lead: look this far ahead on the plan (s): the reference is ``plan.q(t + lead)``.

    Raises:
        ConfigError: not a feasible plan, or a bad gain.
    """

    name = "planned_posture"

    def __init__(
        self, plan: Plan, h2: float = 1.0, feedforward: float | None = None, lead: float = 0.0
    ) -> None:
        if not isinstance(plan, Plan):
            raise ConfigError(f"plan must be a feasible Plan (planning.plan_path), got {type(plan).__name__}")
        self.plan = plan
        self.h2 = Real(0.0, open_lo=True).check(h2, "h2", ConfigError)
        self.feedforward = (
            None
            if feedforward is None
            else Real(0.0, open_lo=True).check(feedforward, "feedforward", ConfigError)
        )
        self.lead = Real(0.0).check(lead, "lead", ConfigError)
        self.t = 0.0
        self._qp, self._vp = plan.q(lead), plan.qdot(lead)

    def observe(self, t: float, other: Any = None) -> None:
        """The controller's time t (s): the reference becomes plan.q(t + lead)."""
        self.t = float(t)
        self._qp, self._vp = self.plan._interp(self.t + self.lead)

    @property
    def reference(self) -> NDArray[np.float64]:
        """The planned posture (n,) (rad) the objective pulls towards now."""
        return self._qp.copy()

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        e = np.asarray(q, dtype=np.float64) - self._qp
        return -0.5 * self.h2 * np.sum(e * e, axis=-1)

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        g = self.h2 * (self._qp - np.asarray(q, dtype=np.float64))
        if self.feedforward is not None:
            g = g + self._vp / self.feedforward
        return g

    def describe(self) -> dict:
        return {"kind": self.name, "h2": self.h2, "feedforward": self.feedforward, "lead": self.lead,
                "plan": {"duration": self.plan.duration, "samples": self.plan.samples, "cost": self.plan.cost,
                         "stops": len(self.plan.stops)}}  # fmt: skip


# Kept for code written against the first planner: a WeightedSum now forwards observe() itself.
ObservedSum = WeightedSum

TRACKING_H2 = 3.0
"""diag(H2) of :func:`tracking_objective`: with the recommended k1 = 30 /s the pull ``k1 H2 (q_p - q)``
corrects a lag at 90 /s, within about one 10 ms control step without overshooting it (k1 H2 dt < 1).
The feed-forward ``qdot_p`` is the plan's velocity at the plan's posture: a good guess only near it.
With H2 = 1 (30 /s) the feed-forward dominates once the arm lags by a few hundredths of a rad, and on
a curved self-motion it then points past the arm's own null space; on the family benchmark a lag
that a damper started (over 1 rad) was then never recovered (seed 1 ``shapes`` 4)."""


TRACKING_GAIN_MARGIN = 1.25
""":func:`tracking_gain` raises the dampers' gain to this times the plan's :attr:`Plan.approach_gain`."""

TRACKING_GAIN_MAX = 3.0
"""The most :func:`tracking_gain` raises the dampers' gain to (m/s): three times NEO's xi. A plan that
needs more is tracked at this gain, and its run says the tracker may lag it."""


TRACKING_STEP_SHARE = 0.5
"""With ``d_i`` given, :func:`tracking_gain` raises the gain to at most this share of ``(d_i - d_s) / dt``:
the dampers' one-step factor ``1 - xi dt / (d_i - d_s)`` stays at least 1/2, so a step cannot carry a
pair past d_s in the linearised model (at xi = 3 m/s, dt = 0.1 s and d_i = 0.3 m it would be -0.02)."""


def tracking_gain(plan: Plan, xi: float, d_i: float | None = None, dt: float | None = None) -> float:
    """The damper gain (m/s) that tracks ``plan``: the configured ``xi``, or where the plan comes nearer
    a shape than the dampers at ``xi`` allow (:attr:`Plan.approach_gain` > xi) the plan's need times
    :data:`TRACKING_GAIN_MARGIN`, at most :data:`TRACKING_GAIN_MAX` and, given the dampers' influence
    distance ``d_i`` (m), at most :data:`TRACKING_STEP_SHARE` of ``(d_i - d_s) / dt`` (``dt``: the
    control period, s; default the plan's step; d_s the plan's ``damper_stop``); never below ``xi``.
    A plan that needs an unbounded gain (a pair nearing inside d_s: ``approach_gain`` inf) is tracked
    at ``xi``: no gain lets the dampers follow it, and raising every pair's would only weaken them.

    The planner already prefers plans within the bound at ``xi`` (``PlanOptions.damper_gain``); where
    none exists the best plan approaches a shape faster, with the known motion of every obstacle
    accounted for and ``d_min`` kept all along. Tracked at ``xi``, its link is slowed, the plan runs on
    and the lag leaves the arm where the passage the plan used has closed (on the family benchmark
    both plan + track failures were such plans, needing 1.2 and 1.7 m/s). At the raised gain the
    dampers still stop every pair at d_s, against what the plan did not foresee, and let the arm come
    no nearer faster than the plan does with the margin. Track without the predictive rows
    (``Controller(predict=None)``): they extrapolate the arm along its present velocity, which a plan
    turning the arm around an obstacle leaves, and held the arm back in the same scene.
    """
    xi = float(xi)
    need = float(plan.approach_gain)
    if not need > xi or not math.isfinite(need):
        return xi
    g = min(TRACKING_GAIN_MARGIN * need, TRACKING_GAIN_MAX)
    if d_i is not None:
        step = float(dt) if dt is not None else 1.0 / plan.options.rate
        g = min(g, TRACKING_STEP_SHARE * (float(d_i) - plan.options.damper_stop) / step)
    return max(xi, g)


def tracking_objective(
    plan: Plan,
    k1: float,
    h2: float = TRACKING_H2,
    clearance: Objective | None = None,
    clearance_weight: float = 1.0,
) -> Objective:
    """The objective that tracks ``plan`` with null-space gain k1 (1/s): :class:`PlannedPosture` with
    diag(H2) = ``h2`` (:data:`TRACKING_H2`) and the feed-forward, plus ``clearance_weight`` times
    ``clearance`` (e.g. ``control.Clearance(model)``) when given."""
    pp = PlannedPosture(plan, h2=h2, feedforward=k1)
    if clearance is None:
        return pp
    return ObservedSum([(1.0, pp), (float(clearance_weight), clearance)])

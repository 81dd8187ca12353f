"""A reactive look along the present self-motion: the clearest posture reachable from here, now.

The clearance gradient (:class:`~baxter_redundancy.control.objectives.Clearance`) sees only the
slope of the distances at the present posture: near a shape it can pull the arm into a dead end of
its self-motion, or hold it where a damper then blocks the task, while a clear posture exists further
along (issue 20: most of the reactive step's failures on the family benchmark). :class:`SelfMotionScan`
looks along the whole self-motion of the present pose instead, at the present instant only: no part
of the tool path ahead is used, so it stays a reactive objective.

Every ``period`` s of controller time (and at the latest at the ``EVALS + 1``-th new posture):

1. ``samples`` postures of the present self-motion: traced once at the first posture
   (as :func:`~baxter_redundancy.planning.plan_path` samples its start) and from then on carried to the
   present tool pose by the IK corrector, each from its own last posture (the planner's step 1, one
   pose at a time);
2. each sample's clearance: the smallest distance of the proximity model's pairs at the present time
   ``t`` and at ``t + lead`` (where the obstacles' known motion puts them then: the look the
   predictive rows take), the smaller of the two;
3. from the sample nearest the arm, walk both ways along the self-motion over samples that are valid
   and clear now (``d(t) >= d_clear``); each one whose clearance less ``cost`` per sample of arc
   walked beats the best so far (first the arm's own sample) by more than ``margin`` becomes the best;
4. the waypoint: at most ``hop`` samples from the arm's towards it. The objective is the posture pull
   ``xi = e min(1, reach / |e|)`` with ``e = q_w - q`` (rad), the gradient of a Huber potential
   (:meth:`SelfMotionScan.value`): projected onto the null space it moves the arm along its
   self-motion towards the clearer side (a waypoint near the arm keeps the chord close to the arc) at
   a bounded pace.

With no clearer sample (or a scan that cannot run: the arm at a singularity, the self-motion at the
limits) the objective is zero until the next scan. Use it beside the clearance gradient, as
``[controller] scan = true`` builds it: ``WeightedSum([(1, Clearance(model)), (1, SelfMotionScan(arm,
model))])``. Cost: one scan is ``samples`` re-projections and ``samples`` distance evaluations
(``2 samples`` with moving obstacles and ``lead > 0``; about 0.3 ms on Baxter at 64 samples), once per
``period``. A time given to :meth:`~SelfMotionScan.observe` before the last one starts a new run: the
samples are traced again.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.objective import Objective
from baxter_redundancy.errors import ConfigError, InputError, SingularityError
from baxter_redundancy.geometry.proximity import ProximityModel
from baxter_redundancy.planning import _kernels as _P
from baxter_redundancy.planning.planner import _start_samples
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Int, Real

__all__ = ["SelfMotionScan"]

EVALS = 5
"""A scan runs at the latest at the ``EVALS + 1``-th evaluation at a new posture after the last one (a
controller that is never given the time, ``observe``, still re-scans)."""

CHUNK = 16
"""Postures per thread task of a scan's distance evaluation."""

_TOL, _ITER = 1e-10, 30  # the corrector's tolerance (m, rad) and iterations, as the planner's


class SelfMotionScan(Objective):
    """A pull along the present self-motion towards its clearest reachable posture (module docstring).

    Args:
        arm: the arm (7 joints: its self-motion is a curve).
        proximity: a :class:`~baxter_redundancy.geometry.ProximityModel` (the dampers' own, usually).
        samples: postures on the self-motion, >= 8.
        period: controller time between scans (s), > 0.
        lead: the second look's time ahead (s), >= 0 (0: the present only).
        d_clear: the clearance a sample needs at the present to be walked over (m), >= 0.
        margin: how much clearer (m) the chosen sample must be than the arm's own.
        cost: clearance (m) given up per sample of arc walked (prefers the nearer of two).
        hop: the waypoint's distance from the arm's sample (samples), >= 1.
        gain: the pull's weight (1: ``xi = q_w - q``).
        reach: the pull's largest length (rad): ``q_w - q`` is scaled down to it where longer (with
            k1 = 30 /s the scan asks at most ``30 reach`` rad/s of the joints; unscaled it asked
            10-15 rad/s, and the QP drove the arm at its speed caps on 2,091 of the tuning seed's 34,000
            steps).

    Raises:
        ConfigError: a bad setting, not a ProximityModel, or an arm without 7 joints.
    """

    name = "self_motion_scan"

    def __init__(
        self,
        arm: Arm,
        proximity: ProximityModel,
        samples: int = 64,
        period: float = 0.05,
        lead: float = 0.5,
        d_clear: float = 0.02,
        margin: float = 0.01,
        cost: float = 0.001,
        hop: int = 3,
        gain: float = 1.0,
        reach: float = 0.1,
    ) -> None:
        if not isinstance(proximity, ProximityModel):
            raise ConfigError(f"proximity must be a ProximityModel, got {type(proximity).__name__}")
        if arm.n != 7:
            raise ConfigError(f"the self-motion scan needs a 7-joint arm (a curve), {arm.name} has {arm.n}")
        self.arm, self.proximity = arm, proximity
        self._moving = bool(getattr(proximity.scene, "moving", False))
        self.samples = Int(8, 4096).check(samples, "samples", ConfigError)
        self.period = Real(0.0, 10.0, open_lo=True).check(period, "period", ConfigError)
        self.lead = Real(0.0, 10.0).check(lead, "lead", ConfigError)
        self.d_clear = Real(0.0, 1.0).check(d_clear, "d_clear", ConfigError)
        self.margin = Real(0.0, 1.0).check(margin, "margin", ConfigError)
        self.cost = Real(0.0, 1.0).check(cost, "cost", ConfigError)
        self.hop = Int(1, 4096).check(hop, "hop", ConfigError)
        self.gain = Real(0.0, 1e3, open_lo=True).check(gain, "gain", ConfigError)
        self.reach = Real(0.0, 10.0, open_lo=True).check(reach, "reach", ConfigError)
        self.t = 0.0
        self._other: Any = None
        self.scans = 0
        self._Q: NDArray[np.float64] | None = None
        self._closed = False
        self._next = -math.inf
        self._evals = 0
        self._last_q: bytes | None = None
        self._wp: NDArray[np.float64] | None = None
        self._target: NDArray[np.float64] | None = None

    def observe(self, t: float, other: Any = None) -> None:
        """The controller's time t (s) and the other arm's (q, qdot) for the next evaluations.

        A time before the last one is a new run: the scan forgets its samples (traced again at the next
        posture), its waypoint and when it scanned.
        """
        t = float(t)
        if t < self.t:
            self._Q, self._closed, self._wp, self._target = None, False, None, None
            self._next, self._evals, self._last_q = -math.inf, 0, None
        self.t, self._other = t, other

    def _distances(self, Q: NDArray[np.float64], t: float) -> NDArray[np.float64] | None:
        """The smallest distance (m) of every posture of Q (M, n) at time t (the other arm where it was
        observed); None when the model needs the other arm's state and has none."""
        model = self.proximity
        try:
            have, qo, qdo = (
                model.other_state(*self._other) if self._other is not None else model.other_state()
            )
        except (InputError, TypeError, ValueError):
            return None
        static, rows, _ = model.compiled
        M = Q.shape[0]
        d, w = np.empty(M), np.empty(M)
        c = self.arm.chain
        _P.measures(Q, np.full(M, t), c.table, c.T_flange_tool, static, have, qo, qdo, float(model.influence),
                    rows.shape[0], CHUNK, d, w)  # fmt: skip
        return d

    @property
    def waypoint(self) -> NDArray[np.float64] | None:
        """The posture (n,) (rad) the objective pulls towards now, or None (no clearer sample)."""
        return None if self._wp is None else self._wp.copy()

    @property
    def target(self) -> NDArray[np.float64] | None:
        """The clearest reachable sample (n,) (rad) the last scan chose, or None."""
        return None if self._target is None else self._target.copy()

    def _due(self, q: NDArray[np.float64]) -> bool:
        key = q.tobytes()
        if key != self._last_q:
            self._last_q = key
            self._evals += 1
        return self.t >= self._next - 1e-9 or self._evals > EVALS

    def _scan(self, q: NDArray[np.float64]) -> NDArray[np.float64] | None:
        arm, M = self.arm, self.samples
        self._target = None
        T = arm.fk(q, check_limits=False)  # a measured q may sit a rounding error past a limit
        c = arm.chain
        if self._Q is None:
            try:
                Q, self._closed, _, _ = _start_samples(arm, q.copy(), T, M, _TOL, _ITER)
            except (InputError, SingularityError):
                return None
            self._Q = np.ascontiguousarray(Q)
        ok = np.zeros(M, dtype=np.bool_)
        Ts = np.ascontiguousarray(np.broadcast_to(T, (M, 4, 4)))
        _P.project_many(Ts, self._Q, c.table, c.T_flange_tool, arm.lower, arm.upper, _TOL, _ITER, ok)
        d_now = self._distances(self._Q, self.t)
        if d_now is None:
            return None
        d = d_now
        if self.lead > 0.0 and self._moving:  # (fixed shapes and the other arm: where they are now)
            d_lead = self._distances(self._Q, self.t + self.lead)
            if d_lead is None:
                return None
            d = np.minimum(d_now, d_lead)
        passable = ok & (d_now >= self.d_clear)
        j = int(np.argmin(np.sum((self._Q - q) ** 2, axis=1)))
        best, best_score, way, far = j, d[j], 0, 0
        for sign in (1, -1):
            i = j
            for walked in range(1, M):
                i += sign
                if self._closed:
                    i %= M
                elif not 0 <= i < M:
                    break
                if i == j or not passable[i]:
                    break
                score = d[i] - self.cost * walked
                if score > best_score + self.margin:
                    best, best_score, way, far = i, score, sign, walked
        if best == j:
            return None
        self._target = self._Q[best].copy()
        # the waypoint on the way walked (on a loop the other way round may be blocked)
        w = j + way * min(far, self.hop)
        return self._Q[w % M].copy()

    def update(self, q: ArrayLike) -> None:
        """Scan at the posture q (n,) (rad) if one is due (``period`` s of controller time since the last,
        or more than :data:`EVALS` new postures): the resolvers call it through :meth:`add_to` once a
        step; :meth:`value` and :meth:`gradient` are the pull towards the waypoint it left."""
        qa = np.asarray(q, dtype=np.float64)
        if self._due(qa):
            self._wp = self._scan(qa)
            self.scans += 1
            self._next = self.t + self.period
            self._evals = 0

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """``p = -1/2 |e|^2`` for ``|e| <= reach``, ``-(reach |e| - reach^2 / 2)`` beyond (a Huber
        potential: its gradient is the pull ``e`` scaled to norm ``reach``), ``e = q_w - q``; 0 with no
        waypoint."""
        qa = np.asarray(q, dtype=np.float64)
        if self._wp is None:
            return np.zeros(qa.shape[:-1])
        r = np.linalg.norm(self._wp - qa, axis=-1)
        return -self.gain * np.where(r <= self.reach, 0.5 * r * r, self.reach * r - 0.5 * self.reach**2)

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        """The pull ``xi = gain e min(1, reach / |e|)``, ``e = q_w - q`` (rad); zeros with no waypoint."""
        qa = np.asarray(q, dtype=np.float64)
        if self._wp is None:
            return np.zeros_like(qa)
        return self.gain * self._pull(qa)

    def _pull(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """``q_w - q`` (rad), scaled down to norm ``reach`` where longer."""
        e = self._wp - q  # type: ignore[operator]
        r = np.linalg.norm(e, axis=-1, keepdims=True)
        return e * np.minimum(1.0, self.reach / np.maximum(r, 1e-300))

    def add_to(self, arm: Arm, q: NDArray[np.float64], weight: float, out: NDArray[np.float64]) -> None:
        """``out[:n] += weight * xi(q)`` and ``out[n] += weight * p(q)``: the resolvers' path (beside
        :meth:`Clearance.add_to <baxter_redundancy.control.objectives.Clearance.add_to>`, which then stays
        compiled).

        Args:
            arm: the arm (n joints).
            q: joint angles (n,) (rad), float64.
            weight: the objective's weight.
            out: (n + 1,) float64: the gradient (rad) then the value, accumulated.
        """
        qa = np.asarray(q, dtype=np.float64)
        self.update(qa)
        if self._wp is None:
            return
        n = self.arm.n
        out[:n] += weight * self.gradient(arm, qa)
        out[n] += weight * float(self.value(arm, qa))

    def describe(self) -> dict:
        return {"kind": self.name, "samples": self.samples, "period": self.period, "lead": self.lead,
                "d_clear": self.d_clear, "margin": self.margin, "cost": self.cost, "hop": self.hop,
                "gain": self.gain, "reach": self.reach}  # fmt: skip

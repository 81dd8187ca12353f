"""Global redundancy resolution along a tool path: dynamic programming over self-motion samples.

A reactive step (the QP with its dampers) sees only the present: a link slowed by its damper near an
obstacle can block the task while a clear posture exists elsewhere on the self-motion. The planner
looks at the whole path first (as Hauser & Emmons, T-ASE 2018, and Ferrentino et al., Robotics 2021,
do with a redundancy parameter):

1. **Samples.** The tool path (any :class:`~baxter_redundancy.loop.trajectory.Trajectory`) is sampled
   at the planning rate: poses ``T_k`` at ``t_k = k / rate``, k = 0..K. At ``t_0`` the start
   posture's self-motion is traced (:func:`~baxter_redundancy.analysis.selfmotion.trace_self_motion`)
   and cut into M postures evenly spaced in joint-space arc length, the start posture being sample 0.
   Each sample is carried to the next pose by the IK corrector seeded from its own last posture
   (minimum-norm re-projection, orthogonal to the self-motion, to ``tol``): sample j at every instant
   is the same point of the same self-motion component (the redundancy parameter is the arc length
   at ``t_0`` carried along the flow), so neighbouring samples stay neighbours and no sample jumps to
   another IK branch. A sample that leaves the joint limits or stops converging is invalid there.
2. **Scores.** Every sample (k, j) gets its clearance ``d`` (the smallest signed distance of the
   :class:`~baxter_redundancy.geometry.ProximityModel`'s pairs at time ``t_k``: the scene's obstacles
   where their known motion puts them, Baxter's body, the own links), its manipulability ``w`` and
   its joint-limit margin ``m`` (rad). Its score is the smallest normalised margin

       ``s = min((d - d_min) / d_ref, w / w_ref, m / m_ref)``

   and it is *clear* when ``d >= d_min`` (a hard constraint, like the joint limits).
3. **Edges.** Transitions happen over a stride of S instants (S dt s): from sample i at ``t_k`` to
   sample j at ``t_{k+S}`` when every joint's change fits ``speed_fraction`` of its speed cap in
   ``S dt`` and every sample between i and j (along the self-motion) is clear and valid at every
   instant of the stride (the posture passes over them). S is the smallest stride over which a
   neighbouring sample can be reached within the caps (so with M = 64 at 100 Hz, S is several
   instants); the edge's score is the smallest score over those samples and instants. The arm
   starts at rest (``start_at_rest``): over the first ``speed_fraction * accel_time`` s a move along
   the self-motion (beyond what staying at sample i moves the joints) may cover only what a joint
   leaving rest at the acceleration cap ``v_max / accel_time`` covers, ``v t^2 / (2 T)``, not
   ``v t`` (a plan that sweeps at full speed from t = 0 cannot be tracked: the controller's
   ``max_acceleration`` holds the arm back, and its catching up later overshoots the plan).
4. **Cost.** Maximise the smallest score over the whole path (the bottleneck: the plan's worst
   instant is as good as it can be), ties broken by the largest sum of edge scores less
   ``smoothness`` times the joint-space length (rad) of the moves. This is "maximise the smallest of
   the three margins" (the first choice of issue 20): a weighted sum would trade a near-contact at one
   instant for comfort elsewhere. With ``damper_gain`` (the QP's xi; ``damper_stop`` its d_s and the
   proximity model's influence its d_i) an edge's score is also at most its shortfall from the
   dampers' approach bound ``d' >= -xi (d - d_s) / (d_i - d_s)`` (in ``d_ref`` units, negative; +inf
   where the edge keeps to it): where some plan keeps to the bound the DP picks one, else the one that
   misses it least. A plan that brings an obstacle nearer faster than the dampers allow is one the
   tracking QP cannot follow: its link is slowed, the plan runs on, and the lag (over 1 rad in the
   benchmark's failures) puts the arm where the passage the plan used has closed. The bound changes
   only the choice among plans, never the verdict. Every plan also gives the least damper gain it
   keeps to per pair (:attr:`Plan.approach_gain`), which the tracker then uses
   (:func:`~baxter_redundancy.planning.tracking.tracking_gain`).
6. **Smoothing.** The continuous plan's postures go through two centred moving averages over
   ``2 accel_time`` each (the start posture and its slope kept), are re-projected onto the poses and
   measured again: the DP's moves change the joint velocities in steps at the stride boundaries
   (move, rest, move at one sample per stride), far past the acceleration cap; smoothed, a change
   of ``speed_fraction`` of a cap takes at least ``2 accel_time`` (the first step keeps the smoothed
   slope at the start: up to about a third of a cap on the family benchmark's scenes). If the smoothed postures are not
   all valid and clear or pass a speed cap, the plan keeps the DP's (``smooth``: on by default).
5. **The plan.** The chosen samples, linearly interpolated over each stride and re-projected onto
   the pose of every instant, give the posture at every ``t_k`` (the result checks that every step
   fits the caps and reports the largest fraction it uses). Between instants :meth:`Plan.q`
   interpolates linearly. The re-projection can move a posture past what step 3 checked: where a
   step then passes a joint's cap (``speed_ratio > 1``, seen with ``speed_fraction`` near 1), steps
   3-5 run again within a smaller share of the caps (the last ``speed_fraction`` times
   ``REPAIR_MARGIN / speed_ratio``, at most ``REPAIRS`` times), and a plan that still passes a cap
   is answered :class:`Infeasible` (``"unreachable"``): a feasible plan's steps fit the caps.

When no sequence exists the answer is :class:`Infeasible` with the first instant and the reason:
``"no clear posture"`` (no valid clear sample at ``t``) or ``"unreachable"`` (clear samples exist at
``t``, none within the speed caps, and the start's acceleration bound, from those reachable before). The verdict is about the start
posture's self-motion component, sampled M times: other IK components of the pose are reached only
by a stop (a reconfiguration) and are not searched; a finer sampling may find a narrow passage the M
samples miss. For ``"unreachable"`` the verdict adds the fewest stops for reconfiguration that pass the
whole path (a stop: the task waits at a stride boundary while the arm moves along its self-motion
through clear samples), found over reachable sets per number of stops. With ``allow_stops`` (fixed
obstacles) the answer is then a :class:`Plan` with those stops (:attr:`Plan.stops`): the segments
between them optimised as above, each stop a move along the self-motion at the stop's pose timed
within ``speed_fraction`` of the speed and acceleration caps, and the path's time paused for it
(:class:`~baxter_redundancy.planning.retiming.TimeMap`; :meth:`Plan.retimed` gives the path to track).

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.geometry import ProximityModel
    >>> from baxter_redundancy.loop import Line
    >>> from baxter_redundancy.planning import plan_path
    >>> arm = br.baxter.left_arm()
    >>> q0 = arm.pose("thesis_start")
    >>> path = Line.along(arm, q0, axis="y", speed=0.05, duration=1.0)
    >>> plan = plan_path(arm, path, q0, ProximityModel(arm), rate=50.0, samples=32)
    >>> plan.feasible, plan.q_samples.shape
    (True, (51, 7))
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.analysis.selfmotion import joint_limit_margin, trace_self_motion
from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry.proximity import ProximityModel
from baxter_redundancy.kinematics.ik import pose_errors
from baxter_redundancy.loop.trajectory import Trajectory
from baxter_redundancy.planning import _kernels as _P
from baxter_redundancy.planning.retiming import Paused, TimeMap
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Int, Real

__all__ = ["Infeasible", "Plan", "PlanOptions", "Stop", "plan_path"]

Reason = Literal["no clear posture", "unreachable", "start not clear"]


@dataclass(frozen=True)
class PlanOptions:
    """Settings of :func:`plan_path` (units: s, m, rad).

    Attributes:
        rate: planning rate (Hz): the path is sampled every 1 / rate s (at least one step within the
            path: rate >= 1 / its duration).
        samples: M, self-motion samples per instant (>= 4).
        d_min: the clearance a posture needs (m) to count as clear (hard); 0 = touching allowed.
        d_ref: clearance (m) above ``d_min`` worth one unit of score.
        w_ref: manipulability worth one unit of score (Baxter's arm: w is 0.05-0.15 away from
            singularities).
        m_ref: joint-limit margin (rad) worth one unit of score.
        speed_fraction: the share of each joint's speed cap an edge may use (< 1 leaves room for the
            re-projection between samples and for the controller's corrections; a plan whose
            re-projected steps pass a cap is searched again within a smaller share, see step 5).
        stride: instants per transition; None: the smallest that lets a neighbouring sample be
            reached within the caps (at most ``max_stride``).
        max_stride: the largest automatic stride.
        smoothness: the tie-break's weight of joint-space motion (1/rad).
        max_stops: the most reconfiguration stops searched for when no continuous plan exists.
        allow_stops: when no continuous plan exists but stops pass the path (fixed obstacles only),
            answer with a :class:`Plan` that stops the fewest times (:attr:`Plan.stops`) instead of
            :class:`Infeasible`.
        accel_time: a stop's self-motion reaches ``speed_fraction`` of a joint's speed cap no faster
            than in this time (s): the acceleration cap is ``speed_fraction * v_max / accel_time``
            (the controller's default ``max_acceleration`` is ``v_max / 0.25 s``).
        stop_ramp: the path slows to rest over this time (s) before a stop and speeds up over it
            after (:class:`~baxter_redundancy.planning.retiming.TimeMap`); shorter where stops are
            close together or near the start.
        tol: IK tolerance of every planned posture (m and rad).
        max_iter: corrector iterations per pose.
        smooth: smooth a continuous plan's postures over ``2 accel_time`` (step 6).
        start_at_rest: the self-motion leaves rest at the start within the acceleration cap
            ``v_max / accel_time`` (step 3).
        damper_gain: the tracking QP's damper gain xi (m/s): prefer plans within its approach bound
            (step 4); None: no such preference (the config path passes ``[controller].xi``).
        damper_stop: the dampers' stopping distance d_s (m) (``[controller].d_s``); with
            ``damper_gain``, below the proximity model's influence (their d_i).
    """

    rate: float = 100.0
    samples: int = 64
    d_min: float = 0.01
    d_ref: float = 0.05
    w_ref: float = 0.05
    m_ref: float = 0.2
    speed_fraction: float = 0.8
    stride: int | None = None
    max_stride: int = 50
    smoothness: float = 0.01
    max_stops: int = 5
    allow_stops: bool = False
    accel_time: float = 0.25
    stop_ramp: float = 0.5
    tol: float = 1e-9
    max_iter: int = 20
    smooth: bool = True
    start_at_rest: bool = True
    damper_gain: float | None = None
    damper_stop: float = 0.005

    def __post_init__(self) -> None:
        pos = Real(0.0, open_lo=True)
        for name in ("rate", "d_ref", "w_ref", "m_ref", "tol", "accel_time"):
            pos.check(getattr(self, name), name, InputError)
        if self.damper_gain is not None:
            pos.check(self.damper_gain, "damper_gain", InputError)
        Real(0.0).check(self.damper_stop, "damper_stop", InputError)
        Real().check(self.d_min, "d_min", InputError)
        Real(0.0, 1.0, open_lo=True).check(self.speed_fraction, "speed_fraction", InputError)
        Real(0.0).check(self.smoothness, "smoothness", InputError)
        Real(0.0).check(self.stop_ramp, "stop_ramp", InputError)
        if not isinstance(self.allow_stops, bool):
            raise InputError(f"allow_stops must be True or False, got {self.allow_stops!r}")
        Int(4, what="an integer >= 4").check(self.samples, "samples", InputError)
        Int(1, what="a positive integer").check(self.max_stride, "max_stride", InputError)
        Int(1, what="a positive integer").check(self.max_iter, "max_iter", InputError)
        Int(0, what="a non-negative integer").check(self.max_stops, "max_stops", InputError)
        if self.stride is not None:
            Int(1, what="a positive integer").check(self.stride, "stride", InputError)


@dataclass(frozen=True, eq=False)
class Stop:
    """One stop for reconfiguration of a :class:`Plan`: the tool holds the pose of path instant
    ``index`` while the arm moves along its self-motion from the arriving to the departing posture.

    Attributes:
        index: the path instant k of the stop. path_time: its time on the path, t_k (s).
        t: the run time (s) the pause begins (the path slowed to rest over ``ramp`` s before).
        duration: the pause (s): the move's time at ``speed_fraction`` of the speed and acceleration
            caps, a whole number of planning steps. ramp: the path's slow-down (and speed-up) time (s).
        q: the move's postures every planning step (m + 1, n) (rad), on the pose of instant k:
            ``q[0]`` the arriving posture, ``q[-1]`` the departing one (``Plan.q_samples[index]``).
        clearance: their smallest signed distance (m + 1,) (m).
        from_sample, to_sample: the self-motion samples the move joins.
        speed_ratio: the move's largest ``|dq| / (v_max dt)`` (<= speed_fraction).
        accel_ratio: its largest ``|d2q| / (a_max dt^2)``, a_max = v_max / accel_time (<= speed_fraction).
    """

    index: int
    path_time: float
    t: float
    duration: float
    ramp: float
    q: NDArray[np.float64]
    clearance: NDArray[np.float64]
    from_sample: int
    to_sample: int
    speed_ratio: float
    accel_ratio: float


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned posture sequence along a path (K + 1 instants), with stops if it needs them.

    Attributes:
        arm: the arm.
        times: the path's instants t_k (K + 1,) (s).
        q_samples: the posture at every instant (K + 1, n) (rad), on the path's pose to ``tol``
            (at a stop's instant: the posture it departs with).
        clearance: its smallest signed distance to the proximity model's shapes (K + 1,) (m),
            capped at the model's influence distance.
        w: its manipulability (K + 1,).
        limit_margin: its distance to the nearest joint limit (K + 1,) (rad).
        score: the per-instant score ``min((d - d_min) / d_ref, w / w_ref, m / m_ref)`` (K + 1,).
        cost: the plan's bottleneck: the smallest score of its edges (the quantity maximised; with
            stops, the smallest over the segments between them); negative where the DP's best plan
            misses the dampers' approach bound (step 4; ``damper_gain``).
        speed_ratio: the largest ``|dq| / (v_max dt)`` over the steps and joints (<= 1: within caps),
            the stops' moves included.
        position_error: |p_k - p(q_k)| of every planned posture (K + 1,) (m), recomputed by FK.
        orientation_error: the rotation angle to the path's orientation (K + 1,) (rad).
        stride: instants per transition. samples: M. nodes: the chosen sample at every stride
            boundary (K // stride + 1 or + 2,) int (after the stop, at a stop).
        options: the settings used.
        stops: the stops for reconfiguration (:class:`Stop`), () for a continuous plan (the fewest
            that pass the path: made only with ``allow_stops``).
        time_map: the run time -> path time map of the stops
            (:class:`~baxter_redundancy.planning.retiming.TimeMap`), None without stops. The plan's
            :meth:`q` and :meth:`qdot` take the run's time; :meth:`retimed` gives the path to track.
        approach_gain: the smallest damper gain xi (m/s) under which every pair of the proximity
            model keeps to the dampers' approach bound along the planned postures (the stops' moves
            included), with the model's influence as d_i and ``damper_stop`` as d_s: the largest
            ``-(d_i - d_s) / dt * ln((d_{k+1} - d_s) / (min(d_k, d_i) - d_s))`` over the pairs and
            steps that come nearer within d_i (0 where none does; inf where one reaches d_s). The
            tracking QP needs a gain of at least this to follow the plan
            (:func:`~baxter_redundancy.planning.tracking.tracking_gain`).
    """

    arm: Arm
    times: NDArray[np.float64]
    q_samples: NDArray[np.float64]
    clearance: NDArray[np.float64]
    w: NDArray[np.float64]
    limit_margin: NDArray[np.float64]
    score: NDArray[np.float64]
    cost: float
    speed_ratio: float
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    stride: int
    samples: int
    nodes: NDArray[np.int64]
    options: PlanOptions = field(repr=False)
    stops: tuple[Stop, ...] = ()
    time_map: TimeMap | None = field(default=None, repr=False)
    approach_gain: float = 0.0

    feasible = True

    @property
    def duration(self) -> float:
        """The path's last instant (s)."""
        return float(self.times[-1])

    @property
    def run_duration(self) -> float:
        """The run's length (s): the path's plus every stop's pause and ramp."""
        return self.duration + (0.0 if self.time_map is None else self.time_map.extra)

    @property
    def within_dampers(self) -> bool:
        """Whether the plan keeps to the tracking QP's damper approach bound (step 4), i.e.
        :attr:`cost` >= 0; True when it was planned without ``damper_gain``. A plan that misses it
        is one the tracker may lag: on the family benchmark every plan + track failure was such a
        plan (docs/benchmarks/avoidance.md)."""
        return bool(self.cost >= 0.0)

    @property
    def damper_shortfall(self) -> float:
        """How far (m, in a stride) the plan's fastest approach misses the dampers' bound
        (``-cost * d_ref``); 0 for a plan within it."""
        return 0.0 if self.within_dampers else float(-self.cost * self.options.d_ref)

    @property
    def min_clearance(self) -> float:
        """The smallest clearance (m) of the planned postures, the stops' moves included."""
        return float(min([self.clearance.min(), *(s.clearance.min() for s in self.stops)]))

    def retimed(self, trajectory: Trajectory) -> Trajectory:
        """The trajectory to track with this plan: ``trajectory`` itself, or with the plan's pauses
        inserted (:class:`~baxter_redundancy.planning.retiming.Paused`) when it stops."""
        return trajectory if self.time_map is None else Paused(trajectory, self.time_map)

    def sampled(self, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The planned postures every dt (s) of the run: (times (N,) from 0 to :attr:`run_duration`,
        postures (N, n) (rad)), the stops' moves included (for records and figures)."""
        t = np.arange(0.0, self.run_duration + 0.5 * dt, dt)
        return t, np.array([self._interp(float(x))[0] for x in t])

    def q(self, t: float) -> NDArray[np.float64]:
        """The planned posture (n,) at run time t (s): linear between instants, held outside."""
        return self._interp(t)[0]

    def qdot(self, t: float) -> NDArray[np.float64]:
        """The planned joint velocity (n,) (rad/s) at run time t: the slope of the step holding t (0 outside)."""
        return self._interp(t)[1]

    def _interp(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self.time_map is None:
            return self._on_path(t)
        i, since = self.time_map.pause_at(t)
        if i >= 0:
            Qs, dt = self.stops[i].q, 1.0 / self.options.rate
            m = Qs.shape[0] - 1
            x = min(since / dt, float(m))
            k = min(int(x), m - 1)
            return Qs[k] + (x - k) * (Qs[k + 1] - Qs[k]), (Qs[k + 1] - Qs[k]) / dt
        tau, rate = self.time_map.path_time(t)
        q, v = self._on_path(float(tau[0]))
        return q, v * float(rate[0])

    def _on_path(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        ts, Q = self.times, self.q_samples
        if not t > ts[0]:
            return Q[0].copy(), np.zeros(Q.shape[1])
        if t >= ts[-1]:
            return Q[-1].copy(), np.zeros(Q.shape[1])
        dt = ts[1] - ts[0]
        k = min(int((t - ts[0]) / dt), len(ts) - 2)
        f = (t - ts[k]) / dt
        end = Q[k + 1]
        for s in self.stops:  # the step arriving at a stop ends at the arriving posture
            if s.index == k + 1:
                end = s.q[0]
        v = (end - Q[k]) / dt
        return Q[k] + f * (end - Q[k]), v


@dataclass(frozen=True)
class Infeasible:
    """No continuous plan: where and why.

    Attributes:
        t: the first instant (s) the plan cannot pass. index: its sample index k.
        reason: ``"no clear posture"`` (no valid sample of the self-motion with d >= d_min at t),
            ``"unreachable"`` (clear samples exist at t, none reachable within the speed caps from
            the samples reachable before) or ``"start not clear"`` (the start posture itself has
            d < d_min: t = 0).
        best_clearance: the largest clearance of a valid sample at t (m; -inf if none is valid).
        reached: the last instant (s) some sample was still reachable.
        message: one readable sentence.
        stops: the fewest stops for reconfiguration that pass the whole path (a stop: the task waits
            at a stride boundary while the arm moves along its self-motion, through clear samples, to
            another posture), or None when stops do not help (no clear posture at some instant) or
            more than ``PlanOptions.max_stops`` would be needed.
        stop_times: the instants (s) of those stops, ().
    """

    t: float
    index: int
    reason: Reason
    best_clearance: float
    reached: float
    message: str
    stops: int | None = None
    stop_times: tuple[float, ...] = ()

    feasible = False


MAX_POSTURES = 4_000_000
"""The most postures ((K + 1) instants x M samples) a plan may hold: 224 MB of joint values for a
7-joint arm, about a minute of planning; an hour's path at 100 Hz (23 million) would take gigabytes."""


def _check_inputs(
    arm: Arm, trajectory: Trajectory, q0: ArrayLike, proximity: ProximityModel
) -> NDArray[np.float64]:
    if not isinstance(arm, Arm):
        raise InputError(f"arm must be an Arm, got {type(arm).__name__}")
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"trajectory must be a loop Trajectory, got {type(trajectory).__name__}")
    if not isinstance(proximity, ProximityModel):
        raise InputError(f"proximity must be a ProximityModel, got {type(proximity).__name__}")
    if proximity.arm is not arm and proximity.arm.name != arm.name:
        raise InputError(f"the proximity model is of arm {proximity.arm.name!r}, not {arm.name!r}")
    if proximity.other_arm is not None:
        raise InputError(
            "the planner does not model the other arm yet: use a ProximityModel without other_arm"
        )
    return arm.check(q0).astype(np.float64)


def _start_samples(
    arm: Arm, q0: NDArray[np.float64], T0: NDArray[np.float64], M: int, tol: float, max_iter: int
) -> tuple[NDArray[np.float64], bool, int, NDArray[np.bool_]]:
    """M postures of q0's self-motion at T0, evenly spaced in arc length: (postures (M, n), closed?,
    the index of q0 among them (0 on a closed curve), on the pose within the limits (M,)). A curve that
    closes only modulo 2 pi (:attr:`~baxter_redundancy.analysis.selfmotion.SelfMotion.seam`: its ends a
    joint's full turn apart) is sampled as an open one with q0 in the middle: the half of the loop
    behind q0 a full turn back on those joints (the joint values the arm reaches by moving that way;
    samples the turn puts past a limit are invalid), the far ends a turn apart and not neighbours."""
    sm = trace_self_motion(arm, q0, T0, step=0.05)
    s = sm.s
    if sm.seam:  # M samples around the loop, q0 in the middle, the half behind it a full turn back
        L = sm.loop_length
        j0 = M // 2
        arc = (np.arange(M) - j0) * (L / M)
        out, ok = sm.at_arc(arc % L, tol=tol, max_iter=max_iter)
        turn = sm.q[-1] + sm.closing_gap - sm.q[0]  # whole turns of the joints that came round
        out[arc < 0] -= turn
        ok &= np.all((out >= arm.lower) & (out <= arm.upper), axis=1)
        out[j0] = q0
        ok[j0] = True
        return np.ascontiguousarray(out), False, j0, ok
    if sm.closed:
        want = (s[sm.start_index] + sm.loop_length * np.arange(M) / M) % sm.loop_length
        i0 = 0
    else:
        h = (s[-1] - s[0]) / (M - 1)  # an even grid through the start: q0 is a sample, no uneven gap
        if not h > 0:
            raise InputError("the start posture's self-motion is a single point (at the joint limits)")
        i0 = int(np.floor((s[sm.start_index] - s[0]) / h))
        want = np.minimum(s[sm.start_index] + (np.arange(M) - i0) * h, s[-1])
    out, ok = sm.at_arc(want, tol=tol, max_iter=max_iter)
    j0 = 0 if sm.closed else i0
    out[j0] = q0
    ok[j0] = True
    return out, sm.closed, j0, ok


def plan_path(
    arm: Arm,
    trajectory: Trajectory,
    q0: ArrayLike,
    proximity: ProximityModel,
    options: PlanOptions | None = None,
    **overrides: object,
) -> Plan | Infeasible:
    """Plan the postures along ``trajectory`` from ``q0`` (see the module docstring).

    Args:
        arm: the arm (7 joints: its self-motion is a curve).
        trajectory: the tool path in {0} (its ``duration`` sets the last instant).
        q0: the start posture (n,) (rad), on the path's first pose (to 1e-4).
        proximity: what the arm must stay clear of, with the known motion of moving obstacles.
        options: :class:`PlanOptions`; keyword ``overrides`` replace single fields (``rate=50.0``).

    Returns:
        A :class:`Plan`, or :class:`Infeasible` with the first instant that cannot be passed.

    Raises:
        InputError: a bad argument (named), or q0 off the path's first pose.
        SingularityError: J is rank deficient at q0 (its self-motion is not a curve there).
    """
    opt = options if options is not None else PlanOptions()
    if overrides:
        known = set(PlanOptions.__dataclass_fields__)
        bad = sorted(set(overrides) - known)
        if bad:
            raise InputError(f"unknown plan option(s) {', '.join(bad)}; known: {', '.join(sorted(known))}")
        opt = PlanOptions(**{**{k: getattr(opt, k) for k in known}, **overrides})  # type: ignore[arg-type]
    q0 = _check_inputs(arm, trajectory, q0, proximity)
    if opt.damper_gain is not None and not opt.damper_stop < proximity.influence:
        raise InputError(
            f"damper_stop = {opt.damper_stop:g} m must be below the proximity model's influence "
            f"{proximity.influence:g} m (the dampers' d_i: they act between d_s and d_i)"
        )
    dt = 1.0 / opt.rate
    if 0.0 < trajectory.duration * opt.rate < 1.0 - 1e-9:  # (a path of no duration: one step, held)
        raise InputError(
            f"rate = {opt.rate:g} Hz gives no planning step within the path's {trajectory.duration:g} s (its one "
            f"step would end at {dt:g} s): need rate >= 1 / duration = {1.0 / trajectory.duration:g} Hz"
        )
    K = max(1, math.ceil(trajectory.duration * opt.rate - 1e-9))
    M = int(opt.samples)
    if (K + 1) * M > MAX_POSTURES:
        raise InputError(
            f"the plan would hold {K + 1} instants x {M} samples = {(K + 1) * M:,} postures "
            f"(about {(K + 1) * M * arm.n * 8 / 1e6:,.0f} MB for the postures alone; at most {MAX_POSTURES:,}): "
            "plan a shorter path, at a lower rate or with fewer samples"
        )
    times = np.arange(K + 1) * dt
    Ts = np.ascontiguousarray(trajectory.sample(times).poses())
    dp, ang = pose_errors(arm, q0, Ts[0])
    if dp > 1e-4 or ang > 1e-4:
        raise InputError(
            f"q0 is not on the path's first pose (position error {float(dp):.3g} m, orientation error "
            f"{float(ang):.3g} rad; need <= 1e-4)"
        )
    c = arm.chain
    Q0, closed, j0, on0 = _start_samples(arm, q0, Ts[0], M, opt.tol, opt.max_iter)
    Q = np.empty((K + 1, M, arm.n))
    Q[0] = Q0
    valid = np.zeros((K + 1, M), dtype=np.bool_)
    valid[0] = on0
    _P.continue_nodes(Ts, Q, c.table, c.T_flange_tool, arm.lower, arm.upper, opt.tol, opt.max_iter, valid)
    d, w = _measure(arm, proximity, Q.reshape(-1, arm.n), np.repeat(times, M))
    d, w = d.reshape(K + 1, M), w.reshape(K + 1, M)
    margin = joint_limit_margin(arm, Q)
    score = np.minimum(np.minimum((d - opt.d_min) / opt.d_ref, w / opt.w_ref), margin / opt.m_ref)
    ok = valid & (d >= opt.d_min)
    score = np.where(ok, score, -np.inf)
    if not ok[0, j0]:
        return Infeasible(
            0.0, 0, "start not clear", float(d[0, j0]), 0.0,
            f"the start posture is not clear: d = {1e3 * d[0, j0]:.1f} mm < d_min = {1e3 * opt.d_min:.1f} mm",
        )  # fmt: skip
    grid = (arm, proximity, Ts, times, Q, ok, d, valid, score, closed, j0)
    out = _search(*grid, opt)
    sopt, tried = opt, []
    for _ in range(REPAIRS):  # the re-projection moved the postures past the caps: search tighter
        if not isinstance(out, Plan) or out.speed_ratio <= 1.0:
            break
        tried.append((sopt.speed_fraction, out.speed_ratio))
        sopt = dataclasses.replace(sopt, speed_fraction=sopt.speed_fraction * REPAIR_MARGIN / out.speed_ratio)
        out = _search(*grid, sopt)
    how = ", ".join(f"{f:.4g} used {r:.4f}" for f, r in tried)
    note = (f" (searched within {sopt.speed_fraction:.4g} of the speed caps: re-projected onto the path, the "
            f"plans found at speed fraction {how} of a cap)" if tried else "")  # fmt: skip
    if isinstance(out, Plan) and out.speed_ratio > 1.0:
        return _over_caps(out, d, valid, note)
    if isinstance(out, Infeasible):
        return dataclasses.replace(out, message=out.message + note) if tried else out
    return dataclasses.replace(out, options=opt, approach_gain=_approach_gain(out, proximity, opt))


REPAIRS = 4
"""How often :func:`plan_path` searches again, within a smaller share of the speed caps, when the dense
plan's re-projection onto the path's poses moved a step past a joint's cap (``speed_ratio > 1``)."""

REPAIR_MARGIN = 0.99
"""Such a new search's speed fraction: the last one's times this, divided by the speed ratio it gave."""


def _over_caps(plan: Plan, d: NDArray[np.float64], valid: NDArray[np.bool_], note: str) -> Infeasible:
    """The verdict on a plan whose steps still pass a joint's speed cap after the repairs: unreachable
    at the first instant a step passing a cap arrives at."""
    dt = dt_of(plan.times)
    over = np.abs(np.diff(plan.q_samples, axis=0)) / (plan.arm.velocity_limits * dt) > 1.0
    k = int(np.flatnonzero(over.any(axis=1))[0]) + 1 if over.any() else len(plan.times) - 1
    best = float(np.where(valid[k], d[k], -np.inf).max())
    msg = (f"clear postures exist at t = {plan.times[k]:.3f} s, but the step there passes a joint's speed cap "
           f"once re-projected onto the path (speed ratio {plan.speed_ratio:.4f} > 1){note}")  # fmt: skip
    return Infeasible(float(plan.times[k]), k, "unreachable", best, float(plan.times[k - 1]), msg)


def _search(
    arm: Arm,
    proximity: ProximityModel,
    Ts: NDArray[np.float64],
    times: NDArray[np.float64],
    Q: NDArray[np.float64],
    ok: NDArray[np.bool_],
    d: NDArray[np.float64],
    valid: NDArray[np.bool_],
    score: NDArray[np.float64],
    closed: bool,
    j0: int,
    opt: PlanOptions,
) -> Plan | Infeasible:
    """Steps 3-5 of the module docstring on the sampled grid: the DP, the verdict (and stops), the plan."""
    dt, K = dt_of(times), len(times) - 1
    vmax = arm.velocity_limits
    S = opt.stride if opt.stride is not None else _auto_stride(Q[0], vmax, dt, opt, closed)
    bounds = np.unique(np.r_[np.arange(0, K, S), K])
    appr = _approach(d, proximity, dt, opt)
    step = vmax * opt.speed_fraction * dt
    nodes, cost, fail = _dp(Q, ok, score, bounds, step, closed, opt.smoothness, j0, appr, _ramp(opt))
    if fail is not None:
        v = _verdict(fail, Q, ok, d, valid, bounds, times, step, closed, j0, arm, opt)
        if v.reason == "unreachable" and opt.max_stops > 0:
            found = _fewest_stops(Q, ok, bounds, step, closed, j0, opt.max_stops, _ramp(opt))
            if found is not None:
                stops = [int(bounds[s]) for s, _, _ in found[0]]
                if opt.allow_stops and not proximity.scene.moving:
                    return _stopped(
                        arm, proximity, Ts, times, Q, ok, score, bounds, S, closed, j0, found, opt, appr
                    )
                note = (" (a plan with stops is made for fixed obstacles only: their motion during the pauses "
                        "is not checked)" if opt.allow_stops else "")  # fmt: skip
                v = dataclasses.replace(
                    v, stops=len(stops), stop_times=tuple(float(times[k]) for k in stops),
                    message=f"{v.message}; {len(stops)} stop(s) for reconfiguration would pass it "
                    f"(at t = {', '.join(f'{times[k]:.2f}' for k in stops)} s){note}",
                )  # fmt: skip
        return v
    plan = _dense(arm, proximity, Ts, times, Q, nodes, nodes, bounds, cost, S, opt)
    return _smoothed(plan, proximity, Ts, opt) if opt.smooth else plan


def _box(x: NDArray[np.float64], h: int) -> NDArray[np.float64]:
    """The centred moving average of x (N, n) over 2h + 1 rows, x extended by point reflection about
    its first row (which keeps it and the slope there) and mirrored about its last (at rest there)."""
    N = x.shape[0]
    h = min(h, N - 1)
    if h < 1:
        return x.copy()
    ext = np.concatenate([2.0 * x[0] - x[h:0:-1], x, x[-2 : -h - 2 : -1]])  # (N + 2h, n)
    c = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(ext, axis=0)])
    return (c[2 * h + 1 :] - c[:N]) / (2 * h + 1)


def _smoothed(plan: Plan, proximity: ProximityModel, Ts: NDArray[np.float64], opt: PlanOptions) -> Plan:
    """Step 6 of the module docstring: the continuous plan's postures through two centred moving
    averages over ``2 accel_time`` each (the start posture kept), re-projected onto the poses and
    measured again; the plan as the DP found it when the smoothed one is not valid and clear, or
    passes a speed cap."""
    arm, times = plan.arm, plan.times
    h = round(opt.accel_time * opt.rate)
    if h < 1 or len(times) < 3:
        return plan
    q = _box(_box(plan.q_samples, h), h)
    q[0] = plan.q_samples[0]  # (kept up to rounding by the reflection: exactly)
    c = arm.chain
    sub, good = np.ascontiguousarray(q[1:]), np.zeros(len(q) - 1, dtype=np.bool_)
    _P.project_many(np.ascontiguousarray(Ts[1:]), sub, c.table, c.T_flange_tool, arm.lower, arm.upper, opt.tol,
                    opt.max_iter, good)  # fmt: skip
    q[1:] = sub
    d, w = _measure(arm, proximity, q, times)
    dt = dt_of(times)
    ratio = float(np.max(np.abs(np.diff(q, axis=0)) / (arm.velocity_limits * dt)))
    if not good.all() or d.min() < opt.d_min or ratio > 1.0:
        return plan
    margin = joint_limit_margin(arm, q)
    score = np.minimum(np.minimum((d - opt.d_min) / opt.d_ref, w / opt.w_ref), margin / opt.m_ref)
    ep, eo = pose_errors(arm, q, Ts)
    return dataclasses.replace(plan, q_samples=q, clearance=d, w=w, limit_margin=margin, score=score,
                               speed_ratio=ratio, position_error=ep, orientation_error=eo)  # fmt: skip


def _ramp(opt: PlanOptions) -> float:
    """The instants a joint takes from rest to ``speed_fraction`` of its cap at the acceleration cap
    ``v_max / accel_time``."""
    return opt.speed_fraction * opt.accel_time * opt.rate if opt.start_at_rest else 0.0


def _span(bounds: NDArray[np.int64], ramp: float) -> NDArray[np.float64]:
    """Per segment of ``bounds`` (instants from the start, its first 0), the instants of motion at
    ``speed_fraction`` of the caps that a joint leaving rest at instant 0 covers within it: b - a
    after ``ramp`` instants, ``(b^2 - a^2) / (2 ramp)`` before (the acceleration cap)."""
    b = np.asarray(bounds, dtype=np.float64) - float(bounds[0])
    if not ramp > 0:
        return np.diff(b)
    P = np.where(b <= ramp, b * b / (2.0 * ramp), b - 0.5 * ramp)
    return np.diff(P)


_NO_APPROACH = (np.zeros((1, 1)), np.array([-1.0, 0.0, 0.0, 1.0]))  # the verdict's DP: no approach bound


def _approach(
    d: NDArray[np.float64], proximity: ProximityModel, dt: float, opt: PlanOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The clearances and the dampers' approach bound (decay per instant, d_s, d_i, d_ref) of the DP's
    edges (:func:`._kernels.approach_score`); none (decay -1) without ``damper_gain``."""
    d_i = float(proximity.influence)
    if opt.damper_gain is None or not d_i > opt.damper_stop:
        return np.ascontiguousarray(d), _NO_APPROACH[1]
    decay = math.exp(-opt.damper_gain * dt / (d_i - opt.damper_stop))
    return np.ascontiguousarray(d), np.array([decay, opt.damper_stop, d_i, opt.d_ref])


def _measure(
    arm: Arm, model: ProximityModel, Q: NDArray[np.float64], times: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    static, rows, _ = model.compiled
    have, qo, qdo = model.other_state()
    N = Q.shape[0]
    d, w = np.empty(N), np.empty(N)
    c = arm.chain
    _P.measures(np.ascontiguousarray(Q), np.ascontiguousarray(times), c.table, c.T_flange_tool, static, have,
                qo, qdo, float(model.influence), rows.shape[0], 64, d, w)  # fmt: skip
    return d, w


def _auto_stride(
    Q0: NDArray[np.float64], vmax: NDArray[np.float64], dt: float, opt: PlanOptions, closed: bool
) -> int:
    """The smallest stride over which every neighbouring sample is reachable within the caps (at t_0)."""
    gaps = np.abs(np.diff(np.vstack([Q0, Q0[:1]]) if closed else Q0, axis=0))  # (M or M - 1, n)
    need = float(np.max(gaps / vmax)) / (opt.speed_fraction * dt)
    return int(np.clip(math.ceil(need * 1.1), 1, opt.max_stride))


def _dp(
    Q: NDArray[np.float64],
    ok: NDArray[np.bool_],
    score: NDArray[np.float64],
    bounds: NDArray[np.int64],
    step: NDArray[np.float64],
    closed: bool,
    smooth: float,
    j0: int,
    appr: tuple[NDArray[np.float64], NDArray[np.float64]],
    ramp: float,
) -> tuple[NDArray[np.int64], float, int | None]:
    """The compiled DP (:func:`._kernels.bottleneck_dp`) and its back-tracking: (the chosen sample at
    every boundary, the bottleneck, None), or (empty, -inf, the segment where the set emptied)."""
    M = Q.shape[1]
    back = np.zeros((len(bounds) - 1, M), dtype=np.int64)
    V, Ssum, fail = _P.bottleneck_dp(Q, ok, score, bounds, _span(bounds, ramp), step, closed, float(smooth), j0, back,
                                     *appr)  # fmt: skip
    if fail >= 0:
        return np.zeros(0, np.int64), -np.inf, int(fail)
    best = V.max()
    cands = np.flatnonzero(V >= best)
    j = int(cands[np.argmax(Ssum[cands])])
    nodes = [j]
    for s in range(len(bounds) - 2, -1, -1):
        j = (j - int(back[s, j])) % M if closed else j - int(back[s, j])
        nodes.append(j)
    return np.array(nodes[::-1], dtype=np.int64), float(best), None


def _verdict(
    seg: int,
    Q: NDArray[np.float64],
    ok: NDArray[np.bool_],
    d: NDArray[np.float64],
    valid: NDArray[np.bool_],
    bounds: NDArray[np.int64],
    times: NDArray[np.float64],
    step: NDArray[np.float64],
    closed: bool,
    j0: int,
    arm: Arm,
    opt: PlanOptions,
) -> Infeasible:
    """Where the reachable set empties, at the resolution of the instants (not the stride)."""
    clear_any = ok.any(axis=1)
    a, b = int(bounds[seg]), int(bounds[min(seg + 1, len(bounds) - 1)])
    k_fail = b
    zero = np.zeros(ok.shape)
    for m in range(1, b - a + 1):  # the strides before, then one edge from a to a + m
        sub = np.r_[bounds[: seg + 1], a + m].astype(np.int64)
        back = np.zeros((len(sub) - 1, Q.shape[1]), dtype=np.int64)
        span = _span(sub, _ramp(opt))
        if _P.bottleneck_dp(Q, ok, zero, sub, span, step, closed, 0.0, j0, back, *_NO_APPROACH)[2] >= 0:
            k_fail = a + m
            break
    if seg == 0 and not ok[0, j0]:
        k_fail = 0
    no_clear = np.flatnonzero(~clear_any[: k_fail + 1])
    k = int(no_clear[0]) if no_clear.size else k_fail
    reason: Reason = "no clear posture" if not clear_any[k] else "unreachable"
    dv = np.where(valid[k], d[k], -np.inf)
    best = float(dv.max())
    reached = float(times[max(k - 1, 0)])
    if reason == "no clear posture" and not valid[k].any():
        inside = ((Q[k] >= arm.lower) & (Q[k] <= arm.upper)).all(axis=1)
        msg = (f"no valid posture of the start posture's self-motion at t = {times[k]:.3f} s: of its "
               f"{Q.shape[1]} samples, {int(inside.sum())} did not converge onto the pose (to tol = {opt.tol:g} "
               f"within max_iter = {opt.max_iter} corrector iterations) and {int((~inside).sum())} left the "
               "joint limits")  # fmt: skip
    elif reason == "no clear posture":
        msg = (f"no clear posture of the start posture's self-motion at t = {times[k]:.3f} s "
               f"(the best sample clears by {1e3 * best:.1f} mm)")  # fmt: skip
    else:
        msg = (f"clear postures exist at t = {times[k]:.3f} s, but none is reachable within the speed caps "
               f"from the postures reachable before")  # fmt: skip
    return Infeasible(float(times[k]), k, reason, best, reached, msg)


def _fewest_stops(
    Q: NDArray[np.float64],
    ok: NDArray[np.bool_],
    bounds: NDArray[np.int64],
    step: NDArray[np.float64],
    closed: bool,
    j0: int,
    max_stops: int,
    ramp: float,
) -> tuple[list[tuple[int, int, int]], NDArray[np.int64], NDArray[np.int64]] | None:
    """The fewest stops that pass the whole path, or None (more than ``max_stops``, or none needed).

    Returns ``(moves, n_in, n_out)``: per stop (boundary index s, from sample, to sample), in order;
    the sample arriving at and departing from every boundary (equal where no stop is).

    Reachable sets per number of stops L = 0..max_stops at every stride boundary: a stride grows each
    set by one edge (:func:`._kernels.grow_once`); at the boundary a stop floods a set of L stops
    along the runs of clear samples into the set of L + 1 (:func:`._kernels.flood`). Back-tracking
    from the end finds the boundaries where the stops happen.
    """
    M, B, L1 = Q.shape[1], len(bounds), max_stops + 1
    R = np.zeros((B, L1, M), dtype=np.bool_)  # after the stops at the boundary
    G = np.zeros((B, L1, M), dtype=np.bool_)  # after the stride's growth, before the stops
    grow_pred = np.full((B, L1, M), -1, dtype=np.int64)
    stop_pred = np.full((B, L1, M), -1, dtype=np.int64)
    G[0, 0, j0] = ok[0, j0]
    tmp, pred = np.zeros(M, dtype=np.bool_), np.zeros(M, dtype=np.int64)
    span = _span(bounds, ramp)
    for s in range(B):
        if s:
            a, b = int(bounds[s - 1]), int(bounds[s])
            for L in range(L1):
                _P.grow_once(
                    Q, ok, a, b, float(span[s - 1]), step, closed, R[s - 1, L], G[s, L], grow_pred[s, L]
                )
        k = int(bounds[s])
        R[s, 0] = G[s, 0]
        for L in range(1, L1):
            _P.flood(ok[k], closed, R[s, L - 1], tmp, pred)
            new = tmp & ~G[s, L]
            R[s, L] = G[s, L] | tmp
            stop_pred[s, L] = np.where(new, pred, -1)
    done = [L for L in range(L1) if R[B - 1, L].any()]
    if not done or done[0] == 0:
        return None
    L = done[0]
    j = int(np.flatnonzero(R[B - 1, L])[0])
    moves: list[tuple[int, int, int]] = []
    n_in, n_out = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
    for s in range(B - 1, -1, -1):
        n_out[s] = j
        while L > 0 and stop_pred[s, L, j] >= 0 and not G[s, L, j]:
            i = int(stop_pred[s, L, j])
            moves.append((s, i, j))
            j, L = i, L - 1
        n_in[s] = j
        if s:
            j = int(grow_pred[s, L, j])
    return moves[::-1], n_in, n_out


def _run_path(okk: NDArray[np.bool_], i: int, j: int, closed: bool) -> list[int]:
    """The samples from i to j along the self-motion through ``okk`` samples only (the shorter way
    round on a closed curve): a stop's move."""
    M = okk.shape[0]
    best: list[int] | None = None
    for sgn in (1, -1):
        idx, k = [i], i
        while k != j:
            k = k + sgn
            if closed:
                k %= M
            elif k < 0 or k >= M:
                break
            if not okk[k] or len(idx) > M:
                break
            idx.append(k)
        if idx[-1] == j and (best is None or len(idx) < len(best)):
            best = idx
    if best is None:  # cannot happen: the stop search joined i and j through clear samples
        raise AssertionError(f"samples {i} and {j} are not joined by clear samples")
    return best


def _stop_move(
    arm: Arm, T: NDArray[np.float64], P: NDArray[np.float64], dt: float, opt: PlanOptions
) -> tuple[NDArray[np.float64], float, float]:
    """A move through the postures P (m, n) of one pose T at rest at both ends: a quintic in the
    joint-space arc length over the polyline, sampled every dt and re-projected onto T, its time the
    least (a whole number of steps) within ``speed_fraction`` of the speed and acceleration caps.
    Returns (postures (steps + 1, n), speed ratio, acceleration ratio)."""
    vmax = arm.velocity_limits
    amax = vmax / opt.accel_time
    f = opt.speed_fraction
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    lam = np.r_[0.0, np.cumsum(seg)] / max(float(seg.sum()), 1e-300)
    slope = np.max(np.abs(np.diff(P, axis=0)) / np.maximum(np.diff(lam), 1e-300)[:, None], axis=0)
    D = max(15.0 / 8.0 * float(np.max(slope / (f * vmax))), math.sqrt(10.0 / math.sqrt(3.0) * float(np.max(slope / (f * amax)))), dt)  # fmt: skip
    c = arm.chain
    for _ in range(40):
        m = max(2, math.ceil(D / dt - 1e-9))
        x = np.arange(m + 1) / m
        phi = x**3 * (10 - 15 * x + 6 * x * x)
        idx = np.clip(np.searchsorted(lam, phi, side="right") - 1, 0, len(lam) - 2)
        g = ((phi - lam[idx]) / np.maximum(lam[idx + 1] - lam[idx], 1e-300))[:, None]
        out = np.ascontiguousarray((1.0 - g) * P[idx] + g * P[idx + 1])
        good = np.zeros(m + 1, dtype=np.bool_)
        _P.project_many(np.broadcast_to(T, (m + 1, 4, 4)).copy(), out, c.table, c.T_flange_tool, arm.lower,
                        arm.upper, opt.tol, opt.max_iter, good)  # fmt: skip
        out[0], out[-1] = P[0], P[-1]
        v = float(np.max(np.abs(np.diff(out, axis=0)) / (vmax * dt)))
        a = float(np.max(np.abs(np.diff(out, 2, axis=0)) / (amax * dt * dt)))
        if v <= f and a <= f and good[1:-1].all():
            break
        D = 1.2 * m * dt
    return out, v, a


def _stopped(
    arm: Arm,
    proximity: ProximityModel,
    Ts: NDArray[np.float64],
    times: NDArray[np.float64],
    Q: NDArray[np.float64],
    ok: NDArray[np.bool_],
    score: NDArray[np.float64],
    bounds: NDArray[np.int64],
    S: int,
    closed: bool,
    j0: int,
    found: tuple[list[tuple[int, int, int]], NDArray[np.int64], NDArray[np.int64]],
    opt: PlanOptions,
    appr: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> Plan:
    """The plan with the fewest stops: each segment between stops optimised by the same DP as a
    continuous plan (from the sample the last stop departs from, to the clear run of samples the
    next stop moves through), the moves along the self-motion timed within the caps, the pauses
    inserted into the run's time."""
    moves, n_in, n_out = found
    M = Q.shape[1]
    step = arm.velocity_limits * opt.speed_fraction * dt_of(times)
    cuts = [0, *(s for s, _, _ in moves), len(bounds) - 1]
    nodes_in, nodes_out = n_in.copy(), n_out.copy()
    costs = []
    for a_s, b_s in itertools.pairwise(cuts):
        if b_s == a_s:
            continue
        a, b = int(bounds[a_s]), int(bounds[b_s])
        okseg = ok[a : b + 1].copy()
        last = b_s == len(bounds) - 1
        if not last:  # end in the clear run of samples the stop's move starts from
            run = np.zeros(M, dtype=np.bool_)
            run[int(n_in[b_s])] = True
            tmp, pred = np.zeros(M, dtype=np.bool_), np.zeros(M, dtype=np.int64)
            _P.flood(ok[b], closed, run, tmp, pred)
            okseg[-1] &= tmp
        nodes, cost, fail = _dp(Q[a : b + 1], okseg, np.ascontiguousarray(score[a : b + 1]),
                                np.ascontiguousarray(bounds[a_s : b_s + 1] - a), step, closed, opt.smoothness,
                                int(nodes_out[a_s]), (np.ascontiguousarray(appr[0][a : b + 1]), appr[1]),
                                _ramp(opt) if a_s == 0 else 0.0)  # fmt: skip
        if fail is not None:  # cannot happen: the back-tracked path is one such sequence
            raise AssertionError(f"segment {a}-{b} of a stopped plan has no sequence")
        nodes_in[a_s + 1 : b_s + 1] = nodes[1:]
        nodes_out[a_s + 1 : b_s + 1 if last else b_s] = nodes[1:] if last else nodes[1:-1]
        costs.append(cost)
    plan = _dense(arm, proximity, Ts, times, Q, nodes_in, nodes_out, bounds, min(costs), S, opt)
    dt = dt_of(times)
    K = len(times) - 1
    raw = []
    for s, _, j in moves:
        k = int(bounds[s])
        path = _run_path(ok[k], int(nodes_in[s]), int(j), closed)
        q, v, a = _stop_move(arm, Ts[k], Q[k, path], dt, opt)
        raw.append((k, q, v, a, path[0], path[-1]))
    taus = [float(times[k]) for k, *_ in raw]
    ramps = []
    for i, tau in enumerate(taus):
        r = min(opt.stop_ramp, 2.0 * tau, 2.0 * (float(times[K]) - tau))
        if i:
            r = min(r, tau - taus[i - 1])
        if i + 1 < len(taus):
            r = min(r, taus[i + 1] - tau)
        ramps.append(max(r, 0.0))
    tm = TimeMap([(tau, (len(q) - 1) * dt, r) for tau, (_, q, *_), r in zip(taus, raw, ramps, strict=True)])
    stops = []
    for i, (k, q, v, a, i0, i1) in enumerate(raw):
        d, _ = _measure(arm, proximity, q, np.full(len(q), times[k]))
        stops.append(Stop(k, float(times[k]), float(tm.start[i]), float(tm.pause[i]), float(tm.ramp[i]), q, d,
                          int(i0), int(i1), v, a))  # fmt: skip
    ratio = max([plan.speed_ratio, *(s.speed_ratio for s in stops)])
    return dataclasses.replace(plan, stops=tuple(stops), time_map=tm, speed_ratio=ratio)


def _approach_gain(plan: Plan, proximity: ProximityModel, opt: PlanOptions) -> float:
    """:attr:`Plan.approach_gain` (:func:`._kernels.approach_gain`): per pair of the model (kind, link,
    other shape), over consecutive planned postures (every planning step of the run, the stops' moves
    included)."""
    dt = 1.0 / opt.rate
    t, Q = plan.sampled(dt) if plan.stops else (plan.times, plan.q_samples)
    d_i, d_s = float(proximity.influence), float(opt.damper_stop)
    if not d_i > d_s:
        return 0.0
    static, rows, _ = proximity.compiled
    have, qo, qdo = proximity.other_state()
    g = _P.approach_gain(np.ascontiguousarray(Q, dtype=np.float64), np.ascontiguousarray(t, dtype=np.float64),
                         static, have, qo, qdo, d_i, rows.shape[0], d_s, dt)  # fmt: skip
    if g < 0.0:
        raise ProximityModel.kernel_error(-1, Q[0], qo, qdo)
    return float(g)


def dt_of(times: NDArray[np.float64]) -> float:
    """The planning step (s) of the instants ``times``."""
    return float(times[1] - times[0])


def _dense(
    arm: Arm,
    proximity: ProximityModel,
    Ts: NDArray[np.float64],
    times: NDArray[np.float64],
    Q: NDArray[np.float64],
    nodes_in: NDArray[np.int64],
    nodes: NDArray[np.int64],
    bounds: NDArray[np.int64],
    cost: float,
    S: int,
    opt: PlanOptions,
) -> Plan:
    """The posture at every instant: the chosen samples interpolated over each stride, re-projected.
    ``nodes_in`` / ``nodes``: the sample arriving at / departing from each boundary (they differ at a
    stop only); the posture at a boundary is the departing one."""
    K1, n = Q.shape[0], arm.n
    out = np.empty((K1, n))
    for s in range(len(bounds) - 1):
        a, b = int(bounds[s]), int(bounds[s + 1])
        qa, qb = Q[a, nodes[s]], Q[b, nodes_in[s + 1]]
        if nodes[s] == nodes_in[s + 1]:
            out[a : b + 1] = Q[a : b + 1, nodes[s]]
            continue
        f = ((np.arange(a, b + 1) - a) / (b - a))[:, None]
        out[a : b + 1] = (1.0 - f) * qa + f * qb
    out[0] = Q[0, nodes[0]]
    c = arm.chain
    inner = np.ones(K1, dtype=np.bool_)
    inner[bounds] = False
    idx = np.flatnonzero(inner)
    if idx.size:
        sub, ok = np.ascontiguousarray(out[idx]), np.zeros(idx.size, dtype=np.bool_)
        _P.project_many(np.ascontiguousarray(Ts[idx]), sub, c.table, c.T_flange_tool, arm.lower, arm.upper,
                        opt.tol, opt.max_iter, ok)  # fmt: skip
        out[idx] = sub
    d, w = _measure(arm, proximity, out, times)
    margin = joint_limit_margin(arm, out)
    score = np.minimum(np.minimum((d - opt.d_min) / opt.d_ref, w / opt.w_ref), margin / opt.m_ref)
    dt = float(times[1] - times[0])
    arrive = out.copy()  # the posture each step ends at: at a stop, the arriving one
    for s in np.flatnonzero(nodes_in != nodes):
        arrive[bounds[s]] = Q[bounds[s], nodes_in[s]]
    ratio = float(np.max(np.abs(arrive[1:] - out[:-1]) / (arm.velocity_limits * dt))) if K1 > 1 else 0.0
    ep, eo = pose_errors(arm, out, Ts)
    return Plan(arm, times, out, d, w, margin, score, cost, ratio, ep, eo, S, int(Q.shape[1]), nodes, opt)

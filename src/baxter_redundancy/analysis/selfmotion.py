"""Self-motion: every posture of a 7-DOF arm that holds one tool pose, and the best of them.

At a tool pose ``T`` where the Jacobian J (6, 7) has full rank, the configurations
with ``fk(q) = T`` form a one-dimensional manifold (thesis chapter II §2, Figure
2.1: the same end-effector pose, different postures, different manipulability).
:func:`trace_self_motion` follows it by predictor-corrector continuation (the package's one
self-motion walker, :func:`~baxter_redundancy.kinematics.continuation.walk_self_motion`):

* predictor: a step of length ``h`` (rad, joint-space arc length) along the null
  direction ``n(q)``, the right singular vector of J for its zero singular value,
  its sign kept continuous (``n_k . n_{k-1} > 0``);
* corrector: Gauss-Newton re-projection onto the pose with minimum-norm steps
  ``dq = J^+ e`` (orthogonal to the null space) to ``tol`` (default 1e-10 m / rad);
* step control: ``h`` halves when the corrector fails, the tangent turns by more
  than 30 degrees, or the predictor leaves the joint limits; it stops at a limit
  once ``h`` falls below ``min_step``.

It goes both ways from the start until the curve closes (comes back to the start)
or meets a joint limit, and returns the postures with w, the minimum singular value
and the joint-limit margin. :meth:`SelfMotion.best` picks the best posture by w (or
another criterion), refined between samples. :func:`self_motion_family` traces all
the components met by IK from many random starts (a pose can have several).

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.analysis.selfmotion import trace_self_motion
    >>> arm = br.baxter.left_arm()
    >>> sm = trace_self_motion(arm, arm.pose("neutral"))
    >>> bool(np.abs(arm.fk(sm.q)[:, :3, 3] - sm.T_target[:3, 3]).max() < 1e-6)
    True
    >>> bool(sm.best().w >= sm.w.max())
    True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError, SingularityError
from baxter_redundancy.kinematics import _ik_kernels as _K
from baxter_redundancy.kinematics.continuation import project, walk_self_motion
from baxter_redundancy.kinematics.ik import RngLike, check_pose, ik_many
from baxter_redundancy.kinematics.manipulability import null_direction
from baxter_redundancy.kinematics.transforms import to_base

if TYPE_CHECKING:
    from baxter_redundancy.robots.arm import Arm

__all__ = [
    "Posture",
    "SelfMotion",
    "TrajectoryRun",
    "best_posture",
    "joint_limit_margin",
    "null_direction",
    "self_motion_family",
    "trace_self_motion",
]

Criterion = Literal["w", "sigma_min", "margin"] | Callable[[NDArray[np.float64]], NDArray[np.float64]]


def joint_limit_margin(arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
    """Distance (rad) of each configuration (..., 7) to its nearest joint limit, (...)."""
    Q = np.asarray(q, dtype=np.float64)
    return np.minimum(Q - arm.lower, arm.upper - Q).min(axis=-1)


@dataclass(frozen=True)
class Posture:
    """One posture on a self-motion manifold.

    Attributes:
        q: joint configuration (rad), (7,).
        w: Yoshikawa manipulability (2.4).
        sigma_min: smallest singular value of J (6, 7).
        margin: distance to the nearest joint limit (rad).
        s: joint-space arc length along the manifold (rad) from its first sample.
        index: index of the nearest sample of the manifold.
    """

    q: NDArray[np.float64]
    w: float
    sigma_min: float
    margin: float
    s: float
    index: int


@dataclass(frozen=True, eq=False)
class SelfMotion:
    """A traced self-motion manifold: K postures in order along the curve.

    Attributes:
        arm: the arm.
        T_target: the tool pose held (4, 4), in the arm base frame {0}.
        q: postures (K, 7) (rad), ordered along the curve.
        s: joint-space arc length (K,) (rad), increasing from 0.
        w: manipulability (K,).
        sigma_min: smallest singular value of J (K,).
        margin: joint-limit margin (K,) (rad).
        position_error: |p - p_target| of each posture (K,) (m), recomputed by FK.
        orientation_error: rotation angle to the target (K,) (rad), recomputed by FK.
        start_index: the index of the start posture.
        closed: True when the curve came back to its start (a loop; the last sample is then
            within 1.5 steps of the first, joint angles compared modulo 2 pi).
        ends: why each end stopped: ``"closed"``, ``"limit <joint> (lower|upper)"``,
            ``"stalled"`` or ``"max_steps"`` (first end = the start of ``q``).
    """

    arm: Arm
    T_target: NDArray[np.float64]
    q: NDArray[np.float64]
    s: NDArray[np.float64]
    w: NDArray[np.float64]
    sigma_min: NDArray[np.float64]
    margin: NDArray[np.float64]
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    start_index: int
    closed: bool
    ends: tuple[str, str]
    tol: float = field(default=1e-10, repr=False)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @property
    def length(self) -> float:
        """Joint-space length of the traced curve (rad)."""
        return float(self.s[-1]) if len(self) else 0.0

    @property
    def loop_length(self) -> float:
        """The curve's length (rad) with the closing gap from the last sample back to the first on a
        closed curve (the period of its arc length); :attr:`length` on an open one."""
        if not self.closed:
            return self.length
        return float(self.s[-1] + np.linalg.norm(self.closing_gap))

    @property
    def closing_gap(self) -> NDArray[np.float64]:
        """On a closed curve the step (n,) (rad) from the last sample back to the first, each joint's
        wrapped into [-pi, pi): a curve that closes modulo 2 pi (a joint with more than a turn of range
        came round once) is then continuous across it; zeros on an open curve."""
        if not self.closed:
            return np.zeros(self.q.shape[1])
        return _wrap(self.q[0] - self.q[-1])

    @property
    def seam(self) -> bool:
        """True when the curve closes only modulo 2 pi: its first and last samples are the same posture
        with a joint a full turn apart (the loop cannot be passed in joint space without that turn)."""
        return bool(self.closed and np.max(np.abs(self.q[0] - self.q[-1] - self.closing_gap)) > np.pi)

    def at_arc(
        self, s: ArrayLike, tol: float | None = None, max_iter: int = 30, accept: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Postures at arc lengths s (N,) (rad) along the curve, between the samples.

        Each is linear between the two samples around it (on a closed curve across the closing gap
        too, :attr:`closing_gap`, s taken modulo :attr:`loop_length`), then re-projected onto ``T_target`` by the
        minimum-norm corrector (orthogonal to the self-motion).

        Args:
            s: arc lengths (N,) (rad), within ``[0, length]`` (``[0, loop_length)`` when closed).
            tol: the corrector's tolerance (m and rad); default the trace's. max_iter: its iterations.
            accept: the pose error (m and rad) a posture may keep to count as reached; default ``tol``.

        Returns:
            (postures (N, n) (rad), reached (N,) bool: within ``accept`` of the pose and the limits).
        """
        tol = self.tol if tol is None else float(tol)
        accept = tol if accept is None else float(accept)
        want = np.atleast_1d(np.asarray(s, dtype=np.float64))
        if self.closed:
            L = self.loop_length
            Qc, sc = np.vstack([self.q, self.q[-1:] + self.closing_gap]), np.append(self.s, L)
            want = want % L
        else:
            Qc, sc = self.q, self.s
        idx = np.clip(np.searchsorted(sc, want) - 1, 0, len(sc) - 2)
        f = ((want - sc[idx]) / np.maximum(sc[idx + 1] - sc[idx], 1e-300))[:, None]
        out = np.ascontiguousarray((1.0 - f) * Qc[idx] + f * Qc[idx + 1])
        ok = np.zeros(len(out), dtype=np.bool_)
        c, arm = self.arm.chain, self.arm
        for k in range(len(out)):
            dp, th, _ = _K.newton_project(self.T_target, out[k], c.table, c.T_flange_tool, c.lower, c.upper, tol,
                                          max_iter, False)  # fmt: skip
            ok[k] = (
                dp <= accept
                and th <= accept
                and not (np.any(out[k] < arm.lower) or np.any(out[k] > arm.upper))
            )
        return out, ok

    def posture(self, k: int) -> Posture:
        """Sample ``k`` as a :class:`Posture`."""
        return Posture(
            self.q[k].copy(),
            float(self.w[k]),
            float(self.sigma_min[k]),
            float(self.margin[k]),
            float(self.s[k]),
            k,
        )

    def scores(self, criterion: Criterion = "w") -> NDArray[np.float64]:
        """Score of every sample (larger is better) for ``criterion``."""
        if callable(criterion):
            sc = np.asarray(criterion(self.q), dtype=np.float64)
            if sc.shape != (len(self),):
                raise InputError(f"criterion must return ({len(self)},) scores, got shape {sc.shape}")
            return sc
        table = {"w": self.w, "sigma_min": self.sigma_min, "margin": self.margin}
        if criterion not in table:
            raise InputError(
                f"unknown criterion {criterion!r}; expected 'w', 'sigma_min', 'margin' or a callable"
            )
        return table[criterion]

    def best(self, criterion: Criterion = "w", refine: bool = True) -> Posture:
        """The best posture by ``criterion`` (largest w by default).

        With ``refine`` (built-in criteria), the maximum is refined between the two
        neighbours of the best sample by a bounded scalar search along the curve
        (each trial point re-projected onto the pose), so the answer is never worse
        than the best sample.
        """
        sc = self.scores(criterion)
        k = int(np.argmax(sc))
        best = self.posture(k)
        if not refine or callable(criterion) or len(self) < 3 or not (0 < k < len(self) - 1):
            return best
        from scipy.optimize import minimize_scalar

        arm = self.arm

        def at(s: float) -> tuple[NDArray[np.float64], float]:
            Q, ok = self.at_arc(np.array([s]), accept=1e-9)
            if not ok[0]:
                return Q[0], -np.inf
            return Q[0], float(self._score_one(Q[0], criterion))

        r = minimize_scalar(
            lambda s: -at(s)[1],
            bounds=(self.s[k - 1], self.s[k + 1]),
            method="bounded",
            options={"xatol": 1e-7},
        )
        q, val = at(float(r.x))
        if val > sc[k]:
            st = arm.state(q)
            sv = np.linalg.svd(st.J, compute_uv=False)
            best = Posture(q, float(st.w), float(sv[-1]), float(joint_limit_margin(arm, q)), float(r.x), k)
        return best

    def _score_one(self, q: NDArray[np.float64], criterion: Criterion) -> float:
        if criterion == "w":
            return float(self.arm.manipulability(q))
        if criterion == "sigma_min":
            return float(np.linalg.svd(self.arm.jacobian(q), compute_uv=False)[-1])
        return float(joint_limit_margin(self.arm, q))

    def worst(self, criterion: Criterion = "w") -> Posture:
        """The sample with the smallest score."""
        return self.posture(int(np.argmin(self.scores(criterion))))

    def spread(self, n: int = 4, criterion: Criterion = "w") -> list[Posture]:
        """``n`` samples from best to worst at evenly spaced score quantiles (Figure 2.1: W1 > ... > W4)."""
        if n < 1:
            raise InputError(f"n must be >= 1, got {n}")
        order = np.argsort(-self.scores(criterion))
        picks = order[np.unique(np.round(np.linspace(0, len(order) - 1, n)).astype(int))]
        return [self.posture(int(k)) for k in picks]

    def to_csv(self, path: str) -> None:
        """Write the samples: s, q1..q7, w, sigma_min, margin, position and orientation errors."""
        names = ",".join(self.arm.joint_names)
        header = f"s_rad,{names},w,sigma_min,margin_rad,position_error_m,orientation_error_rad"
        data = np.column_stack(
            [self.s, self.q, self.w, self.sigma_min, self.margin, self.position_error, self.orientation_error]
        )
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.12g")


def _wrap(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles (rad) wrapped into [-pi, pi)."""
    return (np.asarray(x, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def _check_redundancy(arm: Arm) -> None:
    """The self-motion of a 6D pose is a curve for 7 joints only (a 1-D null space of J (6, n))."""
    if arm.n != 7:
        what = "no self-motion (no redundancy)" if arm.n <= 6 else f"a {arm.n - 6}-D self-motion, not a curve"
        raise InputError(f"the self-motion is traced for 7-joint arms; {arm.n} joints have {what}")


def trace_self_motion(
    arm: Arm,
    q0: ArrayLike,
    T_target: ArrayLike | None = None,
    step: float = 0.02,
    min_step: float = 1e-5,
    max_steps: int = 20_000,
    tol: float = 1e-10,
) -> SelfMotion:
    """Trace the self-motion manifold through ``q0`` at its tool pose (or at ``T_target``).

    Args:
        arm: the arm.
        q0: start configuration (7,), within the limits; re-projected onto the pose.
        T_target: pose to hold (4, 4) in {0}; default ``arm.fk(q0)``.
        step: largest predictor step (rad, joint-space arc length); also the sample spacing.
        min_step: smallest step before stopping at a limit (rad).
        max_steps: most postures per direction.
        tol: corrector tolerance (m and rad).

    Returns:
        :class:`SelfMotion`.

    Raises:
        InputError: bad arguments, an arm without exactly 7 joints, or ``q0`` does not reach ``T_target``.
        SingularityError: J is rank deficient at ``q0`` (the null space is not a line).
    """
    if not (step > 0 and min_step > 0 and min_step < step and tol > 0 and max_steps >= 1):
        raise InputError("need step > min_step > 0, tol > 0 and max_steps >= 1")
    _check_redundancy(arm)
    q = arm.check(q0).astype(np.float64).copy()
    if q.shape != (arm.n,):
        raise InputError(f"q0 must be one configuration ({arm.n},), got shape {q.shape}")
    T = arm.fk(q) if T_target is None else check_pose(T_target)
    T = np.ascontiguousarray(T)
    from baxter_redundancy.kinematics.ik import pose_errors

    dp0, ang0 = pose_errors(arm, q, T)
    if dp0 > 1e-4 or ang0 > 1e-4:
        raise InputError(
            f"q0 does not reach T_target (position error {float(dp0):.3g} m, orientation error "
            f"{float(ang0):.3g} rad; need <= 1e-4): solve IK first"
        )
    if not project(arm, T, q, tol, 30) or np.any(q < arm.lower) or np.any(q > arm.upper):
        raise InputError("q0 does not reach T_target within the joint limits (re-projection failed)")
    t0, sv = null_direction(arm.jacobian(q))
    if sv[-1] < 1e-9 * sv[0]:
        raise SingularityError(
            f"J is singular at q0 (sigma_6 = {sv[-1]:.3g}): the self-motion is not a curve"
        )
    fwd, why_f = walk_self_motion(arm, T, q, t0, step, min_step, max_steps, tol, True)
    if why_f == "closed":
        # the loop: the last sample is within 1.5 steps of the first (angles modulo 2 pi)
        Q = np.vstack([q[None], np.array(fwd).reshape(-1, arm.n)])
        ends = ("closed", "closed")
        start, closed = 0, True
    else:
        bwd, why_b = walk_self_motion(arm, T, q, -t0, step, min_step, max_steps, tol, False)
        parts = [np.array(bwd[::-1]).reshape(-1, arm.n), q[None], np.array(fwd).reshape(-1, arm.n)]
        Q = np.vstack(parts)
        start, closed, ends = len(bwd), False, (why_b, why_f)
    return _finish(arm, T, Q, start, closed, ends, tol)


def _finish(
    arm: Arm,
    T: NDArray[np.float64],
    Q: NDArray[np.float64],
    start: int,
    closed: bool,
    ends: tuple[str, str],
    tol: float,
) -> SelfMotion:
    from baxter_redundancy.kinematics.ik import pose_errors

    Q = np.ascontiguousarray(Q)
    st = arm.state(Q)
    sv = np.linalg.svd(st.J, compute_uv=False)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    dp, ang = pose_errors(arm, Q, np.broadcast_to(T, (len(Q), 4, 4)))
    return SelfMotion(
        arm, T, Q, s, st.w, sv[:, -1], joint_limit_margin(arm, Q), dp, ang, start, closed, ends, tol
    )


def self_motion_family(
    arm: Arm,
    T_target: ArrayLike,
    n_starts: int = 64,
    frame: Literal["base", "body"] = "base",
    rng: RngLike = 0,
    step: float = 0.02,
    **trace_options: float,
) -> list[SelfMotion]:
    """All self-motion components of a pose met from ``n_starts`` IK solutions.

    IK is solved from random starts (within the limits); each solution not already on
    a traced component is traced with :func:`trace_self_motion`. Components are
    returned longest first. An empty list means the pose was not reached.
    """
    _check_redundancy(arm)
    T = check_pose(T_target)
    if frame == "body":
        T = to_base(arm.T_body_base, T)
    elif frame != "base":
        raise InputError(f"unknown frame {frame!r}; expected 'base' or 'body'")
    g = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    seeds = g.uniform(arm.lower, arm.upper, size=(n_starts, arm.n))
    res = ik_many(arm, np.broadcast_to(T, (n_starts, 4, 4)), seed=seeds, rng=g, tol=1e-10, tol_rot=1e-10)
    comps: list[SelfMotion] = []
    for k in np.flatnonzero(res.success):
        qk = res.q[k]
        if any(np.min(np.linalg.norm(c.q - qk, axis=1)) < 2.0 * step for c in comps):
            continue
        try:
            comps.append(trace_self_motion(arm, qk, T, step=step, **trace_options))  # type: ignore[arg-type]
        except SingularityError:
            continue
    comps.sort(key=lambda c: -c.length)
    return comps


def best_posture(
    arm: Arm,
    T_target: ArrayLike,
    criterion: Criterion = "w",
    frame: Literal["base", "body"] = "base",
    n_starts: int = 64,
    rng: RngLike = 0,
) -> tuple[Posture, SelfMotion]:
    """The best posture of a tool pose over all the self-motion components found.

    Returns:
        The best :class:`Posture` (by ``criterion``, refined) and the component it lies on.

    Raises:
        InputError: the pose was not reached from any of the ``n_starts`` IK starts.
    """
    comps = self_motion_family(arm, T_target, n_starts=n_starts, frame=frame, rng=rng)
    if not comps:
        raise InputError(f"the pose was not reached from {n_starts} IK starts: no posture to choose from")
    cands = [c.best(criterion) for c in comps]
    if callable(criterion):
        scores = [float(c.scores(criterion)[p.index]) for c, p in zip(comps, cands, strict=True)]
    else:
        scores = [{"w": p.w, "sigma_min": p.sigma_min, "margin": p.margin}[criterion] for p in cands]
    k = int(np.argmax(scores))
    return cands[k], comps[k]


@dataclass(frozen=True, eq=False)
class TrajectoryRun:
    """One end-effector trajectory tracked from one start posture (Figures 2.2/2.3).

    Made by :func:`baxter_redundancy.experiments.selfmotion.run_same_trajectory`; it lives
    here, below ``plots/``, so that the figures can read it.

    Attributes:
        label: e.g. ``"posture 1 (w = 0.12)"``.
        t: times (N,) (s).
        q: joint trajectory (N, 7) (rad).
        w: manipulability along it (N,).
        position_error: tracking error |p - p_desired| (N,) (m).
        p_desired: desired tool positions (N, 3) in {0} (m).
        controller: which controller ran it.
        hit_limit: True when a joint came within 1e-4 rad of a limit or a command was
            rejected at a limit.
    """

    label: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    w: NDArray[np.float64]
    position_error: NDArray[np.float64]
    p_desired: NDArray[np.float64]
    controller: str
    hit_limit: bool

"""The Cartesian velocity controller: (3.3) with error feedback (4.3), one compiled step.

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.control import Controller, Manipulability, pack_reference
    >>> arm = br.baxter.left_arm()
    >>> ctl = Controller(arm, objective=Manipulability(), k1=5.0, dt=0.01)
    >>> q = arm.pose("thesis_start")
    >>> T = arm.fk(q)
    >>> ref = pack_reference(T[:3, 3], T[:3, :3], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0])
    >>> cmd = ctl.step(q, ref)  # from rest: the acceleration bound lets it reach s of the task
    >>> bool(np.allclose(arm.jacobian(q) @ cmd.qdot, [0, 0.1 * cmd.scale, 0, 0, 0, 0]))
    True
    >>> ctl.reset()  # the next step starts from rest again (a new run)
"""

from __future__ import annotations

from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.limits import (
    AccelerationLimit,
    JointDamper,
    JointPositionLimit,
    Limit,
    ObstacleDamper,
    PredictiveObstacleDamper,
    SelfCollisionDamper,
    VelocityLimit,
)
from baxter_redundancy.control.limits.dampers import PREDICTION_HORIZON, damper_parameters
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.params import DAMPER_GAIN, DT, INFLUENCE, STOP_DISTANCE, ControllerParams
from baxter_redundancy.control.resolvers import ClosedFormResolver, MaciejewskiKleinResolver, QPResolver
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers.buffer import N_DIAG
from baxter_redundancy.control.tasks import PoseTask, PositionTask
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Real, from_mapping

Task = Literal["pose", "position"]
ResolverKind = Literal["closed_form", "qp", "mk"]
RESOLVERS = ("closed_form", "qp", "mk")

ACCEL_TIME = 0.25  # s: default time for a joint to reach its full speed (see Controller, max_acceleration)


class Command(NamedTuple):
    """One control step's output.

    Attributes:
        qdot: joint-velocity command (n,) (rad/s), within speed and joint limits.
        w: manipulability at q. objective: p(q). k1: gain used. scale: uniform factor.
        position_error: |p* - p| (m). orientation_error: |log(R* R^T)| (rad).
        damping: lambda used. svd_branch: True if the SVD fallback / DLS ran.
        clamped: joints clamped at a bound (saturation in the null space).
        fallback: True if no scaled task solution fitted the joint boxes (clamped per joint,
            the task direction is not kept: the task is infeasible within the limits).
        accel_limited: True if the acceleration bound limited a joint this step.
        solver: 0 solved (always for the closed forms), 1 QP infeasible, 2 QP solver failure
            (both: a safe fallback command, ``fallback`` True).
        clearance: the smallest signed distance (m) of the pairs the dampers saw (inf: none).
    """

    qdot: NDArray[np.float64]
    w: float
    objective: float
    k1: float
    scale: float
    position_error: float
    orientation_error: float
    damping: float
    svd_branch: bool
    clamped: int = 0
    fallback: bool = False
    accel_limited: bool = False
    solver: int = 0
    clearance: float = float("inf")


def pack_reference(p: ArrayLike, R: ArrayLike, v: ArrayLike, omega: ArrayLike) -> NDArray[np.float64]:
    """The (18,) reference of the step: p* (m), R* (3, 3), v* (m/s), omega* (rad/s) in {0}."""
    ref = np.empty(18)
    ref[:3] = p
    ref[3:12] = np.asarray(R, dtype=np.float64).reshape(9)
    ref[12:15] = v
    ref[15:18] = omega
    return ref


class Controller:
    """qdot = J+ rdot_M + (I - J+ J) k1 xi with rdot_M = rdot* + H1 (r* - r).

    Args:
        arm: the arm (its chain, limits and speeds).
        objective: the secondary objective p(q) (None: no null-space term).
        k1: null-space gain of (3.3).
        kp, ko: diagonal error-feedback gains H1 for position and orientation (1/s), (4.3).
        task: ``"pose"`` (m = 6) or ``"position"`` (m = 3, orientation free).
        dt: control period (s), below the velocity mode's 0.2 s command timeout (every built-in robot's);
            the joint-limit check looks one period ahead (with braking, below).
        method: ``"pinv"`` (exact pseudo-inverse, SVD fallback near rank loss) or
            ``"dls"`` (damped least squares, adaptive damping below ``eps``).
        lam_max, eps: damping parameters of ``"dls"``.
        gain_bound: ``(k3, qdot_H)`` to cap k1 by (3.4), or None.
        speed_limits: joint speeds to scale into (default: the arm's, Table 1.4).
        margin: commands keep joints this far inside their limits (rad).
        rcond: relative rank threshold.
        max_acceleration: the bound a_max (rad/s^2), one number or one per joint, on the change
            of the command: ``|qdot[k+1] - qdot[k]| <= a_max dt``; ``np.inf`` switches it off.
            Default: ``speed_limits / 0.25 s`` (8 rad/s^2 for s0-e1, 16 rad/s^2 for the wrist):
            a joint reaches full speed in 0.25 s. Baxter publishes no acceleration limit (its
            URDF has none; Rethink's MoveIt config plans with 1 rad/s^2, a planning value); for
            s1 with the arm stretched (about 2.8 kg m^2 estimated from the URDF inertias, 50 Nm
            peak effort) 8 rad/s^2 is about the peak torque left after gravity, so it is not
            conservative to go higher on the shoulder. Joints moving towards a limit brake in
            time with this deceleration (stopping distance ``v^2 / (2 a_max)``).
        resolver: ``"closed_form"`` (default: (3.3), :class:`ClosedFormResolver`), ``"qp"``
            (:class:`QPResolver`, NEO's QP) or ``"mk"`` (:class:`MaciejewskiKleinResolver`).
        proximity: a ``ProximityModel`` (``geometry.proximity``) or None; with it the
            ``"qp"`` and ``"mk"`` resolvers get an :class:`ObstacleDamper` and a
            :class:`SelfCollisionDamper` with ``d_i``, ``d_s``, ``xi`` (the closed form refuses
            it: use ``objective=Clearance(proximity)`` there).
        d_i, d_s, xi: the dampers' influence distance (m), stopping distance (m, ``0 <= d_s < d_i``)
            and approach speed at d_i (m/s); the recommended set of ``control.params`` (0.3, 0.005, 1.0:
            NEO's d_i and xi, a 5 mm stopping distance chosen on the avoidance benchmarks).
        joint_damper: ``(rho_i, rho_s, gain)`` to add NEO's :class:`JointDamper` (rad, rad, rad/s),
            or None (default).
        slack_weight, manipulability, qp_solver: the QP's task-slack penalty rho, the weight c_m of
            its ``-J_m^T qdot`` term and its solver (:class:`QPResolver`).
        predict: the horizon tau (s) of the predictive rows on the scene's moving obstacles
            (:class:`PredictiveObstacleDamper`: the distance to where each will be at t + tau stays
            above d_s), added with ``resolver="qp"`` when the proximity model's scene has a moving
            obstacle; None: off. Default 0.25 s (the acceleration time of a joint, see there).

    The controller keeps its previous command (the acceleration bound's reference);
    :meth:`reset` sets it (to rest by default) before a new run.

    Raises:
        ConfigError: a parameter out of range (the message names it).
    """

    def __init__(
        self,
        arm: Arm,
        objective: Objective | None = None,
        k1: float = 0.0,
        kp: float = 10.0,
        ko: float = 10.0,
        task: Task = "pose",
        dt: float = 0.01,
        method: Literal["pinv", "dls"] = "pinv",
        lam_max: float = 0.05,
        eps: float = 0.05,
        gain_bound: tuple[float, float] | None = None,
        speed_limits: ArrayLike | None = None,
        margin: float = 1e-6,
        rcond: float = 1e-10,
        max_acceleration: ArrayLike | None = None,
        resolver: ResolverKind = "closed_form",
        proximity: Any = None,
        d_i: float = INFLUENCE,
        d_s: float = STOP_DISTANCE,
        xi: float = DAMPER_GAIN,
        joint_damper: tuple[float, float, float] | None = None,
        slack_weight: float = 1e5,
        manipulability: float = 0.0,
        qp_solver: Literal["daqp", "proxsuite", "quadprog"] = "daqp",
        predict: float | None = PREDICTION_HORIZON,
    ) -> None:
        if not isinstance(arm, Arm):
            raise ConfigError(
                f"arm must be an Arm (e.g. baxter.left_arm()), got {type(arm).__name__} {arm!r}"
            )
        if objective is not None and not isinstance(objective, Objective):
            raise ConfigError(
                f"objective must be an Objective (e.g. Manipulability(), Posture(theta_r), JointLimits()) "
                f"or None, got {type(objective).__name__} {objective!r}"
            )
        self.arm = arm
        self.objective = objective
        p = from_mapping(
            ControllerParams,
            {
                "k1": k1, "kp": kp, "ko": ko, "task": task, "method": method, "lam_max": lam_max,
                "eps": eps, "gain_bound": gain_bound, "max_acceleration": max_acceleration,
            },
            error=ConfigError,
        )  # fmt: skip
        self.dt = DT.check(dt, "dt", ConfigError)
        p.check_stable(self.dt, ConfigError)
        self.k1, self.kp, self.ko, self.lam_max, self.eps = p.k1, p.kp, p.ko, p.lam_max, p.eps
        self.task, self.method, self.gain_bound = p.task, p.method, p.gain_bound  # type: ignore[assignment]
        self.margin = Real(0.0).check(margin, "margin", ConfigError)
        self.rcond = Real(0.0, 1.0, open_lo=True).check(rcond, "rcond", ConfigError)
        n = arm.n
        try:
            vmax = arm.velocity_limits if speed_limits is None else as_real(speed_limits, "speed_limits")
        except InputError as exc:
            raise ConfigError(str(exc)) from None
        if vmax.shape != (n,) or not np.all(vmax > 0):
            raise ConfigError(f"speed_limits must be {n} positive numbers, got {speed_limits!r}")
        self.speed_limits = np.minimum(vmax, arm.velocity_limits)
        if max_acceleration is None:
            amax = self.speed_limits / ACCEL_TIME
        else:
            try:
                amax = np.broadcast_to(np.asarray(p.max_acceleration, dtype=np.float64), (n,)).copy()
            except ValueError:
                raise ConfigError(
                    f"max_acceleration must be one number or {n} numbers (rad/s^2), got {max_acceleration!r}"
                ) from None
        self.max_acceleration = amax
        limits: list[Limit] = [
            VelocityLimit(self.speed_limits),
            AccelerationLimit(amax),
            JointPositionLimit(arm.lower, arm.upper, self.margin, deceleration=amax),
        ]
        if resolver not in RESOLVERS:
            raise ConfigError(f"resolver = {resolver!r} is not one of {', '.join(RESOLVERS)}")
        self.resolver_kind: str = resolver
        self.proximity = proximity
        self.dampers = damper_parameters(d_i, d_s, xi)  # (d_i, d_s, xi), validated even if unused
        if proximity is not None:
            if resolver == "closed_form":
                raise ConfigError(
                    "proximity needs resolver='qp' or resolver='mk': the closed form cannot enforce "
                    "collision dampers (with the closed form, use objective=Clearance(proximity))"
                )
            limits += [
                ObstacleDamper(proximity, *self.dampers),
                SelfCollisionDamper(proximity, *self.dampers),
            ]
            scene = getattr(proximity, "scene", None)
            if predict is not None and resolver == "qp" and bool(getattr(scene, "moving", False)):
                limits.append(PredictiveObstacleDamper(proximity, predict, *self.dampers))
        self.predict = (
            None if predict is None else Real(0.0, 10.0, open_lo=True).check(predict, "predict", ConfigError)
        )
        self.joint_damper: tuple[float, float, float] | None = None
        if joint_damper is not None:
            try:
                rho_i, rho_s, gain = joint_damper
            except (TypeError, ValueError):
                raise ConfigError(
                    f"joint_damper must be (rho_i, rho_s, gain) or None, got {joint_damper!r}"
                ) from None
            jd = JointDamper(arm.lower, arm.upper, rho_i, rho_s, gain)
            self.joint_damper = (jd.rho_i, jd.rho_s, jd.gain)
            limits.append(jd)
        primary = PoseTask(self.kp, self.ko) if task == "pose" else PositionTask(self.kp)
        common = dict(
            k1=self.k1, method=method, lam_max=self.lam_max, eps=self.eps, rcond=self.rcond,
            gain_bound=gain_bound, dt=self.dt,
        )  # fmt: skip
        self.qp: dict[str, Any] | None = None
        if resolver == "qp":
            self.resolver: ClosedFormResolver | QPResolver | MaciejewskiKleinResolver = QPResolver(
                arm, primary, objective, limits, slack_weight=slack_weight, manipulability=manipulability,
                solver=qp_solver, **common,
            )  # fmt: skip
            self.qp = {"slack_weight": self.resolver.slack_weight, "manipulability": self.resolver.manipulability,
                       "solver": qp_solver}  # fmt: skip
        elif resolver == "mk":
            self.resolver = MaciejewskiKleinResolver(arm, primary, objective, limits, **common)
        else:
            self.resolver = ClosedFormResolver(arm, primary, objective, limits, **common)
        self._prev = self.resolver.params.prev  # the previous command (rad/s): the acceleration bound's
        # the resolver with braking rows and a per-step stage (the loop's hooks below), or None
        self._qp: QPResolver | None = self.resolver if isinstance(self.resolver, QPResolver) else None
        self._i_fallback = n + B.FALLBACK  # the fallback diagnostic's place in step_into's out

    def step_into(self, q: NDArray[np.float64], ref: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """The fast path: q (n,) and ref (18,) float64, contiguous; writes out (n + N_DIAG,).

        ``out[:n]`` is the command, ``out[n + slot]`` the diagnostics (the public slots of
        :mod:`baxter_redundancy.control.resolvers.buffer`; :class:`CommandBuffer` names them).
        The command becomes the previous command of the next step (acceleration bound).
        """
        self.resolver.step_into(q, ref, out)

    @property
    def needs_time(self) -> bool:
        """Whether :meth:`observe` matters: a proximity model, a limit or an objective that watches
        the time or the other arm (the closed loop skips the call otherwise)."""
        return (
            self.proximity is not None
            or hasattr(self.objective, "observe")
            or any(type(lim).observe is not Limit.observe for lim in self.resolver.limits)
        )

    def observe(self, t: float, other: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        """Before a step: the time t (s) and the other arm's (q (n,), qdot (n,)) or None.

        Forwarded to the resolver's limits (:meth:`Limit.observe`: moving obstacles, the other
        arm) and to an objective that has ``observe`` (:class:`Clearance`).
        """
        self.resolver.observe(t, other)  # type: ignore[arg-type]
        obs = getattr(self.objective, "observe", None)
        if obs is not None:
            obs(t, other)

    def reset(self, qdot: ArrayLike | None = None) -> None:
        """Forget the previous command: the next step starts from ``qdot`` (default: at rest).

        Call it before a new run, or with the robot's executed velocity when it differs from
        the last command (a rejected command, a timeout).
        """
        self.resolver.reset(qdot)

    # ---- what the closed loop asks besides step_into, observe, needs_time and reset (loop.runner) ----
    @property
    def brakes_with_rows(self) -> bool:
        """Whether the resolver has a braking step that keeps its collision rows (:meth:`brake_into`,
        :meth:`threatened`): the QP's. False (the closed forms): the loop's braking command stands."""
        return self._qp is not None

    def brake_into(
        self,
        q: NDArray[np.float64],
        target: NDArray[np.float64],
        out: NDArray[np.float64],
        always: bool = False,
    ) -> None:
        """A braking step at ``q`` (n,) (rad) nearest to ``target`` (n,) (rad/s) that keeps the collision
        rows (:meth:`QPResolver.brake_into`), written into ``out[:n]``; called right after
        :meth:`step_into` at the same q.

        Default (:attr:`brakes_with_rows` False: no rows to keep): ``out`` is left as it is, or set to
        ``target`` when ``always``.
        """
        if self._qp is not None:
            self._qp.brake_into(q, target, out, always=always)
        elif always:
            out[: self.arm.n] = target

    def threatened(self, q: NDArray[np.float64]) -> bool:
        """Whether a moving shape of the collision rows is within their influence distance and closing
        in at ``q`` (n,) (rad) (:meth:`QPResolver.threatened`). Default (no rows): False."""
        return self._qp is not None and self._qp.threatened(q)

    def step_status(self, out: NDArray[np.float64]) -> int:
        """The status of the step just written into ``out`` (an index into
        :data:`~baxter_redundancy.loop.result.STATUS_NAMES`): the QP's stage
        (:attr:`QPResolver.last_outcome`: solved, relaxed, fallback, stopped); for the closed forms
        2 (fallback) when the step's ``fallback`` diagnostic is set, else 0 (solved)."""
        qp = self._qp
        if qp is not None:
            return qp.last_outcome  # type: ignore[no-any-return]
        return 2 if out[self._i_fallback] else 0

    @property
    def previous_command(self) -> NDArray[np.float64]:
        """The last command (n,) (rad/s), a copy."""
        return self._prev.copy()

    def step(self, q: ArrayLike, ref: ArrayLike) -> Command:
        """Validate q and ref and return the :class:`Command` of one step."""
        qq = np.ascontiguousarray(self.arm.check(q, check_limits=False), dtype=np.float64)
        r = np.ascontiguousarray(ref, dtype=np.float64)
        if qq.shape != (self.arm.n,) or r.shape != (18,) or not np.isfinite(r).all():
            raise InputError(
                f"step takes q ({self.arm.n},) and a finite reference (18,); got {qq.shape}, {r.shape}"
            )
        out = np.empty(self.arm.n + N_DIAG)
        self.step_into(qq, r, out)
        n = self.arm.n
        d = out[n:]
        return Command(
            out[:n].copy(),
            float(d[B.W]),
            float(d[B.P]),
            float(d[B.K1]),
            float(d[B.SCALE]),
            float(d[B.EP]),
            float(d[B.EO]),
            float(d[B.LAM]),
            bool(d[B.SING]),
            int(d[B.CLAMPED]),
            bool(d[B.FALLBACK]),
            bool(d[B.ACCEL]),
            int(d[B.SOLVER]),
            float(d[B.CLEARANCE]),
        )

    def describe(self) -> dict:
        """JSON-able parameters (for run metadata)."""
        return {
            "k1": self.k1,
            "kp": self.kp,
            "ko": self.ko,
            "task": self.task,
            "dt": self.dt,
            "method": self.method,
            "lam_max": self.lam_max,
            "eps": self.eps,
            "gain_bound": list(self.gain_bound) if self.gain_bound else None,
            "speed_limits": self.speed_limits.tolist(),
            "margin": self.margin,
            "max_acceleration": self.max_acceleration.tolist(),
            "objective": self.objective.describe() if self.objective is not None else None,
            "resolver": self.resolver_kind,
            "dampers": (
                dict(zip(("d_i", "d_s", "xi"), self.dampers, strict=True))
                if self.proximity is not None
                else None
            ),
            "joint_damper": (
                dict(zip(("rho_i", "rho_s", "gain"), self.joint_damper, strict=True))
                if self.joint_damper is not None
                else None
            ),
            "qp": self.qp,
        }

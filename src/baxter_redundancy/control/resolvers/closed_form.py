"""The closed-form resolver (3.3): qdot = J+ rdot_M + (I - J+ J) k1 xi, compiled.

The built-in task (:class:`PoseTask`, :class:`PositionTask`), objectives (manipulability,
posture, joint limits and their weighted sums) and limits (:class:`VelocityLimit`,
:class:`AccelerationLimit`, :class:`JointPositionLimit`) are compiled into the typed
:class:`~._step.StepParams` of one numba step (packed once into a structref, which the step
takes as one argument): the fast path. A user :class:`Objective`
(its :meth:`~Objective.gradient` and :meth:`~Objective.value`) or a user :class:`Limit` (its
:meth:`~Limit.box`) is evaluated in Python before each step and handed to the same compiled
step (the gradient added with its weight, the box intersected with the compiled ones): the
slower Python path, tens of microseconds a step instead of about three. An objective with an
``add_to(arm, q, weight, out)`` method (:class:`~baxter_redundancy.control.objectives.Clearance`)
adds its weighted gradient and value itself, compiled; a lone Clearance on a ``ProximityModel``
(no other Python part or limit) runs as :meth:`Clearance.prepare` and one compiled call of the rest
with the step (:func:`~._resolver_kernels.clearance_step`), about 7 us a step on the benchmark's scenes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numba import typeof, types
from numpy.typing import NDArray

from baxter_redundancy.control._pair_kernels import PAIRS_DATA
from baxter_redundancy.control.limits import AccelerationLimit, JointPositionLimit, Limit, VelocityLimit
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.resolvers._resolver_kernels import clearance_step
from baxter_redundancy.control.resolvers._step import STEP_DATA, StepParams, closed_form_step, pack
from baxter_redundancy.control.resolvers.resolver import Resolver
from baxter_redundancy.control.tasks import PoseTask, PositionTask, Task
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.robots.arm import Arm


class ClosedFormResolver(Resolver):
    """(3.3) with the robust J+ / adaptive DLS, the bound (3.4) and saturation in the null space.

    Args:
        arm: the arm.
        task: a :class:`PoseTask` or :class:`PositionTask` (its gains are H1 of (4.3)).
        objective: the null-space objective (None: none).
        limits: the limits; the built-in ones compiled, others evaluated in Python.
        k1: null-space gain. method: ``"pinv"`` or ``"dls"``. lam_max, eps, rcond: see
            :class:`~baxter_redundancy.control.controller.Controller`.
        gain_bound: ``(k3, qdot_H)`` of (3.4) or None.
        dt: control period (s).
        sns_always: run the saturation in the null space even where the command fits (a
            reference for tests: it gives the same command, slower).

    Raises:
        ConfigError: a part of an unsupported kind, or of the wrong size.
    """

    def __init__(
        self,
        arm: Arm,
        task: Task,
        objective: Objective | None = None,
        limits: Sequence[Limit] = (),
        *,
        k1: float = 0.0,
        method: Literal["pinv", "dls"] = "pinv",
        lam_max: float = 0.05,
        eps: float = 0.05,
        rcond: float = 1e-10,
        gain_bound: tuple[float, float] | None = None,
        dt: float = 0.01,
        sns_always: bool = False,
    ) -> None:
        from baxter_redundancy.control.objectives import WeightedSum

        if type(task) not in (PoseTask, PositionTask):
            raise ConfigError(
                f"task must be a PoseTask or a PositionTask for the closed form, got {type(task).__name__}"
            )
        self.arm, self.task, self.objective = arm, task, objective
        self.limits = tuple(limits)
        n = arm.n
        inf = np.full(n, np.inf)
        vmax, amax = inf.copy(), inf.copy()
        lower, upper, brake, margin = -inf, inf.copy(), inf.copy(), 0.0
        self._python_limits: list[Limit] = []
        have_position = False
        for lim in self.limits:
            if not isinstance(lim, Limit):
                raise ConfigError(f"limits must be Limits, got {type(lim).__name__} {lim!r}")
            if not lim.is_box:
                raise ConfigError(
                    f"limits: {type(lim).__name__} ({lim.name}) has inequality rows that the closed form "
                    f"cannot enforce; use the QP resolver (QPResolver, Controller(resolver='qp')) or the "
                    f"Maciejewski-Klein resolver (resolver='mk'), or the Clearance objective"
                )
            kind = type(lim)
            if kind is VelocityLimit and lim.vmax.shape == (n,):
                vmax = np.minimum(vmax, lim.vmax)
            elif kind is AccelerationLimit and lim.amax.shape == (n,):
                amax = np.minimum(amax, lim.amax)
            elif kind is JointPositionLimit and lim.lower.shape == (n,) and not have_position:
                lower, upper, brake, margin = lim.lower, lim.upper, lim.deceleration, lim.margin
                have_position = True
            else:
                self._python_limits.append(lim)
        c_manip = c_post = c_lim = c_x = 0.0
        theta_r, h2 = np.zeros(n), np.ones(n)
        self._python_parts: list[tuple[float, Objective]] = []
        if objective is not None:
            if not isinstance(objective, Objective):
                raise ConfigError(f"objective must be an Objective or None, got {type(objective).__name__}")
            t = objective.terms()
            c_manip, c_post, c_lim, c_x = t.manipulability, t.posture, t.limits, t.extra
            if t.theta_r is not None:
                if t.theta_r.shape != (n,):
                    raise ConfigError(f"theta_r must have {n} joint angles, got shape {t.theta_r.shape}")
                theta_r, h2 = t.theta_r, t.h2
            if t.extra:
                self._python_parts = (
                    objective.python_parts() if isinstance(objective, WeightedSum) else [(1.0, objective)]
                )
                for _, part in self._python_parts:  # a second Posture is evaluated in Python
                    tr = part.terms().theta_r
                    if tr is not None and np.shape(tr) != (n,):
                        raise ConfigError(f"theta_r must have {n} joint angles, got shape {np.shape(tr)}")
        k3, qdh = gain_bound if gain_bound is not None else (0.0, 0.0)
        f64 = np.ascontiguousarray
        self.params = StepParams(
            dh=f64(arm.chain.table, dtype=np.float64),
            tool=f64(arm.chain.T_flange_tool, dtype=np.float64),
            m=int(task.m),
            kp=float(task.kp),
            ko=float(task.ko),
            k1=float(k1),
            k3=float(k3),
            qdot_h=float(qdh),
            dls=method == "dls",
            lam_max=float(lam_max),
            eps=float(eps),
            rcond=float(rcond),
            c_manip=float(c_manip),
            c_posture=float(c_post),
            c_limits=float(c_lim),
            c_extra=float(c_x),
            theta_r=f64(theta_r, dtype=np.float64),
            h2=f64(h2, dtype=np.float64),
            obj_lower=f64(arm.lower, dtype=np.float64),
            obj_upper=f64(arm.upper, dtype=np.float64),
            dt=float(dt),
            vmax=f64(vmax),
            amax=f64(amax),
            lower=f64(lower, dtype=np.float64),
            upper=f64(upper, dtype=np.float64),
            margin=float(margin),
            brake=f64(brake, dtype=np.float64),
            sns_always=bool(sns_always),
            prev=np.zeros(n),
            xi_extra=np.zeros(n + 1),
            box_lo=-inf,
            box_hi=inf.copy(),
        )
        vec = typeof(np.zeros(n))
        # the compiled specialisation, called directly (no type dispatch per step)
        self._entry = closed_form_step.compile((vec, vec, STEP_DATA, vec))
        self.python_path = bool(self._python_parts or self._python_limits)
        self._observers = [
            lim for lim in self.limits if type(lim).observe is not Limit.observe
        ]  # others: no-ops
        # every Python part adds its own weighted gradient and value (Clearance.add_to: compiled)
        self._adders = all(callable(getattr(o, "add_to", None)) for _, o in self._python_parts)
        # a lone Clearance on a ProximityModel: its second half and the step in one compiled call
        self._clearance: Objective | None = None
        if len(self._python_parts) == 1 and not self._python_limits:
            w, obj = self._python_parts[0]
            if getattr(obj, "compiled_data", None) is not None:
                self._clearance, self._clearance_weight = obj, float(w)
                self._clearance_entry = clearance_step.compile(
                    (vec, vec, STEP_DATA, PAIRS_DATA, types.int64, types.float64, vec)
                )

    @property
    def params(self) -> StepParams:
        """The compiled step's parameters (setting them packs them again for the step)."""
        return self._params

    @params.setter
    def params(self, value: StepParams) -> None:
        if type(value) is not StepParams:
            raise ConfigError(f"params must be a StepParams, got {type(value).__name__}")
        self._params = value
        self._data = pack(value)  # the structref the step takes: its arrays are those of value

    def observe(self, t: float, other: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> None:
        """Time t (s) and the other arm's (q, qdot) (or None): passed to every limit that watches them."""
        for lim in self._observers:
            lim.observe(t, other)

    def reset(self, qdot: NDArray[np.float64] | None = None) -> None:
        if qdot is None:
            self.params.prev[:] = 0.0
            return
        v = np.asarray(qdot, dtype=np.float64)
        if v.shape != (self.arm.n,) or not np.isfinite(v).all():
            raise InputError(f"reset takes a finite joint velocity ({self.arm.n},), got {qdot!r}")
        self.params.prev[:] = v

    def _python_inputs(self, q: NDArray[np.float64]) -> None:
        P, arm = self.params, self.arm
        if self._python_parts and self._adders:
            xe = P.xi_extra
            xe[:] = 0.0
            for c, o in self._python_parts:
                o.add_to(arm, q, c, xe)
        elif self._python_parts:
            P.xi_extra[: arm.n] = sum(c * o.gradient(arm, q) for c, o in self._python_parts)
            P.xi_extra[arm.n] = sum(c * float(o.value(arm, q)) for c, o in self._python_parts)
        if self._python_limits:
            P.box_lo[:], P.box_hi[:] = -np.inf, np.inf
            for lim in self._python_limits:
                lo, hi = lim.box(arm, q, P.prev.copy(), P.dt)
                np.maximum(P.box_lo, lo, out=P.box_lo)
                np.minimum(P.box_hi, hi, out=P.box_hi)

    def step_into(self, q: NDArray[np.float64], ref: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """The fast path: q (n,), ref (18,) and out (n + N_DIAG,) float64 and C-contiguous.

        The arrays are not checked (the compiled code reads them as such): validate first, as
        :meth:`Controller.step` does.
        """
        clearance: Any = self._clearance
        if clearance is not None:
            k = clearance.prepare(q)
            if k is not None:
                self._clearance_entry(
                    q, ref, self._data, clearance.compiled_data, k, self._clearance_weight, out
                )
                return
        if self.python_path:
            self._python_inputs(q)
        self._entry(q, ref, self._data, out)

"""Maciejewski & Klein (1985): obstacle avoidance by task priority with the closest point's Jacobian.

"Obstacle avoidance for kinematically redundant manipulators in dynamically varying
environments", Int. J. Robotics Research 4(3), eq. (10):

    qdot = J+ xdot + a_h (J_o N)+ (a_o xdot_o - J_o J+ xdot) + [N - (J_o N)+ (J_o N)] k1 xi

with N = I - J+ J. Here the obstacle's "Jacobian" is the distance row ``J_o = g^T = dd/dq``
(n,) of the closest pair among the dampers' pairs (d < d_i), so ``(J_o N)+ = N g / (g^T N g)``
(damped by ``lam_o^2``), and the escape speed is the damper's ``xi`` (m/s), less the pair's own
rate ``ddt`` (a moving obstacle): ``a_o xdot_o = xi - ddt``. The activation gain (the "usual"
one): ``a_h = 1`` for ``d <= d_s``, ``0`` for ``d >= d_i``, and the smooth
``(1 + cos(pi (d - d_s) / (d_i - d_s))) / 2`` between. Without an active pair the step is the
closed form (3.3) itself (bit for bit). The joint box is enforced as in the closed form
(saturation in the null space): the avoidance term is a baseline, it does not guarantee the
dampers' rows. On a ``geometry.ProximityModel`` the whole step (the closest pair, its activation
and the step) is one compiled call (``_resolver_kernels.mk_pairs_step``); on a duck-typed proximity model the
dampers' Python path below, the reference it is tested against. Half of its steps on the
benchmark's scenes leave the joint box and run SNS; it asks SNS to solve a well-conditioned reduced
problem as ``Qr^T L^-1`` (``exact_first``: the same J+ to rounding) rather than by LAPACK's SVD
(about 6 us for 6 x 7), which takes its median step from about 13 us to 8 us.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numba import typeof, types
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control import _pair_kernels
from baxter_redundancy.control.limits import CollisionDamper, Limit
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._resolver_kernels import mk_pairs_step, mk_step
from baxter_redundancy.control.resolvers._step import STEP_DATA
from baxter_redundancy.control.resolvers.closed_form import ClosedFormResolver
from baxter_redundancy.control.resolvers.resolver import Resolver
from baxter_redundancy.control.tasks import Task
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.geometry.proximity import ProximityModel
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Real


def _same_other(a: Any, b: Any) -> bool:
    """Whether two dampers observed the same other-arm state (None: none)."""
    if a is b:
        return True
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]))


def activation(d: float, d_i: float, d_s: float) -> float:
    """a_h in [0, 1]: 1 at d <= d_s, 0 at d >= d_i, a raised cosine between."""
    if d <= d_s:
        return 1.0
    if d >= d_i:
        return 0.0
    return 0.5 * (1.0 + np.cos(np.pi * (d - d_s) / (d_i - d_s)))


class MaciejewskiKleinResolver(Resolver):
    """The closed form (3.3) plus Maciejewski and Klein's avoidance term (module doc).

    Args:
        arm, task, objective, limits: as :class:`ClosedFormResolver`; the collision dampers among
            the limits give the pairs (and their d_i, d_s, xi), the box limits the joint box.
        k1, method, lam_max, eps, rcond, gain_bound, dt: as :class:`ClosedFormResolver`.
        lam_o: damping (m/rad) of the avoidance row's pseudo-inverse (where ``g^T N g`` -> 0).

    Raises:
        ConfigError: a limit with rows that is not a :class:`CollisionDamper`, or a bad parameter.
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
        lam_o: float = 1e-3,
    ) -> None:
        lims = tuple(limits)
        for lim in lims:
            if not isinstance(lim, Limit):
                raise ConfigError(f"limits must be Limits, got {type(lim).__name__} {lim!r}")
            if not lim.is_box and not isinstance(lim, CollisionDamper):
                raise ConfigError(
                    f"limits: {type(lim).__name__} has inequality rows; the Maciejewski-Klein resolver takes "
                    f"box limits and collision dampers only (use the QP resolver)"
                )
        self.dampers = tuple(lim for lim in lims if isinstance(lim, CollisionDamper))
        self.closed_form = ClosedFormResolver(
            arm, task, objective, [lim for lim in lims if lim.is_box], k1=k1, method=method,
            lam_max=lam_max, eps=eps, rcond=rcond, gain_bound=gain_bound, dt=dt,
        )  # fmt: skip
        self.arm, self.task, self.objective, self.limits = arm, task, objective, lims
        self.lam_o = Real(0.0).check(lam_o, "lam_o", ConfigError)
        self._observers = [lim for lim in lims if type(lim).observe is not Limit.observe]  # others: no-ops
        vec = typeof(np.zeros(arm.n))
        self._entry = mk_step.compile((vec, vec, STEP_DATA, vec, typeof(np.zeros(3)), vec))
        self._coef = np.zeros(3)
        # the compiled path: every damper on one geometry.ProximityModel (else the Python reference)
        models = {id(dmp.proximity) for dmp in self.dampers}
        self._model = self.dampers[0]._model if self.dampers and len(models) == 1 else None
        self._fused: Any = None
        if self._model is not None:
            table = np.array([[*dmp._mask, dmp.d_i, dmp.d_s, dmp.xi] for dmp in self.dampers])
            self._pp, self._pairs = _pair_kernels.pack_pairs(
                self._model, table=table, lam_o2=self.lam_o * self.lam_o
            )
            self._fused = mk_pairs_step.compile(
                (vec, vec, STEP_DATA, _pair_kernels.PAIRS_DATA, types.float64, vec)
            )
            self._seen = -1  # the dampers' observation count at the last _sync (-1: the Python path)
            self._t = 0.0
            self._sync()

    def _sync(self) -> None:
        """Take the dampers' observed state for the compiled path (the Python path where they differ)."""
        d0 = self.dampers[0]
        st, t0, o0 = d0._state, d0.t, d0.other
        self._t = t0
        self._seen = -1  # the Python path, unless every damper has the compiled state of one observation
        total = 0
        for dmp in self.dampers:
            if dmp._state is None or dmp.t != t0 or (dmp.other is not o0 and not _same_other(dmp.other, o0)):
                return
            total += dmp.version
        if st[0]:  # type: ignore[index]
            _pair_kernels.set_other(self._pp, st)  # type: ignore[arg-type]
        else:
            self._pp.other[14] = 0.0
        self._seen = total

    def observe(self, t: float, other: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        for lim in self._observers:  # the limits that watch the time or the other arm
            lim.observe(t, other)
        if self._fused is not None:
            self._sync()

    @property
    def params(self) -> Any:
        """The step parameters (those of the closed form)."""
        return self.closed_form.params

    def reset(self, qdot: NDArray[np.float64] | None = None) -> None:
        self.closed_form.reset(qdot)

    def step_into(self, q: NDArray[np.float64], ref: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """One step: q (n,), ref (18,), out (n + N_DIAG,) float64, contiguous (not checked)."""
        cf = self.closed_form
        if cf.python_path:
            cf._python_inputs(q)
        if self._fused is not None and self._current():
            c = self._fused(q, ref, cf._data, self._pairs, self._t, out)
            if c < 0:
                st = self.dampers[0]._state
                raise ProximityModel.kernel_error(c, q, st[1], st[2])
            res = self._pp.work
            for k, dmp in enumerate(self.dampers):
                dmp.clearance = float(res[14 + k])
            return
        best = None
        clear = np.inf
        for dmp in self.dampers:
            d, g, ddt = dmp.pairs(self.arm, q)
            clear = min(clear, dmp.clearance)
            if d.shape[0]:
                k = int(np.argmin(d))
                if best is None or d[k] < best[0]:
                    best = (float(d[k]), g[k], float(ddt[k]), dmp)
        a_h = 0.0
        if best is not None:
            d0, g0, ddt0, dmp = best
            a_h = activation(d0, dmp.d_i, dmp.d_s)
        if a_h > 0.0 and np.isfinite(g0).all() and np.isfinite(ddt0):
            self._coef[0] = a_h
            self._coef[1] = dmp.xi - ddt0
            self._coef[2] = self.lam_o * self.lam_o
            self._entry(q, ref, cf._data, np.ascontiguousarray(g0, dtype=np.float64), self._coef, out)
        else:
            cf._entry(q, ref, cf._data, out)
        out[self.arm.n + B.CLEARANCE] = clear

    def _current(self) -> bool:
        """Whether the compiled path has the dampers' current state: the sum of their observation
        counts is that of the last :meth:`_sync` (a damper observed on its own since raises it)."""
        total = 0
        for dmp in self.dampers:
            total += dmp.version
        return total == self._seen

    def describe(self) -> dict:
        """A JSON-able description (for run metadata)."""
        return {"kind": "mk", "lam_o": self.lam_o, "limits": [lim.describe() for lim in self.limits]}

"""Velocity dampers (Haviland & Corke, "NEO", RA-L 2021): joint limits, obstacles, self-collision.

A damper lets a distance ``d`` shrink no faster than ``xi (d - d_s) / (d_i - d_s)`` once it is
inside the influence distance ``d_i``: the allowed approach speed falls linearly to 0 at the
stopping distance ``d_s``. For a pair with the distance gradient ``g = dd/dq`` (n,) and the rate
``ddt`` that the other side's own motion adds (contract of ``geometry.proximity``):

    ddot = g . qdot + ddt >= -xi (d - d_s) / (d_i - d_s)
    i.e. the row  -g qdot <= xi (d - d_s) / (d_i - d_s) + ddt       for every pair with d < d_i.

One choice differs from NEO: inside ``d_s`` (and in penetration) the term ``d - d_s`` is taken
as 0, so the damper forbids any further approach but does not demand a retreat. Stopping
(``qdot = 0``) then always satisfies the rows of fixed shapes (the package's Limit contract,
:func:`baxter_redundancy.testing.check_limit`), so a QP with the dampers is infeasible only where
the acceleration bound forbids stopping in time or a moving obstacle pushes in (``ddt < 0``);
the QP resolver then falls back to a safe command (flagged).

Defaults are NEO's: obstacles ``d_i = 0.3 m, d_s = 0.05 m, xi = 1.0`` (Robotics Toolbox
``link_collision_damper``); joints ``rho_i = 0.9 rad, rho_s = 0.05 rad, gain 1.0`` (the NEO
example of the Robotics Toolbox, ``examples/neo.py``).

The joint damper is a box (per joint). The obstacle and self-collision dampers are general
inequalities: :meth:`CollisionDamper.box` is only a conservative inner box (every velocity in it
satisfies the rows), so the closed-form resolver refuses them (``is_box = False``); the QP and
the Maciejewski-Klein resolvers consume them.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control import _pair_kernels
from baxter_redundancy.control.limits.limit import Limit
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.geometry.proximity import ProximityModel
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Real

OBSTACLE, BODY, OWN_LINK, OTHER_ARM = 0, 1, 2, 3  # Proximity.kind (geometry.proximity contract)


def damper_parameters(d_i: float, d_s: float, xi: float, what: str = "") -> tuple[float, float, float]:
    """Validated (d_i, d_s, xi): ``0 <= d_s < d_i`` finite, ``xi > 0`` finite; ConfigError names them."""
    p = f"{what}." if what else ""
    d_i = Real(0.0, open_lo=True).check(d_i, f"{p}d_i", ConfigError)
    d_s = Real(0.0).check(d_s, f"{p}d_s", ConfigError)
    xi = Real(0.0, open_lo=True).check(xi, f"{p}xi", ConfigError)
    if not d_s < d_i:
        raise ConfigError(f"{p}d_s = {d_s!r} must be smaller than {p}d_i = {d_i!r}")
    return float(d_i), float(d_s), float(xi)


class JointDamper(Limit):
    """NEO's joint-position damper: ``qdot_j <= xi (rho - rho_s) / (rho_i - rho_s)`` per side.

    ``rho = upper_j - q_j`` (the lower side: ``q_j - lower_j`` and ``-qdot_j``); active for
    ``rho < rho_i``, no motion towards the limit for ``rho <= rho_s`` (clipped at 0: see the module).

    Args:
        lower, upper: joint limits (n,) (rad).
        rho_i: influence distance (rad). rho_s: stopping distance (rad), ``0 <= rho_s < rho_i``.
        gain: xi, the speed allowed at rho_i (rad/s).
    """

    name = "joint_damper"

    def __init__(
        self, lower: ArrayLike, upper: ArrayLike, rho_i: float = 0.9, rho_s: float = 0.05, gain: float = 1.0
    ) -> None:
        lo, up = np.asarray(lower, dtype=np.float64).copy(), np.asarray(upper, dtype=np.float64).copy()
        if lo.shape != up.shape or lo.ndim != 1 or not np.all(lo < up):
            raise ConfigError(f"joint limits must be (n,) with lower < upper, got {lower!r}, {upper!r}")
        self.lower, self.upper = lo, up
        self.rho_i, self.rho_s, self.gain = damper_parameters(rho_i, rho_s, gain, "joint_damper")

    def _side(self, rho: NDArray[np.float64]) -> NDArray[np.float64]:
        v = self.gain * np.maximum(rho - self.rho_s, 0.0) / (self.rho_i - self.rho_s)
        return np.where(rho < self.rho_i, v, np.inf)

    def box(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        qq = np.asarray(q, dtype=np.float64)
        return -self._side(qq - self.lower), self._side(self.upper - qq)

    def describe(self) -> dict:
        return {"kind": self.name, "rho_i": self.rho_i, "rho_s": self.rho_s, "gain": self.gain}


class _Cache:
    """The last proximity of one model, shared by the dampers on it (one geometry call per step)."""

    __slots__ = ("key", "value")

    def __init__(self) -> None:
        self.key: Any = None
        self.value: Any = None


_CACHES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _cache_of(model: Any) -> _Cache:
    try:
        c = _CACHES.get(model)
        if c is None:
            c = _CACHES[model] = _Cache()
        return c
    except TypeError:  # not weak-referenceable: a cache of its own
        return _Cache()


def proximity_at(model: Any, q: NDArray[np.float64], t: float, other: Any = None) -> Any:
    """``model.compute(q, t, q_other, qdot_other)``, computed once per state for every user of the
    model (the dampers and a :class:`~baxter_redundancy.control.objectives.Clearance` on it)."""
    qq = np.asarray(q, dtype=np.float64)
    o = None if other is None else tuple(np.asarray(x, dtype=np.float64) for x in other)
    key = (qq.tobytes(), float(t), None if o is None else (o[0].tobytes(), o[1].tobytes()))
    c = _cache_of(model)
    if c.key != key:
        c.value = model.compute(qq, float(t)) if o is None else model.compute(qq, float(t), o[0], o[1])
        c.key = key
    return c.value


class CollisionDamper(Limit):
    """Velocity dampers on the pairs of a proximity model: ``-g qdot <= xi (d - d_s)/(d_i - d_s) + ddt``.

    Args:
        proximity: a ``ProximityModel`` (``geometry.proximity``): ``compute(q, t, q_other,
            qdot_other)`` returns the pairs with their signed distance ``d`` (P,) (m), gradient
            ``grad`` (P, n) (m/rad), rate ``ddt`` (P,) (m/s) and ``kind`` (P,).
        d_i: influence distance (m), at most the model's ``influence``. d_s: stopping distance (m).
        xi: the approach speed allowed at d_i (m/s).
        kinds: the pair kinds this damper takes (0 obstacle, 1 body, 2 own link, 3 other arm).

    Attributes:
        clearance: the smallest d (m) among this damper's pairs at the last evaluation (inf: none).
    """

    name = "collision_damper"
    is_box = False
    kinds: tuple[int, ...] = (OBSTACLE, BODY, OWN_LINK, OTHER_ARM)

    def __init__(
        self,
        proximity: Any,
        d_i: float = 0.3,
        d_s: float = 0.05,
        xi: float = 1.0,
        kinds: tuple[int, ...] | None = None,
    ) -> None:
        if not callable(getattr(proximity, "compute", None)):
            raise ConfigError(
                f"proximity must be a ProximityModel (with compute(q, t, q_other, qdot_other)), "
                f"got {type(proximity).__name__}"
            )
        self.proximity = proximity
        self.d_i, self.d_s, self.xi = damper_parameters(d_i, d_s, xi, self.name)
        influence = getattr(proximity, "influence", None)
        if influence is not None and self.d_i > float(influence) + 1e-12:
            raise ConfigError(
                f"{self.name}.d_i = {self.d_i!r} exceeds the proximity model's influence = {influence!r} "
                f"(pairs beyond it are not computed)"
            )
        if kinds is not None:
            if not kinds or any(isinstance(k, bool) or k not in (0, 1, 2, 3) for k in kinds):
                raise ConfigError(f"{self.name}.kinds must be pair kinds in 0..3, got {kinds!r}")
            self.kinds = tuple(int(k) for k in kinds)
        self._take = np.zeros(16, dtype=bool)  # kind -> taken by this damper
        self._take[list(self.kinds)] = True
        self._cache = _cache_of(proximity)
        # the compiled path (control._pair_kernels) on a geometry.ProximityModel; others: the Python reference
        self._model = proximity if isinstance(proximity, ProximityModel) else None
        self._mask = self._take[: _pair_kernels.N_KINDS].astype(np.float64)  # kind -> 1.0 if taken
        self._res = np.zeros(2)
        self.t = 0.0
        self.other: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self.clearance = np.inf
        self._state: tuple[bool, NDArray[np.float64], NDArray[np.float64]] | None = None
        # the compiled state without another arm (None: the model needs one, or no compiled path)
        self._alone = (
            self._model.other_state() if self._model is not None and self._model.other_arm is None else None
        )
        self.version = 0  # counts the observations (a resolver's compiled path checks it is current)
        self.observe(0.0)

    def observe(self, t: float, other: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        self.t = float(t)
        self.version += 1
        if other is None:
            self.other = None
            self._state = self._alone
            return
        qo, vo = (np.asarray(x, dtype=np.float64) for x in other)
        self.other = (qo, vo)
        self._state = None
        if self._model is not None:
            try:  # a state the model refuses leaves it to the Python path, which raises at evaluation
                self._state = self._model.other_state(qo, vo)
            except (InputError, TypeError, ValueError):
                self._state = None

    def compiled_state(self, q: Any) -> tuple[bool, NDArray[np.float64], NDArray[np.float64]] | None:
        """The other arm's state for the compiled path at q, or None where the Python reference runs
        (not a ``ProximityModel``, a state it refuses, or q not (7,) float64 C-contiguous)."""
        st = self._state
        if (
            st is not None
            and type(q) is np.ndarray
            and q.dtype == np.float64
            and q.shape == (7,)
            and q.flags.c_contiguous
        ):
            return st
        return None

    def _proximity(self, q: NDArray[np.float64]) -> Any:
        qq = np.asarray(q, dtype=np.float64)
        o = self.other
        key = (qq.tobytes(), self.t, None if o is None else (o[0].tobytes(), o[1].tobytes()))
        c = self._cache
        if c.key != key:
            if o is None:
                c.value = self.proximity.compute(qq, self.t)
            else:
                c.value = self.proximity.compute(qq, self.t, o[0], o[1])
            c.key = key
        return c.value

    def pairs(
        self, arm: Arm, q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The active pairs (d < d_i) of this damper's kinds: d (k,), grad (k, n), ddt (k,).

        Also sets :attr:`clearance` (the smallest d of this damper's kinds, active or not). On a
        ``ProximityModel``: one compiled call (``control._pair_kernels.damper_pairs``) on the model's shared
        rows; else the Python reference below.
        """
        st = self.compiled_state(q)
        if st is not None:
            static, rows, key = self._model.compiled  # type: ignore[union-attr]
            res = self._res
            out = _pair_kernels.entry("damper_pairs")(
                q, static, self.t, st[0], st[1], st[2], self._model.influence, rows, key, self._mask,  # type: ignore[union-attr]
                self.d_i, res,
            )  # fmt: skip
            if res[0] < 0:
                raise ProximityModel.kernel_error(int(res[0]), q, st[1], st[2])
            self.clearance = float(res[1])
            return out
        p = self._proximity(q)
        d = np.asarray(p.d, dtype=np.float64)
        if d.shape[0] == 0:
            self.clearance = np.inf
            return d, np.asarray(p.grad, dtype=np.float64).reshape(0, arm.n), d
        mine = self._take[np.asarray(p.kind)]
        dm = d[mine]
        self.clearance = float(dm.min()) if dm.shape[0] else np.inf
        sel = mine & (d < self.d_i)
        return d[sel], np.asarray(p.grad, dtype=np.float64)[sel], np.asarray(p.ddt, dtype=np.float64)[sel]

    def inequalities(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        st = self.compiled_state(q)
        if st is not None:  # compiled (control._pair_kernels.damper_rows), the arithmetic below
            static, rows, key = self._model.compiled  # type: ignore[union-attr]
            res = self._res
            G, h = _pair_kernels.entry("damper_rows")(
                q, static, self.t, st[0], st[1], st[2], self._model.influence, rows, key, self._mask,  # type: ignore[union-attr]
                self.d_i, self.d_s, self.xi, res,
            )  # fmt: skip
            if res[0] < 0:
                raise ProximityModel.kernel_error(int(res[0]), q, st[1], st[2])
            self.clearance = float(res[1])
            return G, h
        d, g, ddt = self.pairs(arm, q)
        if g.shape[0] == 0:
            return np.zeros((0, arm.n)), np.zeros(0)
        h = self.xi * np.maximum(d - self.d_s, 0.0) / (self.d_i - self.d_s) + ddt
        return -g, h

    def classified_rows(
        self, arm: Arm, q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """The rows of :meth:`inequalities` with which of them watch a moving shape (Python path).

        For the QP's prioritised relaxation (``control.resolvers.qp``): a row is *moving* when its
        other side is an obstacle of the scene with a velocity or waypoints (a model without a
        ``scene``: an obstacle pair with ``ddt != 0``), or the other arm; rows of fixed obstacles,
        Baxter's body and the arm's own links are not.

        Returns:
            ``(G (k, n), h (k,), moving (k,) bool)``, the rows in the model's pair order.
        """
        p = self._proximity(q)
        d = np.asarray(p.d, dtype=np.float64)
        n = arm.n
        if d.shape[0] == 0:
            return np.zeros((0, n)), np.zeros(0), np.zeros(0, dtype=bool)
        kind = np.asarray(p.kind)
        sel = self._take[kind] & (d < self.d_i)
        scene = getattr(self.proximity, "scene", None)
        other = np.asarray(p.other)
        moving = kind == OTHER_ARM
        obs = kind == OBSTACLE
        if scene is None:  # a model without a scene: a pair whose other side moves now
            moving = moving | (obs & (np.asarray(p.ddt) != 0.0))
        elif obs.any():
            moving_obs = np.array([bool(o.moving) for o in scene], dtype=bool)
            moving = moving | (obs & moving_obs[np.where(obs, other, 0).clip(0, max(len(moving_obs) - 1, 0))])
        g = np.asarray(p.grad, dtype=np.float64)[sel]
        h = self.xi * np.maximum(d[sel] - self.d_s, 0.0) / (self.d_i - self.d_s) + np.asarray(p.ddt)[sel]
        return -g, np.asarray(h, dtype=np.float64), np.asarray(moving[sel], dtype=bool)

    def closing(self, arm: Arm, q: NDArray[np.float64]) -> bool:
        """Whether a moving shape of this damper's pairs is within d_i and closing in (``ddt < 0``)."""
        p = self._proximity(q)
        d = np.asarray(p.d, dtype=np.float64)
        if d.shape[0] == 0:
            return False
        kind = np.asarray(p.kind)
        sel = self._take[kind] & (d < self.d_i) & (np.asarray(p.ddt) < 0.0)
        return bool(sel.any())

    def box(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """A conservative inner box: ``|qdot_j| <= min over rows r with G_rj != 0 of h_r / |G_r|_1``.

        Every velocity in it satisfies the rows (``G_r qdot <= sum_j |G_rj| b_j <= h_r``); it is
        not the damper itself (the closed form refuses a damper for that reason).
        """
        G, h = self.inequalities(arm, q, qdot_prev, dt)
        n = arm.n
        b = np.full(n, np.inf)
        for r in range(G.shape[0]):
            norm1 = float(np.abs(G[r]).sum())
            if norm1 > 0.0:
                cap = max(float(h[r]), 0.0) / norm1
                b = np.where(G[r] != 0.0, np.minimum(b, cap), b)
        return -b, b

    def describe(self) -> dict:
        return {"kind": self.name, "d_i": self.d_i, "d_s": self.d_s, "xi": self.xi, "pairs": list(self.kinds)}


class ObstacleDamper(CollisionDamper):
    """The velocity damper on the arm's pairs with the scene's obstacles (kind 0), NEO's (5)."""

    name = "obstacle_damper"
    kinds = (OBSTACLE,)


class SelfCollisionDamper(CollisionDamper):
    """The velocity damper against Baxter's body, the arm's own links and the other arm (kinds 1-3)."""

    name = "self_collision_damper"
    kinds = (BODY, OWN_LINK, OTHER_ARM)


PREDICTION_HORIZON = 0.25  # s: tau of PredictiveObstacleDamper (see there: the acceleration time of a joint)


class PredictiveObstacleDamper(CollisionDamper):
    """Rows on the distance to each *moving* obstacle of the scene one horizon ``tau`` ahead.

    The damper sees a moving obstacle through its present rate ``ddt`` only, so an obstacle beyond
    d_i, or one whose waypoints turn it towards the arm, is seen late. This limit places each
    obstacle with a velocity or waypoints where its known motion puts it at ``t + tau`` and asks the
    arm, continuing with its command for tau, to stay at least d_s from it there:

        d(q + qdot tau, t + tau) ~ d_tau + g_tau . qdot tau >= d_s
        i.e. the row  -g_tau qdot <= (d_tau - d_s) / tau     for every moving-obstacle pair with d_tau < D

    (``d_tau``, ``g_tau``: the pair's distance and gradient with the arm at q and the obstacle at
    ``t + tau``, from ``ProximityModel.compute(q, t + tau)``; D the model's influence). Unlike the
    damper it is not clipped at d_s: where the obstacle will be inside d_s it asks for a retreat
    now; where that cannot be had within the limits the QP relaxes these rows first (they are
    moving rows), by the least each needs.

    ``tau = 0.25 s`` by default (:data:`PREDICTION_HORIZON`): the time a joint needs to reach its
    full speed under the default acceleration bound (``Controller``: speed caps / 0.25 s), i.e. the
    warning the arm needs to get fully out of the way; it also equals the damper's own time
    constant ``(d_i - d_s) / xi`` at NEO's defaults, so both rows ask for the same speeds for a
    steady approach. A longer horizon over-constrains (the arm's motion is extrapolated linearly,
    and an obstacle crossing far ahead would already push), a shorter one warns too late for the
    acceleration bound (an obstacle at 0.5 m/s moves 12.5 cm in 0.25 s).

    Args:
        proximity: a ``ProximityModel`` (its ``scene`` says which obstacles move).
        horizon: tau (s), > 0. d_s: the stopping distance (m). d_i, xi: as the damper's (only
            d_i's bound by the model's influence is checked; the rows do not use them).
    """

    name = "predictive_obstacle_damper"
    kinds = (OBSTACLE,)

    def __init__(
        self,
        proximity: Any,
        horizon: float = PREDICTION_HORIZON,
        d_i: float = 0.3,
        d_s: float = 0.05,
        xi: float = 1.0,
    ) -> None:
        super().__init__(proximity, d_i, d_s, xi)
        self.horizon = float(
            Real(0.0, 10.0, open_lo=True).check(horizon, f"{self.name}.horizon", ConfigError)
        )
        scene = getattr(proximity, "scene", None)
        self._moving = np.array([bool(o.moving) for o in scene] if scene is not None else [], dtype=bool)
        self.clearance = np.inf  # the present distances are the damper's to report
        self.predicted_clearance = np.inf  # the smallest d_tau at the last evaluation (m)

    def compiled_state(self, q: Any) -> None:
        return None  # the Python path only: one geometry call at t + tau

    def _ahead(self, arm: Arm, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        qq = np.asarray(q, dtype=np.float64)
        t = self.t + self.horizon
        o = self.other
        p = self.proximity.compute(qq, t) if o is None else self.proximity.compute(qq, t, o[0], o[1])
        kind, other = np.asarray(p.kind), np.asarray(p.other)
        if self._moving.shape[0] == 0 or kind.shape[0] == 0:
            return np.zeros((0, arm.n)), np.zeros(0)
        obs = kind == OBSTACLE
        sel = obs & self._moving[np.where(obs, other, 0).clip(0, self._moving.shape[0] - 1)]
        d = np.asarray(p.d, dtype=np.float64)[sel]
        self.predicted_clearance = float(d.min()) if d.shape[0] else np.inf
        return -np.asarray(p.grad, dtype=np.float64)[sel], (d - self.d_s) / self.horizon

    def inequalities(
        self, arm: Arm, q: NDArray[np.float64], qdot_prev: NDArray[np.float64], dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self._ahead(arm, q)

    def classified_rows(
        self, arm: Arm, q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        G, h = self._ahead(arm, q)
        return G, h, np.ones(len(h), dtype=bool)  # every row is a moving obstacle's

    def closing(self, arm: Arm, q: NDArray[np.float64]) -> bool:
        return False  # the present-time damper says it

    def describe(self) -> dict:
        return {"kind": self.name, "horizon": self.horizon, "d_s": self.d_s}

"""Clearance: a smooth minimum of a proximity model's distances (m), to maximise."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control import _pair_kernels
from baxter_redundancy.control.limits.dampers import proximity_at
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.geometry.proximity import ProximityModel
from baxter_redundancy.robots.arm import Arm

__all__ = ["Clearance"]


class Clearance(Objective):
    """Clearance: a smooth minimum of the distances of a proximity model's pairs (m), to maximise.

    With ``D`` the model's influence distance and ``u_k = beta (D - d_k)`` for the P pairs it
    returns (those with d_k < D):

        p = D - log(S) / beta,   S = 1 + sum_k (exp(u_k) - 1 - u_k),
        xi = dp/dq = sum_k (exp(u_k) - 1) / S * grad_k.

    Each pair's term and its derivative vanish at ``d_k = D``, so p is continuously
    differentiable as pairs enter or leave the model's list; well inside D, p is the usual
    soft-min ``-log(sum_k exp(-beta d_k)) / beta`` (within ``log(P) / beta`` of the minimum).
    Gradient projection of it with the closed form ((3.3) with ``k1 xi``) pushes the arm away from
    the closest things without a taught posture. The resolvers take it through :meth:`add_to` (and
    the closed form, for a lone Clearance, through :meth:`prepare` and one compiled call of its
    second half with the step, ``resolvers._resolver_kernels.clearance_step``): on a ``geometry.ProximityModel``
    compiled (``control._pair_kernels``: the pairs' ``u`` and gradients, numpy's ``expm1``, then the sum,
    log and ``(e / S) @ grad``), on the model's rows of the state that the dampers on it share, with
    the Python reference's arithmetic (bit for bit on the machines tested: numpy's pairwise sum and
    its SIMD ``expm1``, the BLAS ``dgemv``); on any other proximity model (duck-typed ``compute``)
    the Python reference :meth:`value` / :meth:`gradient` (the documented fallback, and what the
    compiled path is tested against, ``tests/test_compiled_pairs.py``). The compiled path copies the
    other arm's state at :meth:`observe`.

    Args:
        proximity: a ``ProximityModel`` (``geometry.proximity``), with ``influence`` (m).
        beta: sharpness (1/m), in (0, 500].
        kinds: pair kinds to take (0 obstacle, 1 body, 2 own link, 3 other arm); None: all.
    """

    name = "clearance"

    def __init__(self, proximity: Any, beta: float = 50.0, kinds: Sequence[int] | None = None) -> None:
        if not callable(getattr(proximity, "compute", None)):
            raise ConfigError(f"proximity must be a ProximityModel, got {type(proximity).__name__}")
        D = getattr(proximity, "influence", None)
        if D is None or not (np.isfinite(float(D)) and float(D) > 0):
            raise ConfigError(f"proximity.influence must be a finite distance > 0 (m), got {D!r}")
        if isinstance(beta, bool) or not isinstance(beta, int | float) or not (0.0 < beta <= 500.0):
            raise ConfigError(f"beta = {beta!r} is out of range ((0.0, 500.0], 1/m)")
        self.proximity, self.beta, self.influence = proximity, float(beta), float(D)
        self.kinds = None if kinds is None else tuple(int(k) for k in kinds)
        self.t = 0.0
        self.other: Any = None
        self._key: Any = None
        self._val: tuple[float, NDArray[np.float64]] = (0.0, np.zeros(0))
        self._model = proximity if isinstance(proximity, ProximityModel) else None
        self._take = np.zeros(_pair_kernels.N_KINDS)
        for kind in range(_pair_kernels.N_KINDS):
            self._take[kind] = 1.0 if self.kinds is None or kind in self.kinds else 0.0
        self._state: tuple[bool, NDArray[np.float64], NDArray[np.float64]] | None = None
        self.compiled_data: Any = (
            None  # the compiled path's control._pair_kernels.PairsData (None: Python path)
        )
        if self._model is not None:
            self._pp, self.compiled_data = _pair_kernels.pack_pairs(
                self._model, beta=self.beta, take=self._take
            )
            self._first, self._add = _pair_kernels.pairs_entries()
        self._alone = (  # the compiled state without another arm (None: the model needs one, or none)
            self._model.other_state() if self._model is not None and self._model.other_arm is None else None
        )
        self.observe(0.0)

    def observe(self, t: float, other: Any = None) -> None:
        """The time (s) and the other arm's (q, qdot) for the next evaluations."""
        self.t, self.other = float(t), other
        if other is None and self._alone is not None:
            self._state = self._alone
            self._pp.other[14] = 0.0
            return
        self._state = None
        if self._model is not None:
            try:  # a state the model refuses leaves it to the Python path, which raises at evaluation
                self._state = (
                    self._model.other_state(*other) if other is not None else self._model.other_state()
                )
                _pair_kernels.set_other(self._pp, self._state)
            except (InputError, TypeError, ValueError):
                self._state = None

    def prepare(self, q: NDArray[np.float64]) -> int | None:
        """The compiled path's first half at q (n,) float64, C-contiguous (not checked): the pairs'
        ``u`` and gradients (``control._pair_kernels.soft_min_pairs``) and numpy's ``expm1`` of ``u``; the
        second half, ``control._pair_kernels.soft_min_add(k, data, out)``, adds the weighted gradient and
        value. Returns k, or None where the Python path runs (no ``ProximityModel``, a refused state).

        Raises:
            InputError: a non-finite state (as ``ProximityModel.compute``).
        """
        if self._state is None:
            return None
        k = self._first(q, self.t, self.compiled_data)
        if k < 0:
            raise ProximityModel.kernel_error(k, q, self._state[1], self._state[2])
        np.expm1(self._pp.u, out=self._pp.e)  # numpy's, as the reference's (its SIMD expm1 is not libm's)
        return k

    def add_to(self, arm: Arm, q: NDArray[np.float64], weight: float, out: NDArray[np.float64]) -> None:
        """``out[:n] += weight * xi(q)`` and ``out[n] += weight * p(q)``: the resolvers' path.

        Args:
            arm: the arm (n joints).
            q: joint angles (n,) (rad), float64.
            weight: the objective's weight.
            out: (n + 1,) float64, C-contiguous: the gradient (m/rad) then the value (m), accumulated.

        Raises:
            InputError: a bad state (as ``ProximityModel.compute``).
        """
        if (
            self._state is not None
            and type(q) is np.ndarray
            and q.dtype == np.float64
            and q.shape == (7,)
            and q.flags.c_contiguous
            and out.shape == (8,)
        ):
            self._add(self.prepare(q), self.compiled_data, float(weight), out)
            return
        val, grad = self._one(arm, np.ascontiguousarray(q, dtype=np.float64))
        n = arm.n
        out[:n] += weight * grad
        out[n] += weight * val

    def _one(self, arm: Arm, q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        key = (q.tobytes(), self.t, id(self.other))
        if key == self._key:
            return self._val
        p = proximity_at(self.proximity, q, self.t, self.other)  # shared with the dampers on the model
        d = np.asarray(p.d, dtype=np.float64)
        g = np.asarray(p.grad, dtype=np.float64).reshape(d.shape[0], arm.n)
        if self.kinds is not None and d.shape[0]:
            sel = np.isin(np.asarray(p.kind), self.kinds)
            d, g = d[sel], g[sel]
        u = np.minimum(self.beta * (self.influence - d), 700.0)
        e = np.expm1(u)
        S = 1.0 + float(np.sum(e - u))
        val = (self.influence - np.log(S) / self.beta, (e / S) @ g if d.shape[0] else np.zeros(arm.n))
        self._key, self._val = key, val
        return val

    def _batch(self, arm: Arm, q: ArrayLike, k: int) -> NDArray[np.float64]:
        Q = np.asarray(q, dtype=np.float64)
        if Q.ndim == 1:
            r = self._one(arm, np.ascontiguousarray(Q))[k]
            return np.asarray(r)
        flat = Q.reshape(-1, Q.shape[-1])
        rows = [np.asarray(self._one(arm, np.ascontiguousarray(x))[k]) for x in flat]
        return np.array(rows).reshape(Q.shape[:-1] + rows[0].shape)

    def value(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return self._batch(arm, q, 0)

    def gradient(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return self._batch(arm, q, 1)

    def describe(self) -> dict:
        return {"kind": self.name, "beta": self.beta, "influence": self.influence, "kinds": self.kinds}

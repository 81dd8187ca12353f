"""The QP resolver's compiled step around the solve: its work arrays in one structref, two calls a step.

``QPResolver`` on plain collision dampers of one ``ProximityModel`` (the default setup) calls
:func:`qp_assemble` (the cost and box, :func:`._resolver_kernels.qp_setup`, then every damper's rows and the
solver's bounds, :func:`~baxter_redundancy.control._pair_kernels.qp_rows`), DAQP, then :func:`qp_done`
(:func:`._resolver_kernels.qp_finish` and the diagnostics). The arrays live in a :class:`QPWork` packed once
(shared with Python, which hands G, h and the bounds to the solver), so a call unboxes one
pointer instead of some twenty arrays. The arithmetic is that of the kernels it calls.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple, get_type_hints

import numpy as np
from numba import njit, types
from numba.experimental import structref

from baxter_redundancy import _numba_cache
from baxter_redundancy.control import _pair_kernels
from baxter_redundancy.control.resolvers import _resolver_kernels
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._resolver_kernels import qp_finish, qp_setup
from baxter_redundancy.control.resolvers._step import STEP_DATA

_numba_cache.drop_stale(__file__, _pair_kernels, _resolver_kernels)


class QPWorkParams(NamedTuple):
    """The QP step's arrays (n joints, R_max rows), as ``QPResolver`` allocates them.

    Attributes:
        cfg: (rho, k1, c_m, lambda). W: diag of the weights (n,). want_gw: 1.0 if c_m != 0 (1,).
        J (6, n), rdot (6,), xi, gw (n,), H (n, n), f, lo, hi (n,), diag (4,): as ``qp_setup``.
        G (R_max, n), h (R_max,), bu, bl (n + R_max,): as ``_pair_kernels.qp_rows``.
    """

    cfg: np.ndarray
    W: np.ndarray
    want_gw: np.ndarray
    J: np.ndarray
    rdot: np.ndarray
    xi: np.ndarray
    gw: np.ndarray
    H: np.ndarray
    f: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    diag: np.ndarray
    G: np.ndarray
    h: np.ndarray
    bu: np.ndarray
    bl: np.ndarray


_M = types.float64[:, ::1]
_V = types.float64[::1]
_2D = ("J", "H", "G")


@structref.register
class QPWorkType(types.StructRef):
    """The numba type of :class:`QPWork`."""

    def preprocess_fields(self, fields):
        """numba's hook: the fields' types without literal values."""
        return tuple((name, types.unliteral(t)) for name, t in fields)


class QPWork(structref.StructRefProxy):
    """A :class:`QPWorkParams` as one structref (opaque from Python)."""


QP_WORK = QPWorkType([(name, _M if name in _2D else _V) for name in get_type_hints(QPWorkParams)])
structref.define_boxing(QPWorkType, QPWork)


@njit(cache=True)
def _pack(P):  # pragma: no cover - compiled
    d = structref.new(QP_WORK)
    d.cfg = P.cfg
    d.W = P.W
    d.want_gw = P.want_gw
    d.J = P.J
    d.rdot = P.rdot
    d.xi = P.xi
    d.gw = P.gw
    d.H = P.H
    d.f = P.f
    d.lo = P.lo
    d.hi = P.hi
    d.diag = P.diag
    d.G = P.G
    d.h = P.h
    d.bu = P.bu
    d.bl = P.bl
    return d


def pack_work(params: QPWorkParams) -> Any:
    """The :class:`QPWork` of ``params`` (its arrays shared)."""
    return _pack(params)


@njit(cache=True)
def qp_assemble(q, ref, P, D, Wk, t):  # pragma: no cover - compiled
    """The QP at q: ``qp_setup`` (cost H, f, box lo, hi, diag) then ``qp_rows`` (G, h, bu, bl).

    Args:
        q (n,), ref (18,), P: the closed form's StepData, D: the dampers' PairsData, Wk: a QPWork,
        t: the dampers' time (s).

    Returns:
        The number of rows, or the proximity kernel's negative code.
    """
    qp_setup(q, ref, P, Wk.cfg, Wk.W, Wk.want_gw[0] != 0.0, Wk.J, Wk.rdot, Wk.xi, Wk.gw, Wk.H, Wk.f,
             Wk.lo, Wk.hi, Wk.diag)  # fmt: skip
    return _pair_kernels.qp_rows(q, t, D, Wk.lo, Wk.hi, Wk.G, Wk.h, Wk.bu, Wk.bl)


@njit(cache=True)
def qp_done(x, k, tol, P, Wk, clear, out):  # pragma: no cover - compiled
    """``qp_finish`` on the solution x (n,) and the first k rows; where it accepts x, the slots K1,
    LAM (``cfg[1]``, ``cfg[3]``), W, P, EP, EO (``diag``), SOLVER = 0 and CLEARANCE = ``clear`` too.
    Returns whether x was accepted (out untouched otherwise)."""
    if not qp_finish(x, Wk.G[:k], Wk.h[:k], Wk.lo, Wk.hi, tol, P, Wk.J, Wk.rdot, out):
        return False
    n = x.shape[0]
    out[n + B.K1] = Wk.cfg[1]
    out[n + B.LAM] = Wk.cfg[3]
    out[n + B.W] = Wk.diag[0]
    out[n + B.P] = Wk.diag[1]
    out[n + B.EP] = Wk.diag[2]
    out[n + B.EO] = Wk.diag[3]
    out[n + B.SOLVER] = 0.0
    out[n + B.CLEARANCE] = clear
    return True


@functools.cache
def entries() -> tuple[Any, Any]:
    """The compiled :func:`qp_assemble` and :func:`qp_done` for C-contiguous float64 arrays."""
    return (
        qp_assemble.compile((_V, _V, STEP_DATA, _pair_kernels.PAIRS_DATA, QP_WORK, types.float64)),
        qp_done.compile((_V, types.int64, types.float64, STEP_DATA, QP_WORK, types.float64, _V)),
    )

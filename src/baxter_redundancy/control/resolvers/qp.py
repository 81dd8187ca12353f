"""The QP resolver: NEO's quadratic program (Haviland & Corke, RA-L 2021) on the package's limits.

At each step, with the task Jacobian J (m, n), the task velocity ``v = rdot_M`` of (4.3), the
objective gradient xi (n,) and the manipulability gradient ``J_m`` (n,):

    minimise    1/2 (qdot - k1 xi)^T W (qdot - k1 xi) + rho/2 |delta|^2 - c_m J_m^T qdot
    subject to  J qdot + delta = v                       (the task, with slack delta (m,))
                lo <= qdot <= hi                         (speed caps, acceleration bound, joint
                                                          limits with braking, other box limits)
                G qdot <= h                              (every limit's inequality rows: dampers)

The slack is eliminated (``delta = v - J qdot``), which leaves the equivalent n-variable QP
``1/2 qdot^T (W + rho J^T J) qdot - (W k1 xi + c_m J_m + rho J^T v)^T qdot`` under the box and the
rows. With no bound active and ``W = I`` it is (3.3) with damped least squares (lambda^2 = 1/rho):
the closed form's command within ~1/(rho s_min^2).

An infeasible or failed solve (or a solution that misses a row by more than 1e-7) gives a safe
command instead, with ``SOLVER`` = 1 (infeasible) or 2 (failure) and ``FALLBACK`` = 1 in the
buffer: for an infeasible step, the QP with the rows relaxed by one common margin (heavily
penalised) and the box kept hard, i.e. the command that comes closest to the dampers within the
speed caps, the acceleration bound and the joint limits (a moving obstacle faster than the arm
can accelerate away, or a pair inside d_s approached at speed); if that fails too, or after a
solver failure, the closed form's command if it satisfies the rows, else the command nearest
to rest within the box (a stop within the acceleration bound). Every command is clipped into the
box, so no speed or joint limit is ever exceeded.

The dense solver is DAQP (Arnström, Bemporad, Axehill, IEEE TAC 2022), chosen by measurement on
this problem (``benchmarks/bench_qp_solvers.py``); ``solver="proxsuite"`` or ``"quadprog"`` select
the others of that comparison.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
from numba import typeof, types
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.limits import Limit
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._step import STEP_DATA
from baxter_redundancy.control.resolvers._terms import qp_finish, qp_setup
from baxter_redundancy.control.resolvers.closed_form import ClosedFormResolver
from baxter_redundancy.control.resolvers.resolver import Resolver
from baxter_redundancy.control.tasks import Task
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Real

SOLVED, INFEASIBLE, FAILED = 0, 1, 2
BIG = 1e20  # stands for an infinite bound in the solvers' arrays
ROW_TOL = 1e-7  # a solution may miss a row by this much (rad/s-scaled units of h)
RELAX = 1e6  # weight of the row margin in the relaxed QP (1e9: a 2 ms p99 with daqp)

QPSolve = Callable[..., tuple[NDArray[np.float64] | None, int]]


def _daqp(H, f, lo, hi, G, h) -> tuple[NDArray[np.float64] | None, int]:
    import daqp

    k = G.shape[0]
    bu = np.concatenate([np.minimum(hi, BIG), np.minimum(h, BIG)])
    bl = np.concatenate([np.maximum(lo, -BIG), np.full(k, -BIG)])
    x, _, flag, _ = daqp.solve(H, f, np.ascontiguousarray(G), bu, bl, np.zeros(bu.shape[0], dtype=np.int32))
    if flag in (1, 2):
        return np.asarray(x, dtype=np.float64), SOLVED
    return None, INFEASIBLE if flag in (-1, -6) else FAILED


def _proxsuite(H, f, lo, hi, G, h) -> tuple[NDArray[np.float64] | None, int]:
    from proxsuite import proxqp

    n, k = H.shape[0], G.shape[0]
    qp = proxqp.dense.QP(n, 0, k, True)
    qp.settings.eps_abs = 1e-8
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 1000  # the default 10^4 took seconds on a few hard problems here
    qp.settings.verbose = False
    inf = 1e30  # proxsuite's "no bound" (its default infinity)
    qp.init(H, f, None, None, G if k else None, np.full(k, -inf) if k else None,
            np.minimum(h, inf) if k else None, np.maximum(lo, -inf), np.minimum(hi, inf))  # fmt: skip
    qp.solve()
    st = qp.results.info.status
    if st == proxqp.PROXQP_SOLVED:
        return np.asarray(qp.results.x, dtype=np.float64), SOLVED
    infeasible = st in (proxqp.PROXQP_PRIMAL_INFEASIBLE, proxqp.PROXQP_DUAL_INFEASIBLE)
    return None, INFEASIBLE if infeasible else FAILED


def _quadprog(H, f, lo, hi, G, h) -> tuple[NDArray[np.float64] | None, int]:
    import quadprog

    n = H.shape[0]
    eye = np.eye(n)
    fl, fh, fr = np.isfinite(lo), np.isfinite(hi), np.isfinite(h)
    C = np.concatenate([eye[fl], -eye[fh], -G[fr]]).T  # C^T x >= b
    b = np.concatenate([lo[fl], -hi[fh], -h[fr]])
    try:
        x = quadprog.solve_qp(H, -f, np.ascontiguousarray(C), b, 0)[0]
    except ValueError as exc:
        return None, INFEASIBLE if "inconsistent" in str(exc) else FAILED
    return np.asarray(x, dtype=np.float64), SOLVED


SOLVERS: dict[str, QPSolve] = {"daqp": _daqp, "proxsuite": _proxsuite, "quadprog": _quadprog}


class QPResolver(Resolver):
    """NEO's QP on the package's tasks, objectives and limits (module doc).

    Args:
        arm, task, objective, limits: as :class:`ClosedFormResolver`; limits with inequality rows
            (``is_box = False``: the dampers) enter as rows, the others as the joint box.
        k1: weight of the objective's gradient (the preferred null motion ``k1 xi``, as in (3.3)).
        weights: diag(W) (n,) or one number > 0: the joint-velocity norm's weights.
        slack_weight: rho > 0, the task-slack penalty (1/rho is the damping lambda^2).
        manipulability: c_m >= 0, the weight of NEO's ``-J_m^T qdot`` term (J_m = dw/dq).
        method, lam_max, eps, rcond, gain_bound, dt: the fallback closed form's (gain_bound
            applies to it only).
        solver: ``"daqp"`` (default), ``"proxsuite"`` or ``"quadprog"``.

    Raises:
        ConfigError: a parameter out of range, or a part of an unsupported kind.
    """

    def __init__(
        self,
        arm: Arm,
        task: Task,
        objective: Objective | None = None,
        limits: Sequence[Limit] = (),
        *,
        k1: float = 0.0,
        weights: ArrayLike = 1.0,
        slack_weight: float = 1e5,
        manipulability: float = 0.0,
        method: Literal["pinv", "dls"] = "pinv",
        lam_max: float = 0.05,
        eps: float = 0.05,
        rcond: float = 1e-10,
        gain_bound: tuple[float, float] | None = None,
        dt: float = 0.01,
        solver: Literal["daqp", "proxsuite", "quadprog"] = "daqp",
    ) -> None:
        lims = tuple(limits)
        for lim in lims:
            if not isinstance(lim, Limit):
                raise ConfigError(f"limits must be Limits, got {type(lim).__name__} {lim!r}")
        self.rows = tuple(lim for lim in lims if not lim.is_box)
        self.fallback = ClosedFormResolver(
            arm, task, objective, [lim for lim in lims if lim.is_box], k1=k1, method=method,
            lam_max=lam_max, eps=eps, rcond=rcond, gain_bound=gain_bound, dt=dt,
        )  # fmt: skip
        self.arm, self.task, self.objective, self.limits = arm, task, objective, lims
        n = arm.n
        try:
            w = np.broadcast_to(np.asarray(weights, dtype=np.float64), (n,)).copy()
        except (ValueError, TypeError):
            raise ConfigError(f"weights must be one number or {n} numbers, got {weights!r}") from None
        if not (np.isfinite(w).all() and np.all(w > 0)):
            raise ConfigError(f"weights must be finite and > 0, got {weights!r}")
        self.weights = w
        self.k1 = Real().check(k1, "k1", ConfigError)
        self.slack_weight = Real(0.0, open_lo=True).check(slack_weight, "slack_weight", ConfigError)
        self.manipulability = Real(0.0).check(manipulability, "manipulability", ConfigError)
        if solver not in SOLVERS:
            raise ConfigError(f"solver = {solver!r} is not one of {sorted(SOLVERS)}")
        self.solver = solver
        self._solve = SOLVERS[solver]
        m = task.m
        self._m = m
        self._J = np.empty((6, n))
        self._rdot = np.zeros(6)
        self._xi = np.zeros(n)
        self._gw = np.zeros(n)
        self._lo = np.empty(n)
        self._hi = np.empty(n)
        self._diag = np.empty(4)
        self._H = np.empty((n, n))
        self._f = np.empty(n)
        self._n = n
        self._G0, self._h0 = np.zeros((0, n)), np.zeros(0)
        self._lam = 1.0 / np.sqrt(self.slack_weight)
        self._cfg = np.array([self.slack_weight, self.k1, self.manipulability])
        self._want_gw = self.manipulability != 0.0
        vec, mat, sq = typeof(np.zeros(n)), typeof(np.zeros((6, n))), typeof(np.zeros((n, n)))
        self._setup = qp_setup.compile(
            (vec, vec, STEP_DATA, vec, vec, types.boolean, mat, vec, vec, vec, sq, vec, vec, vec, vec)
        )
        self._finish = qp_finish.compile((vec, sq, vec, vec, vec, types.float64, STEP_DATA, mat, vec, vec))
        self.last_status = SOLVED

    @property
    def params(self) -> Any:
        """The shared step parameters (those of the fallback closed form)."""
        return self.fallback.params

    def reset(self, qdot: NDArray[np.float64] | None = None) -> None:
        self.fallback.reset(qdot)

    def _rows(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        n = self.arm.n
        prev = self.fallback.params.prev
        dt = self.fallback.params.dt
        Gs, hs, clear = [], [], np.inf
        for lim in self.rows:
            G, h = lim.inequalities(self.arm, q, prev, dt)
            if len(h):
                Gs.append(np.ascontiguousarray(G, dtype=np.float64).reshape(-1, n))
                hs.append(np.ascontiguousarray(h, dtype=np.float64))
            clear = min(clear, float(getattr(lim, "clearance", np.inf)))
        if not Gs:
            return self._G0, self._h0, clear
        if len(Gs) == 1:
            return Gs[0], hs[0], clear
        return np.concatenate(Gs), np.concatenate(hs), clear

    def step_into(self, q: NDArray[np.float64], ref: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """One QP step: q (n,), ref (18,), out (n + N_DIAG,) float64, contiguous (not checked)."""
        cf = self.fallback
        if cf.python_path:
            cf._python_inputs(q)
        lo, hi, H, f = self._lo, self._hi, self._H, self._f
        self._setup(q, ref, cf._data, self._cfg, self.weights, self._want_gw, self._J, self._rdot, self._xi,
                    self._gw, H, f, lo, hi, self._diag)  # fmt: skip
        G, h, clear = self._rows(q)
        x, status = None, FAILED
        try:
            x, status = self._solve(H, f, lo, hi, G, h)
        except Exception:  # any solver error is a failed solve: fall back safely
            x, status = None, FAILED
        if (
            x is None
            or x.shape != lo.shape
            or not self._finish(
                np.ascontiguousarray(x, dtype=np.float64),
                G,
                h,
                lo,
                hi,
                ROW_TOL,
                cf._data,
                self._J,
                self._rdot,
                out,
            )
        ):
            status = FAILED if status == SOLVED else status
            self._fall_back(q, ref, out, G, h, status)
        else:
            out[self._n + B.K1] = self.k1
            out[self._n + B.LAM] = self._lam
        self.last_status = status
        d = out[self._n :]
        d[B.W], d[B.P], d[B.EP], d[B.EO] = self._diag
        d[B.SOLVER] = status
        d[B.CLEARANCE] = clear

    def _relaxed(self, G: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The infeasible QP with every row relaxed by one margin s >= 0 (cost ``RELAX s^2 / 2``).

        The box stays hard: the command closest to satisfying the dampers that the speed caps,
        the acceleration bound and the joint limits allow. None if that fails too.
        """
        n = self._n
        H = np.zeros((n + 1, n + 1))
        H[:n, :n] = self._H
        H[n, n] = RELAX
        f = np.append(self._f, 0.0)
        Ga = np.hstack([G, -np.ones((G.shape[0], 1))])
        lo, hi = np.append(self._lo, 0.0), np.append(self._hi, np.inf)
        try:
            x, status = self._solve(H, f, lo, hi, Ga, h)
        except Exception:  # any solver error: no relaxed command
            return None
        if x is None or status != SOLVED or not np.isfinite(x).all() or x.shape != (n + 1,):
            return None
        return np.asarray(x[:n], dtype=np.float64)

    def _fall_back(
        self,
        q: NDArray[np.float64],
        ref: NDArray[np.float64],
        out: NDArray[np.float64],
        G: NDArray[np.float64],
        h: NDArray[np.float64],
        status: int,
    ) -> None:
        """A safe command after an infeasible or failed solve, within the box (module doc)."""
        n = self._n
        cf = self.fallback
        P = cf.params
        lo, hi = self._lo.copy(), self._hi.copy()
        saved = P.prev.copy()
        if status == INFEASIBLE and G.shape[0]:
            x = self._relaxed(G, h)
            if x is not None and np.all(x >= lo - 1e-7) and np.all(x <= hi + 1e-7):
                x = np.minimum(np.maximum(x, lo), hi)
                out[:n] = x
                P.prev[:] = x
                d = out[n:]
                d[B.SCALE] = 0.0
                d[B.K1] = self.k1
                d[B.LAM] = self._lam
                d[B.SING] = 0.0
                d[B.CLAMPED] = float(np.count_nonzero((x <= lo) | (x >= hi)))
                d[B.ACCEL] = float(np.any(np.abs(x - saved) >= P.amax * P.dt * (1.0 - 1e-9)))
                d[B.FALLBACK] = 1.0
                return
        cf._entry(q, ref, cf._data, out)  # the closed form: writes prev and its slots
        x = out[:n]
        if not (np.isfinite(x).all() and (len(h) == 0 or np.all(G @ x <= h + ROW_TOL))):
            x = np.minimum(np.maximum(0.0, lo), hi)  # nearest to rest within the box
            out[:n] = x
            P.prev[:] = x
            d = out[n:]
            d[B.SCALE] = 0.0
            d[B.K1] = 0.0
            d[B.CLAMPED] = float(np.count_nonzero((x <= lo) | (x >= hi)))
            d[B.ACCEL] = float(np.any(np.abs(x - saved) >= P.amax * P.dt * (1.0 - 1e-9)))
        out[n + B.FALLBACK] = 1.0

    def describe(self) -> dict:
        """A JSON-able description (for run metadata)."""
        return {
            "kind": "qp",
            "solver": self.solver,
            "k1": self.k1,
            "weights": self.weights.tolist(),
            "slack_weight": self.slack_weight,
            "manipulability": self.manipulability,
            "limits": [lim.describe() for lim in self.limits],
        }

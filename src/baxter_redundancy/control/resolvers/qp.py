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
buffer. An infeasible step is relaxed in priority order (``last_outcome`` says which stage gave
the command):

1. the task goes first: it is already soft (its slack delta, weight rho), so an infeasible QP means
   the box and the rows conflict, and the task gets only what the rows below leave;
2. ``RELAXED``: the rows of *moving* shapes (scene obstacles with a velocity or waypoints, the
   other arm) are relaxed, each by the least it needs (``min |s|^2`` with ``G_m qdot - s <= h_m``),
   while the rows of fixed obstacles, Baxter's body and the arm's own links and the box stay hard;
   the task QP is then solved on the rows relaxed by exactly that much. A moving obstacle that
   pushes in faster than the arm can accelerate away thus gets the arm's best evasion, and the
   task error grows instead of a fixed obstacle being entered;
3. ``STOPPED``: if the fixed rows cannot be kept within the box either (a fixed pair approached
   faster than the acceleration bound can stop), the task is dropped: the command within the
   box that comes closest to every row (each its own slack, weight ``RELAX``) and otherwise nearest
   to rest, i.e. a stop within the speed caps and the acceleration bound; if even that solve fails,
   the previous command scaled down as far as the box allows (one scale for every joint: a
   coordinated stop). The closed loop records a ``collision_stop`` event.

After a solver failure (``FALLBACK``) the closed form's command if it satisfies the rows, else
the command nearest to rest within the box. Every command is clipped into the box, so no speed or
joint limit is ever exceeded. (Before this order, every row was relaxed by one shared margin, so
a moving obstacle could push the arm up to 34 mm into a fixed one.)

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

from baxter_redundancy.control import _pair_kernels
from baxter_redundancy.control.limits import Limit
from baxter_redundancy.control.limits.dampers import CollisionDamper, ObstacleDamper, SelfCollisionDamper
from baxter_redundancy.control.objective import Objective
from baxter_redundancy.control.resolvers import _qp_kernels as _qpk
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.control.resolvers._resolver_kernels import qp_finish, qp_setup
from baxter_redundancy.control.resolvers._step import STEP_DATA
from baxter_redundancy.control.resolvers.closed_form import ClosedFormResolver
from baxter_redundancy.control.resolvers.maciejewski_klein import _same_other
from baxter_redundancy.control.resolvers.resolver import Resolver
from baxter_redundancy.control.tasks import Task
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.geometry.proximity import ProximityModel
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.validate import Real

SOLVED, INFEASIBLE, FAILED = 0, 1, 2
# a step's outcome (``QPResolver.last_outcome``; the run's per-step status, ``loop.result.STATUS_NAMES``)
SOLVED_STEP, RELAXED, FALLBACK, STOPPED = 0, 1, 2, 3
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
        self._cfg = np.array([self.slack_weight, self.k1, self.manipulability, self._lam])
        self._want_gw = self.manipulability != 0.0
        vec, mat, sq = typeof(np.zeros(n)), typeof(np.zeros((6, n))), typeof(np.zeros((n, n)))
        self._setup = qp_setup.compile(
            (vec, vec, STEP_DATA, vec, vec, types.boolean, mat, vec, vec, vec, sq, vec, vec, vec, vec)
        )
        self._finish = qp_finish.compile((vec, sq, vec, vec, vec, types.float64, STEP_DATA, mat, vec, vec))
        self.last_status = SOLVED
        self.last_outcome = SOLVED_STEP
        self._observers = [lim for lim in lims if type(lim).observe is not Limit.observe]
        self._rows_fast: Any = None
        self._daqp_solve: Any = None
        self._assemble: Any = None
        self._init_fast_rows()

    def _init_fast_rows(self) -> None:
        """The compiled rows (``control._pair_kernels.qp_rows``: every damper's rows and DAQP's bounds in one
        call, into buffers kept here) where every row limit is a plain collision damper on one
        ``ProximityModel``; other rows keep the Python path (:meth:`_rows`)."""
        dampers = self.rows
        plain = (CollisionDamper, ObstacleDamper, SelfCollisionDamper)
        if not dampers or any(type(lim) not in plain for lim in dampers):
            return
        model = dampers[0]._model  # type: ignore[attr-defined]
        if not isinstance(model, ProximityModel) or any(lim.proximity is not model for lim in dampers):
            return
        table = np.array([[*lim._mask, lim.d_i, lim.d_s, lim.xi] for lim in dampers])  # type: ignore[attr-defined]
        self._pp, self._pairs_data = _pair_kernels.pack_pairs(model, table=table)
        n, rmax = self._n, len(dampers) * model.compiled[1].shape[0]
        self._Gb, self._hb = np.zeros((rmax, n)), np.zeros(rmax)
        self._bu, self._bl = np.zeros(n + rmax), np.zeros(n + rmax)
        self._sense = np.zeros(n + rmax, dtype=np.int32)
        self._rows_fast = _pair_kernels.qp_rows_entry()
        if self.solver == "daqp":
            import daqp

            self._daqp_solve = daqp.solve
            work = _qpk.QPWorkParams(
                cfg=self._cfg, W=self.weights, want_gw=np.array([1.0 if self._want_gw else 0.0]), J=self._J,
                rdot=self._rdot, xi=self._xi, gw=self._gw, H=self._H, f=self._f, lo=self._lo, hi=self._hi,
                diag=self._diag, G=self._Gb, h=self._hb, bu=self._bu, bl=self._bl,
            )  # fmt: skip
            self._work = _qpk.pack_work(work)
            self._assemble, self._done = _qpk.entries()
        self._rows_t = 0.0
        self._rows_seen = -1  # the dampers' observation count at the last _sync_rows (-1: the Python path)
        self._sync_rows()

    def _sync_rows(self) -> None:
        """Take the dampers' observed state for the compiled rows (the Python path where they differ)."""
        d0 = self.rows[0]
        st, t0, o0 = d0._state, d0.t, d0.other  # type: ignore[attr-defined]
        self._rows_t = t0
        self._rows_seen = -1
        total = 0
        for lim in self.rows:
            if lim._state is None or lim.t != t0 or not _same_other(lim.other, o0):  # type: ignore[attr-defined]
                return
            total += lim.version  # type: ignore[attr-defined]
        if st[0]:
            _pair_kernels.set_other(self._pp, st)
        else:
            self._pp.other[14] = 0.0
        self._rows_seen = total

    def observe(self, t: float, other: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> None:
        for lim in self._observers:  # the limits that watch the time or the other arm (others: no-ops)
            lim.observe(t, other)
        if self._rows_fast is not None:
            self._sync_rows()

    def _fast_rows(
        self, q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float, int] | None:
        """The step's rows from the compiled path (after the cost and box of the step are set):
        ``(G (k, n), h (k,), clearance, k)``, views of this resolver's buffers; None where the
        Python path runs (another kind of row limit, a damper observed on its own, an unusual q)."""
        if not self._fast_state(q):
            return None
        k = self._rows_fast(q, self._rows_t, self._pairs_data, self._lo, self._hi, self._Gb, self._hb,
                            self._bu, self._bl)  # fmt: skip
        return self._Gb[:k], self._hb[:k], self._clearances(q, k), k

    def _fast_state(self, q: NDArray[np.float64]) -> bool:
        """Whether the compiled rows have the dampers' current state (their observation counts sum to
        that of the last :meth:`_sync_rows`) and q is (7,) float64 C-contiguous."""
        if self._rows_fast is None or not (
            type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (7,) and q.flags.c_contiguous
        ):
            return False
        total = 0
        for lim in self.rows:
            total += lim.version  # type: ignore[attr-defined]
        return total == self._rows_seen

    def _clearances(self, q: NDArray[np.float64], k: int) -> float:
        """After a compiled rows call that returned k: each damper's clearance set, their least returned
        (a negative k: the proximity kernel's error raised)."""
        if k < 0:
            st = self.rows[0]._state  # type: ignore[attr-defined]
            raise ProximityModel.kernel_error(k, q, st[1], st[2])
        res = self._pp.work.tolist()
        clear = np.inf
        for j, lim in enumerate(self.rows):
            c = res[1 + j]
            lim.clearance = c  # type: ignore[attr-defined]
            if c < clear:
                clear = c
        return clear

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
        if self._assemble is not None and self._fast_state(q):  # the default setup: two compiled calls
            k = self._assemble(q, ref, cf._data, self._pairs_data, self._work, self._rows_t)
            clear = self._clearances(q, k)
            self.last_outcome = SOLVED_STEP
            G, h, m = self._Gb[:k], self._hb[:k], self._n + k
            try:
                x, _, flag, _ = self._daqp_solve(
                    self._H, self._f, G, self._bu[:m], self._bl[:m], self._sense[:m]
                )
                status = SOLVED if flag in (1, 2) else (INFEASIBLE if flag in (-1, -6) else FAILED)
            except Exception:  # any solver error is a failed solve: fall back safely
                x, status = None, FAILED
            if status == SOLVED and x.shape == self._lo.shape:
                if self._done(
                    np.ascontiguousarray(x, dtype=np.float64), k, ROW_TOL, cf._data, self._work, clear, out
                ):
                    self.last_status = SOLVED
                    return
                status = FAILED
            self._fall_back(q, ref, out, G, h, status)
            self.last_status = status
            d = out[self._n :]
            d[B.W], d[B.P], d[B.EP], d[B.EO] = self._diag
            d[B.SOLVER] = status
            d[B.CLEARANCE] = clear
            return
        lo, hi, H, f = self._lo, self._hi, self._H, self._f
        self._setup(q, ref, cf._data, self._cfg, self.weights, self._want_gw, self._J, self._rdot, self._xi,
                    self._gw, H, f, lo, hi, self._diag)  # fmt: skip
        fast = self._fast_rows(q)
        self.last_outcome = SOLVED_STEP
        x, status = None, FAILED
        if fast is not None:
            G, h, clear, k = fast
            try:
                if self._daqp_solve is not None:  # _daqp on the bounds qp_rows wrote (no copies)
                    m = self._n + k
                    x, _, flag, _ = self._daqp_solve(H, f, G, self._bu[:m], self._bl[:m], self._sense[:m])
                    if flag in (1, 2):
                        status = SOLVED
                    else:
                        x, status = None, INFEASIBLE if flag in (-1, -6) else FAILED
                else:
                    x, status = self._solve(H, f, lo, hi, G, h)
            except Exception:  # any solver error is a failed solve: fall back safely
                x, status = None, FAILED
        else:
            G, h, clear = self._rows(q)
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

    def _qp(self, H, f, lo, hi, G, h) -> NDArray[np.float64] | None:
        """One solve that must succeed and satisfy its rows and box (else None)."""
        try:
            x, status = self._solve(H, f, lo, hi, G, h)
        except Exception:  # any solver error: no command from this stage
            return None
        if x is None or status != SOLVED or x.shape != lo.shape or not np.isfinite(x).all():
            return None
        x = np.asarray(x, dtype=np.float64)
        if np.any(x < lo - 1e-7) or np.any(x > hi + 1e-7) or (len(h) and np.any(G @ x > h + 1e-6)):
            return None
        return x

    def _classified(
        self, q: NDArray[np.float64], G: NDArray[np.float64], h: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """The step's rows with a flag per row: True for a moving obstacle's (or the other arm's).

        The collision dampers' rows are recomputed on their Python path (the fallback is rare), the
        other row limits' are taken as they are (never moving). If the recomputed rows do not match
        the step's in number, every row is taken as fixed (nothing is relaxed before the stop).
        """
        n = self._n
        prev, dt = self.fallback.params.prev, self.fallback.params.dt
        Gs, hs, ms = [], [], []
        for lim in self.rows:
            cr = getattr(lim, "classified_rows", None)
            if cr is not None:
                Gl, hl, ml = cr(self.arm, q)
            else:
                Gl, hl = lim.inequalities(self.arm, q, prev, dt)
                Gl = np.asarray(Gl, dtype=np.float64).reshape(-1, n)
                hl = np.asarray(hl, dtype=np.float64)
                ml = np.zeros(len(hl), dtype=bool)
            Gs.append(Gl)
            hs.append(hl)
            ms.append(ml)
        if not Gs or sum(len(x) for x in hs) != len(h):
            return G, h, np.zeros(len(h), dtype=bool)
        return np.concatenate(Gs), np.concatenate(hs), np.concatenate(ms)

    def _prioritised(
        self, q: NDArray[np.float64], G: NDArray[np.float64], h: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64] | None, int]:
        """The infeasible step relaxed in priority order (module doc): ``(qdot or None, outcome)``.

        1. The task is already soft (its slack, weight rho). 2. The moving-obstacle rows are
        relaxed by the least each needs: ``min |s|^2`` with ``G_m qdot - s <= h_m``, ``s >= 0``, the
        fixed rows (fixed obstacles, the body, own links) and the box hard; then the task QP is
        solved on the rows relaxed by exactly that ``s`` (plus 1e-9). 3. If the fixed rows cannot
        be kept within the box either: the stop, the command within the box that comes closest to
        every row (the task dropped, each row its own slack) and otherwise nearest to rest.
        """
        n = self._n
        lo, hi = self._lo, self._hi
        G, h, moving = self._classified(q, G, h)
        km = int(np.count_nonzero(moving))
        if km:
            fixed = ~moving
            Gm, hm = G[moving], h[moving]
            Ga = np.zeros((G.shape[0], n + km))
            Ga[:, :n] = G
            Ga[np.flatnonzero(moving), n + np.arange(km)] = -1.0
            Hs = np.zeros((n + km, n + km))
            Hs[:n, :n] = 1e-8 * np.eye(n)
            Hs[n:, n:] = np.eye(km)
            lo_s = np.concatenate([lo, np.zeros(km)])
            hi_s = np.concatenate([hi, np.full(km, np.inf)])
            xs = self._qp(Hs, np.zeros(n + km), lo_s, hi_s, Ga, h)
            if xs is not None:
                need = np.maximum(Gm @ xs[:n] - hm, 0.0) + 1e-9  # the least each moving row needs
                h2 = h.copy()
                h2[moving] = hm + need
                x = self._qp(self._H, self._f, lo, hi, G, h2)
                if x is None:
                    x = xs[:n]
                if not fixed.any() or np.all(G[fixed] @ x <= h[fixed] + 1e-6):
                    return x, RELAXED
        # the stop: every row its own slack (weight RELAX), the task dropped, then nearest to rest
        k = G.shape[0]
        Ga = np.hstack([G, -np.eye(k)])
        Hs = np.zeros((n + k, n + k))
        Hs[:n, :n] = np.diag(self.weights)
        Hs[n:, n:] = RELAX * np.eye(k)
        lo_s, hi_s = np.concatenate([lo, np.zeros(k)]), np.concatenate([hi, np.full(k, np.inf)])
        xs = self._qp(Hs, np.zeros(n + k), lo_s, hi_s, Ga, h)
        if xs is not None:
            return xs[:n], STOPPED
        return None, STOPPED

    def _coordinated_stop(self) -> NDArray[np.float64]:
        """The previous command scaled down as far as the box allows (one scale: the tool keeps its
        path), i.e. a stop within the acceleration bound; clipped into the box."""
        prev = self.fallback.params.prev
        lo, hi = self._lo, self._hi
        s = 0.0
        for j in range(self._n):
            v = prev[j]
            if v > 0.0 and lo[j] > 0.0:
                s = max(s, lo[j] / v)
            elif v < 0.0 and hi[j] < 0.0:
                s = max(s, hi[j] / v)
        return np.minimum(np.maximum(min(s, 1.0) * prev, lo), hi)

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
        x = None
        if status == INFEASIBLE and G.shape[0]:
            x, outcome = self._prioritised(q, G, h)
            if x is None:
                x = self._coordinated_stop()
            self.last_outcome = outcome
        if x is not None:
            x = np.minimum(np.maximum(x, lo), hi)
            out[:n] = x
            P.prev[:] = x
            d = out[n:]
            d[B.SCALE] = 0.0
            d[B.K1] = self.k1 if self.last_outcome == RELAXED else 0.0
            d[B.LAM] = self._lam
            d[B.SING] = 0.0
            d[B.CLAMPED] = float(np.count_nonzero((x <= lo) | (x >= hi)))
            d[B.ACCEL] = float(np.any(np.abs(x - saved) >= P.amax * P.dt * (1.0 - 1e-9)))
            d[B.FALLBACK] = 1.0
            return
        self.last_outcome = FALLBACK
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

    def threatened(self, q: NDArray[np.float64]) -> bool:
        """Whether a moving shape of the rows' pairs is within d_i and closing in at q (Python path)."""
        for lim in self.rows:
            closing = getattr(lim, "closing", None)
            if closing is not None and closing(self.arm, q):
                return True
        return False

    def brake_into(
        self,
        q: NDArray[np.float64],
        target: NDArray[np.float64],
        out: NDArray[np.float64],
        always: bool = False,
    ) -> None:
        """A braking step that keeps the collision rows: the command nearest to ``target`` (n,) (rad/s).

        Called by the closed loop's braking right after :meth:`step_into` at the same q (so the
        box of that step, from the previous command, is current): ``min |qdot - target|_W^2`` within
        the box (speed caps, acceleration bound, joint limits) and the rows (dampers). Where no
        command keeps every row, the rows get a slack each, moving-obstacle rows first as in
        :meth:`_prioritised`. Writes ``out[:n]`` and the previous command; sets
        :attr:`last_outcome` (SOLVED_STEP when the rows held, RELAXED or STOPPED otherwise). A
        ``target`` that keeps every row is left as it is (``out`` untouched) unless ``always``
        (then it is clipped into the box: e.g. a stop at each joint's bound).
        """
        n = self._n
        lo, hi = self._lo, self._hi
        self.last_outcome = SOLVED_STEP
        G, h, _ = self._rows(q)
        t_in = np.asarray(target, dtype=np.float64)
        tgt = np.minimum(np.maximum(t_in, lo), hi)
        if not len(h) or np.all(G @ (tgt if always else t_in) <= h + ROW_TOL):
            if always:  # the braking command keeps every row: it stands (clipped into the box)
                out[:n] = tgt
                self.fallback.params.prev[:] = tgt
            return
        Wd = np.diag(self.weights)
        x = self._qp(Wd, -self.weights * tgt, lo, hi, G, h)
        outcome = SOLVED_STEP
        if x is None:
            saved_H, saved_f = self._H, self._f
            self._H, self._f = Wd, -self.weights * tgt
            try:
                x, outcome = self._prioritised(q, G, h)
            finally:
                self._H, self._f = saved_H, saved_f
        if x is None:
            x, outcome = tgt, STOPPED
        x = np.minimum(np.maximum(x, lo), hi)
        out[:n] = x
        self.fallback.params.prev[:] = x
        self.last_outcome = outcome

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

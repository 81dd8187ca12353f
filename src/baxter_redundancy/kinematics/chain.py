"""Serial chains, and their batched kinematics.

A chain is one constant placement per joint followed by a rotation about the joint's local z.
:class:`DHChain` holds a modified-DH table (thesis (1.17)-(1.19)), :class:`SerialChain` any
serial chain as its placements (e.g. read from a URDF: each joint axis rotated onto z); both
carry joint limits, the mount and the tool transform, and a kernel table (``chain.table``) that
one set of compiled kernels reads (:mod:`._kernels`). The functions here validate the joint
input once and call those kernels.
Shapes: ``q`` is ``(..., n)``; poses ``(..., 4, 4)``; Jacobians ``(..., 6, n)``
with rows ``[v; omega]`` (1.27); Hessians ``(..., n, 6, n)`` with ``H[..., i, :, :]
= dJ/dq_i``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError, JointLimitError
from baxter_redundancy.kinematics import _kernels, _manipulability_kernels

JacobianFrame = Literal["base", "body", "tool"]
PoseFrame = Literal["base", "body"]


def _shown(value: object, limit: int = 120) -> str:
    """``value`` for a one-line message: arrays as lists (no multi-line numpy repr), cut at ``limit``."""
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value).replace("\n", " ")
    return text if len(text) <= limit else text[: limit - 5] + " ...]"


def as_real(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a float64 array, refusing what a float conversion would silently mangle.

    Raises:
        InputError: naming ``name`` and the value, for complex numbers (numpy would drop the
            imaginary part with only a warning), strings, booleans, integers too large for a float,
            or anything non-numeric.
    """
    try:
        A = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise InputError(f"{name} must be numeric, got {_shown(value)}") from exc
    kind = A.dtype.kind
    if kind in "iuf":
        return A.astype(np.float64, copy=False)
    if kind == "c":
        raise InputError(f"{name} must be real, got complex values {_shown(value)}")
    if kind == "O":
        try:
            if any(isinstance(x, complex | np.complexfloating) for x in A.ravel()):
                raise InputError(f"{name} must be real, got complex values {_shown(value)}")
            if any(isinstance(x, bool | np.bool_ | str | bytes) for x in A.ravel()):
                raise TypeError
            return A.astype(np.float64)
        except OverflowError as exc:  # a Python int beyond a float's range (10**400)
            raise InputError(f"{name} holds a number too large for a float, got {_shown(value)}") from exc
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name} must be numeric, got {_shown(value)}") from exc
    raise InputError(f"{name} must be numeric, got {_shown(value)}")


def _snap(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Round cos/sin of multiples of 90 degrees to exact 0 and +-1."""
    x = np.where(np.abs(x) < 1e-15, 0.0, x)
    return np.where(np.abs(np.abs(x) - 1.0) < 1e-15, np.sign(x), x)


def _check_transform(value: object, name: str) -> NDArray[np.float64]:
    """``value`` as a read-only finite (4, 4) float array, or an InputError naming ``name``."""
    T = np.array(as_real(value, name))  # type: ignore[arg-type]
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"{name} must be a finite 4x4 transform, got shape {T.shape}")
    # rigid, as the placements: the kernels read only the top 3 rows, so a transposed transform (the
    # offset in the bottom row) lost its offset, and a scaled or mirrored one gave poses that are not
    R = T[:3, :3]
    if (
        np.abs(R.T @ R - np.eye(3)).max() > 1e-9
        or np.linalg.det(R) < 0
        or np.any(T[3] != (0.0, 0.0, 0.0, 1.0))
    ):
        raise InputError(
            f"{name} must be a rigid transform (a rotation, an offset, bottom row 0 0 0 1), got "
            f"{np.array2string(T, precision=4, separator=', ')}".replace("\n", "")
        )
    T.setflags(write=False)
    return T


class _ChainBase:
    """What every chain shares: joint-input validation and the errors that name a joint.

    A subclass (a frozen dataclass) sets ``joint_names``, ``lower``, ``upper``, ``T_body_base``,
    ``T_flange_tool`` and ``table`` (the kernel table, (n, 5) DH or (n, 12) placements).
    """

    joint_names: tuple[str, ...]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    T_body_base: NDArray[np.float64]
    T_flange_tool: NDArray[np.float64]
    table: NDArray[np.float64]

    def _check_limits_and_mounts(self) -> None:
        n = len(self.joint_names)
        for name in ("lower", "upper"):
            v = np.array(as_real(getattr(self, name), f"joint limits {name!r}"))
            if v.shape != (n,) or not np.isfinite(v).all():
                raise InputError(f"joint limits {name!r} must be {n} finite numbers, got {v!r}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        if np.any(self.lower > self.upper):
            j = int(np.argmax(self.lower > self.upper))
            raise InputError(f"joint {self.joint_names[j]}: lower limit exceeds upper limit")
        for name in ("T_body_base", "T_flange_tool"):
            object.__setattr__(self, name, _check_transform(getattr(self, name), name))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def prepare(self, q: ArrayLike, check_limits: bool = True) -> tuple[NDArray[np.float64], tuple[int, ...]]:
        """Validate joint input; return it as a C-contiguous (N, n) array and the batch shape.

        Raises:
            InputError: wrong shape, NaN or infinite entries.
            JointLimitError: with ``check_limits``, a value outside [lower, upper].
        """
        Q = as_real(q, "joint configuration")
        n = len(self.joint_names)
        if Q.ndim == 0 or Q.shape[-1] != n:
            raise InputError(f"joint configuration must have shape (..., {n}), got shape {Q.shape}")
        batch = Q.shape[:-1]
        Q2 = np.ascontiguousarray(Q.reshape(-1, n))
        if not Q2.flags.writeable:  # a read-only input (a Result's q): one kernel specialisation for both
            Q2 = Q2.copy()
        status, row, j = _kernels.check_q(Q2, self.lower, self.upper, check_limits)
        if status != _kernels.OK:
            raise self.input_error(status, Q2, row, j, bool(batch))
        return Q2, batch

    def is_single(self, q: object) -> bool:
        """True for a float64 ndarray of shape (n,): the one-call fast path applies."""
        return type(q) is np.ndarray and q.shape == (len(self.joint_names),) and q.dtype == np.float64

    def input_error(
        self, status: int, Q2: NDArray[np.float64], row: int, j: int, batched: bool
    ) -> InputError:
        """The exception for a failed check (status from the kernels)."""
        if status == _kernels.NOT_FINITE:
            where = f" (configuration {row} of the batch)" if batched else ""
            return InputError(
                f"joint {self.joint_names[j]} is {Q2[row, j]}{where}: joint values must be finite"
            )
        return JointLimitError(
            self.joint_names[j],
            float(Q2[row, j]),
            float(self.lower[j]),
            float(self.upper[j]),
            int(row),
            batched=batched,
        )


@dataclass(frozen=True, eq=False)
class DHChain(_ChainBase):
    """A revolute serial chain in modified DH (Craig), thesis (1.17)-(1.19).

    Attributes:
        joint_names: names of the n joints.
        alpha, a, d, offset: DH columns alpha_{i-1} (rad), a_{i-1} (m), d_i (m) and
            the constant added to theta_i (rad), each (n,).
        lower, upper: joint limits (rad), (n,).
        T_body_base: pose of the chain's base frame {0} in the body frame {B}, (4, 4).
        T_flange_tool: pose of the tool frame in the last frame {n}, (4, 4).
        dh: the kernel table (n, 5): cos(alpha), sin(alpha), a, d, offset (also ``table``).
    """

    joint_names: tuple[str, ...]
    alpha: NDArray[np.float64]
    a: NDArray[np.float64]
    d: NDArray[np.float64]
    offset: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    T_body_base: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    T_flange_tool: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    dh: NDArray[np.float64] = field(init=False, repr=False)  # (n, 5) kernel table

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for name in ("alpha", "a", "d", "offset", "lower", "upper"):
            v = np.array(as_real(getattr(self, name), f"DH column {name!r}"))
            if v.shape != (n,) or not np.isfinite(v).all():
                raise InputError(f"DH column {name!r} must be {n} finite numbers, got {v!r}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        self._check_limits_and_mounts()
        dh = np.column_stack(
            [_snap(np.cos(self.alpha)), _snap(np.sin(self.alpha)), self.a, self.d, self.offset]
        )
        dh.setflags(write=False)
        object.__setattr__(self, "dh", np.ascontiguousarray(dh))

    @property
    def table(self) -> NDArray[np.float64]:  # type: ignore[override]
        """The kernel table (n, 5): the DH form of :mod:`._kernels`."""
        return self.dh

    @property
    def placements(self) -> NDArray[np.float64]:
        """The chain as placements (n, 4, 4): ``P_i = RotX(alpha) TransX(a) RotZ(offset) TransZ(d)``.

        ``T_{i-1,i} = P_i RotZ(theta_i)`` (TransZ and RotZ commute), so a :class:`SerialChain`
        built from these gives the same kinematics (to rounding, not bit for bit).
        """
        P = np.empty((self.n, 4, 4))
        for i in range(self.n):
            ca, sa, a, d, off = self.dh[i]
            co, so = np.cos(off), np.sin(off)
            rot_x = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
            rot_o = np.array([[co, -so, 0.0], [so, co, 0.0], [0.0, 0.0, 1.0]])
            P[i] = np.eye(4)
            P[i, :3, :3] = rot_x @ rot_o
            P[i, :3, 3] = (a, -sa * d, ca * d)
        return P


@dataclass(frozen=True, eq=False)
class SerialChain(_ChainBase):
    """Any revolute serial chain: joint i is a constant placement ``P_i`` then a rotation about z.

    ``T_{i-1,i} = P_i RotZ(theta_i)``: frame {i} is joint i's frame (its z the joint axis), frame {0}
    the chain's base. A URDF joint becomes one placement (its origin, then the rotation that takes
    z onto its axis); modified and standard DH are special cases.

    Attributes:
        joint_names: names of the n joints.
        placements: the constant transforms P_i (n, 4, 4), rigid (orthonormal rotations).
        lower, upper: joint limits (rad), (n,), finite (a continuous joint gets a wide finite range).
        T_body_base: pose of the base frame {0} in the body frame {B}, (4, 4).
        T_flange_tool: pose of the tool frame in the last frame {n}, (4, 4).
        table: the kernel table (n, 12): each P_i's rotation (row-major) and translation.

    Example:
        >>> import numpy as np
        >>> from baxter_redundancy.kinematics import SerialChain, forward_kinematics
        >>> P = np.tile(np.eye(4), (2, 1, 1))
        >>> P[1, 0, 3] = 0.5  # joint 2 sits 0.5 m along x of joint 1's frame
        >>> ch = SerialChain(("j1", "j2"), P, [-3.0, -3.0], [3.0, 3.0])
        >>> forward_kinematics(ch, np.array([np.pi / 2, 0.0]))[:3, 3].round(12).tolist()
        [0.0, 0.5, 0.0]
    """

    joint_names: tuple[str, ...]
    placements: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    T_body_base: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    T_flange_tool: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    table: NDArray[np.float64] = field(init=False, repr=False)  # (n, 12) kernel table

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        if n == 0:
            raise InputError("a chain needs at least one joint")
        P = np.array(as_real(self.placements, "placements"))
        if P.shape != (n, 4, 4) or not np.isfinite(P).all():
            raise InputError(f"placements must be {n} finite 4x4 transforms, got shape {P.shape}")
        err = np.abs(np.swapaxes(P[:, :3, :3], -1, -2) @ P[:, :3, :3] - np.eye(3)).max(axis=(-1, -2))
        bad = (err > 1e-9) | (np.linalg.det(P[:, :3, :3]) < 0) | np.any(P[:, 3] != (0.0, 0.0, 0.0, 1.0), -1)
        if np.any(bad):
            j = int(np.argmax(bad))
            raise InputError(f"placement of joint {self.joint_names[j]} is not a rigid transform")
        P.setflags(write=False)
        object.__setattr__(self, "placements", P)
        self._check_limits_and_mounts()
        table = np.ascontiguousarray(np.concatenate([P[:, :3, :3].reshape(n, 9), P[:, :3, 3]], axis=1))
        table.setflags(write=False)
        object.__setattr__(self, "table", table)


Chain = DHChain | SerialChain
"""Either chain type: what the kinematics functions take."""


class KinematicState(NamedTuple):
    """Fused result of :func:`state` for configurations of batch shape (...).

    Attributes:
        T: tool pose in {0}, (..., 4, 4).
        J: geometric Jacobian in {0} at the tool point, (..., 6, n).
        w: Yoshikawa manipulability, (...).
        xi: analytic gradient dw/dq (3.5), (..., n); None unless asked for.
    """

    T: NDArray[np.float64]
    J: NDArray[np.float64]
    w: NDArray[np.float64]
    xi: NDArray[np.float64] | None


def _block_rotate(R: NDArray[np.float64], J: NDArray[np.float64]) -> NDArray[np.float64]:
    """blockdiag(R, R) @ J for R (..., 3, 3) and J (..., 6, k)."""
    out = np.empty(np.broadcast_shapes(R.shape[:-2], J.shape[:-2]) + J.shape[-2:])
    np.matmul(R, J[..., :3, :], out=out[..., :3, :])
    np.matmul(R, J[..., 3:, :], out=out[..., 3:, :])
    return out


def _check_frame(frame: str, allowed: tuple[str, ...]) -> None:
    if frame not in allowed:
        raise InputError(f"unknown frame {frame!r}; expected one of {', '.join(map(repr, allowed))}")


def forward_kinematics(
    chain: Chain, q: ArrayLike, frame: PoseFrame = "base", check_limits: bool = True
) -> NDArray[np.float64]:
    """Tool pose ``T_base_tool`` (..., 4, 4), or ``T_body_tool`` with ``frame="body"``."""
    _check_frame(frame, ("base", "body"))
    if chain.is_single(q):
        status, j, T1, _ = _kernels.jacobian_single(
            q, chain.table, chain.T_flange_tool, chain.lower, chain.upper, check_limits
        )
        if status:
            raise chain.input_error(status, q.reshape(1, -1), 0, j, False)
        return chain.T_body_base @ T1 if frame == "body" else T1
    Q, batch = chain.prepare(q, check_limits)
    T = np.empty((Q.shape[0], 4, 4))
    _kernels.fk_many(Q, chain.table, chain.T_flange_tool, T)
    if frame == "body":
        T = chain.T_body_base @ T
    return T.reshape(batch + (4, 4))


def frames(
    chain: Chain, q: ArrayLike, frame: PoseFrame = "base", check_limits: bool = True
) -> NDArray[np.float64]:
    """Frames {0}..{n} (..., n+1, 4, 4) in {0} (or in {B} with ``frame="body"``)."""
    _check_frame(frame, ("base", "body"))
    Q, batch = chain.prepare(q, check_limits)
    F = np.empty((Q.shape[0], chain.n + 1, 4, 4))
    _kernels.frames_many(Q, chain.table, F)
    if frame == "body":
        F = chain.T_body_base @ F
    return F.reshape(batch + (chain.n + 1, 4, 4))


def _base_jacobian(chain: Chain, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    T = np.empty((Q.shape[0], 4, 4))
    J = np.empty((Q.shape[0], 6, chain.n))
    _kernels.jacobian_many(Q, chain.table, chain.T_flange_tool, T, J)
    return T, J


def jacobian(
    chain: Chain, q: ArrayLike, frame: JacobianFrame = "base", check_limits: bool = True
) -> NDArray[np.float64]:
    """Geometric Jacobian (..., 6, n) of the tool point, rows [v; omega].

    ``frame`` names the frame whose axes express v and omega: ``"base"`` {0}
    (1.32), ``"body"`` {B} (1.33: blockdiag(R_B0, R_B0) J_0), or ``"tool"``.
    """
    _check_frame(frame, ("base", "body", "tool"))
    if chain.is_single(q):
        status, j, T1, J1 = _kernels.jacobian_single(
            q, chain.table, chain.T_flange_tool, chain.lower, chain.upper, check_limits
        )
        if status:
            raise chain.input_error(status, q.reshape(1, -1), 0, j, False)
        if frame == "base":
            return J1
        R = chain.T_body_base[:3, :3] if frame == "body" else T1[:3, :3].T
        return _block_rotate(R, J1)
    Q, batch = chain.prepare(q, check_limits)
    T, J = _base_jacobian(chain, Q)
    if frame == "body":
        J = _block_rotate(chain.T_body_base[:3, :3], J)
    elif frame == "tool":
        J = _block_rotate(np.swapaxes(T[:, :3, :3], -1, -2), J)
    return J.reshape(batch + (6, chain.n))


def _skew_times(z: NDArray[np.float64], A: NDArray[np.float64]) -> NDArray[np.float64]:
    """[z]x @ A for z (..., 3) and A (..., 3, k): z crossed with every column."""
    return np.cross(z[..., :, None], A, axis=-2)


def hessian(
    chain: Chain, q: ArrayLike, frame: JacobianFrame = "base", check_limits: bool = True
) -> NDArray[np.float64]:
    """Analytic derivative of :func:`jacobian`: (..., n, 6, n), ``H[..., i] = dJ/dq_i``."""
    _check_frame(frame, ("base", "body", "tool"))
    Q, batch = chain.prepare(q, check_limits)
    N, n = Q.shape
    T = np.empty((N, 4, 4))
    J = np.empty((N, 6, n))
    H = np.empty((N, n, 6, n))
    _kernels.hessian_many(Q, chain.table, chain.T_flange_tool, T, J, H)
    if frame == "body":
        H = _block_rotate(chain.T_body_base[:3, :3], H)
    elif frame == "tool":
        # J_tool = blockdiag(R^T, R^T) J_0 with dR/dq_i = [z_i]x R, so
        # dJ_tool/dq_i = blockdiag(R^T, R^T) (H_i - blockdiag([z_i]x, [z_i]x) J_0).
        z = np.swapaxes(J[:, 3:, :], -1, -2)  # (N, n, 3): axis of joint i in {0}
        Jb = J[:, None, :, :]
        D = H.copy()
        D[..., :3, :] -= _skew_times(z, Jb[..., :3, :])
        D[..., 3:, :] -= _skew_times(z, Jb[..., 3:, :])
        Rt = np.swapaxes(T[:, :3, :3], -1, -2)[:, None]
        H = _block_rotate(Rt, D)
    return H.reshape(batch + (n, 6, n))


def state(chain: Chain, q: ArrayLike, gradient: bool = False, check_limits: bool = True) -> KinematicState:
    """FK, base Jacobian and w (and the gradient (3.5)) in one compiled pass."""
    if chain.is_single(q):  # one configuration: validate and compute in one kernel call
        status, j, T1, J1, w1, xi1 = _kernels.state_one(
            q, chain.table, chain.T_flange_tool, chain.lower, chain.upper, check_limits, gradient
        )
        if status:
            raise chain.input_error(status, q.reshape(1, -1), 0, j, False)
        return KinematicState(T1, J1, np.float64(w1), xi1 if gradient else None)
    Q, batch = chain.prepare(q, check_limits)
    N, n = Q.shape
    T = np.empty((N, 4, 4))
    J = np.empty((N, 6, n))
    w = np.empty(N)
    xi = np.empty((N, n))
    _kernels.state_many(Q, chain.table, chain.T_flange_tool, gradient, T, J, w, xi)
    return KinematicState(
        T.reshape(batch + (4, 4)),
        J.reshape(batch + (6, n)),
        w.reshape(batch),
        xi.reshape(batch + (n,)) if gradient else None,
    )


def manipulability_gradient(chain: Chain, q: ArrayLike, check_limits: bool = True) -> NDArray[np.float64]:
    """Analytic xi = dw/dq, thesis (3.5), shape (..., n). Frame- and tool-invariant."""
    xi = state(chain, q, gradient=True, check_limits=check_limits).xi
    assert xi is not None
    return xi


def manipulability_of_configurations(
    chain: Chain, q: ArrayLike, check_limits: bool = True
) -> NDArray[np.float64]:
    """6D manipulability w of many configurations (..., n), the fastest path.

    For 7-joint chains this runs the vectorised, multi-threaded kernel of
    :mod:`._manipulability_kernels`; otherwise the general fused kernel.
    """
    Q, batch = chain.prepare(q, check_limits)
    out = np.empty(Q.shape[0])
    if chain.n == 7:
        _manipulability_kernels.w7_many(Q, chain.table, chain.T_flange_tool[:3, 3].copy(), True, out)
    else:
        out = state(chain, Q, check_limits=False).w
    return out.reshape(batch)

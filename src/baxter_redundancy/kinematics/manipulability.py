"""Manipulability measures of a Jacobian, batched over leading axes.

All functions take ``J`` of shape ``(..., m, n)`` with ``m <= n``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics import _kernels
from baxter_redundancy.kinematics.chain import as_real

Axes = Literal["all", "trans", "rot"]
_AXES_ROWS = {"all": slice(0, 6), "trans": slice(0, 3), "rot": slice(3, 6)}


def _as_jacobian(J: ArrayLike, name: str = "J") -> NDArray[np.float64]:
    A = as_real(J, name)
    if A.ndim < 2:
        raise InputError(f"{name} must have shape (..., m, n), got shape {A.shape}")
    m, n = A.shape[-2:]
    if m > n or m == 0:
        raise InputError(f"{name} must have 1 <= m <= n rows, got shape (m, n) = ({m}, {n})")
    if not np.isfinite(A).all():
        raise InputError(f"{name} contains NaN or infinite entries")
    return A


def select_axes(J: ArrayLike, axes: Axes = "all") -> NDArray[np.float64]:
    """Rows of a 6-row Jacobian: ``"trans"`` (v, rows 0-2), ``"rot"`` (omega, 3-5), ``"all"``."""
    if not isinstance(axes, str) or axes not in _AXES_ROWS:
        raise InputError(f"unknown axes {axes!r}; expected one of 'all', 'trans', 'rot'")
    A = as_real(J, "J")
    if A.ndim < 2 or A.shape[-2] != 6:
        raise InputError(f"axes selection needs a (..., 6, n) Jacobian, got shape {A.shape}")
    return A[..., _AXES_ROWS[axes], :]


def manipulability(J: ArrayLike, axes: Axes = "all") -> NDArray[np.float64] | float:
    """Yoshikawa's measure w = sqrt(det(J J^T)), thesis (2.4), = sigma_1 ... sigma_m.

    Computed from a Gram-Schmidt factorisation of the rows of J, never from the
    determinant of J J^T: w is >= 0, never NaN, and tends to 0 at a singularity
    to rounding level (about 1e-16 |J|^m).

    Args:
        J: Jacobian(s), shape (..., m, n), m <= n. With ``axes`` other than
            ``"all"``, J must have 6 rows [v; omega].
        axes: which rows to use.

    Returns:
        w with shape ``(...)``; a float for a single Jacobian.

    Example:
        >>> import numpy as np
        >>> float(manipulability(np.diag([2.0, 3.0])))
        6.0
    """
    if axes == "all" and type(J) is np.ndarray and J.ndim == 2 and J.dtype == np.float64:
        m, n = J.shape
        if 1 <= m <= n:  # one Jacobian: validate and compute in one kernel call
            finite, w = _kernels.manipulability_single(J)
            if not finite:
                raise InputError("J contains NaN or infinite entries")
            return w
    A = _as_jacobian(select_axes(J, axes) if axes != "all" else J)
    batch = A.shape[:-2]
    flat = np.ascontiguousarray(A.reshape((-1,) + A.shape[-2:]))
    out = np.empty(flat.shape[0])
    _kernels.manipulability_many(flat, out)
    return float(out[0]) if not batch else out.reshape(batch)


def ball_volume(m: int) -> float:
    """d(m) of (2.6): volume of the unit ball in R^m.

    The thesis's two formulas (m even: (2 pi)^(m/2) / (2 4 ... m); m odd:
    2 (2 pi)^((m-1)/2) / (1 3 ... m)) both equal pi^(m/2) / Gamma(m/2 + 1).
    """
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
        raise InputError(f"m must be an integer >= 1, got {m!r}")
    if m % 2 == 0:
        return (2 * math.pi) ** (m // 2) / math.prod(range(2, m + 1, 2))
    return 2 * (2 * math.pi) ** ((m - 1) // 2) / math.prod(range(1, m + 1, 2))


def ellipsoid_volume(J: ArrayLike, axes: Axes = "all") -> NDArray[np.float64] | float:
    """Volume d(m) * w of the manipulability ellipsoid, (2.6)-(2.7), any m."""
    A = _as_jacobian(select_axes(J, axes) if axes != "all" else J)
    return ball_volume(A.shape[-2]) * manipulability(A)


def singular_values(J: ArrayLike, axes: Axes = "all") -> NDArray[np.float64]:
    """Singular values sigma_1 >= ... >= sigma_m, shape (..., m): the ellipsoid's semi-axes."""
    A = _as_jacobian(select_axes(J, axes) if axes != "all" else J)
    return np.linalg.svd(A, compute_uv=False)


def ellipsoid_axes(J: ArrayLike, axes: Axes = "all") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Principal axes of the manipulability ellipsoid, (2.5): ``(sigma, U)``.

    Returns:
        sigma (..., m) and U (..., m, m) whose column i is the unit direction of the
        axis of length sigma_i.
    """
    A = _as_jacobian(select_axes(J, axes) if axes != "all" else J)
    U, s, _ = np.linalg.svd(A, full_matrices=False)
    return s, U


def condition_number(J: ArrayLike, axes: Axes = "all") -> NDArray[np.float64] | float:
    """sigma_max / sigma_min (inf at a singularity), shape (...)."""
    s = singular_values(J, axes)
    with np.errstate(divide="ignore"):
        k = np.where(s[..., -1] > 0, s[..., 0] / np.where(s[..., -1] > 0, s[..., -1], 1.0), np.inf)
    return float(k) if k.ndim == 0 else k


def min_singular_value(J: ArrayLike, axes: Axes = "all") -> NDArray[np.float64] | float:
    """sigma_min, shape (...): distance to the nearest singular Jacobian (2-norm)."""
    s = singular_values(J, axes)[..., -1]
    return float(s) if s.ndim == 0 else s


def null_direction(J: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit null direction (7,) of J (6, 7): the last right singular vector; and the singular values.

    The self-motion tangent at a configuration (up to sign), shared by the self-motion
    tracer (analysis/selfmotion.py) and the posture teacher (geometry/teach.py).
    """
    _, s, Vt = np.linalg.svd(J)
    return Vt[-1], s

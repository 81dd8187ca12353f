"""Rotation log and exp maps and the pose error (batched wrappers of the kernels).

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.kinematics import so3_exp, so3_log
    >>> phi = np.array([0.1, -0.2, 0.3])
    >>> bool(np.allclose(so3_log(so3_exp(phi)), phi))
    True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics import _so3


def so3_log(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vectors (..., 3) (axis times angle in [0, pi]) of rotations (..., 3, 3)."""
    A = np.asarray(R, dtype=np.float64)
    if A.shape[-2:] != (3, 3) or not np.isfinite(A).all():
        raise InputError(f"rotations must be finite (..., 3, 3), got shape {A.shape}")
    flat = np.ascontiguousarray(A.reshape(-1, 3, 3))
    out = np.empty((flat.shape[0], 3))
    _so3.so3_log_many(flat, out)
    return out.reshape((*A.shape[:-2], 3))


def so3_exp(phi: ArrayLike) -> NDArray[np.float64]:
    """Rotations (..., 3, 3) of rotation vectors (..., 3) (Rodrigues)."""
    v = np.asarray(phi, dtype=np.float64)
    if v.shape[-1:] != (3,) or not np.isfinite(v).all():
        raise InputError(f"rotation vectors must be finite (..., 3), got shape {v.shape}")
    flat = np.ascontiguousarray(v.reshape(-1, 3))
    out = np.empty((flat.shape[0], 3, 3))
    _so3.so3_exp_many(flat, out)
    return out.reshape((*v.shape[:-1], 3, 3))


def pose_error(T_target: ArrayLike, T: ArrayLike) -> NDArray[np.float64]:
    """6-vectors [p* - p; log(R* R^T)] (..., 6) that carry poses T to T_target (..., 4, 4).

    The orientation part is the rotation vector in the poses' parent frame, so that
    ``J @ dq = error`` (J with rows [v; omega] in the same frame) is the Newton step.
    """
    Tt = np.asarray(T_target, dtype=np.float64)
    Tc = np.asarray(T, dtype=np.float64)
    shape = np.broadcast_shapes(Tt.shape, Tc.shape)
    if shape[-2:] != (4, 4) or not (np.isfinite(Tt).all() and np.isfinite(Tc).all()):
        raise InputError(f"poses must be finite (..., 4, 4), got shapes {Tt.shape} and {Tc.shape}")
    A = np.ascontiguousarray(np.broadcast_to(Tc, shape).reshape(-1, 4, 4))
    B = np.ascontiguousarray(np.broadcast_to(Tt, shape).reshape(-1, 4, 4))
    E = np.empty((A.shape[0], 6))
    _so3.pose_error_many(A, B, E)
    return E.reshape((*shape[:-2], 6))
